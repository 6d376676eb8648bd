r"""`ESOCBFSafetyFilter`: the ESO-CBF safety filter as a `gymnasium.Wrapper`.

The wrapper is a thin adapter over `esocbf_gym.filter.core.SafetyFilterCore`, which holds the
filter (observer, bound, margin, rows, QP; no Gymnasium): it reads what the core needs from the
env's `safety_spec` (or from its keyword arguments), takes q from each observation and calls
``core.step(q_k, action)`` before ``env.step``. It sees joint positions and the torque it applies,
nothing else: never the simulator's velocities or disturbance.

Per step (control period dt)
----------------------------
1. u_nom ← the action (N·m), checked for shape and finiteness;
2. robot terms: kinematics at the estimate, p(ẑ1), J(ẑ1), J̇(ẑ1, a)·a with a = ẑ2 + β1ω∘z̃1;
   dynamics M, M⁻¹, G at the measurement q_k (z_p with the predictive ESO): the M(z1)⁻¹ of ḡ
   (eq. 15) and of eq. 11, one factorisation for the rows and the observer
   (`FilterConfig.mass_matrix_at="estimate"`: at ẑ1);
3. one HOCBF row per obstacle: ĥ = ‖p(ẑ1) − c‖² − (r + m(t))² (eq. 28), row of eq. 21;
   the margin m(t) is tabulated at reset with ṁ, m̈, which enter ĥ̇ and ĥ̈ as
   ĥ̇ ∋ −2(r+m)ṁ and ĥ̈ ∋ −2ṁ² − 2(r+m)m̈;
4. u ← argmin ‖u − u_nom‖² s.t. rows and the torque box (fast exact path or qpsolvers);
5. env.step(u); the observer is advanced with the measurement q_k and the applied u_k.

Margin modes (`FilterConfig.margin`)
------------------------------------
| mode | rows | guarantees, under which assumptions |
|---|---|---|
| "paper" | eq. 21 on the estimate ẑ1 with ĥ of eq. 28, margin m(t) = γ(δ, t) of eq. 20 (eq. 26 with the PESO) | the paper's construction. γ bounds a joint-space state-error norm (rad and rad/s mixed), not metres, and its φ drops the forcing term, so it decays to 0 while the true error does not: nothing is guaranteed in metres (measured: small violations when the obstacle or disturbance changes) |
| "sound" | `robust.RobustSphereBarrier`: the HOCBF of the true h(q) on the measured q, every term the observer supplies (q̇ ≈ ẑ2, Δd ≈ ẑ3) taken at its worst case within the sound bound (bounds.SoundBound with δ_d and the sampling term) | h(q(t)) ≥ 0 in continuous time if \|d/dt Δd\| ≤ δ_d, the initial error is within the bound, q is noise-free, the rows are feasible, and there is no input delay (rejected at construction) |
| "none" | eq. 21 on the estimate, no margin | a plain HOCBF on the estimates |

The paper-mode margin is replaced by its envelope that decays no faster than e^{−rate·t}
(`margin_rate`, default min(k1, k2); 0 restores the raw γ): γ decays at the observer's rate
ω, and its curvature −2ṁ² − 2(r+m)m̈ in ĥ̈ otherwise demands large torques far from any
obstacle. The envelope is ≥ γ, so it only adds conservatism.

Joint-limit rows (beyond the paper, `accel_limit_scale`, `velocity_limit_scale`): the
estimated acceleration M⁻¹u + ẑ3 + β2ω²∘z̃1 is kept within scale·q̈max and a velocity CBF keeps ẑ2
within scale·q̇max, because Franka's reflexes stop the robot above those limits and the
paper's QP (torque box only) lets a saturated nominal spin a light wrist joint in the
barrier's null space (measured: a joint-6 acceleration reflex at 5.4 s without these rows).

Start of an episode (`FilterConfig.start`)
------------------------------------------
Theorem 1 requires ĥ(x̂₀) > 0, but γ is large in the first instants: the initial error δ/ω² in
ẑ3 flows into the position and velocity errors, so γ rises from γ(0) (0 for the paper's bound)
to a peak of metres before it decays. The filter is in phase "start" until the margin has passed
its last rise (ṁ ≤ 0 from then on), ĥ > 0 and ψ1 ≥ 0 for every obstacle (or `max_hold_time`
passes, which is reported in info as `hold_expired`):

* "pass" (default): u_nom passes (clipped) unfiltered; no guarantee until the phase ends, which
  is what the paper's Theorem 1 also offers (it assumes ĥ(x̂₀) > 0);
* "hold": the arm is held at q(0) by a gravity-compensated PD that, once the observer has
  converged (after 4/ω_min, ramped over the next 4/ω_min), also cancels the ESO's estimate of
  the rest of Δd: u = G − M(K_p(q − q(0)) + K_d ẑ2 + s(ẑ3 + M⁻¹G)), clipped to the box, with
  per-joint bandwidth min(√hold_gain, ω/4) so the observer stays faster than the loop it feeds;
* "relaxed": the slack-relaxed QP from the first step (the best safe action while ĥ ≤ 0).

`info["safety_filter"]["phase"]` is "start" or "active".

An obstacle the arm starts in, or within the noise bound's margin of (the theorem needs h ≥ 0 at
the start), is warned at reset, once per filter, naming it (``start_overlap`` lists them); the
start phase is skipped then, so that the rows, which push h up while h < 0, drive the arm out.

An arm that states no joint limits (no ``safety_spec``, no ``accel_limits=``) gets them derived
from the model over its joint box, the torque limits and the stated disturbance
(`esocbf_gym.filter.defaults`); every derived default is recorded in ``config.derivation``.

Fallbacks
---------
An infeasible QP is re-solved with slacks on the joint-limit rows only (status "relaxed_limits": the
obstacle rows still hold), then on every row with the obstacle rows weighted first ("relaxed"); if that fails too, or the inputs
are not finite, the braking torque u = G − M·brake_gain·ẑ2 (clipped; M, G as in step 2) is applied
("fallback_brake"). In the certified mode (end-effector point), an answer of those levels that would take
a joint past the robot's own q̈max or q̇max (a reflex stop) is replaced by one that keeps the rows built with
those limits and relaxes the obstacle rows instead ("relaxed_barrier"; docs/certified.md, Fallbacks).
No solver error escapes mid-episode.

Observations: the filter copies the joint positions of each observation. If they are not n
finite values, `reset` raises ValueError naming them. During an episode a reading that is not n
finite values, or moves more than physically possible in one period, is refused at the next
`step` (`esocbf_gym.filter.faults`): that step applies the braking torque (qp_status
"sensor_fault", info["safety_filter"]["fault"] names the kind, ["faults"] counts them per
episode) and the observer advances on its own prediction instead of the reading. With
`FilterConfig.fault_detection=False` that `step` raises ValueError instead.

Example
-------
>>> import gymnasium as gym, esocbf_gym
>>> from esocbf_gym.agents import PIDController
>>> env = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"))
>>> pid = PIDController.from_env(env)
>>> obs, info = env.reset(seed=0)
>>> action, _ = pid.predict(obs)
>>> obs, reward, terminated, truncated, info = env.step(action)
>>> sorted(info["safety_filter"])[:3]
['fault', 'faults', 'gamma']
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from esocbf_gym.filter.config import FilterConfig
from esocbf_gym.filter.core import _DEFAULT_HORIZON_S, SafetyFilterCore, as_obstacles, resolve_config
from esocbf_gym.filter.defaults import derive_limits_for, resolved_config, start_overlap
from esocbf_gym.models.robot_model import PinocchioRobotModel, RobotModel

__all__ = ["ESOCBFSafetyFilter"]

_F64 = np.dtype(np.float64)
# kept importable under its old name
_as_obstacles = as_obstacles


def _check_torque_box(tau: np.ndarray, space: Any) -> None:
    """The filter's torque box must lie inside the env's action box: a safe torque outside it
    would be clipped by the env (or refused) and the barrier's guarantee lost."""
    if not isinstance(space, gym.spaces.Box) or space.shape != tau.shape:
        return
    high = np.asarray(space.high, float).reshape(-1)
    low = np.asarray(space.low, float).reshape(-1)
    over = np.flatnonzero((tau > high * (1 + 1e-9) + 1e-12) | (-tau < low * (1 + 1e-9) - 1e-12))
    if over.size:
        raise ValueError(f"torque_limits exceed the env's action box on joints {over.tolist()}: "
                         f"{tau[over].tolist()} N·m against [{low[over].tolist()}, {high[over].tolist()}]; "
                         "pass torque_limits within the action space")


def _check_period(dt: float, env: gym.Env) -> None:
    """dt against the period the env itself reports (MujocoEnv.dt, or the MuJoCo model's
    timestep × frame_skip), where it can be read: a wrong dt makes the observer integrate at the
    wrong rate (measured: 156 violations with a 10× wrong dt)."""
    inner = env.unwrapped
    period = getattr(inner, "dt", None)
    if period is None:
        m = getattr(inner, "model", None)
        ts = getattr(getattr(m, "opt", None), "timestep", None)
        if ts is not None:
            period = float(ts) * float(getattr(inner, "frame_skip", 1))
    try:
        period = float(period)
    except (TypeError, ValueError):
        return
    if math.isfinite(period) and period > 0 and abs(dt - period) > 1e-9 + 1e-6 * period:
        raise ValueError(f"dt = {dt:g} s, but the env steps {period:g} s per action (env.unwrapped.dt); "
                         "pass the env's control period")


def _check_model_against_env(robot_model: RobotModel, env: gym.Env) -> Any:
    """A Pinocchio model against the env's own MuJoCo model, where both exist and their joints
    share names (`esocbf_gym.models.consistency.check_against_mujoco`); raises ModelMismatchError
    when they disagree. Returns the ModelCheck, or None when there was nothing to compare."""
    if not isinstance(robot_model, PinocchioRobotModel):
        return None
    m = getattr(env.unwrapped, "model", None)
    if m is None or type(m).__name__ != "MjModel":
        return None
    from esocbf_gym.models.consistency import check_against_mujoco

    try:
        return check_against_mujoco(robot_model, m)
    except ValueError as exc:
        if type(exc).__name__ == "ModelMismatchError":
            raise
        return None  # joint or frame names differ: the models cannot be matched


class ESOCBFSafetyFilter(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Filters a torque action into the closest safe torque (paper eqs. 11, 21, 28).

    The filter itself is ``self.core`` (`SafetyFilterCore`); its ``observer``, ``config``,
    ``model``, ``qp``, ``barrier``, ``kernels`` … are readable here too.

    Parameters
    ----------
    env : a Gymnasium env whose action is joint torque in N·m. The project's envs expose
        `env.unwrapped.safety_spec` and need nothing else.
    config : FilterConfig, mapping, YAML path or None (defaults).
    robot_model : controller-side model (RobotModel); default: Pinocchio from the spec's file.
    obstacles : [(centre (3,) m, radius m), ...]; default: the spec's.
    torque_limits : (n,) N·m, symmetric box; default: the spec's or the action space's.
    dt : control period (s); default: the spec's.
    q_from_obs : callable obs → q (rad, (n,)); default: the spec's.
    accel_limits : (n,) rad/s²; default: the spec's ``qdd_max``, else derived from the robot (certified mode).
    horizon_s : length of the precomputed margin table (s); afterwards the bound's final value.
    kernels : None (compiled path when available), True (required), False (Python path).
    safety_geometry : what the filter protects: None (the spec's: its ``collision_spheres`` when
        the env was made with ``safety_geometry="arm"``, else the end-effector point), "ee" (the
        point only) or "arm"; with spheres, or an obstacle that is not a static sphere, every
        (sphere, obstacle) pair gets rows (`esocbf_gym.safety.pair_rows`, docs/whole_arm.md).
    self_collision : rows for the arm's self-collision pairs (`esocbf_gym.safety.self_rows`:
        h = ‖p_a − p_b‖² − (r_a + r_b)², both spheres moved by q): None (the spec's: the
        ``self_collision_pairs`` of an env made with ``safety_geometry="arm", self_collision=True``,
        the hand and link7 against link0-link3), False (none) or True (insists on the spec's pairs).
        They need the spheres, so not with ``safety_geometry="ee"``. In both the paper and the
        certified mode; the certified mode then runs on the Python path (``kernels_unavailable``
        says so; ``kernels=True`` raises).
    **overrides : FilterConfig fields.

    `info["safety_filter"]` (every step and at reset)
    -------------------------------------------------
    | key | unit | meaning |
    |---|---|---|
    | u_nom | N·m | the action received |
    | u_safe | N·m | the torque sent to the env |
    | intervened | bool | ‖u_safe − u_nom‖ > 1e-9 |
    | h_hat | m² | ĥ(ẑ1) per obstacle (eq. 28) |
    | psi1 | m²/s | ψ1 = ĥ̇ + k1 ĥ per obstacle |
    | gamma | m | the margin m(t) added to every radius (0 in the sound mode, whose robustness is in the rows) |
    | qp_status | str | unconstrained, fast_path, optimal, relaxed_limits, relaxed_barrier, relaxed, fallback_brake, hold, pass, invalid_input, sensor_fault |
    | fallbacks | dict | steps of this episode per fallback status (relaxed_limits, relaxed_barrier, relaxed, fallback_brake, invalid_input) |
    | fault | str | fault kind of the step's reading ("shape", "non_finite", "jump", "stuck"; "" if accepted; filter/faults.py) |
    | faults | – | readings refused in this episode |
    | solve_time_s | s | time spent in the QP |
    | z_hat | – | observer state (3, n): ẑ1 rad, ẑ2 rad/s, ẑ3 rad/s² |
    | phase | str | "start" or "active" |
    | t | s | filter time since reset |
    """

    def __init__(
        self,
        env: gym.Env,
        config: FilterConfig | dict | str | None = None,
        *,
        robot_model: RobotModel | None = None,
        obstacles: Sequence[Any] | None = None,
        torque_limits: Sequence[float] | np.ndarray | None = None,
        dt: float | None = None,
        q_from_obs: Callable[[Any], np.ndarray] | None = None,
        accel_limits: Sequence[float] | np.ndarray | None = None,
        horizon_s: float = _DEFAULT_HORIZON_S,
        kernels: bool | None = None,
        safety_geometry: str | None = None,
        self_collision: bool | None = None,
        **overrides: Any,
    ) -> None:
        # Only plain arguments are recorded (env.spec re-creation, check_env); a robot model or a
        # callable cannot be deep-copied and is not needed for envs with a safety_spec.
        gym.utils.RecordConstructorArgs.__init__(self, config=config, horizon_s=horizon_s, **overrides,
                                                 **({} if safety_geometry is None else {"safety_geometry": safety_geometry}),
                                                 **({} if self_collision is None else {"self_collision": self_collision}))
        gym.Wrapper.__init__(self, env)
        cfg = resolve_config(config, overrides)
        spec = getattr(env.unwrapped, "safety_spec", None)

        if robot_model is None:
            if spec is None:
                raise ValueError("robot_model is required for environments without a safety_spec")
            robot_model = PinocchioRobotModel.from_mjcf(spec.model_path, spec.ee_frame,
                                                        gravity_compensated=getattr(spec, "gravity_compensated", False))
        if not isinstance(robot_model, RobotModel):
            raise ValueError("robot_model must implement esocbf_gym.models.robot_model.RobotModel")
        if getattr(spec, "gravity_compensated", False) and not getattr(robot_model, "gravity_compensated", False):
            # the command is the torque on top of G(q): a model with gravity would add it twice
            raise ValueError("robot_model: the env's torque interface is gravity-compensated "
                             "(safety_spec.torque_interface); pass a model built with gravity_compensated=True")
        # Obstacles given by the user are fixed; those of a safety_spec are re-read at every
        # reset, because a task may move them per episode (PandaReach does).
        self._obstacles_from_spec = obstacles is None and spec is not None
        if self._obstacles_from_spec:
            obstacles = spec.obstacles
        # whole-arm safety: the spec's collision spheres (safety_geometry="arm") are protected
        # instead of the end-effector point, every one against every obstacle (safety.pair_rows)
        if safety_geometry not in (None, "ee", "arm"):
            raise ValueError(f'safety_geometry must be None (the spec\'s), "ee" or "arm", got {safety_geometry!r}')
        spheres = getattr(spec, "collision_spheres", None) if spec is not None else None
        if safety_geometry == "ee":  # the end-effector point only, whatever the env counts
            spheres = None
        elif safety_geometry == "arm" and spheres is None:
            raise ValueError('safety_geometry="arm" needs an env whose safety_spec has collision_spheres '
                             '(make it with safety_geometry="arm")')
        # self-collision rows: the spec's pairs (the env's self_collision option) unless told otherwise
        if self_collision not in (None, True, False):
            raise ValueError(f"self_collision must be None (the spec's), True or False, got {self_collision!r}")
        self_pairs = getattr(spec, "self_collision_pairs", None) if spheres is not None else None
        if self_collision is False:
            self_pairs = None
        elif self_collision is True and (self_pairs is None or len(self_pairs) == 0):
            raise ValueError("self_collision=True needs an env made with safety_geometry=\"arm\", self_collision=True "
                             "(its safety_spec.self_collision_pairs), and the filter's safety_geometry not \"ee\"")
        if spheres is None and not any(hasattr(o, "kind") and o.kind != "sphere" for o in obstacles or ()):
            as_obstacles(obstacles)  # named errors in the order the arguments are listed
        if torque_limits is None:
            if spec is not None:
                torque_limits = spec.torque_limits
            elif isinstance(env.action_space, gym.spaces.Box):
                torque_limits = env.action_space.high
            else:
                raise ValueError("torque_limits is required for environments without a safety_spec")
        n = int(robot_model.n)
        tau = np.asarray(torque_limits, float).reshape(-1)
        if tau.shape != (n,) or np.any(~np.isfinite(tau)) or np.any(tau <= 0):
            raise ValueError(f"torque_limits must be {n} finite positive values, got {torque_limits!r}")
        _check_torque_box(tau, env.action_space)
        if dt is None:
            if spec is None:
                raise ValueError("dt is required for environments without a safety_spec")
            dt = spec.dt
        if not (isinstance(dt, (int, float)) and not isinstance(dt, bool) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        _check_period(float(dt), env)
        self.model_check = _check_model_against_env(robot_model, env)
        if q_from_obs is None:
            if spec is None:
                raise ValueError("q_from_obs (obs -> joint positions) is required for environments without a safety_spec")
            q_from_obs = spec.q_from_obs
        if not callable(q_from_obs):
            raise ValueError("q_from_obs must be callable obs -> q")
        self._q_from_obs = q_from_obs
        if cfg.delay is None:
            cfg = cfg.replace(delay=float(getattr(spec, "action_delay", 0.0)) if spec is not None else 0.0)
        if accel_limits is None and spec is not None:
            accel_limits = getattr(spec, "qdd_max", None)
        velocity_limits = getattr(spec, "qd_max", None) if spec is not None else None
        # the joint limits the certified rows enforce, derived from the robot where none are stated
        limits_record: dict[str, str] = {}
        if cfg.margin == "certified" and (accel_limits is None or velocity_limits is None):
            qdd, qd, limits_record = derive_limits_for(robot_model, cfg, tau, need_accel=accel_limits is None,
                                                       need_velocity=velocity_limits is None)
            accel_limits = qdd if accel_limits is None else accel_limits
            velocity_limits = qd if velocity_limits is None else velocity_limits

        self.core = SafetyFilterCore(robot_model, obstacles, torque_limits=torque_limits, dt=dt, config=cfg,
                                     accel_limits=accel_limits, velocity_limits=velocity_limits,
                                     horizon_s=horizon_s, kernels=kernels, collision_spheres=spheres,
                                     self_collision_pairs=self_pairs,
                                     time_origin=float(getattr(spec, "time_origin", 0.0)) if spec is not None else 0.0)
        # the resolved config: every default the filter derived, stated, with the record of from what
        self.core.config = resolved_config(self.core, cfg, limits_record)
        n = self.core.n
        if cfg.observe_estimates:
            if not isinstance(env.observation_space, gym.spaces.Box):
                raise ValueError("observe_estimates=True needs a Box observation space")
            low = np.concatenate([env.observation_space.low.reshape(-1), np.full(2 * n, -np.inf)])
            high = np.concatenate([env.observation_space.high.reshape(-1), np.full(2 * n, np.inf)])
            self.observation_space = gym.spaces.Box(low, high, dtype=env.observation_space.dtype)
        self._observe_estimates = cfg.observe_estimates
        # the spec's q_from_obs is obs[..., joint_position_slice]: read the slice directly
        self._q_slice = spec.joint_position_slice if (spec is not None and getattr(q_from_obs, "__func__", None)
                                                      is type(spec).q_from_obs) else None
        self._core_step = self.core.step
        # Per-episode state (cleared in reset): the latest measurement q_k (rad), the filter's copy;
        # the obstacles the episode started in or at: [(index, what)]
        self._q_k: np.ndarray | None = None
        self.start_overlap: list[tuple[int, str]] = []
        self._warned_overlap = False

    # ------------------------------------------------------------------ the core's state, readable here
    config = property(lambda self: self.core.config, doc="the resolved FilterConfig")
    model = property(lambda self: self.core.model, doc="the controller-side robot model")
    observer = property(lambda self: self.core.observer, doc="the ESO / predictive ESO")
    qp = property(lambda self: self.core.qp, doc="the SafetyQP")
    barrier = property(lambda self: self.core.barrier, doc="the barrier rows (SphereBarrier)")
    n = property(lambda self: self.core.n, doc="number of joints")
    dt = property(lambda self: self.core.dt, doc="control period (s)")
    omega = property(lambda self: self.core.omega, doc="observer bandwidths (n,) rad/s")
    torque_limits = property(lambda self: self.core.torque_limits, doc="(n,) N·m")
    centers = property(lambda self: self.core.centers, doc="obstacle centres (K, 3) m")
    radii = property(lambda self: self.core.radii, doc="obstacle radii (K,) m")
    kernels = property(lambda self: self.core.kernels, doc="True when steps run on the compiled path")
    kernels_unavailable = property(lambda self: self.core.kernels_unavailable,
                                   doc="why the compiled path does not serve this filter (None: it does)")

    # ------------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        if self._obstacles_from_spec:
            self.core.set_obstacles(self.env.unwrapped.safety_spec.obstacles)
        q0 = self._extract_q(obs)
        diag = self.core.reset(q0)
        self._q_k = q0
        self._check_start_overlap(q0)
        info = dict(info)
        info["safety_filter"] = diag
        return self._observation(obs), info

    def step(self, action: Any):
        q = self._q_k
        if q is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        u, diag = self._core_step(q, action)
        obs, reward, terminated, truncated, info = self.env.step(u)
        qs = self._q_slice
        # a copy: the filter's measurement must not change if the caller edits its observation;
        # checked where it is used, at the start of the next step
        if qs is not None and type(obs) is np.ndarray and obs.dtype is _F64 and obs.ndim == 1:
            self._q_k = obs[qs].copy()
        else:
            self._q_k = self._raw_q(obs)
        info["safety_filter"] = diag
        if self._observe_estimates:
            obs = self._observation(obs)
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------ helpers
    def _check_start_overlap(self, q0: np.ndarray) -> None:
        """An obstacle the arm starts in (h(q0) < 0), or within the noise margin of (the theorem needs
        h ≥ 0 at the start): warned once per filter, naming it; a start phase that would hold or pass
        the nominal there ends now, so that the rows (h < 0 makes them push h up) drive the arm out."""
        core = self.core
        noise = core.config.noise_bound
        eps = np.full(core.n, 5.0e-5) if noise is None else np.broadcast_to(np.asarray(noise, float), (core.n,))
        self.start_overlap = start_overlap(core.model, q0, core.centers, core.radii, eps)
        if not self.start_overlap:
            return
        released = core._phase == "start"
        if released:
            core._phase = "active"
        if not self._warned_overlap:
            self._warned_overlap = True
            what = "; ".join(f"obstacle {i} (centre {np.round(core.centers[i], 4).tolist()} m, radius "
                             f"{core.radii[i]:.4g} m): {txt}" for i, txt in self.start_overlap)
            warnings.warn(
                f"ESOCBFSafetyFilter: the arm starts inside or at the surface of {what}. The filter's guarantee "
                f"needs the start outside every obstacle; its rows push the end-effector point out "
                f"(h < 0 makes them demand a growing h)" + (f", so the start phase (start={core.config.start!r}) "
                f"is skipped" if released else "") + ". Move the obstacle or the start. (Warned once per filter.)",
                RuntimeWarning, stacklevel=3)

    def _extract_q(self, obs: Any) -> np.ndarray:
        return self.core._check_q(self._raw_q(obs))

    def _raw_q(self, obs: Any) -> np.ndarray:
        return np.array(self._q_from_obs(obs), dtype=float).reshape(-1)

    def _observation(self, obs: Any) -> Any:
        if not self._observe_estimates:
            return obs
        z = self.core.observer.z_hat
        return np.concatenate([np.asarray(obs).reshape(-1), z[1], z[2]]).astype(self.observation_space.dtype)

    def _bench_parts(self) -> dict[str, Any]:
        """The core's parts, timed by esocbf_gym.experiments.bench (see SafetyFilterCore._bench_parts)."""
        return self.core._bench_parts()
