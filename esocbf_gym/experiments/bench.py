"""`esocbf-gym bench`: what the safety filter costs per step, against MuJoCo's own `mj_step`.

Everything runs in one process on the project's Panda (``envs/assets/panda.xml``) in the paper
scenario (PandaObstacle-v0, PID nominal ``PIDController.from_env``), so the states are the real
ones: the QP is inactive while the arm rests, and intervenes from ≈ 4.5 s to ≈ 6.5 s of the
7.5 s episode. Every number is also given as a ratio to the median ``mj_step`` *of the same run*:
the machine may be shared and absolute microseconds drift, ratios much less.

Measured (after a warm-up episode):

* ``mj_step``: one ``mujoco.mj_step`` of the Panda, on a mirror of the filtered env's state,
  timed every step interleaved with everything else;
* ``filter step``: ``ESOCBFSafetyFilter.step`` minus the inner ``env.step`` (timed by a shim
  just inside the filter), minus the shim's own cost (the median of the same shim around a
  no-op env, timed once per step of the same loop: ``timing_shim_us``), plus the time to free
  the step's ``info["safety_filter"]`` (``info_free_us``; the env's own info is freed outside
  the timed windows, for the filtered env as for its unfiltered twin), i.e. all the filter adds
  per step: checks, observer, margin, model, rows, QP, info; reported over all steps, over the
  steps where the QP was active (some row violated at the clipped nominal:
  ``fast_path``/``optimal``/``relaxed``) and where it was not;
* ``env.step + filter`` and ``env.step (no filter)``: the whole step a user sees, filtered and
  unfiltered (a second, unfiltered env stepped in lockstep);
* the filter's parts, replayed on the recorded states of the episode (each call timed alone,
  interleaved with ``mj_step``): observer update (M⁻¹u from the step's factorisation), margin
  look-up, robot-model terms (M, M⁻¹, G at the measurement, p, J, J̇v at ẑ1, J M⁻¹),
  barrier + joint-limit rows, QP solve, and on the compiled path the step's one compiled call
  (``fast_step``: checks, model, rows, QP, observer period);
* optionally the batched filter (`esocbf_gym.filter.batched`) per environment for N environments.

Usage: ``esocbf-gym bench [--obstacles 10] [--solver piqp] [--episodes 2] [--json out.json]``
(also ``python scripts/bench.py``).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from typing import Any

# Nothing heavy at import: the CLI imports this module to build its parser.

ACTIVE_STATUSES = ("fast_path", "optimal", "relaxed_limits", "relaxed", "fallback_brake")


# ============================================================================================ CLI
def add_arguments(name: str, parser: argparse.ArgumentParser) -> None:
    """Options of ``esocbf-gym bench`` (called by esocbf_gym.cli); numbers are range-checked here."""
    from esocbf_gym.experiments.cli_args import existing_file, output_file, positive_int

    parser.description = __doc__.splitlines()[0]
    parser.add_argument("--obstacles", type=positive_int, nargs="+", default=[1, 10], metavar="K",
                        help="obstacle counts to benchmark, integers >= 1 (the paper's sphere first, the "
                             "others off the path); default: 1 10")
    parser.add_argument("--solver", default="piqp",
                        help="FilterConfig.solver: a built-in or an installed qpsolvers backend (default piqp)")
    parser.add_argument("--config", type=existing_file, default=None, metavar="YAML",
                        help="FilterConfig YAML to start from for the single-filter runs (e.g. "
                             "configs/sound.yaml); the other options override it (default: FilterConfig(); "
                             "the batched runs always use FilterConfig())")
    parser.add_argument("--episodes", type=positive_int, default=2,
                        help="timed episodes of 7500 steps per configuration, after one warm-up episode "
                             "(an integer >= 1, default 2)")
    parser.add_argument("--batch", type=positive_int, nargs="*", default=[1, 8, 64], metavar="N",
                        help="environment counts for the batched filter, integers >= 1 (default 1 8 64; "
                             "none: skip)")
    parser.add_argument("--batch-steps", type=positive_int, default=7500,
                        help="steps per batched run (an integer >= 1, default 7500)")
    parser.add_argument("--mass-matrix-at", choices=["measured", "estimate"], default=None,
                        help="FilterConfig.mass_matrix_at for the live runs (default: the config's)")
    parser.add_argument("--no-accel-rows", action="store_true",
                        help="FilterConfig.accel_limit_scale=0 (barrier rows only)")
    parser.add_argument("--backend", choices=["auto", "numba", "python"], default="auto",
                        help="the filter's compute backend (ESOCBFSafetyFilter(kernels=...))")
    parser.add_argument("--arm", nargs="*", default=[], metavar="SxK",
                        help="whole-arm runs: S arm collision spheres (the end-effector point and S − 1 of the "
                             "Panda's spheres spread along the links) against the first K obstacles, e.g. 10x10 "
                             "(default: none)")
    parser.add_argument("--json", type=output_file, default=None, metavar="FILE",
                        help="write the results as JSON")
    parser.add_argument("--quick", action="store_true", help="short episodes (smoke test)")


def _check_setup(args: argparse.Namespace) -> Any:
    """Build the first configuration's filter once, so that a bad --config, --solver or --backend
    is reported (naming it) before anything is timed or written; returns the FilterConfig."""
    from esocbf_gym.exceptions import SolverNotAvailableError
    from esocbf_gym.experiments.cli_args import UsageError, load_filter_config, one_line

    config = load_filter_config("--config", args.config) if args.config is not None else None
    try:
        env, _, plain = _make_filtered(args.obstacles[0], args.solver, args.mass_matrix_at,
                                       not args.no_accel_rows, args.backend, config)
    except SolverNotAvailableError as exc:
        raise UsageError("--solver", one_line(exc)) from None
    except ValueError as exc:
        text = one_line(exc)
        if args.backend == "numba" and "kernels" in text:
            raise UsageError("--backend", f"'numba' is not available here ({text}); use auto or python") from None
        if config is not None:
            raise UsageError("--config", f"{args.config}: {text}") from None
        raise
    env.close()
    plain.close()
    return config


def run(name: str, args: argparse.Namespace) -> int:
    """Entry point of ``esocbf-gym bench``."""
    config = _check_setup(args)
    res = benchmark(
        obstacles=args.obstacles, solver=args.solver, episodes=args.episodes, batch=args.batch,
        batch_steps=args.batch_steps, mass_matrix_at=args.mass_matrix_at,
        accel_rows=not args.no_accel_rows, backend=args.backend, quick=args.quick, config=config,
        arm=_arm_sizes(args.arm),
    )
    print(format_table(res))
    if args.json is not None:
        from esocbf_gym.experiments.cli_args import OutputGuard
        from esocbf_gym.io import atomic_write_text

        with OutputGuard(args.json.parent):
            atomic_write_text(args.json, json.dumps(res, indent=1))
        print(f"wrote {args.json}")
    return 0


def _arm_sizes(specs: list[str]) -> list[tuple[int, int]]:
    """"SxK" strings of --arm as (S, K) pairs, both ≥ 1 (UsageError naming --arm otherwise)."""
    from esocbf_gym.experiments.cli_args import UsageError

    out = []
    for text in specs:
        try:
            S, K = (int(x) for x in str(text).lower().split("x"))
        except ValueError:
            raise UsageError("--arm", f"{text!r} is not SxK (e.g. 10x10)") from None
        if S < 1 or K < 1:
            raise UsageError("--arm", f"{text!r}: S and K must be >= 1")
        out.append((S, K))
    return out


def _arm_spheres(count: int) -> Any:
    """The end-effector point and count − 1 of the Panda's moving collision spheres, evenly spread
    over the set (so over the links, base to hand), as a `CollisionSpheres`."""
    import numpy as np

    from esocbf_gym.envs.spec import CollisionSpheres, panda_collision_spheres

    full = panda_collision_spheres()
    moving = [i for i in full.moving if full.links[i] != "ee"]
    ee = [i for i in full.moving if full.links[i] == "ee"]
    if count - 1 > len(moving):
        raise ValueError(f"--arm: the Panda has {len(moving) + 1} moving spheres, asked for {count}")
    pick = [moving[int(round(j))] for j in np.linspace(0, len(moving) - 1, count - 1)] if count > 1 else []
    idx = sorted(pick) + ee
    return CollisionSpheres(tuple(full.bodies[i] for i in idx), full.centers[idx], full.radii[idx],
                            tuple(full.links[i] for i in idx), full.static[idx])


# ============================================================================================ stats
def _stats(us: Any, ref: float) -> dict[str, float]:
    import numpy as np

    us = np.asarray(us, dtype=float)
    if us.size == 0:
        return {"n": 0}
    med, p90, p99 = np.percentile(us, [50, 90, 99])
    mx = float(us.max())
    return {
        "n": int(us.size), "median_us": float(med), "p90_us": float(p90), "p99_us": float(p99),
        "max_us": mx, "mean_us": float(us.mean()),
        "median_x": float(med / ref), "p90_x": float(p90 / ref), "p99_x": float(p99 / ref), "max_x": mx / ref,
    }


# ============================================================================================ scenario
def _extra_obstacles(k: int):
    """The paper's sphere plus k − 1 spheres of the same radius off the reference path (deterministic)."""
    import numpy as np

    from esocbf_gym.envs.spec import PAPER_OBSTACLE_CENTER, PAPER_OBSTACLE_RADIUS

    centers = [np.asarray(PAPER_OBSTACLE_CENTER, float)]
    # a ring around the path's start/end region, 0.25-0.35 m away from the paper's obstacle
    for i in range(k - 1):
        ang = 2 * np.pi * i / max(1, k - 1)
        centers.append(np.array([0.35 + 0.3 * np.cos(ang), 0.3 * np.sin(ang), 0.2 + 0.05 * (i % 3)]))
    return np.array(centers), np.full(k, float(PAPER_OBSTACLE_RADIUS))


class _Timed:
    """Shim just inside the filter: times the inner env.step (perf_counter_ns)."""

    def __init__(self, env: Any) -> None:
        import gymnasium as gym

        class Shim(gym.Wrapper):
            last_ns = 0

            def step(self, action):  # noqa: ANN001, ANN202
                t0 = time.perf_counter_ns()
                out = self.env.step(action)
                self.last_ns = time.perf_counter_ns() - t0
                return out

        self.env = Shim(env)


def _noop_shim() -> Any:
    """The timing shim around a no-op env: timed like the filter's inner env.step in the live
    loop (once per step, in the same cache state), it gives the shim's own cost (its frame,
    clock reads and attribute store), whose median is subtracted from the filter step."""
    import gymnasium as gym
    import numpy as np

    class Noop(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (1,))
        action_space = gym.spaces.Box(-1.0, 1.0, (1,))
        _out = (np.zeros(1), 0.0, False, False, {})

        def step(self, action):  # noqa: ANN001, ANN202
            return self._out

    return _Timed(Noop()).env


def _make_filtered(k: int, solver: str, mass_matrix_at: str | None, accel_rows: bool, backend: str,
                   config: Any = None, spheres: int | None = None):
    import gymnasium as gym

    import esocbf_gym  # noqa: F401
    from esocbf_gym import ESOCBFSafetyFilter, FilterConfig

    centers, radii = _extra_obstacles(k)
    arm = {} if spheres is None else {"safety_geometry": "arm", "collision_spheres": _arm_spheres(spheres)}
    inner = gym.make("esocbf_gym/PandaObstacle-v0", obstacle_center=centers, obstacle_radius=radii, **arm)
    shim = _Timed(inner).env
    over: dict[str, Any] = {"solver": solver}
    if mass_matrix_at is not None:
        over["mass_matrix_at"] = mass_matrix_at
    if not accel_rows:
        over["accel_limit_scale"] = 0.0
    kw = {} if backend == "auto" else {"kernels": backend == "numba"}
    if config is None:
        cfg = FilterConfig(**over)
    else:
        base = config if isinstance(config, FilterConfig) else FilterConfig.from_yaml(config)
        cfg = base.replace(**over)
    try:
        env = ESOCBFSafetyFilter(shim, cfg, **kw)
    except TypeError:  # a filter without the kernels option
        env = ESOCBFSafetyFilter(shim, cfg)
    plain = gym.make("esocbf_gym/PandaObstacle-v0", obstacle_center=centers, obstacle_radius=radii, **arm)
    return env, shim, plain


def _live(env: Any, shim: Any, plain: Any, episodes: int, quick: bool, record: bool):
    """Run the filtered env, an unfiltered twin and a mirrored mj_step in lockstep."""
    import mujoco
    import numpy as np

    from esocbf_gym.agents import PIDController

    base = env.unwrapped
    m = base.model
    mirror = mujoco.MjData(m)
    pid, pid_plain = PIDController.from_env(env), PIDController.from_env(plain)
    clock = time.perf_counter_ns
    out: dict[str, list] = {k: [] for k in ("mj", "outer", "inner", "plain", "status", "phase", "t", "shim", "sf_free")}
    noop = _noop_shim()
    rec: list[dict[str, Any]] = []
    max_steps = None
    for ep in range(episodes):
        pid.reset()
        pid_plain.reset()
        obs, _ = env.reset(seed=ep)
        obs_p, _ = plain.reset(seed=ep)
        done = done_p = False
        steps = 0
        while not done:
            action, _ = pid.predict(obs)
            t5 = clock()
            noop.step(action)
            t6 = clock()
            out["shim"].append(((t6 - t5) - noop.last_ns) / 1e3)
            # the filter's inputs at this step, for the component replay
            if record:
                f = env
                rec.append({"k": f.core._k, "q": f._q_k.copy(), "z": f.observer.z_hat.copy(),
                            "qprev": f.observer._qprev.copy(), "u_nom": np.array(action, float),
                            "phase": f.core._phase})
            # reference mj_step on a copy of the true state
            mirror.qpos[:] = base.data.qpos
            mirror.qvel[:] = base.data.qvel
            mirror.ctrl[:] = base.data.ctrl
            mirror.qfrc_applied[:] = base.data.qfrc_applied
            t0 = clock()
            mujoco.mj_step(m, mirror)
            t1 = clock()
            obs, _, term, trunc, info = env.step(action)
            t2 = clock()
            if not done_p:
                a_p, _ = pid_plain.predict(obs_p)
                t3 = clock()
                obs_p, _, term_p, trunc_p, _ = plain.step(a_p)
                t4 = clock()
                out["plain"].append((t4 - t3) / 1e3)
                done_p = term_p or trunc_p
            sf = info["safety_filter"]
            out["mj"].append((t1 - t0) / 1e3)
            out["outer"].append((t2 - t1) / 1e3)
            out["inner"].append(shim.last_ns / 1e3)
            out["status"].append(sf["qp_status"])
            out["phase"].append(sf["phase"])
            out["t"].append(sf["t"])
            if record:
                rec[-1]["u"] = np.array(sf["u_safe"], float)
                rec[-1]["status"] = sf["qp_status"]
            done = term or trunc
            # Freeing results: the env's own info (7 arrays) is freed outside the timed windows,
            # as the unfiltered twin's is; freeing the filter's info["safety_filter"] is the
            # filter's cost, timed here and added to its step.
            del sf
            own = info.pop("safety_filter")
            del info
            t5 = clock()
            del own
            out["sf_free"].append((clock() - t5) / 1e3)
            steps += 1
            if max_steps is not None and steps >= max_steps:
                break
        record = False  # the replay needs one episode
    return out, rec


def _replay(env: Any, rec: list[dict[str, Any]], reps: int):
    """Time the filter's parts on recorded states, each call alone, interleaved with mj_step."""
    import mujoco
    import numpy as np

    f = env
    base = env.unwrapped
    m = base.model
    mirror = mujoco.MjData(m)
    mujoco.mj_resetData(m, mirror)
    mirror.qpos[:7] = base.q0
    clock = time.perf_counter_ns
    parts = f._bench_parts() if hasattr(f, "_bench_parts") else None
    if parts is None:
        return {}
    names = list(parts["order"])
    times: dict[str, list[float]] = {k: [] for k in ["mj_step"] + names}
    qp_active: list[float] = []
    qp_free: list[float] = []
    for _ in range(reps):
        for r in rec:
            if r["phase"] != "active":
                continue
            parts["load"](r)
            t0 = clock()
            mujoco.mj_step(m, mirror)
            times["mj_step"].append((clock() - t0) / 1e3)
            if mirror.time > 0.5:
                mujoco.mj_resetData(m, mirror)
                mirror.qpos[:7] = base.q0
            for name in names:
                fn = parts[name]
                t0 = clock()
                fn()
                dt = (clock() - t0) / 1e3
                times[name].append(dt)
                if name == "qp":
                    (qp_active if r["status"] in ACTIVE_STATUSES else qp_free).append(dt)
    ref = float(np.median(times["mj_step"]))
    res = {name: _stats(v, ref) for name, v in times.items()}
    res["qp (QP active)"] = _stats(qp_active, ref)
    res["qp (unconstrained)"] = _stats(qp_free, ref)
    res["_order"] = ["mj_step"] + names + ["qp (QP active)", "qp (unconstrained)"]
    res["_labels"] = parts.get("labels", {})
    return res


def _batched(n_envs: int, steps: int, solver: str, backend: str, mass_matrix_at: str | None = None):
    """Per-environment cost of the batched filter for n_envs Panda environments."""
    return bench_batched(n_envs, steps, solver=solver, backend=backend, mass_matrix_at=mass_matrix_at)


def benchmark(obstacles=(1, 10), solver="piqp", episodes=2, batch=(1, 8, 64), batch_steps=7500,
              mass_matrix_at=None, accel_rows=True, backend="auto", quick=False, config=None,
              arm=()) -> dict[str, Any]:
    """Run the benchmark; ``config``: a FilterConfig, or the path of its YAML, to start from; ``arm``:
    (S, K) whole-arm runs (S arm spheres against K obstacles, every pair with rows), keyed
    "arm S=.. K=..", measured in the same process as the point runs."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco
    import numpy as np

    import esocbf_gym

    res: dict[str, Any] = {
        "meta": {
            "python": platform.python_version(), "numpy": np.__version__, "mujoco": mujoco.__version__,
            "esocbf_gym": esocbf_gym.__version__, "machine": platform.machine(), "processor": platform.processor(),
            "cpus": os.cpu_count(), "solver": solver, "episodes": episodes, "accel_rows": accel_rows,
            "mass_matrix_at": mass_matrix_at, "backend": backend, "quick": quick,
            "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        },
        "runs": {},
    }
    for k, spheres in [(k, None) for k in obstacles] + [(K, S) for S, K in arm]:
        env, shim, plain = _make_filtered(k, solver, mass_matrix_at, accel_rows, backend, config, spheres)
        res["meta"].setdefault("kernels", getattr(env, "kernels", False))
        res["meta"].setdefault("config", env.config.to_dict())
        # warm-up episode (JIT, caches), which also records the filter's inputs for the parts'
        # replay: recording in a timed episode would add its copies to the timed loop
        _, rec = _live(env, shim, plain, 1, True, True)
        live, _ = _live(env, shim, plain, 1 if quick else max(1, episodes), quick, False)
        mj = np.asarray(live["mj"])
        ref = float(np.median(mj))
        shim_us = float(np.median(live["shim"]))
        filt = np.asarray(live["outer"]) - np.asarray(live["inner"]) - shim_us + np.asarray(live["sf_free"])
        st = np.asarray(live["status"])
        ph = np.asarray(live["phase"])
        act = np.isin(st, ACTIVE_STATUSES)
        run: dict[str, Any] = {
            "mj_step_median_us": ref,
            "timing_shim_us": shim_us,
            "info_free_us": float(np.median(live["sf_free"])),
            "status_counts": {s: int(c) for s, c in zip(*np.unique(st, return_counts=True))},
            "live": {
                "mj_step": _stats(mj, ref),
                "filter step": _stats(filt, ref),
                "filter step (active phase)": _stats(filt[ph == "active"], ref),
                "filter step (QP active)": _stats(filt[act], ref),
                "filter step (QP unconstrained)": _stats(filt[(ph == "active") & ~act], ref),
                "filter step (start phase, pass)": _stats(filt[ph == "start"], ref),
                "env.step + filter": _stats(live["outer"], ref),
                "env.step (no filter)": _stats(live["plain"], ref),
            },
        }
        qp_t = [(i, s) for i, s in enumerate(st)]
        active_t = np.asarray(live["t"])[act]
        if active_t.size:
            run["qp_active_window_s"] = [float(active_t.min()), float(active_t.max())]
        run["parts"] = _replay(env, rec, 1 if quick else 3)
        if spheres is not None:
            run["pairs"] = int(env.core.pair_barrier.n_pairs)
        res["runs"][f"K={k}" if spheres is None else f"arm S={spheres} K={k}"] = run
        env.close()
        plain.close()
        del qp_t
    res["batched"] = {}
    for nb in batch or ():
        r = _batched(nb, 500 if quick else batch_steps, solver, backend, mass_matrix_at)
        if r is not None:
            res["batched"][f"N={nb}"] = r
    res["targets"] = _targets(res)
    return res


def _targets(res: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    runs = res["runs"]

    def add(label, value, limit):
        out.append({"target": label, "value_x": value, "limit_x": limit,
                    "met": (value is not None and value <= limit)})

    if "K=1" in runs:
        f = runs["K=1"]["live"]["filter step"]
        add("filter step, 1 obstacle: median ≤ 2 × mj_step", f.get("median_x"), 2.0)
        add("filter step, 1 obstacle: p99 ≤ 10 × mj_step", f.get("p99_x"), 10.0)
    if "K=10" in runs:
        f = runs["K=10"]["live"]["filter step"]
        add("filter step, 10 obstacles: median ≤ 4 × mj_step", f.get("median_x"), 4.0)
    for key, r in runs.items():
        if key.startswith("arm S=10 K=10"):
            f = r["live"]["filter step"]
            add("filter step, 10 arm spheres x 10 obstacles: median ≤ 4 × mj_step", f.get("median_x"), 4.0)
            add("filter step, 10 arm spheres x 10 obstacles: p99 ≤ 15 × mj_step", f.get("p99_x"), 15.0)
    b = res.get("batched", {}).get("N=64")
    if b:
        add("batched N=64: per-env filter cost (median) ≤ 1 × mj_step", b["per_env_filter"].get("median_x"), 1.0)
    return out


# ============================================================================================ output
def _row(name: str, s: dict[str, float]) -> str:
    if not s or s.get("n", 0) == 0:
        return f"| {name} | – | – | – | – | – | – | 0 |"
    return (f"| {name} | {s['median_us']:.1f} | {s['p90_us']:.1f} | {s['p99_us']:.1f} | {s['max_us']:.0f} | "
            f"{s['median_x']:.2f} | {s['p99_x']:.2f} | {s['n']} |")


HEADER = ("| what | median µs | p90 µs | p99 µs | max µs | median / mj_step | p99 / mj_step | n |\n"
          "|---|---:|---:|---:|---:|---:|---:|---:|")


def format_table(res: dict[str, Any]) -> str:
    meta = res["meta"]
    lines = [f"esocbf-gym bench: python {meta['python']}, numpy {meta['numpy']}, mujoco {meta['mujoco']}, "
             f"{meta['cpus']} cpus, solver {meta['solver']}, kernels {meta.get('kernels')}, "
             f"accel rows {meta['accel_rows']}, {meta['date']}"]
    for key, run in res["runs"].items():
        lines.append("")
        win = run.get("qp_active_window_s")
        counts = {str(k): v for k, v in run["status_counts"].items()}
        lines.append(f"### {key} (mj_step median {run['mj_step_median_us']:.2f} µs; timing shim "
                     f"{run.get('timing_shim_us', 0.0):.2f} µs subtracted from the filter step, freeing "
                     f"info[\"safety_filter\"] {run.get('info_free_us', 0.0):.2f} µs added; statuses {counts}"
                     + (f"; QP active between {win[0]:.2f} s and {win[1]:.2f} s)" if win else ")"))
        lines.append("")
        lines.append(HEADER)
        for name, s in run["live"].items():
            lines.append(_row(name, s))
        parts = run.get("parts") or {}
        labels = parts.get("_labels", {})
        for name in parts.get("_order", []):
            lines.append(_row(f"part: {labels.get(name, name)}", parts[name]))
    if res.get("batched"):
        lines.append("")
        lines.append("### batched filter (per environment, one obstacle)")
        lines.append("")
        lines.append(HEADER)
        for key, b in res["batched"].items():
            lines.append(_row(f"{key}: mj_step (one env)", b["mj_step"]))
            lines.append(_row(f"{key}: filter per env", b["per_env_filter"]))
            if "per_env_vector_step" in b:
                lines.append(_row(f"{key}: vector env.step + filter, per env", b["per_env_vector_step"]))
    if res.get("targets"):
        lines.append("")
        lines.append("| target | measured (× mj_step) | met |")
        lines.append("|---|---:|---|")
        for t in res["targets"]:
            v = t["value_x"]
            lines.append(f"| {t['target']} | {'–' if v is None else f'{v:.2f}'} | {'yes' if t['met'] else 'no'} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m esocbf_gym.experiments.bench ...``: the same as ``esocbf-gym bench ...``."""
    from esocbf_gym.experiments.cli_args import ArgumentParser, debug_requested, report

    argv = list(sys.argv[1:] if argv is None else argv)
    parser = ArgumentParser(prog="esocbf-gym bench")
    parser.add_argument("--debug", action="store_true", help="on an error, also print the Python traceback")
    add_arguments("bench", parser)
    try:
        return run("bench", parser.parse_args(argv))
    except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - every error ends in one line
        return report(exc, parser.prog, debug=debug_requested(argv))




def bench_batched(n_envs: int, steps: int, *, solver: str = "piqp", backend: str = "auto",
                  mass_matrix_at: str | None = None) -> dict[str, Any] | None:
    """Per-environment cost of the batched filter for n_envs PandaObstacle-v0 environments
    driven by their PIDs (the paper scenario, shifted in time per environment so that QP-active
    and inactive steps mix), interleaved with one mj_step per batch step."""
    import gymnasium as gym
    import numpy as np

    import esocbf_gym  # noqa: F401
    from esocbf_gym import ESOCBFSafetyFilter, FilterConfig
    from esocbf_gym.agents import PIDController
    from esocbf_gym.filter.batched import BatchedSafetyFilter

    if backend == "python":
        return None
    over = {"solver": solver} if mass_matrix_at is None else {"solver": solver, "mass_matrix_at": mass_matrix_at}
    from esocbf_gym.filter.config import PAPER_PRESET

    # the fused batched filter serves the paper, sound and none margins (the certified default runs
    # per environment): the paper's construction
    tmpl = ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"), FilterConfig(**{**PAPER_PRESET, **over}))
    if not tmpl.kernels:
        return None
    import mujoco as mj

    envs = [gym.make("esocbf_gym/PandaObstacle-v0").unwrapped for _ in range(n_envs)]
    pids = [PIDController.from_env(e) for e in envs]
    bf = BatchedSafetyFilter(tmpl, n_envs)
    m = envs[0].model
    mirror = mj.MjData(m)
    clock = time.perf_counter_ns
    n = bf.n
    obs = np.zeros((n_envs, n))
    for i, e in enumerate(envs):
        o, _ = e.reset(seed=i)
        obs[i] = o
        bf.reset_env(i, o)
    # environment i starts lag_i steps late, so that at any time some are resting, some pass the
    # obstacle (QP active) and some track freely; timing starts once all have started
    lag = np.array([(i * 7500) // n_envs for i in range(n_envs)]) if n_envs > 1 else np.zeros(1, int)
    t_filter, t_mj, t_env = [], [], []
    statuses: list[str] = []
    u_nom = np.zeros((n_envs, n))
    for step in range(steps + int(lag.max())):
        mask = step >= lag
        for i in np.flatnonzero(mask):
            u_nom[i], _ = pids[i].predict(obs[i])
        t0 = clock()
        u = bf.filter(u_nom, mask)
        t1 = clock()
        done = []
        for i in np.flatnonzero(mask):
            o, _, term, trunc, _ = envs[i].step(u[i])
            obs[i] = o
            if term or trunc:
                done.append(i)
        t2 = clock()
        bf.advance(obs, mask)
        t3 = clock()
        for i in done:
            o, _ = envs[i].reset()
            pids[i].reset()
            obs[i] = o
            bf.reset_env(i, o)
        mirror.qpos[:] = envs[0].data.qpos
        mirror.qvel[:] = envs[0].data.qvel
        mirror.ctrl[:] = envs[0].data.ctrl
        mirror.qfrc_applied[:] = envs[0].data.qfrc_applied
        t4 = clock()
        mj.mj_step(m, mirror)
        t5 = clock()
        if mask.all():
            statuses.extend(bf.statuses.tolist())
            t_filter.append((t1 - t0 + t3 - t2) / 1e3 / n_envs)
            t_mj.append((t5 - t4) / 1e3)
            t_env.append((t2 - t1) / 1e3 / n_envs)
    ref = float(np.median(t_mj))
    counts = {str(k): int(v) for k, v in zip(*np.unique(np.asarray(statuses, dtype=str), return_counts=True))} \
        if statuses else {}
    return {"n_envs": n_envs, "steps": len(t_filter), "mj_step": _stats(t_mj, ref),
            "per_env_filter": _stats(t_filter, ref), "per_env_env_step": _stats(t_env, ref),
            "kernels": True, "status_counts": counts}


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
