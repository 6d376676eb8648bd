"""Self-collision on a reference that folds the hand into the upper arm (docs/whole_arm.md,
section 5): PandaObstacle-v0 with ``safety_geometry="arm", self_collision=True``, the reference's
goal and via point at each folding goal, the only obstacle moved out of the way, the env's PID as
the nominal; per run the steps with h_self < 0, the minimum h_self (m², true state) and the reflex
stop if any.

    python scripts/self_collision_fold.py [--goals all|first] [--timing short|default|long]
        [--filters none,default,k20,paper,paper-k20,paper-w60] [--out table.md]

Filters: none (the PID alone), default (`ESOCBFSafetyFilter(env)`, the certified mode with the
self rows), default-noself (the same with ``self_collision=False``), k20 (certified, k1 = k2 = 20),
paper (`PAPER_PRESET`), paper-k20 (`PAPER_PRESET` with k1 = k2 = 20), paper-w60 (`PAPER_PRESET`
with ω = 60 rad/s on every joint). Timings: short (1 s rest,
2.5 s motion, 4 s episode), default (the env's), long (the env's motion, 12 s episode).
"""

from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np

GOALS = [(0.08, 0.0, 0.35), (0.06, 0.0, 0.30), (0.08, 0.0, 0.28), (0.06, 0.05, 0.30), (0.06, -0.05, 0.32),
         (0.05, 0.0, 0.25), (0.10, 0.10, 0.30), (0.04, 0.08, 0.35)]
TIMINGS = {"short": dict(reference_start=1.0, reference_duration=2.5, episode_duration=4.0),
           "default": {}, "long": dict(episode_duration=12.0)}


def filter_kwargs(name: str) -> dict | None:
    """The `ESOCBFSafetyFilter` keyword arguments of a filter name; None for the unfiltered PID."""
    from esocbf_gym.filter.config import PAPER_PRESET, FilterConfig

    table = {"none": None, "default": {}, "default-noself": {"self_collision": False},
             "k20": {"k1": 20.0, "k2": 20.0},
             "paper": {"config": FilterConfig.from_dict(PAPER_PRESET)},
             "paper-k20": {"config": FilterConfig.from_dict({**PAPER_PRESET, "k1": 20.0, "k2": 20.0})},
             "paper-w60": {"config": FilterConfig.from_dict({**PAPER_PRESET, "omega": 60.0})}}
    if name not in table:
        raise ValueError(f"--filters: unknown filter {name!r} (known: {', '.join(table)})")
    return table[name]


def episode(goal: tuple[float, float, float], timing: str, name: str) -> tuple[int, float, str]:
    """(steps with h_self < 0, min h_self in m², reflex reason or "") of one folding episode."""
    import gymnasium as gym

    import esocbf_gym
    from esocbf_gym.agents import PIDController

    kw = dict(safety_geometry="arm", self_collision=True, reference_goal=goal, reference_via=goal,
              obstacle_center=(0.6, -0.6, 1.2), obstacle_radius=0.05, **TIMINGS[timing])
    env = gym.make("esocbf_gym/PandaObstacle-v0", **kw)
    fk = filter_kwargs(name)
    if fk is not None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # the Python-path notice of the self rows
            env = esocbf_gym.ESOCBFSafetyFilter(env, **fk)
    pid = PIDController.from_env(env)
    obs, info = env.reset(seed=0)
    hs = [info["h_self"]]
    while True:
        a, _ = pid.predict(obs)
        obs, _, term, trunc, info = env.step(a)
        hs.append(info["h_self"])
        if term or trunc:
            break
    h = np.asarray(hs)
    return int((h < 0).sum()), float(h.min()), (info.get("reflex") or "") if term else ""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", choices=["all", "first"], default="all", help="the eight goals, or (0.06, 0, 0.30) only")
    ap.add_argument("--timing", choices=sorted(TIMINGS), default="short")
    ap.add_argument("--filters", default="none,default,k20")
    ap.add_argument("--out", default=None, help="also write the markdown table here")
    args = ap.parse_args(argv)
    names = [f.strip() for f in args.filters.split(",") if f.strip()]
    try:
        for f in names:
            filter_kwargs(f)
    except ValueError as exc:
        print(f"self_collision_fold: {exc}", file=sys.stderr)
        return 2
    goals = GOALS if args.goals == "all" else [GOALS[1]]
    lines = ["| goal (m) | " + " | ".join(f"{f}: steps in contact, min h_self" for f in names) + " |",
             "|---|" + "---|" * len(names)]
    for g in goals:
        cells = []
        for f in names:
            neg, hmin, reflex = episode(g, args.timing, f)
            cells.append(f"{neg}, {hmin:+.5f}" + (f", reflex stop ({reflex})" if reflex else ""))
        lines.append(f"| {g} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    if args.out:
        from esocbf_gym.io import atomic_write_text

        atomic_write_text(args.out, "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
