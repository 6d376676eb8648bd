r"""The randomized campaign on the 3-joint example arm (``esocbf_gym/Arm3Obstacle-v0``), a user's own
arm: no safety_spec, the filter wrapped with ``robot_model=MuJoCoRobotModel(...)``, ``obstacles=``,
``torque_limits=``, ``dt=``, ``q_from_obs=`` and, for the ``default`` filter, no `FilterConfig`.

A campaign spec selects it with ``env: esocbf_gym.experiments.campaign_arm3:ARM3``
(``configs/campaigns/arm3.yaml``); everything else of `esocbf_gym.experiments.campaign` (sets,
filters, resume, figures) is unchanged. The scenario of one episode (m, s, N·m, rad):

| quantity | draw |
|---|---|
| joint motion | min-jerk from q0 = (0, 0.4, 0.6) to q0 + Δq over D (``reference_duration``), Δq_1 = ±U(0.5, 1.2), Δq_2 = U(−0.4, 0.3), Δq_3 = U(−0.5, 0.5) |
| obstacle | radius U(``obstacle.radius``); centre = the end-effector point of the motion at the encounter time t_e (U(``encounter_time``), at most D) plus an offset uniform in the ball ``obstacle.offset_max``; moved later along the motion until its surface is ``obstacle.start_clearance`` from p(q0) |
| disturbance | `campaign.draw_disturbance` with ``disturbance.nominal`` (3 torques) |
| noise | std U(``noise``) |

The envelope's ``delay`` and ``delay_excess`` must be 0 (the env has no input delay).
With ``offset_max`` below the smallest radius, the motion passes through every obstacle.

Nominals: ``pid``, a computed-torque PD on the measured q (ω = 20 rad/s, velocity a 50 Hz low-pass
of the finite difference) tracking the motion, and ``jitter``, the same plus a 5 Hz low-passed
random torque (std 0.15 × the torque limit) and held jumps (±0.3 × it, at 2 per s) — both drive the
end-effector point through the obstacle.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

__all__ = ["ARM3", "Arm3Campaign", "Arm3Scenario", "Arm3Nominal"]

_STREAM_GOAL = 7  # beyond campaign's streams 1-6


def _min_jerk(s: float) -> tuple[float, float]:
    s = min(max(s, 0.0), 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4


@dataclass(frozen=True)
class Arm3Scenario:
    """Everything drawn for one episode of the arm3 campaign (SI units)."""

    episode: int
    q_goal: tuple[float, ...]
    reference_duration: float
    encounter_time_drawn: float
    encounter_time: float
    obstacle_center: tuple[float, float, float]
    obstacle_radius: float
    disturbance_shape: str
    disturbance: Mapping[str, Any]
    disturbance_ramp: float
    observation_noise: float
    env_seed: int
    nominal_seed: int
    filter_delay: float = 0.0

    def env_kwargs(self, episode_duration: float) -> dict[str, Any]:
        return {"obstacle_center": list(self.obstacle_center), "obstacle_radius": self.obstacle_radius,
                "disturbance": dict(self.disturbance), "disturbance_ramp": self.disturbance_ramp,
                "observation_noise": self.observation_noise, "episode_duration": episode_duration}

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["obstacle_center"] = list(self.obstacle_center)
        d["q_goal"] = list(self.q_goal)
        d["disturbance"] = dict(self.disturbance)
        return d


class Arm3Nominal:
    """Computed-torque PD tracking the scenario's joint motion, optionally with random torques (module
    docstring); SB3's ``predict`` signature, deterministic given the seed (re-seeded by ``reset``)."""

    def __init__(self, model: Any, q0: np.ndarray, scenario: Arm3Scenario, tau: np.ndarray, dt: float, *,
                 jitter: bool, bandwidth: float = 20.0) -> None:
        self.model, self.q0, self.sc, self.tau, self.dt = model, np.asarray(q0, float), scenario, tau, dt
        self.goal = np.asarray(scenario.q_goal, float)
        self.jitter = jitter
        self.kp, self.kd = bandwidth**2, 2.0 * bandwidth
        self._a_noise = 1.0 - math.exp(-2.0 * math.pi * 5.0 * dt)
        self._w_std = 0.15 * tau * math.sqrt((2.0 - self._a_noise) / self._a_noise)
        self._a_vel = 1.0 - math.exp(-2.0 * math.pi * 50.0 * dt)
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.sc.nominal_seed)
        self._k = 0
        self._q_prev: np.ndarray | None = None
        self._v = np.zeros(self.q0.size)
        self._noise = np.zeros(self.q0.size)
        self._offset = np.zeros(self.q0.size)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        q = np.asarray(observation, float).reshape(-1)
        if self._q_prev is not None:
            self._v += self._a_vel * ((q - self._q_prev) / self.dt - self._v)
        self._q_prev = q.copy()
        D = self.sc.reference_duration
        s, ds = _min_jerk(self._k * self.dt / D)
        q_ref = self.q0 + s * (self.goal - self.q0)
        v_ref = ds / D * (self.goal - self.q0)
        t = self.model.compute(q, self._v)
        u = t.G + t.M @ (self.kp * (q_ref - q) + self.kd * (v_ref - self._v))
        if self.jitter:
            self._noise += self._a_noise * (self._w_std * self._rng.standard_normal(q.size) - self._noise)
            if self._rng.random() < 2.0 * self.dt:
                self._offset = 0.3 * self.tau * self._rng.uniform(-1.0, 1.0, q.size)
            u = u + self._noise + self._offset
        self._k += 1
        return np.clip(u, -self.tau, self.tau), state


class Arm3Campaign:
    """What `esocbf_gym.experiments.campaign` needs of an env it does not know (module docstring)."""

    env_id = "esocbf_gym/Arm3Obstacle-v0"

    def __init__(self) -> None:
        self._model = None
        self.nominals = {"pid": self._nominal(False), "jitter": self._nominal(True)}

    def model(self) -> Any:
        if self._model is None:
            from esocbf_gym.envs.arm3 import ARM3_JOINTS, ARM3_XML
            from esocbf_gym.models.mujoco_model import MuJoCoRobotModel

            self._model = MuJoCoRobotModel(ARM3_XML, list(ARM3_JOINTS), ee_site="ee")
        return self._model

    def draw_scenario(self, envelope: Any, seed: int, episode: int) -> Arm3Scenario:
        from esocbf_gym.envs.arm3 import ARM3_Q0
        from esocbf_gym.experiments import campaign as cp

        if envelope.delay.hi > 0 or envelope.delay_excess.hi > 0:
            raise cp.SpecError("env arm3: the envelope's delay and delay_excess must be [0, 0] (the env has no input delay)")
        if len(envelope.disturbance.nominal) != 3:
            raise cp.SpecError("env arm3: disturbance.nominal must be 3 torques (N*m)")
        model = self.model()
        dt = 1e-3
        q0 = np.asarray(ARM3_Q0, float)
        r_g = cp._rng(seed, episode, _STREAM_GOAL)
        dq = np.array([(1.0 if r_g.random() < 0.5 else -1.0) * (0.5 + 0.7 * r_g.random()),
                       -0.4 + 0.7 * r_g.random(), -0.5 + 1.0 * r_g.random()])
        goal = q0 + dq
        ob = envelope.obstacle
        r_ob = cp._rng(seed, episode, cp._STREAM_OBSTACLE)
        radius = ob.radius.draw(r_ob)
        direction = r_ob.standard_normal(3)
        direction /= max(float(np.linalg.norm(direction)), 1e-300)
        offset = ob.offset_max * float(r_ob.random()) ** (1.0 / 3.0) * direction
        r_t = cp._rng(seed, episode, cp._STREAM_TIMING)
        duration = envelope.reference_duration.draw(r_t)
        t_drawn = envelope.encounter_time.draw(r_t)
        p0 = model.ee_position(q0)
        t_e = min(t_drawn, duration)
        while True:
            s, _ = _min_jerk(t_e / duration)
            center = model.ee_position(q0 + s * dq) + offset
            if np.linalg.norm(center - p0) - radius >= ob.start_clearance or t_e >= duration:
                break
            t_e = min(t_e + 0.01, duration)
        dist = cp.draw_disturbance(envelope.disturbance, cp._rng(seed, episode, cp._STREAM_DISTURBANCE), dt)
        noise = envelope.noise.draw(cp._rng(seed, episode, cp._STREAM_NOISE))
        env_seed, nominal_seed = (int(x) for x in cp._rng(seed, episode, cp._STREAM_SEEDS).integers(0, 2**31 - 1, 2))
        return Arm3Scenario(episode=episode, q_goal=tuple(float(x) for x in goal), reference_duration=float(duration),
                            encounter_time_drawn=float(t_drawn), encounter_time=float(t_e),
                            obstacle_center=tuple(float(x) for x in center), obstacle_radius=float(radius),
                            disturbance_shape=dist["type"], disturbance=dist,
                            disturbance_ramp=envelope.disturbance.ramp, observation_noise=float(noise),
                            env_seed=env_seed, nominal_seed=nominal_seed)

    def make_env(self, scenario: Arm3Scenario, episode_duration: float) -> Any:
        import gymnasium as gym

        import esocbf_gym  # noqa: F401  (registers the envs)

        return gym.make(self.env_id, **scenario.env_kwargs(episode_duration))

    def wrap(self, env: Any, config: Any = None, **overrides: Any) -> Any:
        """The filter as a user wraps their own arm: MuJoCo's model of the env, the scenario's sphere."""
        from esocbf_gym.envs.arm3 import ARM3_JOINTS
        from esocbf_gym.filter.wrapper import ESOCBFSafetyFilter
        from esocbf_gym.models.mujoco_model import MuJoCoRobotModel

        base = env.unwrapped
        model = MuJoCoRobotModel(base.model, list(ARM3_JOINTS), ee_site="ee")
        return ESOCBFSafetyFilter(env, config, robot_model=model,
                                  obstacles=[(base.obstacle_center, base.obstacle_radius)],
                                  torque_limits=base.action_space.high, dt=base.dt, q_from_obs=_identity, **overrides)

    def build_filter(self, rf: Any, env: Any, told_delay: float) -> Any:
        if rf.type == "none":
            return env
        if rf.type == "baseline":
            raise ValueError("env arm3: the baselines need a safety_spec, which a user's arm does not have")
        if rf.type == "default":
            return self.wrap(env, delay=told_delay, **rf.overrides)
        return self.wrap(env, rf.config.replace(delay=told_delay))

    def default_config(self) -> dict[str, Any]:
        """The config the ``default`` filter resolves to on the env (its default scene)."""
        import gymnasium as gym

        import esocbf_gym  # noqa: F401

        env = gym.make(self.env_id, episode_duration=0.01)
        try:
            return self.wrap(env).config.to_dict()
        finally:
            env.close()

    def _nominal(self, jitter: bool) -> Any:
        def build(env: Any, scenario: Arm3Scenario, spec: Any) -> Arm3Nominal:
            base = env.unwrapped
            return Arm3Nominal(self.model(), base.q0, scenario, np.asarray(base.action_space.high, float), base.dt,
                               jitter=jitter)

        return build


def _identity(obs: Any) -> Any:
    return obs


#: the entry point a campaign spec names (``env: esocbf_gym.experiments.campaign_arm3:ARM3``)
ARM3 = Arm3Campaign()
