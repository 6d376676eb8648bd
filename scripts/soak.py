"""Soak: many filtered steps with random resets and random nominal actions; no crash, no memory
growth, and the same seed gives the same numbers.

    python scripts/soak.py --steps 1000000 --seed 0 --json soak.json
    python scripts/soak.py --steps 1000000 --seed 0 --realrobot --json soak_realrobot.json

Prints steps, wall time, resident memory (RSS, from /proc/self/statm) after the warm-up and at
the end, the Python heap's growth (tracemalloc, ``--tracemalloc``; slows the run ≈ 3×), the
filter's status counts, a digest of every applied torque (equal for equal seeds) and the digest
after every ``checkpoint`` steps (so that a shorter run with the same seed can be compared with
a longer one). ``--realrobot`` adds the env's real-robot options (`REALROBOT`: friction, the
gravity-compensated interface, libfranka's low-pass and rate limit, encoder resolution, 2e-5 rad
noise, lost and late commands, and sensor faults in every episode, so the filter's fault path runs
throughout).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
import warnings
from collections import Counter
from typing import Any

import gymnasium as gym
import numpy as np

import esocbf_gym  # noqa: F401
from esocbf_gym import ESOCBFSafetyFilter
from esocbf_gym.io import atomic_write_text


#: the env options of ``--realrobot`` (docs/realrobot.md); the sensor faults are scheduled after the
#: reset's reading (a NaN first reading is refused by reset, which needs one position to start from)
REALROBOT: dict[str, Any] = {
    "friction": "franka",
    "torque_interface": "gravity_compensated",
    "torque_lowpass_hz": 100.0,
    "torque_rate_limit": 1000.0,
    "encoder_resolution": 1.2e-5,
    "observation_noise": 2e-5,
    "command_faults": {"drop_prob": 0.01, "jitter": 2e-4},
    "sensor_faults": {"stuck": {"joint": 1, "t": 0.5, "duration": 0.02},
                      "spike": {"joint": 3, "size": 0.01, "t": 1.0},
                      "nan": {"joint": 2, "t": 1.5, "duration": 0.002}},
}


def rss_mib() -> float:
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def soak(steps: int, seed: int = 0, reset_prob: float = 2e-4, env_kwargs: dict[str, Any] | None = None,
         config: Any = None, use_tracemalloc: bool = False, warmup: int = 5000,
         checkpoint: int = 100_000, progress: bool = False) -> dict[str, Any]:
    """Run ``steps`` filtered steps; random torques around gravity (G(q) plus a uniform draw within
    30 % of the box, held for 1–50 steps, plus jitter), a reset with probability ``reset_prob``
    per step and at every episode end. The env's reflexes are off by default (a random torque
    trips them within a few steps, and the soak is about long episodes)."""
    rng = np.random.default_rng(seed)
    kw = {"reflexes": False, **(env_kwargs or {})}
    env = ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **kw), config)
    qs = env.unwrapped.safety_spec.joint_position_slice
    tau = env.torque_limits
    digest = hashlib.sha256()
    statuses: Counter[str] = Counter()
    resets = violations = faults = 0
    lengths: list[int] = []
    ep_len = 0
    checkpoints: dict[int, str] = {}
    obs, _ = env.reset(seed=seed)
    hold, u = 0, np.zeros(7)
    rss0 = heap0 = None
    if use_tracemalloc:
        import tracemalloc

        # traced from the start, compared from the warm-up on: an object allocated before the
        # snapshot and replaced after it (a per-episode table) then counts as -old +new, not +new
        tracemalloc.start()
    t0 = time.perf_counter()
    for k in range(steps):
        if k == warmup:  # after the kernels compiled and the caches filled
            rss0 = rss_mib()
            if use_tracemalloc:
                heap0 = tracemalloc.take_snapshot()
        if hold <= 0:
            u = rng.uniform(-0.3 * tau, 0.3 * tau)
            hold = int(rng.integers(1, 51))
        hold -= 1
        action = np.clip(env.model.gravity(obs[qs]) + u + rng.normal(0.0, 0.05, 7) * tau, -tau, tau)
        obs, _, term, trunc, info = env.step(action)
        sf = info["safety_filter"]
        statuses[sf["qp_status"]] += 1
        faults += bool(sf["fault"])
        violations += int(info["cost"] > 0)
        digest.update(sf["u_safe"].tobytes())
        ep_len += 1
        if (k + 1) % checkpoint == 0:
            checkpoints[k + 1] = digest.hexdigest()
            if progress:  # a partial record survives an interrupted run
                print(json.dumps({"steps": k + 1, "wall_time_s": round(time.perf_counter() - t0, 1),
                                  "rss_mib": round(rss_mib(), 1), "resets": resets, "faults_detected": faults,
                                  "violation_steps": violations, "digest": checkpoints[k + 1]}),
                      file=sys.stderr, flush=True)
        if term or trunc or rng.random() < reset_prob:
            obs, _ = env.reset(seed=int(rng.integers(2**31)))
            resets += 1
            lengths.append(ep_len)
            ep_len = 0
    wall = time.perf_counter() - t0
    out = {"steps": steps, "seed": seed, "wall_time_s": round(wall, 2), "resets": resets,
           "violation_steps": violations, "status_counts": dict(sorted(statuses.items())),
           "rss_after_warmup_mib": None if rss0 is None else round(rss0, 1), "rss_end_mib": round(rss_mib(), 1),
           "digest": digest.hexdigest(), "kernels": env.kernels, "faults_detected": faults,
           "episode_steps": {"min": min(lengths, default=ep_len), "median": float(np.median(lengths)) if lengths else ep_len,
                             "max": max(lengths, default=ep_len)},
           "checkpoint_digests": {str(k): v for k, v in checkpoints.items()},
           "env_kwargs": kw, "config": None if config is None else dict(config)}
    if heap0 is not None:
        import tracemalloc

        diff = tracemalloc.take_snapshot().compare_to(heap0, "filename")
        out["heap_growth_kib"] = round(sum(d.size_diff for d in diff) / 1024, 1)
        out["heap_growth_top"] = [str(d) for d in diff[:5]]
        tracemalloc.stop()
    env.close()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tracemalloc", action="store_true")
    ap.add_argument("--json", default=None)
    ap.add_argument("--realrobot", action="store_true", help="the env's real-robot options (REALROBOT)")
    ap.add_argument("--checkpoint", type=int, default=100_000, help="steps between digests (and progress lines)")
    args = ap.parse_args(argv)
    if args.steps <= 0:
        ap.error("--steps: must be a positive integer")
    warnings.simplefilter("ignore", RuntimeWarning)  # start-phase notes of the random episodes
    res = soak(args.steps, args.seed, use_tracemalloc=args.tracemalloc,
               env_kwargs=dict(REALROBOT) if args.realrobot else None, checkpoint=args.checkpoint, progress=True)
    print(json.dumps(res, indent=2))
    if args.json:
        atomic_write_text(args.json, json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
