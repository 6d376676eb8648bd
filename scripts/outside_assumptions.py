"""What happens outside the filter's assumptions: a disturbance larger than δ allows,
a delay longer than the PESO assumes, joint-position noise. PandaObstacle-v0, PID nominal.

    python scripts/outside_assumptions.py
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import esocbf_gym  # noqa: F401
from esocbf_gym import ESOCBFSafetyFilter, FilterConfig
from esocbf_gym.agents import PIDController
from esocbf_gym.filter.config import SOUND_PRESET
from esocbf_gym.experiments.evaluation import rollout

F = np.array([6.0, 6, 6, 6, 2, 2, 2])
PESO = FilterConfig(omega=(20, 10, 20, 5, 5, 10, 10))
CASES = [
    ("f_dis x3 (paper margin)", {"disturbance": 3 * F}, FilterConfig()),
    ("f_dis x3 (sound)", {"disturbance": 3 * F}, FilterConfig.from_dict(SOUND_PRESET)),
    ("f_dis x3, delta=50 (paper margin, delta too small)", {"disturbance": 3 * F}, FilterConfig(delta=50.0)),
    ("f_dis x3, delta_d=20 (sound, delta_d too small)", {"disturbance": 3 * F},
     FilterConfig.from_dict({**SOUND_PRESET, "delta_d": 20.0})),
    ("env delay 30 ms, PESO for 15 ms", {"action_delay": 0.030}, PESO.replace(delay=0.015)),
    ("env delay 15 ms, ESO without prediction", {"action_delay": 0.015}, PESO.replace(delay=0.0)),
    ("obs noise 1e-5 rad (paper margin)", {"observation_noise": 1e-5}, FilterConfig()),
    ("obs noise 1e-5 rad (sound)", {"observation_noise": 1e-5}, FilterConfig.from_dict(SOUND_PRESET)),
    ("obs noise 1e-4 rad (paper margin)", {"observation_noise": 1e-4}, FilterConfig()),
]


def main() -> None:
    print("| case | violations | min distance [mm] | RMSE [mm] | fallback steps | reflex |")
    print("|---|---|---|---|---|---|")
    for name, env_kw, cfg in CASES:
        env = ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **env_kw), cfg)
        s, _ = rollout(env, PIDController.from_env(env), seed=0)
        print(f"| {name} | {s.violations} | {1e3 * s.min_distance:.1f} | {1e3 * s.tracking_rmse:.1f} | "
              f"{s.fallback_steps} | {s.reflex or 'none'} |", flush=True)


if __name__ == "__main__":
    main()
