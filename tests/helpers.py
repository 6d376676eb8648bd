"""What several test modules share (imported with the tests folder on sys.path, as arm3_env)."""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np


class FaultyObservation(gym.Wrapper):
    """Replaces the observation returned by step number `at` (1-based) with `bad(obs)`; the clean
    one is in ``info["clean_obs"]``."""

    def __init__(self, env: gym.Env, at: int, bad: Callable[[np.ndarray], np.ndarray]) -> None:
        super().__init__(env)
        self.at, self.bad, self.i = at, bad, 0

    def reset(self, **kw):
        self.i = 0
        return self.env.reset(**kw)

    def step(self, action):
        obs, r, te, tr, info = self.env.step(action)
        self.i += 1
        info["clean_obs"] = obs
        if self.i == self.at:
            obs = self.bad(np.array(obs, dtype=float))
        return obs, r, te, tr, info


def nan_at_joint_2(o: np.ndarray) -> np.ndarray:
    o[2] = np.nan
    return o


def true_period_states(c: dict[str, Any], rng: np.random.Generator) -> Callable[[float], tuple]:
    """A true trajectory over one period within a certified case's error bounds: (q, q̇, q̈) at
    time s of the period, from a state within (e_q, e_v, e_d + n_M) of the row's and a constant
    jerk within ±jerk (the held torque)."""
    n = c["q_r"].size
    q0 = c["q_r"] + rng.uniform(-1, 1, n) * c["e_q"]
    v0 = c["v_r"] + rng.uniform(-1, 1, n) * c["e_v"]
    a0 = c["a_nom"] + rng.uniform(-1, 1, n) * (c["e_d"] + c["n_M"])
    j = rng.uniform(-1, 1, n) * c["jerk"]

    def state(s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return q0 + v0 * s + a0 * s * s / 2 + j * s**3 / 6, v0 + a0 * s + j * s * s / 2, a0 + j * s

    return state


def assert_a_copy_steps_as_the_original(env: Any, warm: int, compare: int) -> Any:
    """Run a filtered env's PID for `warm` steps, deep-copy its core, then step both cores on the
    same measurements and nominals for `compare` steps: the torques must be identical. Returns the
    copy."""
    from esocbf_gym.agents import PIDController

    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(warm):
        a, _ = pid.predict(obs)
        obs, *_ = env.step(a)
    twin = copy.deepcopy(env.core)
    q = env.core._q_k.copy()
    for _ in range(compare):
        a, _ = pid.predict(obs)
        u1, _ = env.core.step(q, a)
        u2, _ = twin.step(q, a)
        np.testing.assert_array_equal(u1, u2)
    return twin
