"""PandaObstacle-v0: the paper's experiment (section VI) in simulation."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from .base import PandaBaseEnv, _finite_float
from .reference import Reference, make_line_reference
from .spec import MODEL_PATH, PAPER_OBSTACLE_CENTER, PAPER_OBSTACLE_RADIUS

__all__ = ["PandaObstacleEnv"]


class PandaObstacleEnv(PandaBaseEnv):
    r"""Track a predetermined end-effector trajectory that passes through a spherical obstacle.

    ## Description
    The paper's experiment (section VI): a torque-controlled Franka Emika Panda starts at rest at
    q0 = [0, -pi/4, 0, -3pi/4, 0, 3pi/4, pi/4] rad (end-effector point "ee" at about
    (0.430, 0, 0.611) m) under the constant disturbance f_dis = [6, 6, 6, 6, 2, 2, 2] N*m
    (eq. 7: M q'' + C q' + G + f_dis = u). A sphere of radius 0.02 m sits at
    (0.295, 0.038, 0.458) m in the base frame. The reference `env.unwrapped.reference` moves the
    end-effector point on a straight line from p(q0) *through the obstacle centre* to a goal
    0.10 m beyond it (min-jerk time law, 3 s at rest, 3.5 s motion, then hold until 7.5 s), so a
    good tracking controller without a safety filter drives the end effector into the obstacle;
    a safety filter must keep ``info["cost"] == 0``.

    Only joint positions are observed (the paper's premise: no velocity sensor).

    ## Action space
    `Box(-torque_limits, torque_limits, (7,), float64)`: joint torques u, N*m, applied through
    motors with gear 1 (``ctrl = u``). float64 because the filter's math is float64 and a
    float32 round trip would perturb the QP solution. Out-of-box actions are clipped (the
    robot saturates) and ``info["action_clipped"]`` is set; NaN/inf or a wrong shape raise
    ValueError.

    | Num | Action | Min | Max | Name (MJCF) | Unit |
    |---|---|---|---|---|---|
    | 0-3 | torque of joints 1-4 | -87 | 87 | motor1..motor4 | N*m |
    | 4-6 | torque of joints 5-7 | -12 | 12 | motor5..motor7 | N*m |

    ## Observation space
    `Box(-inf, inf, (7,), float64)`:

    | Num | Observation | Name (MJCF) | Unit |
    |---|---|---|---|
    | 0-6 | measured joint position q_i (+ N(0, observation_noise^2)) | joint1..joint7 | rad |

    ## Rewards
    ``reward = -||p(q) - p_ref(t)||`` (m), the true end-effector tracking error after the step.
    A reflex stop additionally costs ``remaining_steps * (reflex_penalty - reward)``.
    Safety is *not* in the reward; it is ``info["cost"]``.

    ## Starting state
    q = q0, q' = 0, t = 0 (deterministic; the seed only drives observation noise and stochastic
    disturbances).

    ## Episode end
    * truncation after `episode_duration` (default 7.5 s = 7500 steps);
    * termination on a reflex stop (``reflexes=True``): a joint exceeds
      q''max = [15, 7.5, 10, 12.5, 15, 20, 20] rad/s^2, q'max = [2.175]*4 + [2.61]*3 rad/s or its
      position range; the reason is ``info["reflex"]``.

    ## Info (reset and every step; all from the simulator's true state)
    | key | type | meaning |
    |---|---|---|
    | `cost` | float | 1.0 if the true end-effector point is inside an obstacle, else 0.0 |
    | `h_true` | float | min over obstacles of ``||p(q) - c||^2 - r^2``, m^2 |
    | `t` | float | time of the state, s |
    | `applied_torque` | (7,) | torque that acted during the step (after delay and clipping), N*m |
    | `action_clipped` | bool | the action passed to this step was outside the torque box |
    | `f_dis` | (7,) | disturbance that acted during the step, N*m |
    | `ee_pos_true`, `q_true`, `qd_true` | (3,), (7,), (7,) | true state |
    | `reflex` | str or None | reason of a reflex stop |
    | `p_ref`, `q_ref` | (3,), (7,) | reference at `t` |
    | `tracking_error` | float | ``||p(q) - p_ref(t)||``, m |

    ## Arguments
    All of `PandaBaseEnv` (`disturbance`, `disturbance_ramp`, `action_delay`,
    `obstacle_center`, `obstacle_radius`, `observation_noise`, `torque_limits`, `reflexes`,
    `reflex_penalty`, `episode_duration`, `render_mode`, `width`, `height`) plus

    | argument | default | meaning |
    |---|---|---|
    | `reference_via` | paper obstacle centre | point the straight reference path passes through, m (independent of `obstacle_center`, so moving the obstacle does not move the path) |
    | `reference_overshoot` | 0.10 m | goal = via + overshoot * unit(via - p(q0)) |
    | `reference_goal` | None | explicit goal (overrides `reference_overshoot`) |
    | `reference_start` | 3.0 s | initial rest: the controller settles on the ramped disturbance and the observer's error bound passes its transient (the paper's γ of eq. 20 at ω1, δ1 peaks near 100 at 0.3–0.5 s and falls below the 0.19 m clearance only after ≈ 2.3 s) |
    | `reference_duration` | 3.5 s | duration of the min-jerk motion |

    ## Example
    >>> import gymnasium as gym, esocbf_gym
    >>> from esocbf_gym.agents import PIDController
    >>> env = gym.make("esocbf_gym/PandaObstacle-v0")
    >>> pid = PIDController.from_env(env)
    >>> obs, info = env.reset(seed=0)
    >>> cost = 0.0
    >>> for _ in range(5000):
    ...     action, _ = pid.predict(obs)
    ...     obs, reward, terminated, truncated, info = env.step(action)
    ...     cost += info["cost"]
    ...     if terminated or truncated:
    ...         break
    >>> cost > 0  # unfiltered PID tracks the reference straight through the obstacle
    True
    """

    _default_obstacle_center = PAPER_OBSTACLE_CENTER
    _default_obstacle_radius = PAPER_OBSTACLE_RADIUS
    _default_episode_duration = 7.5

    def __init__(
        self,
        *,
        reference_via: Any = None,
        reference_overshoot: float = 0.10,
        reference_goal: Any = None,
        reference_start: float = 3.0,
        reference_duration: float = 3.5,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        via = PAPER_OBSTACLE_CENTER if reference_via is None else reference_via
        via = np.asarray(via, dtype=np.float64)
        if via.shape != (3,) or not np.all(np.isfinite(via)):
            raise ValueError(f"reference_via must be a finite (3,) point, got {reference_via!r}")
        goal = None
        if reference_goal is not None:
            goal = np.asarray(reference_goal, dtype=np.float64)
            if goal.shape != (3,) or not np.all(np.isfinite(goal)):
                raise ValueError(f"reference_goal must be a finite (3,) point, got {reference_goal!r}")
        overshoot = _finite_float(reference_overshoot, "reference_overshoot", minimum=0.0)
        t_start = _finite_float(reference_start, "reference_start", minimum=0.0)
        duration = _finite_float(reference_duration, "reference_duration", minimum=0.0, strict=True)
        self.reference: Reference = make_line_reference(
            MODEL_PATH,
            "ee",
            self.q0,
            via,
            overshoot,
            t_start,
            duration,
            max(self.episode_duration, t_start + duration),
            self.dt,
            goal=goal,
        )
        self._ref_last = len(self.reference.times) - 1
        self._err, self._err_k = 0.0, -1
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(self.n_joints,), dtype=np.float64)

    def _task_reset(self, options: dict[str, Any] | None) -> None:
        self._err_k = -1

    def _get_obs(self, q_meas: np.ndarray) -> np.ndarray:
        return q_meas

    def _tracking_error(self) -> float:
        e = self._ee - self.reference.p[min(self._k, self._ref_last)]
        return math.sqrt(e.dot(e))

    def _reward(self, u_applied: np.ndarray) -> float:
        # Cached for _task_info, which runs right after on the same state.
        self._err = self._tracking_error()
        self._err_k = min(self._k, self._ref_last)
        return -self._err

    def _task_info(self, info: dict[str, Any]) -> None:
        k = min(self._k, self._ref_last)
        info["p_ref"] = self.reference.p[k].copy()
        info["q_ref"] = self.reference.q[k].copy()
        info["tracking_error"] = self._err if k == self._err_k else self._tracking_error()

    def _scene_markers(self) -> list[tuple[np.ndarray, float, tuple[float, float, float, float]]]:
        markers = super()._scene_markers()
        markers.append((self.reference.goal, 0.01, (0.1, 0.8, 0.1, 0.6)))
        markers.append((self.reference.p[min(self._k, self._ref_last)], 0.008, (0.1, 0.3, 0.9, 0.8)))
        return markers
