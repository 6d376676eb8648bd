"""Episode rollouts and the statistics every comparison reports.

One code path for every controller: anything with SB3's ``predict`` (see
`esocbf_gym.agents.PolicyPredictor`), the PID as well as a trained PPO/SAC policy.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from esocbf_gym.safety.qp import FALLBACK_STATUSES as _FALLBACK_STATUSES


@dataclass
class EpisodeStats:
    """Summary of one episode (SI units).

    | field | unit | meaning |
    |---|---|---|
    | steps | – | env steps taken |
    | violations | – | steps with info["cost"] > 0 (true h < 0) |
    | min_distance | m | min over steps and obstacles of ‖p(q) − c‖ − r (true state) |
    | tracking_rmse | m | RMS of ‖p(q) − p_ref(t)‖ when the env has a reference, else NaN |
    | interventions | – | steps where the filter changed the action |
    | fallback_steps | – | steps solved by the relaxed QP or the braking fallback |
    | start_steps | – | steps spent in the filter's start phase |
    | max_abs_u | N·m | max |u| per joint |
    | reflex | str | reason of a reflex stop, "" if none |
    | episode_return | – | sum of rewards |
    | success | bool | info["is_success"] at the end, if the env reports it |
    """

    steps: int = 0
    violations: int = 0
    min_distance: float = float("inf")
    tracking_rmse: float = float("nan")
    interventions: int = 0
    fallback_steps: int = 0
    start_steps: int = 0
    max_abs_u: list[float] = field(default_factory=list)
    reflex: str = ""
    episode_return: float = 0.0
    success: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _true_distance(info: dict[str, Any], centers: np.ndarray, radii: np.ndarray) -> float:
    p = info.get("ee_pos_true")
    if p is None:
        h = float(info.get("h_true", np.inf))
        return h  # no position: fall back on h (m²), still signed like the distance
    d = np.linalg.norm(np.asarray(p)[None, :] - centers, axis=1) - radii
    return float(d.min())


def rollout(env: Any, policy: Any, seed: int | None = None, *, record: bool = False,
            max_steps: int | None = None) -> tuple[EpisodeStats, dict[str, np.ndarray]]:
    """Run one episode of `policy` (SB3 ``predict`` signature) in `env`.

    Returns the statistics and, with ``record=True``, per-step arrays (t, q_true, qd_true,
    ee_pos_true, u_applied, h_true, cost, and the filter's z_hat, h_hat, psi1, gamma, u_nom,
    u_safe when the env is filtered)."""
    spec = getattr(env.unwrapped, "safety_spec", None)
    reference = getattr(env.unwrapped, "reference", None)
    centers = np.array([np.asarray(o.center, float) for o in spec.obstacles]) if spec else np.zeros((0, 3))
    radii = np.array([float(o.radius) for o in spec.obstacles]) if spec else np.zeros(0)
    if hasattr(policy, "reset"):
        policy.reset()
    obs, info = env.reset(seed=seed)
    stats = EpisodeStats()
    sq_err, n_err = 0.0, 0
    max_u = None
    rec: dict[str, list] = {}
    episode_start = np.array([True])
    state = None
    done = False
    while not done:
        action, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=True)
        episode_start = np.array([False])
        obs, reward, terminated, truncated, info = env.step(action)
        done = bool(terminated or truncated)
        stats.steps += 1
        stats.episode_return += float(reward)
        if info.get("cost", 0.0) > 0:
            stats.violations += 1
        if spec is not None:
            stats.min_distance = min(stats.min_distance, _true_distance(info, centers, radii))
        u = np.asarray(info.get("applied_torque", action), float)
        max_u = np.abs(u) if max_u is None else np.maximum(max_u, np.abs(u))
        sf = info.get("safety_filter")
        if sf is not None:
            stats.interventions += int(sf["intervened"])
            stats.fallback_steps += int(sf["qp_status"] in _FALLBACK_STATUSES)
            stats.start_steps += int(sf["phase"] == "start")
        if reference is not None and "ee_pos_true" in info:
            p_ref = reference.at(info["t"])[0] if hasattr(reference, "at") else None
            if p_ref is not None:
                sq_err += float(np.sum((np.asarray(info["ee_pos_true"]) - p_ref) ** 2))
                n_err += 1
        if terminated and info.get("reflex"):
            stats.reflex = str(info["reflex"])
        if record:
            _record(rec, info, u)
        if max_steps is not None and stats.steps >= max_steps:
            break
    stats.success = bool(info.get("is_success", False))
    stats.max_abs_u = [] if max_u is None else [float(x) for x in max_u]
    if n_err:
        stats.tracking_rmse = float(np.sqrt(sq_err / n_err))
    arrays = {k: np.asarray(v) for k, v in rec.items()}
    return stats, arrays


def _record(rec: dict[str, list], info: dict[str, Any], u: np.ndarray) -> None:
    for key in ("t", "q_true", "qd_true", "ee_pos_true", "h_true", "cost", "f_dis", "p_ref"):
        if key in info:
            rec.setdefault(key, []).append(np.copy(info[key]))
    rec.setdefault("u_applied", []).append(np.copy(u))
    sf = info.get("safety_filter")
    if sf is not None:
        for key in ("z_hat", "h_hat", "psi1", "gamma", "u_nom", "u_safe", "intervened"):
            rec.setdefault(key, []).append(np.copy(sf[key]))
        rec.setdefault("qp_status", []).append(sf["qp_status"])
        rec.setdefault("phase", []).append(sf.get("phase", "active"))
