"""A 3-joint MuJoCo arm written from scratch (``assets/arm3.xml``) as a plain Gymnasium env: an
example of a user's own arm, registered as ``esocbf_gym/Arm3Obstacle-v0`` (not among the default
Panda envs).

It has no ``safety_spec``: a filter is wrapped the way a user wraps their own arm,

>>> import gymnasium as gym, esocbf_gym
>>> from esocbf_gym import ESOCBFSafetyFilter, MuJoCoRobotModel
>>> env = gym.make("esocbf_gym/Arm3Obstacle-v0")
>>> base = env.unwrapped
>>> safe = ESOCBFSafetyFilter(env, robot_model=MuJoCoRobotModel(base.model, list(ARM3_JOINTS), ee_site="ee"),
...                           obstacles=[(base.obstacle_center, base.obstacle_radius)],
...                           torque_limits=base.action_space.high, dt=base.dt, q_from_obs=lambda o: o)  # doctest: +SKIP

Its masses come from ``<geom mass=...>`` (no ``<inertial>``), its motors are torque motors (gear 1,
±40, ±40, ±20 N·m), the control period is one MuJoCo step (1 ms), and nothing states joint
velocity or acceleration limits: the filter derives them (docs/any_arm.md).

| keyword | unit | meaning |
|---|---|---|
| obstacle_center, obstacle_radius | m | the sphere the end-effector site ``ee`` must stay out of |
| disturbance | N·m | joint torque disturbance, any form of `envs.disturbance.make_disturbance` (None: none) |
| disturbance_ramp | s | its quintic switch-on |
| observation_noise | rad | std of the Gaussian noise on the observed q |
| q0 | rad | the joint positions at reset (at rest) |
| episode_duration | s | truncation |

Observation: q (3,) rad, noisy. ``info``: ``cost`` (1.0 while the true point is inside the
sphere), ``h_true`` (m², ‖p − c‖² − r²), ``ee_pos_true``, ``q_true``, ``qd_true``, ``f_dis``,
``applied_torque``, ``t``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from .disturbance import make_disturbance

__all__ = ["ARM3_XML", "ARM3_JOINTS", "ARM3_Q0", "Arm3ObstacleEnv"]

ARM3_XML = str(Path(__file__).resolve().parent / "assets" / "arm3.xml")
ARM3_JOINTS = ("j1", "j2", "j3")
ARM3_Q0 = (0.0, 0.4, 0.6)
#: the default sphere: on the way of a motion of joint 1 from q0
ARM3_OBSTACLE = ((0.45, 0.25, 0.05), 0.05)


class Arm3ObstacleEnv(gym.Env):
    """The 3-joint arm with one sphere obstacle (module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, *, obstacle_center: Any = ARM3_OBSTACLE[0], obstacle_radius: float = ARM3_OBSTACLE[1],
                 disturbance: Any = None, disturbance_ramp: float = 0.25, observation_noise: float = 0.0,
                 q0: Any = ARM3_Q0, episode_duration: float = 3.0, xml: str = ARM3_XML) -> None:
        self.model = mujoco.MjModel.from_xml_path(xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dt = float(m.opt.timestep)
        self.n_joints = n = len(ARM3_JOINTS)
        jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ARM3_JOINTS]
        if min(jids) < 0 or m.nu != n:
            raise ValueError(f"xml: {xml} lacks the joints {ARM3_JOINTS} or their {n} motors")
        self._qadr = np.array([m.jnt_qposadr[j] for j in jids])
        self._dadr = np.array([m.jnt_dofadr[j] for j in jids])
        self._ee = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ee")
        hi = np.array(m.actuator_ctrlrange[:, 1], dtype=np.float64)
        self.action_space = gym.spaces.Box(-hi, hi, dtype=np.float64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)
        c = np.asarray(obstacle_center, dtype=np.float64).reshape(-1)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"obstacle_center must be 3 finite numbers (m), got {obstacle_center!r}")
        if not (float(obstacle_radius) > 0):
            raise ValueError(f"obstacle_radius must be > 0 (m), got {obstacle_radius!r}")
        self.obstacle_center, self.obstacle_radius = c, float(obstacle_radius)
        self.q0 = np.asarray(q0, dtype=np.float64).reshape(-1)
        if self.q0.shape != (n,):
            raise ValueError(f"q0 must be {n} joint positions (rad), got {q0!r}")
        if not (float(observation_noise) >= 0):
            raise ValueError(f"observation_noise must be >= 0 (rad), got {observation_noise!r}")
        self.observation_noise = float(observation_noise)
        self._disturbance = make_disturbance(disturbance, n, self.dt, ramp=float(disturbance_ramp))
        self._steps = max(1, int(round(float(episode_duration) / self.dt)))
        self._k = 0

    def _obs(self) -> np.ndarray:
        q = self.data.qpos[self._qadr].copy()
        if self.observation_noise > 0:
            q += self.observation_noise * self.np_random.standard_normal(q.size)
        return q

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qadr] = self.q0
        mujoco.mj_forward(self.model, self.data)
        self._disturbance.reset(self.np_random)
        self._k = 0
        return self._obs(), {}

    def step(self, action: Any):
        u = np.asarray(action, dtype=np.float64).reshape(-1)
        if u.shape != (self.n_joints,) or not np.all(np.isfinite(u)):
            raise ValueError(f"action must be {self.n_joints} finite torques (N·m), got {action!r}")
        u = np.clip(u, self.action_space.low, self.action_space.high)
        f = np.array(self._disturbance(self._k * self.dt), dtype=np.float64)
        self.data.ctrl[:] = u
        self.data.qfrc_applied[self._dadr] = f
        mujoco.mj_step(self.model, self.data)
        self._k += 1
        p = self.data.site_xpos[self._ee].copy()
        h = float(np.sum((p - self.obstacle_center) ** 2) - self.obstacle_radius**2)
        info = {"cost": 1.0 if h < 0.0 else 0.0, "h_true": np.array([h]), "ee_pos_true": p,
                "q_true": self.data.qpos[self._qadr].copy(), "qd_true": self.data.qvel[self._dadr].copy(),
                "f_dis": f, "applied_torque": u, "t": self._k * self.dt}
        return self._obs(), -float(info["cost"]), False, self._k >= self._steps, info
