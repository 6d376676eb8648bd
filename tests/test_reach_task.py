"""PandaReach-v0 as a learning task: the random obstacle blocks the straight path to the goal."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import esocbf_gym  # noqa: F401  (registers the envs)
from esocbf_gym.envs.panda_reach import segment_point_distance


def test_segment_point_distance_matches_dense_sampling():
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 200_001)[:, None]
    for _ in range(20):
        a, b, c = rng.standard_normal((3, 3))
        dense = float(np.min(np.linalg.norm(a + t * (b - a) - c, axis=1)))
        assert abs(segment_point_distance(a, b, c) - dense) < 1e-9 + 1e-5 * np.linalg.norm(b - a)
    a = np.zeros(3)
    assert segment_point_distance(a, a, np.array([3.0, 4.0, 0.0])) == 5.0  # degenerate segment


def test_random_obstacle_blocks_the_straight_path_in_every_episode():
    env = gym.make("esocbf_gym/PandaReach-v0")
    blocked = []
    for seed in range(200):
        _, info = env.reset(seed=seed)
        u = env.unwrapped
        p0 = info["ee_pos_true"]
        c, r = u.safety_spec.obstacles[0].center, u.safety_spec.obstacles[0].radius
        blocked.append(info["path_blocked"])
        assert info["path_blocked"] == (segment_point_distance(p0, info["goal"], c) < r)
    assert np.mean(blocked) == 1.0  # the stated share (>= 50 % asked): all, by construction
    # A goal given with the obstacle off the path is reported as not blocked.
    _, info = env.reset(seed=0, options={"goal": [0.45, 0.2, 0.6], "obstacle_center": [0.3, -0.3, 0.3]})
    assert info["path_blocked"] is False
