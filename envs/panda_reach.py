"""PandaReach-v0: reach a random goal around a random obstacle (learning task)."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from .base import PandaBaseEnv, _finite_float, parse_obstacles
from .spec import PANDA_Q0

__all__ = ["PandaReachEnv", "segment_point_distance"]

_SHOULDER = np.array([0.0, 0.0, 0.333])  # joint-2 axis height of the Panda, m


def segment_point_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Distance (m) from point c to the segment a→b (all (3,), m): the closest point is
    a + t (b − a) with t = clip((c − a)·(b − a) / ‖b − a‖², 0, 1)."""
    ab = np.asarray(b, dtype=np.float64) - a
    den = float(ab.dot(ab))
    t = 0.0 if den == 0.0 else min(1.0, max(0.0, float((np.asarray(c) - a).dot(ab)) / den))
    return float(np.linalg.norm(a + t * ab - c))


class PandaReachEnv(PandaBaseEnv):
    r"""Move the end-effector point to a goal while a sphere sits on (or near) the straight path.

    ## Description
    Same robot, dynamics, disturbance, delay and reflexes as `PandaObstacleEnv` (torque in N*m at
    1 kHz). On every `reset(seed=...)` a goal is drawn 0.18-0.30 m from the start end-effector
    position in a random direction (inside a reachable region: z >= 0.15 m, x >= 0.2 m, at most
    0.75 m from the shoulder), and an obstacle of radius 0.04 m is centred at 40-60 % of the
    straight segment start -> goal, shifted sideways by at most half its radius, so the
    straight-line motion passes through it. Given `obstacle_center` / `goal` make them fixed.

    Designed to be learnable by SB3 on 2 cores when the policy acts at a lower rate through an
    action-repeat wrapper and, if needed, a gravity-compensation / PD action layer: the goals
    are close, the episode is short (2.5 s).

    ## Action space
    `Box(-torque_limits, torque_limits, (7,), float64)`: joint torques, N*m (see
    `PandaObstacleEnv`).

    ## Observation space
    `Box(-inf, inf, (17 + 4K + 1,), float64)`, K obstacles (1 by default), in this order (also
    ``safety_spec.obs_layout``):

    | Num | Observation | Unit |
    |---|---|---|
    | 0-6 | measured joint positions q (+ noise) | rad |
    | 7-9 | end-effector position computed from the *measured* q (forward kinematics) | m |
    | 10-12 | goal position | m |
    | 13-15 | goal - end-effector (from measured q) | m |
    | 16 .. 16+3K-1 | obstacle centres | m |
    | 16+3K .. 16+4K-1 | obstacle radii | m |
    | 16+4K | elapsed fraction of the episode t / T | - |

    Joint velocities are *not* observed (no velocity sensor); estimate them (frame stacking, or
    the safety filter's observer estimates).

    ## Rewards
    ``reward = -||p(q) - goal|| - effort_weight * mean((u / torque_limits)^2)`` per step (true
    end-effector position, applied torque). A reflex stop additionally costs
    ``remaining_steps * (reflex_penalty - reward)``, so stopping the episode early never pays.
    Collisions are not penalised in the reward: they are ``info["cost"]`` (safe-RL convention).

    ## Episode end
    Truncation after `episode_duration` (2.5 s = 2500 steps); termination on a reflex stop.
    Reaching the goal does not end the episode (holding it is part of the task).

    ## Info
    Everything of `PandaObstacleEnv` except the reference entries, plus

    | key | type | meaning |
    |---|---|---|
    | `is_success` | bool | ``||p(q) - goal|| < success_threshold`` at this step (SB3 reads it at episode end) |
    | `distance` | float | ``||p(q) - goal||``, m |
    | `goal` | (3,) | goal position, m |
    | `path_blocked` | bool | the straight segment from the start end-effector position to the goal passes through an obstacle sphere (set at reset; with the random obstacles always True, since the centre is at most half a radius off the segment) |

    ## Arguments
    All of `PandaBaseEnv` plus

    | argument | default | meaning |
    |---|---|---|
    | `goal` | None (random) | fixed goal, m |
    | `goal_distance` | (0.18, 0.30) | range of the random goal's distance from the start, m |
    | `obstacle_offset` | 0.5 | max sideways shift of the random obstacle, in radii |
    | `success_threshold` | 0.02 m | |
    | `effort_weight` | 0.1 | |
    | `initial_joint_noise` | 0.0 rad | uniform perturbation of q0 at reset |

    `reset(options=...)` accepts ``{"goal": (3,), "obstacle_center": (3,)/(K,3),
    "obstacle_radius": ...}`` to pin one episode (K must match the observation size).
    ``env.unwrapped.safety_spec`` is rebuilt by every reset (the obstacles move).

    ## Example
    >>> import gymnasium as gym, esocbf_gym
    >>> env = gym.make("esocbf_gym/PandaReach-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (22,)
    >>> spec = env.unwrapped.safety_spec
    >>> bool(abs(spec.obstacles[0].radius - obs[spec.obs_layout["obstacle_radii"]][0]) < 1e-12)
    True
    """

    _default_obstacle_center = np.array([0.36, 0.02, 0.53])  # replaced at reset unless given
    _default_obstacle_radius = 0.04
    _default_episode_duration = 2.5
    _spec_per_reset = True

    def __init__(
        self,
        *,
        goal: Any = None,
        goal_distance: tuple[float, float] = (0.18, 0.30),
        obstacle_offset: float = 0.5,
        success_threshold: float = 0.02,
        effort_weight: float = 0.1,
        initial_joint_noise: float = 0.0,
        **kwargs: Any,
    ) -> None:
        if kwargs.get("obstacles") is not None:
            raise ValueError("PandaReach-v0 takes obstacle_center/obstacle_radius (its observation lists the sphere "
                             "centres and radii), not obstacles=")
        super().__init__(**kwargs)
        self._fixed_goal = None
        if goal is not None:
            g = np.asarray(goal, dtype=np.float64)
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise ValueError(f"goal must be a finite (3,) point, got {goal!r}")
            self._fixed_goal = g
        try:
            lo, hi = (float(x) for x in goal_distance)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"goal_distance must be a (min, max) pair, got {goal_distance!r}") from exc
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
            raise ValueError(f"goal_distance must satisfy 0 < min <= max, got {goal_distance!r}")
        self.goal_distance = (lo, hi)
        self.obstacle_offset = _finite_float(obstacle_offset, "obstacle_offset", minimum=0.0)
        self.success_threshold = _finite_float(success_threshold, "success_threshold", minimum=0.0, strict=True)
        self.effort_weight = _finite_float(effort_weight, "effort_weight", minimum=0.0)
        self.initial_joint_noise = _finite_float(initial_joint_noise, "initial_joint_noise", minimum=0.0)
        self._inv_tl2 = 1.0 / (self._torque_limits**2 * self.n_joints)
        self._fk_data = mujoco.MjData(self.model)  # forward kinematics of *measured* q
        self._n_obst = self._obst_c.shape[0]
        self._fixed_obstacles = (self._obst_c.copy(), self._obst_r.copy()) if self._obstacles_explicit else None
        self.goal = self._fixed_goal.copy() if self._fixed_goal is not None else np.zeros(3)
        self._dist = 0.0
        self.path_blocked = False
        k = self._n_obst
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(17 + 4 * k + 1,), dtype=np.float64)
        self._obs = np.zeros(self.observation_space.shape)
        self.safety_spec = self._make_spec()

    def _obs_layout(self) -> dict[str, slice]:
        k = self._obst_c.shape[0]
        return {
            "q": slice(0, 7),
            "ee": slice(7, 10),
            "goal": slice(10, 13),
            "goal_delta": slice(13, 16),
            "obstacle_centers": slice(16, 16 + 3 * k),
            "obstacle_radii": slice(16 + 3 * k, 16 + 4 * k),
            "time_fraction": slice(16 + 4 * k, 17 + 4 * k),
        }

    # ------------------------------------------------------------------ task
    def _fk(self, q: np.ndarray) -> np.ndarray:
        d = self._fk_data
        d.qpos[: self.n_joints] = q
        mujoco.mj_kinematics(self.model, d)
        return d.site_xpos[self._site_id].copy()

    def _sample_goal(self, p0: np.ndarray) -> np.ndarray:
        rng = self.np_random
        lo, hi = self.goal_distance
        for _ in range(1000):
            u = rng.standard_normal(3)
            u /= np.linalg.norm(u)
            g = p0 + rng.uniform(lo, hi) * u
            if g[2] >= 0.15 and g[0] >= 0.2 and np.linalg.norm(g - _SHOULDER) <= 0.75:
                return g
        raise RuntimeError("could not sample a reachable goal; check goal_distance")  # pragma: no cover

    def _sample_obstacle(self, p0: np.ndarray, g: np.ndarray, r: float) -> np.ndarray:
        rng = self.np_random
        seg = g - p0
        length = float(np.linalg.norm(seg))
        axis = seg / length
        c = p0 + 0.5 * seg
        for _ in range(1000):
            side = rng.standard_normal(3)
            side -= side.dot(axis) * axis
            side /= np.linalg.norm(side)
            c = p0 + rng.uniform(0.4, 0.6) * seg + rng.uniform(0.0, self.obstacle_offset * r) * side
            # Start and goal must stay clearly outside, else the task is infeasible at t = 0.
            if np.linalg.norm(c - p0) - r >= 0.02 and np.linalg.norm(c - g) - r >= 0.02:
                return c
        return c  # pragma: no cover - only with extreme radii; the task is then simply hard

    def _task_reset(self, options: dict[str, Any] | None) -> None:
        options = dict(options or {})
        unknown = set(options) - {"goal", "obstacle_center", "obstacle_radius"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}")
        q0 = PANDA_Q0.copy()
        if self.initial_joint_noise > 0:
            q0 += self.np_random.uniform(-self.initial_joint_noise, self.initial_joint_noise, self.n_joints)
            q0 = np.clip(q0, self._q_min, self._q_max)
        self.q0 = q0
        p0 = self._fk(q0)

        if "goal" in options:
            g = np.asarray(options["goal"], dtype=np.float64)
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise ValueError(f"options['goal'] must be a finite (3,) point, got {options['goal']!r}")
        elif self._fixed_goal is not None:
            g = self._fixed_goal.copy()
        else:
            g = self._sample_goal(p0)
        self.goal = g

        if "obstacle_center" in options or "obstacle_radius" in options:
            c, r = parse_obstacles(
                options.get("obstacle_center", self._obst_c),
                options.get("obstacle_radius", self._obst_r),
            )
            if c.shape[0] != self._n_obst:
                raise ValueError(
                    f"options['obstacle_center'] must give {self._n_obst} obstacle(s) (observation size), got {c.shape[0]}"
                )
        elif self._fixed_obstacles is not None:
            c, r = self._fixed_obstacles
        else:
            r = self._obst_r.copy()
            c = np.array([self._sample_obstacle(p0, g, float(ri)) for ri in r])
        self._set_obstacles(c.copy(), r.copy())
        self.path_blocked = bool(any(segment_point_distance(p0, g, ci) < ri for ci, ri in zip(c, r)))
        o = self._obs
        lay = self._obs_layout()
        o[lay["goal"]] = g
        o[lay["obstacle_centers"]] = c.ravel()
        o[lay["obstacle_radii"]] = r
        self._dist = float(np.linalg.norm(p0 - g))

    def _get_obs(self, q_meas: np.ndarray) -> np.ndarray:
        o = self._obs
        o[0:7] = q_meas
        # Forward kinematics of the measured q only: the true position must not leak.
        ee = self._ee if self._measurement_exact else self._fk(q_meas)
        o[7:10] = ee
        np.subtract(self.goal, ee, out=o[13:16])
        o[-1] = self._k / self.max_episode_steps
        return o.copy()

    def _reward(self, u_applied: np.ndarray) -> float:
        e = self._ee - self.goal
        self._dist = math.sqrt(e.dot(e))
        effort = float((u_applied * u_applied).dot(self._inv_tl2))
        return -self._dist - self.effort_weight * effort

    def _task_info(self, info: dict[str, Any]) -> None:
        info["distance"] = self._dist
        info["is_success"] = self._dist < self.success_threshold
        info["goal"] = self.goal.copy()
        info["path_blocked"] = self.path_blocked

    def _scene_markers(self) -> list[tuple[np.ndarray, float, tuple[float, float, float, float]]]:
        markers = super()._scene_markers()
        markers.append((self.goal, 0.015, (0.1, 0.8, 0.1, 0.7)))
        return markers
