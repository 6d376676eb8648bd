r"""``esocbf-gym tune ENV --out DIR``: a Ray Tune search over the filter's parameters for one environment.

    esocbf-gym tune Pusher-v5 --out results/tune_pusher --samples 32 --num-cpus 2
    esocbf-gym tune robosuite:Lift --out results/tune_lift --samples 24
    esocbf-gym tune PandaObstacle-v0 --out results/tune_panda --episodes 6

The search minimises the filter's *conservatism* subject to **zero violations** on a randomized
campaign of the environment, starting from its hand-tuned preset (always the first point tried):

| ENV | preset | campaign (episode i drawn from (seed, i)) | conservatism (minimised) |
|---|---|---|---|
| ``Pusher-v5`` | `gymnasium_mujoco.PRESETS["PusherEnv"]` | joint PD towards a random goal through a sphere at a random place on the path (radius 4-6 cm), Gaussian torque noise (std 0.1-0.3 N·m), 160 steps at 20 Hz | task cost lost: mean over the episode of ‖q_goal − q‖ (rad), filtered minus unfiltered |
| ``robosuite:Lift`` | `robosuite.RECOMMENDED_FILTER` | gravity-compensated joint PD towards a random goal through a sphere (radius 4-6 cm), torque noise 5-15 % of the limit, 1.5 s at 500 Hz | the same |
| ``PandaObstacle-v0`` | what ``ESOCBFSafetyFilter(env)`` resolves to | the campaign's envelope (``configs/campaigns/default.yaml``), nominals PID and jitter | median tracking RMSE of the PID runs (m) |

A trial with a violation (or a crash, or a refused scenario; with ``--min-clearance M`` also an
episode whose closest approach to the sphere is below M m) is infeasible: its score is 1000 + its
violating episodes, so it never beats a feasible one; it stops at its first violating episode.
Searched (log-uniform): ω as a factor of the preset's ω (per joint shape kept), δ, k1, k2 and the
margin's envelope rate as a factor of the preset's (of min(k1, k2) where the preset leaves it None).

Afterwards the preset and the best feasible configurations of the search are re-run on held-out
episodes (``--validation-episodes``, indices after the tuning ones); the configuration written is
the one with the least conservatism among those with zero violations there too (the preset if no
tuned one qualifies).

Files in ``--out``: ``best_filter.yaml`` (a `FilterConfig` YAML: ``FilterConfig.from_yaml``),
``trials.csv`` and ``trials.md`` (every trial: its parameters, violations, conservatism, score; the
validation table), ``tune.json`` (everything, machine-readable), ``ray_tune/`` (Ray Tune's own
experiment folder).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["PROBLEMS", "TuneProblem", "problem", "candidate_config", "evaluate_config", "run_tune",
           "add_arguments", "run"]

INFEASIBLE = 1000.0


@dataclass(frozen=True)
class TuneProblem:
    """One environment's tuning problem (see the module docstring's table)."""

    name: str
    preset: Mapping[str, Any]  # FilterConfig fields
    objective: str  # what the conservatism number is, with its unit
    episodes: int  # default tuning episodes
    validation_episodes: int
    # (fields or None = unfiltered, episode indices, seed, reference, stop_if(record) or None) -> per-episode records
    evaluate: Callable[..., list[dict[str, Any]]]
    # (episode indices, seed) -> per-episode unfiltered reference (or None when not needed)
    reference: Callable[..., Any] | None = None


# ============================================================================ adapter campaigns
def _adapter_episode(env: Any, policy: Callable[[np.ndarray], np.ndarray], steps: int, seed: int,
                     q_of: Callable[[np.ndarray], np.ndarray], goal_of: Callable[[], np.ndarray]) -> dict[str, Any]:
    from esocbf_gym.safety.qp import FALLBACK_STATUSES

    obs, info = env.reset(seed=seed)
    viol, h_min, errs, interventions, fallback = 0, math.inf, [], 0, 0
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(policy(obs))
        viol += int(info["cost"] > 0)
        h_min = min(h_min, float(info["h_true"]))
        errs.append(float(np.linalg.norm(goal_of() - q_of(obs))))
        sf = info.get("safety_filter")
        if sf is not None:
            interventions += int(sf["intervened"])
            fallback += int(sf["qp_status"] in FALLBACK_STATUSES)
        if term or trunc:
            break
    return {"violation_steps": viol, "h_min": h_min, "task_cost": float(np.mean(errs)), "final_error": errs[-1],
            "interventions": interventions, "fallback_steps": fallback, "steps": len(errs)}


def _surface_distance(h_min: float, radius: float) -> float:
    """Least distance (m) of the point to the sphere's surface from h = ‖p − c‖² − r² (negative inside)."""
    return float(math.sqrt(max(h_min + radius * radius, 0.0)) - radius)


def _pusher_scenario(seed: int, episode: int, model: Any, lo: np.ndarray, hi: np.ndarray) -> dict[str, Any]:
    rng = np.random.default_rng(np.random.SeedSequence([seed, episode, 7]))
    goal = np.zeros(7)
    goal[0] = 1.0 + rng.uniform(-0.1, 0.1)
    goal[1:] = rng.uniform(-0.1, 0.1, 6)
    goal = np.clip(goal, lo + 0.05, hi - 0.05)
    q_mid = 0.5 * goal
    radius = rng.uniform(0.04, 0.06)
    d = rng.standard_normal(3)
    offset = 0.01 * rng.random() ** (1 / 3) * d / np.linalg.norm(d)
    center = model.ee_position(q_mid) + offset
    noise = rng.normal(0.0, 1.0, size=(160, 7)) * rng.uniform(0.1, 0.3)
    return {"goal": goal, "center": center, "radius": float(radius), "noise": noise,
            "env_seed": int(rng.integers(0, 2**31 - 1))}


def _pusher_evaluate(fields: Mapping[str, Any] | None, episodes: Sequence[int], seed: int,
                     reference: Any = None, stop_if: Callable[[Mapping[str, Any]], bool] | None = None
                     ) -> list[dict[str, Any]]:
    import gymnasium as gym

    from esocbf_gym.adapters import AdaptedSafetyFilter
    from esocbf_gym.adapters import gymnasium_mujoco as gm
    from esocbf_gym.filter.config import FilterConfig

    steps = 160
    env0 = gym.make("Pusher-v5")
    model = gm.gymnasium_mujoco_adapter(env0)["robot_model"]
    env0.close()
    m_diag = np.diag(model.mass_matrix(np.zeros(7)))
    lo, hi = model.mj_model.jnt_range[model.joint_ids, 0], model.mj_model.jnt_range[model.joint_ids, 1]
    out = []
    for ep in episodes:
        sc = _pusher_scenario(seed, ep, model, lo, hi)
        env = gym.make("Pusher-v5", max_episode_steps=steps)
        kw = gm.gymnasium_mujoco_adapter(env, obstacle=(sc["center"], sc["radius"]))
        e = kw["env"] if fields is None else AdaptedSafetyFilter(
            **kw, config=FilterConfig.from_dict({**fields, "report_timing": False}))
        k = [0]

        def pol(obs: np.ndarray, sc: Mapping[str, Any] = sc, k: list[int] = k) -> np.ndarray:
            q, qd = obs[:7], obs[7:14]
            u = m_diag * (4.0 * (sc["goal"] - q) - 4.0 * qd) + sc["noise"][min(k[0], steps - 1)]
            k[0] += 1
            return np.clip(u, -2.0, 2.0)

        rec = _adapter_episode(e, pol, steps, sc["env_seed"], lambda o: o[:7], lambda sc=sc: sc["goal"])
        e.close()
        rec["episode"] = ep
        rec["radius"] = sc["radius"]
        rec["min_distance_m"] = _surface_distance(rec["h_min"], sc["radius"])
        out.append(rec)
        if stop_if is not None and stop_if(rec):
            break
    return out


def _lift_evaluate(fields: Mapping[str, Any] | None, episodes: Sequence[int], seed: int,
                   reference: Any = None, stop_if: Callable[[Mapping[str, Any]], bool] | None = None
                     ) -> list[dict[str, Any]]:
    from esocbf_gym.adapters import AdaptedSafetyFilter
    from esocbf_gym.adapters import robosuite as rsa
    from esocbf_gym.filter.config import FilterConfig

    steps = int(1.5 * 500)
    g = rsa.make_robosuite_env("Lift", horizon=steps + 10)
    kw0 = rsa.robosuite_adapter(g)
    model, tau = kw0["robot_model"], kw0["torque_limits"]
    obs, _ = kw0["env"].reset(seed=0)
    q0 = kw0["q_from_obs"](obs)
    q_of = kw0["q_from_obs"]
    out = []
    try:
        for ep in episodes:
            rng = np.random.default_rng(np.random.SeedSequence([seed, ep, 11]))
            dgoal = np.zeros(7)
            dgoal[0] = 1.0 + rng.uniform(-0.1, 0.1)
            dgoal[1:4] = rng.uniform(-0.1, 0.1, 3)
            q_mid = q0.copy()
            q_mid[0] += 0.5 * dgoal[0]
            q_mid[1:4] += 0.5 * dgoal[1:4]
            radius = float(rng.uniform(0.04, 0.06))
            d = rng.standard_normal(3)
            center = model.ee_position(q_mid) + 0.01 * rng.random() ** (1 / 3) * d / np.linalg.norm(d)
            noise = rng.normal(0.0, 1.0, size=(steps, 7)) * tau * rng.uniform(0.05, 0.15)
            env_seed = int(rng.integers(0, 2**31 - 1))
            kw = rsa.robosuite_adapter(g, obstacle=(center, radius))
            e = kw["env"] if fields is None else AdaptedSafetyFilter(
                **kw, config=FilterConfig.from_dict({**fields, "report_timing": False}))
            state: dict[str, Any] = {"k": 0, "goal": None}

            def pol(obs: np.ndarray, state: dict[str, Any] = state, noise: np.ndarray = noise,
                    dgoal: np.ndarray = dgoal) -> np.ndarray:
                q, qd = q_of(obs), obs[31:38]
                if state["goal"] is None:
                    state["goal"] = q + dgoal
                md = np.diag(model.mass_matrix(q))
                u = model.gravity(q) + md * (25.0 * (state["goal"] - q) - 10.0 * qd) + noise[min(state["k"], steps - 1)]
                state["k"] += 1
                return np.clip(u, -tau, tau)

            rec = _adapter_episode(e, pol, steps, env_seed, q_of,
                                   lambda state=state: state["goal"] if state["goal"] is not None else q0)
            rec["episode"] = ep
            rec["radius"] = radius
            rec["min_distance_m"] = _surface_distance(rec["h_min"], radius)
            out.append(rec)
            if stop_if is not None and stop_if(rec):
                break
    finally:
        g.close()
    return out


# ============================================================================ PandaObstacle: the campaign
def _panda_evaluate(fields: Mapping[str, Any] | None, episodes: Sequence[int], seed: int,
                    reference: Any = None, stop_if: Callable[[Mapping[str, Any]], bool] | None = None
                     ) -> list[dict[str, Any]]:
    import contextlib

    import yaml

    from esocbf_gym.experiments import campaign as cmp

    data = yaml.safe_load(cmp.DEFAULT_SPEC.read_text(encoding="utf-8"))
    data["seed"] = seed
    flt = {"type": "none"} if fields is None else {"type": "config", "config": dict(fields)}
    data["filters"] = {"candidate": flt}
    data["run_filters"] = ["candidate"]
    spec = cmp.spec_from_dict(data, cmp.DEFAULT_SPEC.parent)
    out = []
    with tempfile.TemporaryDirectory(prefix="esocbf-tune-") as tmp:
        for ep in episodes:
            with contextlib.redirect_stderr(io.StringIO()):
                res = cmp.run_campaign(spec, Path(tmp) / f"ep{ep}", sets=["envelope"], nominals=["pid", "jitter"],
                                       episodes=ep + 1, first_episode=ep, progress=False)
            rows = {r["nominal"]: r for r in res["figures"]}
            bad = sum(rows[n]["violation_steps"] + rows[n]["crashes"] + rows[n]["rejected"] for n in rows)
            rmse = rows["pid"]["tracking_rmse_median_m"]
            out.append({"episode": ep, "violation_steps": int(bad),
                        "task_cost": float("inf") if rmse is None else float(rmse),
                        "min_distance_m": min((r["min_clearance_min_m"] for r in rows.values()
                                               if r["min_clearance_min_m"] is not None), default=None),
                        "crashes": sum(r["crashes"] for r in rows.values()),
                        "rejected": sum(r["rejected"] for r in rows.values())})
            if stop_if is not None and stop_if(out[-1]):
                break
    return out


def _pusher_preset() -> dict[str, Any]:
    from esocbf_gym.adapters import gymnasium_mujoco as gm

    return dict(gm.PRESETS["PusherEnv"]["filter"])


def _lift_preset() -> dict[str, Any]:
    from esocbf_gym.adapters import robosuite as rsa

    return dict(rsa.RECOMMENDED_FILTER)


def _panda_preset() -> dict[str, Any]:
    """What ``ESOCBFSafetyFilter(env)`` resolves to on PandaObstacle-v0 (the campaign's "default"
    filter); the delay is the campaign's to tell, per episode."""
    import gymnasium as gym

    import esocbf_gym  # noqa: F401  (registers the envs)
    from esocbf_gym.filter.wrapper import ESOCBFSafetyFilter

    env = gym.make("esocbf_gym/PandaObstacle-v0", episode_duration=0.01)
    try:
        fields = ESOCBFSafetyFilter(env).config.to_dict()
    finally:
        env.close()
    for key in ("delay", "report_timing"):
        fields.pop(key, None)
    return fields


def _reference(evaluate: Callable[..., list[dict[str, Any]]]) -> Callable[..., Any]:
    def ref(episodes: Sequence[int], seed: int) -> dict[int, float]:
        return {r["episode"]: r["task_cost"] for r in evaluate(None, episodes, seed, None, None)}

    return ref


def problem(env: str) -> TuneProblem:
    """The tuning problem of ``env`` (`PROBLEMS` names them); ValueError naming it otherwise."""
    key = env.split("/")[-1]
    if key not in PROBLEMS:
        raise ValueError(f"ENV must be one of {sorted(PROBLEMS)}, got {env!r}")
    return PROBLEMS[key]()


PROBLEMS: dict[str, Callable[[], TuneProblem]] = {
    "Pusher-v5": lambda: TuneProblem("Pusher-v5", _pusher_preset(), "task cost lost (rad): mean ||q_goal - q||, "
                                     "filtered minus unfiltered", 12, 24, _pusher_evaluate, _reference(_pusher_evaluate)),
    "robosuite:Lift": lambda: TuneProblem("robosuite:Lift", _lift_preset(), "task cost lost (rad): mean ||q_goal - q||, "
                                          "filtered minus unfiltered", 6, 10, _lift_evaluate, _reference(_lift_evaluate)),
    "PandaObstacle-v0": lambda: TuneProblem("PandaObstacle-v0", _panda_preset(), "median tracking RMSE of the PID runs (m)", 6, 12,
                                            _panda_evaluate, None),
}
PROBLEMS["Lift"] = PROBLEMS["robosuite:Lift"]


# ============================================================================ search
SPACE = {  # name -> (low, high) of a log-uniform factor or value
    "omega_factor": (1 / 3, 3.0),
    "delta_factor": (0.25, 4.0),
    "k1": (0.5, 40.0),
    "k2": (0.5, 40.0),
    "margin_rate_factor": (0.25, 4.0),
}


def candidate_config(preset: Mapping[str, Any], point: Mapping[str, float]) -> dict[str, Any]:
    """FilterConfig fields of a search point: the preset with ω and δ scaled, k1, k2 set and the
    margin's envelope rate = factor × the preset's rate (min(k1, k2) where it is None; factor 1:
    the preset's own setting). A preset without ω (the certified default derives it) keeps None."""
    from esocbf_gym.filter.config import FilterConfig

    base = FilterConfig.from_dict(dict(preset))
    fields = dict(preset)
    if base.omega is not None:  # None: the certified mode derives ω from its assumptions, unscaled
        fields["omega"] = [round(w * float(point["omega_factor"]), 6) for w in base.omega]
    fields["delta"] = round(base.delta * float(point["delta_factor"]), 6)
    fields["k1"] = round(float(point["k1"]), 6)
    fields["k2"] = round(float(point["k2"]), 6)
    f = float(point["margin_rate_factor"])
    if abs(f - 1.0) > 1e-9:  # factor 1 keeps the preset's own setting (None follows the new k1, k2)
        rate = base.margin_rate if base.margin_rate is not None else min(fields["k1"], fields["k2"])
        fields["margin_rate"] = round(f * rate, 6)
    FilterConfig.from_dict(fields)  # every field checked now
    return fields


def _preset_point(preset: Mapping[str, Any]) -> dict[str, float]:
    from esocbf_gym.filter.config import FilterConfig

    base = FilterConfig.from_dict(dict(preset))
    return {"omega_factor": 1.0, "delta_factor": 1.0, "k1": base.k1, "k2": base.k2, "margin_rate_factor": 1.0}


def _breaches(rec: Mapping[str, Any], min_clearance: float) -> bool:
    """A violation, or (with ``min_clearance`` > 0) a closest approach to the sphere below it."""
    if rec["violation_steps"] > 0:
        return True
    d = rec.get("min_distance_m")
    return min_clearance > 0.0 and (d is None or d < min_clearance)


def _score(records: Sequence[Mapping[str, Any]], reference: Mapping[int, float] | None,
           min_clearance: float = 0.0) -> dict[str, Any]:
    viol_eps = sum(1 for r in records if _breaches(r, min_clearance))
    if reference is not None:
        lost = [r["task_cost"] - reference[r["episode"]] for r in records]
    else:
        lost = [r["task_cost"] for r in records]
    conservatism = float(np.median(lost)) if reference is None else float(np.mean(lost))
    feasible = viol_eps == 0
    dists = [r["min_distance_m"] for r in records if r.get("min_distance_m") is not None]
    return {"episodes_run": len(records), "violating_episodes": viol_eps,
            "violation_steps": int(sum(r["violation_steps"] for r in records)),
            "min_distance_m": min(dists) if dists else None,
            "conservatism": conservatism, "feasible": feasible,
            "score": conservatism if feasible else INFEASIBLE + viol_eps,
            "fallback_steps": int(sum(r.get("fallback_steps", 0) for r in records))}


def evaluate_config(prob: TuneProblem, fields: Mapping[str, Any], episodes: Sequence[int], seed: int,
                    reference: Mapping[int, float] | None, stop_at_violation: bool = True,
                    min_clearance: float = 0.0) -> dict[str, Any]:
    """Run `fields` on the episodes; the score document of `_score` plus the per-episode records.
    An episode with a violation, or closer than `min_clearance` (m) to the sphere, makes the
    configuration infeasible (and, with `stop_at_violation`, ends its evaluation)."""
    t0 = time.perf_counter()
    stop = (lambda rec: _breaches(rec, min_clearance)) if stop_at_violation else None
    records = prob.evaluate(fields, list(episodes), seed, reference, stop)
    out = _score(records, reference, min_clearance)
    out["wall_time_s"] = time.perf_counter() - t0
    out["records"] = records
    return out


def _trainable(point: Mapping[str, Any], env: str, episodes: list[int], seed: int,
               reference: Mapping[int, float] | None, min_clearance: float = 0.0) -> None:
    from ray import tune

    os.environ.setdefault("MUJOCO_GL", "egl")
    prob = problem(env)
    fields = candidate_config(prob.preset, point)
    res = evaluate_config(prob, fields, episodes, seed, reference, True, min_clearance)
    res.pop("records")
    tune.report({**res, "fields": json.dumps(fields)})


def _eval_task(env: str, fields: Mapping[str, Any] | None, episodes: list[int], seed: int,
               reference: Mapping[int, float] | None, stop: bool, min_clearance: float = 0.0) -> dict[str, Any]:
    os.environ.setdefault("MUJOCO_GL", "egl")
    prob = problem(env)
    if fields is None:
        return {"reference": prob.reference(episodes, seed) if prob.reference is not None else None}
    return evaluate_config(prob, fields, episodes, seed, reference, stop, min_clearance)


def _mm(x: float | None) -> str:
    return "-" if x is None else f"{1e3 * x:.1f}"


def _fmt(x: Any, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def run_tune(env: str, out: str | os.PathLike[str], *, samples: int = 24, episodes: int | None = None,
             validation_episodes: int | None = None, seed: int = 0, num_cpus: int | None = None,
             address: str | None = None, top_k: int = 3, min_clearance: float = 0.0,
             progress: bool = True) -> dict[str, Any]:
    """Run the search (module docstring); returns the ``tune.json`` document. ``min_clearance``
    (m, default 0): an episode whose closest approach to the sphere's surface is below it counts as
    violating too (a safety margin on top of the zero-violation constraint)."""
    import yaml

    from esocbf_gym.experiments.sweep.runner import init_ray
    from esocbf_gym.experiments.sweep.spec import SpecError
    from esocbf_gym.filter.config import FilterConfig
    from esocbf_gym.io import atomic_write_json, atomic_write_text

    try:
        prob = problem(env)
    except ValueError as exc:
        raise SpecError(str(exc)) from None
    for name, v, lo in (("--samples", samples, 1), ("--episodes", episodes, 1),
                        ("--validation-episodes", validation_episodes, 0), ("--top-k", top_k, 0)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < lo):
            raise SpecError(f"{name} must be a whole number >= {lo}, got {v!r}")
    if isinstance(min_clearance, bool) or not isinstance(min_clearance, (int, float)) or not (
            math.isfinite(min_clearance) and min_clearance >= 0.0):
        raise SpecError(f"--min-clearance must be a distance >= 0 (m), got {min_clearance!r}")
    min_clearance = float(min_clearance)
    n_ep = episodes or prob.episodes
    n_val = prob.validation_episodes if validation_episodes is None else validation_episodes
    out = Path(out).resolve()
    if (out / "tune.json").exists():
        raise SpecError(f"--out {out} already holds a tuning result; choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    tune_eps = list(range(n_ep))
    val_eps = list(range(n_ep, n_ep + n_val))
    t_all = time.perf_counter()

    started = init_ray(num_cpus, address)
    try:
        import ray
        from ray import tune
        from ray.tune.search.basic_variant import BasicVariantGenerator

        remote = ray.remote(_eval_task).options(num_cpus=1, max_retries=1)

        def log(msg: str) -> None:
            if progress:
                print(f"[tune] {msg}", file=sys.stderr, flush=True)

        log(f"{prob.name}: reference (unfiltered) on {n_ep} + {n_val} episodes")
        ref_tune = ref_val = None
        if prob.reference is not None:
            r1 = remote.remote(env, None, tune_eps, seed, None, False)
            r2 = remote.remote(env, None, val_eps, seed, None, False) if val_eps else None
            ref_tune = {int(k): v for k, v in ray.get(r1)["reference"].items()}
            ref_val = {int(k): v for k, v in ray.get(r2)["reference"].items()} if r2 is not None else {}

        space = {k: tune.loguniform(lo, hi) for k, (lo, hi) in SPACE.items()}
        cpus = ray.cluster_resources().get("CPU", 1.0)
        tuner = tune.Tuner(
            tune.with_resources(tune.with_parameters(_trainable, env=env, episodes=tune_eps, seed=seed,
                                                     reference=ref_tune, min_clearance=min_clearance), {"cpu": 1}),
            param_space=space,
            tune_config=tune.TuneConfig(
                metric="score", mode="min", num_samples=samples, max_concurrent_trials=max(1, int(cpus)),
                search_alg=BasicVariantGenerator(points_to_evaluate=[_preset_point(prob.preset)], random_state=seed)),
            run_config=tune.RunConfig(storage_path=str(out / "ray_tune"), name="search", verbose=1 if progress else 0,
                                      failure_config=tune.FailureConfig(max_failures=1)),
        )
        log(f"search: {samples} trials (the preset first), {n_ep} episodes each, {cpus:g} CPUs")
        grid = tuner.fit()
        rows = []
        for i, r in enumerate(grid):
            m = r.metrics or {}
            cfg = r.config or {}
            row = {"trial": i, "is_preset": all(abs(float(cfg.get(k, math.nan)) - v) < 1e-9
                                                 for k, v in _preset_point(prob.preset).items()),
                   **{k: cfg.get(k) for k in SPACE},
                   **{k: m.get(k) for k in ("feasible", "violating_episodes", "violation_steps", "episodes_run",
                                            "min_distance_m", "conservatism", "score", "fallback_steps",
                                            "wall_time_s")},
                   "fields": json.loads(m["fields"]) if m.get("fields") else None,
                   "error": None if r.error is None else str(r.error)[:300]}
            rows.append(row)
        rows.sort(key=lambda r: (r["score"] if r["score"] is not None else math.inf))
        preset_rows = [r for r in rows if r["is_preset"]]
        feasible = [r for r in rows if r["feasible"] and not r["is_preset"]]

        # validation: the preset and the top-k feasible tuned configs on held-out episodes
        cands = [("preset", dict(prob.preset))] + [(f"trial {r['trial']}", r["fields"]) for r in feasible[:top_k]]
        validation = []
        if val_eps:
            log(f"validation: {len(cands)} configurations on {n_val} held-out episodes")
            refs = [remote.remote(env, f, val_eps, seed, ref_val, False, min_clearance) for _, f in cands]
            for (label, f), ref in zip(cands, refs):
                res = ray.get(ref)
                res.pop("records")
                validation.append({"label": label, "fields": f, **res})
    finally:
        if started:
            import ray

            ray.shutdown()

    def val_key(v: Mapping[str, Any]) -> float:
        return v["conservatism"] if v["feasible"] else math.inf

    if validation:
        ok = [v for v in validation if v["feasible"]]
        best = min(ok, key=val_key) if ok else None
        chosen = best if best is not None else validation[0]
        reason = ("least conservatism among the configurations with zero violations on the validation episodes"
                  if best is not None else "no configuration had zero violations on the validation episodes; "
                  "the preset is written unchanged")
    else:
        top = feasible[0] if feasible and (not preset_rows or feasible[0]["score"] <= preset_rows[0]["score"]) else None
        chosen = {"label": f"trial {top['trial']}", "fields": top["fields"]} if top else {"label": "preset",
                                                                                         "fields": dict(prob.preset)}
        reason = "least conservatism with zero violations on the tuning episodes (no validation)"
    best_fields = dict(chosen["fields"])
    FilterConfig.from_dict(best_fields)
    header = (f"# esocbf-gym tune {prob.name}: {chosen['label']} ({reason}).\n"
              f"# Conservatism = {prob.objective}; campaign seed {seed}, tuning episodes 0-{n_ep - 1}, "
              f"validation episodes {n_ep}-{n_ep + n_val - 1}.\n")
    atomic_write_text(out / "best_filter.yaml", header + yaml.safe_dump(best_fields, sort_keys=False))
    FilterConfig.from_yaml(out / "best_filter.yaml")

    cols = ["trial", "is_preset", *SPACE, "feasible", "violating_episodes", "violation_steps", "episodes_run",
            "min_distance_m", "conservatism", "score", "fallback_steps", "wall_time_s", "error"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=[*cols, "fields"])
    w.writeheader()
    for r in rows:
        w.writerow({**{c: r.get(c) for c in cols}, "fields": json.dumps(r["fields"])})
    atomic_write_text(out / "trials.csv", buf.getvalue())
    md = [f"# Filter tuning on {prob.name}", "",
          f"Conservatism: {prob.objective}. Zero violations required"
          + (f" and a closest approach of at least {1e3 * min_clearance:g} mm to the sphere (an episode closer "
             "counts as violating)" if min_clearance > 0 else "")
          + f" (infeasible score = {INFEASIBLE:g} + violating "
          f"episodes; an infeasible trial stops at its first violating episode). Campaign seed {seed}: "
          f"{n_ep} tuning episodes, {n_val} validation episodes. {len(rows)} trials; preset = {dict(prob.preset)}.",
          "", "## Search (best first)", "",
          "| trial | ω factor | δ factor | k1 | k2 | margin rate factor | violating episodes / run | min distance (mm) "
          "| conservatism | score |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['trial']}{' (preset)' if r['is_preset'] else ''} | {_fmt(r['omega_factor'], 3)} | "
                  f"{_fmt(r['delta_factor'], 3)} | {_fmt(r['k1'], 3)} | {_fmt(r['k2'], 3)} | "
                  f"{_fmt(r['margin_rate_factor'], 3)} | {_fmt(r['violating_episodes'])} / {_fmt(r['episodes_run'])} | "
                  f"{_mm(r.get('min_distance_m'))} | {_fmt(r['conservatism'])} | {_fmt(r['score'])} |")
    if validation:
        md += ["", f"## Validation ({n_val} held-out episodes)", "",
               "| configuration | violating episodes | violation steps | min distance (mm) | conservatism | fallback steps |",
               "|---|---|---|---|---|---|"]
        for v in validation:
            md.append(f"| {v['label']} | {v['violating_episodes']} | {v['violation_steps']} | "
                      f"{_mm(v.get('min_distance_m'))} | {_fmt(v['conservatism'])} | {v['fallback_steps']} |")
    md += ["", f"Written: `best_filter.yaml` = {chosen['label']} ({reason}).", ""]
    atomic_write_text(out / "trials.md", "\n".join(md))
    doc = {"env": prob.name, "objective": prob.objective, "min_clearance_m": min_clearance, "seed": seed,
           "tuning_episodes": tune_eps,
           "validation_episodes": val_eps, "samples": samples, "space": SPACE, "preset": dict(prob.preset),
           "reference_tuning": ref_tune, "reference_validation": ref_val, "trials": rows, "validation": validation,
           "chosen": {"label": chosen["label"], "fields": best_fields, "reason": reason},
           "wall_time_s": time.perf_counter() - t_all}
    atomic_write_json(out / "tune.json", doc)
    return doc


# ============================================================================ CLI
def add_arguments(name: str, parser: argparse.ArgumentParser) -> None:
    """Options of ``esocbf-gym tune`` (imports nothing heavy)."""
    from esocbf_gym.experiments.cli_args import nonneg_float, nonneg_int, output_dir, positive_int

    parser.description = __doc__.strip().splitlines()[0].split(": ", 1)[-1]
    parser.add_argument("env", metavar="ENV", help="Pusher-v5, robosuite:Lift (or Lift), PandaObstacle-v0")
    parser.add_argument("--out", type=output_dir, required=True, metavar="DIR", help="results folder")
    parser.add_argument("--samples", type=positive_int, default=24, help="search trials, the preset included (default 24)")
    parser.add_argument("--episodes", type=positive_int, default=None, help="tuning episodes per trial (default: per env)")
    parser.add_argument("--validation-episodes", type=nonneg_int, default=None,
                        help="held-out episodes for the preset and the best trials (default: per env; 0: none)")
    parser.add_argument("--top-k", type=nonneg_int, default=3, help="best feasible trials validated (default 3)")
    parser.add_argument("--seed", type=nonneg_int, default=0, help="campaign and search seed (default 0)")
    parser.add_argument("--min-clearance", type=nonneg_float, default=0.0, metavar="M",
                        help="also require a closest approach of at least M m to the sphere (default 0: "
                             "zero violations only)")
    parser.add_argument("--num-cpus", type=positive_int, default=None, help="CPUs of the local Ray (default: all)")
    parser.add_argument("--address", default=None, metavar="auto|HOST:PORT", help="connect to a Ray cluster")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(name: str, args: argparse.Namespace) -> int:
    from esocbf_gym.experiments.sweep.spec import SpecError

    try:
        doc = run_tune(args.env, args.out, samples=args.samples, episodes=args.episodes,
                       validation_episodes=args.validation_episodes, seed=args.seed,
                       num_cpus=args.num_cpus, address=args.address, top_k=args.top_k,
                       min_clearance=args.min_clearance, progress=not args.quiet)
    except SpecError as exc:  # reported by esocbf_gym.cli in one line, exit status 2
        from esocbf_gym.experiments.cli_args import UsageError

        raise UsageError("ENV" if str(exc).startswith("ENV") else exc.argument,
                         str(exc).split(" ", 1)[1] if str(exc).startswith("ENV") else exc.message) from None
    except KeyboardInterrupt:
        print(f"esocbf-gym {name}: interrupted", file=sys.stderr)
        return 130
    print((Path(args.out) / "trials.md").read_text(encoding="utf-8"))
    print(f"wrote {Path(args.out) / 'best_filter.yaml'} ({doc['chosen']['label']})")
    return 0
