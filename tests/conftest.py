"""Test-wide setup and shared fixtures.

MuJoCo picks its OpenGL backend when `mujoco` is first imported, so the headless EGL backend
must be chosen here, before any test module imports it (a per-file setdefault is too late once
another module has imported mujoco, and rendering then fails with "gladLoadGL error").

The session fixtures build what several tests need once per run: the Panda's Pinocchio model,
the compiled kernels (loaded from numba's disk cache, or compiled, and warmed by one step), and
recorded filter runs of the Panda scenarios on either compute path (`scenario_run`), which the
compiled-path and batched-filter tests compare against.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

# The shortened scenario: the reference moves through the obstacle from 0.5 s to 1.5 s; with a
# fast observer and an 0.8 s hold limit the start phase hands over at step 800, and the QP is
# active from then to the end.
SHORT_ENV = dict(reference_start=0.5, reference_duration=1.0, episode_duration=1.5)
SHORT_FILTER = dict(omega=150.0, max_hold_time=0.8)

# name: (env kwargs, filter kwargs, config preset, steps). Steps cover the paper scenario up to
# past its QP-active window (t ≈ 4.5–5.9 s with the default config, 4.7–6.6 s with the sound
# preset): the start phase ("pass"), the hand-over, the unconstrained steps, the active QP and
# the return to unconstrained; the 7.5 s episode's last second adds no case.
SCENARIOS: dict[str, tuple[dict, dict, str | None, int]] = {
    "paper": ({}, {}, None, 6100),
    "estimate": ({}, {"mass_matrix_at": "estimate"}, None, 6100),
    "sound": ({}, {}, "sound", 6800),
    "peso": ({**SHORT_ENV, "action_delay": 0.005}, {}, None, 1500),
    # start="hold": the hold torque, computed in Python between the compiled call and the
    # observer period
    "hold": (SHORT_ENV, {**SHORT_FILTER, "start": "hold"}, None, 1500),
    # fast_path=False: the compiled QP hands every active step to SafetyQP (PIQP)
    "deferred": (SHORT_ENV, {**SHORT_FILTER, "fast_path": False}, None, 1500),
}


@dataclass
class ScenarioRun:
    """One filtered run of a scenario with the PID nominal (seed 0), step by step."""

    kernels: bool
    u: np.ndarray  # (T, n) u_safe
    status: list[str]
    phase: list[str]
    h: np.ndarray  # (T, K) ĥ
    psi1: np.ndarray  # (T, K)
    z: np.ndarray  # (T, 3, n) ẑ after the step
    codes: list[int] = field(default_factory=list)  # fast_step's codes (low 4 bits), compiled path only


def make_scenario_filter(name: str, kernels: bool | None = None) -> Any:
    """A fresh filtered env of scenario ``name`` (see SCENARIOS)."""
    import gymnasium as gym

    from esocbf_gym import ESOCBFSafetyFilter, FilterConfig
    from esocbf_gym.filter.config import PAPER_PRESET, SOUND_PRESET

    env_kw, filt_kw, preset, _ = SCENARIOS[name]
    # the scenarios exercise the paper's construction (its start phase, hold, PESO) and the sound
    # preset; the certified default has tests of its own (tests/test_certified.py)
    cfg = FilterConfig.from_dict(SOUND_PRESET if preset == "sound" else PAPER_PRESET)
    return ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **env_kw), cfg, kernels=kernels, **filt_kw)


def _record(name: str, kernels: bool) -> ScenarioRun:
    from esocbf_gym.agents import PIDController

    env = make_scenario_filter(name, kernels)
    assert env.kernels is kernels
    codes: list[int] = []
    if kernels:
        run = env.core._fast.run

        def counted(*args):
            r = run(*args)
            codes.append(int(r[0]) & 15)
            return r

        env.core._fast.run = counted
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    rec: dict[str, list] = {k: [] for k in ("u", "status", "phase", "h", "psi1", "z")}
    for _ in range(SCENARIOS[name][3]):
        obs, _, term, trunc, info = env.step(pid.predict(obs)[0])
        sf = info["safety_filter"]
        for key, src in (("u", "u_safe"), ("status", "qp_status"), ("phase", "phase"), ("h", "h_hat"),
                         ("psi1", "psi1"), ("z", "z_hat")):
            rec[key].append(sf[src])
        if term or trunc:
            break
    env.close()
    return ScenarioRun(kernels, np.array(rec["u"]), rec["status"], rec["phase"], np.array(rec["h"]),
                       np.array(rec["psi1"]), np.array(rec["z"]), codes)


@pytest.fixture(scope="session")
def scenario_run():
    """``scenario_run(name, kernels)``: the recorded run (ScenarioRun), made once per session."""
    runs: dict[tuple[str, bool], ScenarioRun] = {}

    def get(name: str, kernels: bool) -> ScenarioRun:
        key = (name, bool(kernels))
        if key not in runs:
            runs[key] = _record(name, bool(kernels))
        return runs[key]

    return get


@pytest.fixture(scope="session")
def panda_model():
    """The Panda's Pinocchio model (end-effector frame "ee"), built once; tests must not change it."""
    from esocbf_gym.envs import MODEL_PATH
    from esocbf_gym.models.robot_model import PinocchioRobotModel

    return PinocchioRobotModel.from_mjcf(MODEL_PATH, "ee")


@pytest.fixture(scope="session")
def compiled_kernels():
    """The compiled kernels (`esocbf_gym.filter._kernels`), loaded or compiled and warmed by one
    compiled filter step, so that the JIT or cache-load cost falls here, once."""
    pytest.importorskip("numba")
    from esocbf_gym.filter import _kernels as kn

    env = make_scenario_filter("paper", kernels=True)
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape))
    env.close()
    return kn
