"""Filter step cost by robot-model backend, side by side in one run: Pinocchio vs MuJoCo models of
the same arm, each on the compiled and on the Python path (`SafetyFilterCore.step` alone, on
measurements recorded from a PD episode of the arm, so both see the same inputs, the four filters
taking turns 100 steps at a time so that the machine's load falls on all alike), with the
filter's default configuration (the certified mode; the paper's construction where an arm's
control period is too slow for the certified bound, said in the row).

Arms: the project's Panda, the 3-joint example arm (geom masses, ``envs/assets/arm3.xml``),
Gymnasium's Pusher-v5 (its MuJoCo model with the object and goal joints held; the Pinocchio model
from its MJCF with those bodies removed, i.e. the same arm) and robosuite's Lift (robosuite's
Panda as the MuJoCo model; the Pinocchio reference is the project's Panda MJCF, the same robot).

    python scripts/bench_models.py [--steps 3000] [--arms panda,arm3,pusher,lift] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from esocbf_gym import MuJoCoRobotModel, PinocchioRobotModel
from esocbf_gym.envs.arm3 import ARM3_JOINTS, ARM3_Q0, ARM3_XML
from esocbf_gym.envs.spec import MODEL_PATH, PANDA_Q0, PANDA_QDD_MAX, PANDA_TORQUE_LIMITS
from esocbf_gym.filter.core import SafetyFilterCore
from esocbf_gym.io import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
ARMS = ("panda", "arm3", "pusher", "lift")


def _pusher():
    import gymnasium as gym

    from esocbf_gym.adapters.gymnasium_mujoco import PUSHER_JOINTS

    env = gym.make("Pusher-v5")
    base = env.unwrapped
    src = Path(base.fullpath)
    tree = ET.parse(src)
    world = tree.getroot().find("worldbody")
    for body in list(world.findall("body")):
        if body.get("name") in ("object", "goal"):
            world.remove(body)
    tmp = Path(tempfile.mkdtemp()) / "pusher_arm.xml"
    tree.write(tmp)
    mj = MuJoCoRobotModel(base.model, list(PUSHER_JOINTS), ee_body="tips_arm")
    pin = PinocchioRobotModel.from_mjcf(str(tmp), "tips_arm")
    tau = np.abs(base.model.actuator_ctrlrange[:, 1]) * np.abs(base.model.actuator_gear[:, 0])
    q0 = np.zeros(7)
    q0[3], q0[5] = -0.5, -0.3  # inside the elbow's and wrist's ranges [-2.32, 0], [-1.09, 0]
    return "Pusher-v5 (gymnasium)", mj, pin, q0, tau, float(base.dt), None


def _lift():
    from esocbf_gym.adapters.robosuite import make_robosuite_env

    env = make_robosuite_env("Lift")
    base = env.unwrapped if hasattr(env, "unwrapped") else env
    rs = getattr(env, "env", base)
    robot = rs.robots[0]
    gripper = robot.gripper["right"] if isinstance(robot.gripper, dict) else robot.gripper
    mj = MuJoCoRobotModel(rs.sim.model._model, robot.robot_joints, ee_site=gripper.important_sites["grip_site"])
    pin = PinocchioRobotModel.from_mjcf(MODEL_PATH, "ee")
    return ("Lift (robosuite Panda)", mj, pin, np.asarray(PANDA_Q0, float), np.asarray(PANDA_TORQUE_LIMITS, float),
            float(rs.control_timestep), np.asarray(PANDA_QDD_MAX, float))


def _arms(selected):
    if "panda" in selected:
        yield ("Panda (project MJCF)", MuJoCoRobotModel(MODEL_PATH, None, ee_site="ee"),
               PinocchioRobotModel.from_mjcf(MODEL_PATH, "ee"), np.asarray(PANDA_Q0, float),
               np.asarray(PANDA_TORQUE_LIMITS, float), 1e-3, np.asarray(PANDA_QDD_MAX, float))
    if "arm3" in selected:
        yield ("3-joint arm (geom masses)", MuJoCoRobotModel(ARM3_XML, list(ARM3_JOINTS), ee_site="ee"),
               PinocchioRobotModel.from_mjcf(ARM3_XML, "ee"), np.asarray(ARM3_Q0, float),
               np.array([40.0, 40.0, 20.0]), 1e-3, None)
    if "pusher" in selected:
        yield _pusher()
    if "lift" in selected:
        yield _lift()


def _inputs(model, q0, tau, dt, steps):
    """Measurements and nominal torques of an unfiltered episode of the MuJoCo model's own arm
    (torques applied on its dofs, the rest of the scene as it is): a computed-torque joint PD along
    a joint-space sweep (so q and u are consistent, as the observer expects)."""
    import mujoco

    m = model.mj_model  # stepped with its own MjData: the model's data stays untouched
    d = mujoco.MjData(m)
    d.qpos[model.qpos_adr] = q0
    mujoco.mj_forward(m, d)
    sub = max(1, int(round(dt / m.opt.timestep)))
    qs, us = np.zeros((steps, model.n)), np.zeros((steps, model.n))
    q_prev = q0.copy()
    w = min(20.0, 0.2 / dt)
    for k in range(steps):
        q = d.qpos[model.qpos_adr].copy()
        q_ref = q0 + 0.2 * np.sin(2.0 * np.pi * 0.3 * k * dt) * np.ones(model.n)
        t = model.compute(q, (q - q_prev) / dt)
        u = np.clip(t.G + t.M @ (w * w * (q_ref - q) - 2.0 * w * (q - q_prev) / dt), -tau, tau)
        qs[k], us[k] = q, u
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[model.dof_adr] = u
        d.ctrl[:] = 0.0
        for _ in range(sub):
            mujoco.mj_step(m, d)
        q_prev = q
    return qs, us


def time_core(core, qs, us) -> float:
    core.reset(qs[0])
    ts = np.empty(len(qs))
    for k in range(len(qs)):
        t0 = time.perf_counter_ns()
        core.step(qs[k], us[k])
        ts[k] = time.perf_counter_ns() - t0
    return float(np.median(ts[len(ts) // 10:]) / 1e3)


def time_interleaved(cores, qs, us, chunk: int = 100) -> dict:
    """Median µs per step of each core over the same episode, the cores taking turns chunk by chunk,
    so that a change of the machine's load during the run falls on all of them alike."""
    for core in cores.values():
        core.reset(qs[0])
    ts = {key: [] for key in cores}
    for start in range(0, len(qs), chunk):
        for key, core in cores.items():
            for k in range(start, min(start + chunk, len(qs))):
                t0 = time.perf_counter_ns()
                core.step(qs[k], us[k])
                ts[key].append(time.perf_counter_ns() - t0)
    skip = len(qs) // 10
    return {key: float(np.median(v[skip:]) / 1e3) for key, v in ts.items()}


def _core(model, centre, tau, dt, qdd, kernels):
    """The default (certified) filter; the paper's construction where the certified bound refuses
    the arm's control period."""
    try:
        return SafetyFilterCore(model, [(centre, 0.02)], torque_limits=tau, dt=dt, accel_limits=qdd,
                                kernels=kernels), "certified"
    except ValueError:
        return SafetyFilterCore(model, [(centre, 0.02)], torque_limits=tau, dt=dt, accel_limits=qdd,
                                kernels=kernels, margin="paper", start="relaxed", omega=min(50.0, 0.3 / dt),
                                k1=10.0, k2=5.0, mu1=1e-3, mu2=10.0), "paper"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--arms", default=",".join(ARMS), help=f"comma-separated, of {', '.join(ARMS)}")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    selected = [a.strip() for a in args.arms.split(",") if a.strip()]
    for a in selected:
        if a not in ARMS:
            ap.error(f"--arms: unknown arm {a!r} (known: {', '.join(ARMS)})")
    rows = []
    warnings.simplefilter("ignore", RuntimeWarning)
    for name, mj, pin, q0, tau, dt, qdd in _arms(selected):
        models = {"Pinocchio": pin, "MuJoCo": mj}
        qs, us = _inputs(mj, q0, tau, dt, args.steps)
        # an obstacle next to the swept path: the rows are active for part of the episode
        p0 = mj.ee_position(q0)
        mid = mj.ee_position(qs[len(qs) // 4])
        centre = mid + 0.04 * (mid - p0) / max(1e-9, np.linalg.norm(mid - p0))
        cores, modes = {}, {}
        for label, model in models.items():
            for kernels in (True, False):
                core, mode = _core(model, centre, tau, dt, qdd, kernels)
                time_core(core, qs[:200], us[:200])  # warm-up (compile / caches)
                cores[(label, kernels)], modes[(label, kernels)] = core, mode
        res = time_interleaved(cores, qs, us)
        base = res[("Pinocchio", True)]
        for (label, kernels), us_med in res.items():
            rows.append({"arm": name, "model": label, "path": "compiled" if kernels else "python",
                         "margin": modes[(label, kernels)], "dt_s": dt,
                         "median_us": round(us_med, 2), "ratio_to_pinocchio_compiled": round(us_med / base, 3)})
    print(f"{'arm':<28} {'model':<10} {'path':<9} {'margin':<10} {'median µs':>10} {'× Pinocchio compiled':>21}")
    for r in rows:
        print(f"{r['arm']:<28} {r['model']:<10} {r['path']:<9} {r['margin']:<10} {r['median_us']:>10.2f} "
              f"{r['ratio_to_pinocchio_compiled']:>21.2f}")
    if args.json:
        atomic_write_text(args.json, json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
