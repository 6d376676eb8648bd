"""The paper scenario (PandaObstacle-v0, PID nominal) for every (ω_i, δ_j) of section VI with the
paper margin (`config.PAPER_PRESET`), the sound preset, the delayed case with the PESO, and the
library's default (the certified mode) with and without the delay.

    python scripts/filter_grid.py [--out docs/results/filter_grid.md]
"""

from __future__ import annotations

import argparse

import gymnasium as gym

import esocbf_gym  # noqa: F401
from esocbf_gym import ESOCBFSafetyFilter, FilterConfig
from esocbf_gym.agents import PIDController
from esocbf_gym.filter.config import PAPER_PRESET, SOUND_PRESET
from esocbf_gym.experiments.evaluation import rollout
from esocbf_gym.io import atomic_write_text

OMEGAS = [(20, 10, 20, 10, 5, 5, 5), (25, 15, 25, 15, 10, 10, 10), (30, 20, 30, 20, 15, 15, 15), (35, 25, 35, 25, 20, 20, 20)]
DELTAS = [(203.0, 87.0, 12.0), (189.0, 80.0, 10.0), (178.0, 75.0, 8.0), (167.0, 70.0, 5.0)]
PESO_OMEGA1 = (20, 10, 20, 5, 5, 10, 10)


def cases():
    for i, om in enumerate(OMEGAS):
        for j, (d, big, small) in enumerate(DELTAS):
            yield (f"paper ω{i + 1} δ{j + 1}", {"torque_limits": [big] * 4 + [small] * 3},
                   FilterConfig.from_dict({**PAPER_PRESET, "omega": om, "delta": d}))
    yield "sound preset (ω=200, δ_d=200)", {}, FilterConfig.from_dict(SOUND_PRESET)
    yield ("paper PESO ω1 δ1, l_p = 15 ms", {"action_delay": 0.015},
           FilterConfig.from_dict({**PAPER_PRESET, "omega": PESO_OMEGA1}))
    yield "default (certified)", {}, FilterConfig()
    yield "default (certified), l_p = 15 ms", {"action_delay": 0.015}, FilterConfig()
    yield "unfiltered", {}, None
    yield "unfiltered, l_p = 15 ms", {"action_delay": 0.015}, None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="also write the markdown table here")
    args = ap.parse_args()
    lines = ["| case | violations | min distance [mm] | RMSE [mm] | interventions | infeasible/fallback steps | reflex |",
             "|---|---|---|---|---|---|---|"]
    for name, env_kw, cfg in cases():
        env = gym.make("esocbf_gym/PandaObstacle-v0", **env_kw)
        if cfg is not None:
            env = ESOCBFSafetyFilter(env, cfg)
        s, _ = rollout(env, PIDController.from_env(env), seed=0)
        lines.append(f"| {name} | {s.violations} | {1e3 * s.min_distance:.1f} | {1e3 * s.tracking_rmse:.1f} | "
                     f"{s.interventions} | {s.fallback_steps} | {s.reflex or 'none'} |")
        print(lines[-1], flush=True)
    if args.out:
        atomic_write_text(args.out, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
