r"""`SafetyFilterCore`: the ESO-CBF safety filter without Gymnasium.

Built from a `FilterConfig`, a robot model and the obstacles; one call per control period:

>>> core = SafetyFilterCore(model, [((0.5, 0.0, 0.4), 0.02)], torque_limits=tau_max, dt=1e-3)  # doctest: +SKIP
>>> diag = core.reset(q0)                        # q0: (n,) rad, the first measurement      # doctest: +SKIP
>>> u_safe, diag = core.step(q_k, u_nom)         # q_k rad, u_nom N·m -> u_safe N·m           # doctest: +SKIP

`step(q_k, u_nom)` builds the rows at the observer's estimate with the measurement q_k, solves the
QP, and advances the observer over the period with (q_k, u_safe): u_safe must be the torque that
is applied until the next call. Nothing here knows Gymnasium: the same object runs inside a ROS 2
node, a libfranka callback or a plain MuJoCo loop (``examples/plain_mujoco_loop.py``).
`ESOCBFSafetyFilter` (the `gymnasium.Wrapper`), `BatchedSafetyFilter` and `ESOCBFVectorFilter`
are adapters over it.

The core only connects pure pieces: the observer (`esocbf_gym.estimation.observer`, eq. 11 /
eq. 22), the error bound (`esocbf_gym.estimation.bounds`, eqs. 14, 20, 26), the margin
(`esocbf_gym.safety.margins`), the barrier rows (`esocbf_gym.safety.barriers`, eqs. 21, 28) and
the QP (`esocbf_gym.safety.qp`). It sees joint positions and the torque it applies, nothing else.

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
5. the observer is advanced with the measurement q_k and the applied u_k (the caller
   applies u_k over the period).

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

Fallbacks
---------
An infeasible QP is re-solved with slacks on the joint-limit rows only (status "relaxed_limits": the
obstacle rows still hold), then on every row with the obstacle rows weighted first ("relaxed"); if that fails too, or the inputs
are not finite, the braking torque u = G − M·brake_gain·ẑ2 (clipped; M, G as in step 2) is applied
("fallback_brake"). In the certified mode (end-effector point), an answer of those levels that would take
a joint past the robot's own q̈max or q̇max (a reflex stop) is replaced by one that keeps the rows built with
those limits and relaxes the obstacle rows instead ("relaxed_barrier"; docs/certified.md, Fallbacks).
No solver error escapes mid-episode.

Measurements and actions: a reading q_k that is not n finite values, or that moves more than
physically possible in one period, is refused (`esocbf_gym.filter.faults`, on by default,
`FilterConfig.fault_detection`): the braking torque is applied, status "sensor_fault", and the
observer advances on its own prediction instead of the reading; with fault_detection=False
``step`` raises ValueError naming the joints when q_k is not n finite values. An action that is not n finite values raises ValueError (``on_invalid_action="raise"``)
or is replaced by the braking torque (``"safe"``, status "invalid_input").

`step`'s diagnostics
--------------------
| key | unit | meaning |
|---|---|---|
| u_nom | N·m | the action received |
| u_safe | N·m | the torque to apply |
| intervened | bool | ‖u_safe − u_nom‖ > 1e-9 |
| h_hat | m² | ĥ(ẑ1) per obstacle (eq. 28) |
| psi1 | m²/s | ψ1 = ĥ̇ + k1 ĥ per obstacle |
| gamma | m | the margin m(t) added to every radius (0 in the sound mode, whose robustness is in the rows) |
| qp_status | str | unconstrained, fast_path, optimal, relaxed_limits, relaxed_barrier, relaxed, fallback_brake, hold, pass, invalid_input, sensor_fault |
| fallbacks | dict | steps of this episode per fallback status (relaxed_limits, relaxed_barrier, relaxed, fallback_brake, invalid_input) |
| fault | str | the fault kind of this step's reading ("shape", "non_finite", "jump", "stuck"; "" when accepted) |
| faults | – | readings refused in this episode |
| solve_time_s | s | time spent in the QP |
| z_hat | – | observer state (3, n) after the period: ẑ1 rad, ẑ2 rad/s, ẑ3 rad/s² |
| phase | str | "start" or "active" |
| hold_expired | bool | the start phase ended by max_hold_time |
| t | s | filter time since reset, after the step |
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from esocbf_gym.estimation.bounds import PaperBound, PredictiveBound, SoundBound, m_delta_bar, sampling_hold_bound
from esocbf_gym.estimation.observer import ESO, PredictiveESO, peso_delay_margin
from esocbf_gym.filter.config import DEFAULT_NOISE_BOUND, FilterConfig
from esocbf_gym.filter.faults import FaultMonitor, surely_moving
from esocbf_gym.models.robot_model import RobotModel
from esocbf_gym.safety.barriers import SphereBarrier
from esocbf_gym.safety.margins import (
    MarginTable,
    model_lipschitz,
    paper_margin_table,
    rate_limited,
    sound_error_table,
    zero_margin_table,
)
from esocbf_gym.safety.qp import FALLBACK_STATUSES, SafetyQP

#: index of each fallback status in the per-episode counters
_FALLBACK_INDEX = {name: i for i, name in enumerate(FALLBACK_STATUSES)}
from esocbf_gym.safety.robust import RobustSphereBarrier, second_order_lipschitz

__all__ = ["SafetyFilterCore", "as_obstacles", "resolve_config"]

_DEFAULT_HORIZON_S = 10.0


def as_obstacles(obstacles: Any) -> tuple[np.ndarray, np.ndarray]:
    """[(centre (3,) m, radius m), ...] or objects with .center/.radius → centres (K, 3), radii (K,);
    ValueError naming the obstacle otherwise."""
    if obstacles is None:
        raise ValueError("obstacles is required for environments without a safety_spec")
    centers, radii = [], []
    for i, ob in enumerate(obstacles):
        if hasattr(ob, "center"):
            c, r = ob.center, ob.radius
        else:
            try:
                c, r = ob
            except (TypeError, ValueError):
                raise ValueError(f"obstacles[{i}] must be (centre, radius), got {ob!r}") from None
        try:
            c = np.asarray(c, float).reshape(-1)
            r = float(r)
        except (TypeError, ValueError):
            raise ValueError(f"obstacles[{i}] must be (centre (3 numbers, m), radius (m)), got {ob!r}") from None
        if c.shape != (3,):
            raise ValueError(f"obstacles[{i}]: the centre must be 3 numbers (x, y, z in m), got {c.size}")
        centers.append(c)
        radii.append(r)
    if not centers:
        raise ValueError("obstacles must contain at least one (center, radius)")
    return np.array(centers), np.array(radii)


def _cert_kernels() -> Any:
    """The certified compiled kernels' module (its buffer layout), or None without numba."""
    try:
        from esocbf_gym.filter import _certified_kernels
    except Exception:  # noqa: BLE001 - a broken numba raises OSError, AttributeError, ...: the Python path
        return None
    return _certified_kernels


def _chain_params_or_none(model: Any, kernels: bool | None) -> tuple[np.ndarray | None, str | None]:
    """The compiled serial chain's parameters of the model (the certified mode evaluates its local
    model terms with it on both compute paths) and None, or None and why not: numba cannot be
    loaded here (not installed, or broken), or the model is not a serial chain the kernels know
    (`compiled.chain_source`). Never raises for a broken numba."""
    from esocbf_gym.filter.compiled import chain_source, numba_unavailable_reason

    reason = numba_unavailable_reason()
    if reason is not None:
        return None, reason
    try:
        from esocbf_gym.models._chain_kernels import SerialChain

        return SerialChain(*chain_source(model)).params, None
    except (ValueError, TypeError) as exc:
        return None, f"the robot model has no compiled serial chain: {exc}"


def resolve_config(config: Any, overrides: dict[str, Any]) -> FilterConfig:
    """A `FilterConfig` from a FilterConfig, a mapping, a YAML path or None, with field overrides."""
    if config is None:
        cfg = FilterConfig()
    elif isinstance(config, FilterConfig):
        cfg = config
    elif isinstance(config, dict):
        cfg = FilterConfig.from_dict(config)
    elif isinstance(config, str) or hasattr(config, "__fspath__"):
        cfg = FilterConfig.from_yaml(config)
    else:
        raise ValueError(f"config must be a FilterConfig, a mapping or a YAML path, got {type(config).__name__}")
    return cfg.replace(**overrides) if overrides else cfg


_ANNOUNCED: set[str] = set()


def _announce_python_path(reason: str) -> None:
    """Say once per reason and process that a filter runs on the Python path (≈ 10× the
    compiled step's cost), and why; ``kernels=False`` asks for it and is not announced."""
    if reason in _ANNOUNCED:
        return
    _ANNOUNCED.add(reason)
    warnings.warn(f"SafetyFilterCore runs on the Python path (about 10x slower per step than the compiled one): "
                  f"{reason}", RuntimeWarning, stacklevel=4)


class _StepState:
    """The filter's per-episode step state, in slots: the compiled path reads and writes it every
    step (a slot is cheaper than an instance dict, measured ≈ 0.3 µs per step with the frame it
    saves); the core's ``_k``, ``_q_k``, ``_phase``, ``_hold_expired`` are views of it."""

    __slots__ = ("k", "q", "phase", "hold_expired")

    def __init__(self) -> None:
        self.k = 0
        self.q: np.ndarray | None = None
        self.phase = "start"
        self.hold_expired = False


def _state_field(name: str, doc: str) -> property:
    def get(self):  # noqa: ANN001, ANN202
        return getattr(self._st, name)

    def set_(self, value) -> None:  # noqa: ANN001
        setattr(self._st, name, value)

    return property(get, set_, doc=doc)


class SafetyFilterCore:
    """The ESO-CBF safety filter for one arm (paper eqs. 11, 21, 28), independent of Gymnasium.

    Parameters
    ----------
    robot_model : controller-side model (`esocbf_gym.models.robot_model.RobotModel`).
    obstacles : [(centre (3,) m, radius m), ...] or objects with ``center``/``radius``.
    torque_limits : (n,) N·m, symmetric box.
    dt : control period (s).
    config : FilterConfig, mapping, YAML path or None (defaults).
    accel_limits : (n,) rad/s², the joint acceleration limits (joint-limit rows; the sound mode's
        sampling term); None: no acceleration rows.
    velocity_limits : (n,) rad/s, the joint velocity limits (velocity rows; the sound mode's
        zero-order-hold term); None: none.
    horizon_s : length of the precomputed margin table (s); afterwards the bound's final value.
    kernels : None (compiled path when available), True (required), False (Python path).
    self_collision_pairs : (P, 2) indices into ``collision_spheres`` of self-collision pairs that get
        rows (`esocbf_gym.safety.self_rows`, after the obstacle pairs); None or empty: none. A
        certified filter with them runs on the Python path (``kernels_unavailable``).
    **overrides : FilterConfig fields.
    """

    _k = _state_field("k", "index k of the current control step (t = k·dt)")
    _q_k = _state_field("q", "the measurement q_k (rad) of the current step; None before reset")
    _phase = _state_field("phase", '"start" or "active" (see FilterConfig.start)')
    _hold_expired = _state_field("hold_expired", "the start phase ended by max_hold_time")

    def __init__(
        self,
        robot_model: RobotModel,
        obstacles: Sequence[Any],
        *,
        torque_limits: Sequence[float] | np.ndarray,
        dt: float,
        config: FilterConfig | dict | str | None = None,
        accel_limits: Sequence[float] | np.ndarray | None = None,
        velocity_limits: Sequence[float] | np.ndarray | None = None,
        horizon_s: float = _DEFAULT_HORIZON_S,
        kernels: bool | None = None,
        joint_limits: tuple[Sequence[float], Sequence[float]] | None = None,
        delay_prefill: Sequence[float] | np.ndarray | None = None,
        collision_spheres: Any = None,
        time_origin: float = 0.0,
        self_collision_pairs: Any = None,
        **overrides: Any,
    ) -> None:
        self._st = _StepState()
        # whole-arm rows (safety.pair_rows): the spheres protected instead of the end-effector point,
        # and the time of step 0 for moving obstacles; self pairs (safety.self_rows) index the spheres
        self._spheres, self._time_origin = collision_spheres, float(time_origin)
        self._self_pairs = _self_pairs_arg(self_collision_pairs, collision_spheres)
        cfg = resolve_config(config, overrides)
        if cfg.delay is None:
            cfg = cfg.replace(delay=0.0)
        self.config = cfg
        # what pickling and copying rebuild the filter from (__reduce__); obstacles at that time
        self._init_kwargs = dict(torque_limits=torque_limits, dt=dt, config=cfg, accel_limits=accel_limits,
                                 velocity_limits=velocity_limits, horizon_s=horizon_s, kernels=kernels,
                                 collision_spheres=collision_spheres, time_origin=time_origin,
                                 self_collision_pairs=self._self_pairs)
        if not isinstance(robot_model, RobotModel):
            raise ValueError("robot_model must implement esocbf_gym.models.robot_model.RobotModel")
        self.model = robot_model
        n = int(robot_model.n)
        self.n = n
        self._rho = self._lipschitz()
        self.set_obstacles(obstacles)

        tau = np.asarray(torque_limits, float).reshape(-1)
        if tau.shape != (n,) or np.any(~np.isfinite(tau)) or np.any(tau <= 0):
            raise ValueError(f"torque_limits must be {n} finite positive values, got {torque_limits!r}")
        self.torque_limits = tau
        if isinstance(dt, bool) or not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        self.dt = float(dt)

        delay = float(cfg.delay)
        self._certified = cfg.margin == "certified"
        self._cert = None
        if self._certified:
            from esocbf_gym.filter.certified_step import CertifiedSetup, CertifiedStep

            self._chain_params, self._chain_unavailable = _chain_params_or_none(robot_model, kernels)
            box = None
            if joint_limits is not None:
                box = (np.asarray(joint_limits[0], float).reshape(-1), np.asarray(joint_limits[1], float).reshape(-1))
            qdd = None if accel_limits is None else np.asarray(accel_limits, float).reshape(-1)
            qd = None if velocity_limits is None else np.asarray(velocity_limits, float).reshape(-1)
            for name, arr in (("accel_limits", qdd), ("velocity_limits", qd)):
                if arr is not None and (arr.shape != (n,) or np.any(~(arr > 0))):
                    raise ValueError(f"{name} must be {n} positive values, got {arr!r}")
            self._cert_setup = CertifiedSetup(robot_model, cfg, n=n, dt=self.dt, tau=tau, accel_limits=qdd,
                                              velocity_limits=qd, delay=delay, rho=self._rho, joint_box=box)
            self._prefill = None if delay_prefill is None else np.asarray(delay_prefill, float).reshape(-1)
            if self._prefill is not None and self._prefill.shape != (n,):
                raise ValueError(f"delay_prefill must be {n} torques (N·m), got {delay_prefill!r}")
        if cfg.margin == "sound" and delay > 0:
            raise ValueError("FilterConfig.margin='sound' does not cover an input delay (delay > 0): its bound "
                             "has no term for the PESO's prediction error; use margin='paper'")
        self.omega = self._cert_setup.omega if self._certified else cfg.omega_for(n)
        beta = cfg.beta
        if delay > 0 and not self._certified:
            limit = peso_delay_margin(self.omega, beta)
            bad = np.flatnonzero(delay >= limit)
            if bad.size and not cfg.allow_unstable_predictor:
                raise ValueError(
                    f"FilterConfig.omega / delay: with an input delay of {delay:g} s the predictive ESO is "
                    f"unstable on joints {bad.tolist()} (ω·l_p must stay below the limit of "
                    f"observer.peso_delay_margin: l_p < {np.round(limit[bad], 5).tolist()} s, i.e. "
                    f"ω < {np.round(self.omega[bad] * limit[bad] / delay, 2).tolist()} rad/s there); lower omega, "
                    "or set allow_unstable_predictor=True to run the diverging observer anyway")
            self.observer = PredictiveESO(self.omega, beta, self.dt, delay, discretization=cfg.discretization,
                                          robot_model=robot_model)
        else:
            self.observer = ESO(self.omega, beta, self.dt, discretization=cfg.discretization,
                                robot_model=robot_model)

        self._qdd_max = None if accel_limits is None else np.asarray(accel_limits, float)
        self._qd_max = None if velocity_limits is None else np.asarray(velocity_limits, float)
        if cfg.margin == "sound":
            if cfg.discretization == "euler":
                raise ValueError("FilterConfig.margin='sound' needs discretization 'foh' or 'zoh' (the bound does not cover Euler)")
            need = self._qdd_max if cfg.discretization == "foh" else self._qd_max
            if need is None:
                raise ValueError("margin='sound' needs the joint acceleration limits (accel_limits, rad/s²) for the sampling term")
        self._accel_rows = accel_limits is not None and cfg.accel_limit_scale > 0
        K = self._n_barrier
        n_rows = K + (2 * n if self._accel_rows else 0)
        if self._certified:
            n_rows = 2 * K + 2 * n  # two rows per obstacle (row time, end of period) + the joint-limit box
        if self._accel_rows:
            qdd = np.asarray(accel_limits, float).reshape(-1)
            if qdd.shape != (n,) or np.any(~(qdd > 0)):
                raise ValueError(f"accel_limits must be {n} positive values (rad/s²), got {accel_limits!r}")
            self._qdd_lim = cfg.accel_limit_scale * qdd
            self._qd_lim = None if (self._qd_max is None or cfg.velocity_limit_scale <= 0) else \
                cfg.velocity_limit_scale * self._qd_max
            self._lo = np.zeros(n)
            self._hi = np.zeros(n)
        self._fallbacks = np.zeros(len(FALLBACK_STATUSES), dtype=np.int64)
        self._A = np.zeros((n_rows, n))
        self._b = np.zeros(n_rows)
        # the obstacle rows come first and are relaxed last (safety.qp, fallback levels)
        self.qp = SafetyQP(n, n_rows, -tau, tau, solver=cfg.solver, fast_path=cfg.fast_path,
                           slack_weight=cfg.slack_weight, priority_rows=2 * K if self._certified else K)
        self._horizon_steps = max(2, int(round(horizon_s / self.dt)) + 1)
        self._sound = cfg.margin == "sound"
        self._dyn_at_measurement = cfg.mass_matrix_at == "measured"
        self._beta1_omega = beta[0] * self.omega
        self._beta2_omega2 = beta[1] * self.omega**2
        self._beta1sq_omega2 = beta[0] ** 2 * self.omega**2
        self._margins: MarginTable | None = None
        self._table_cache: dict[bytes, MarginTable] = {}
        w_hold = np.minimum(math.sqrt(cfg.hold_gain), self.omega / 4.0)
        self._hold_kp, self._hold_kd = w_hold**2, 2.0 * w_hold
        self._hold_t0 = 4.0 / float(np.min(self.omega))

        # Compiled per-step path (esocbf_gym.filter.compiled): None = when available, True = required.
        self._fast = None
        self.kernels_unavailable: str | None = "disabled (kernels=False)"
        if self.pair_barrier is not None and kernels is not False and not self._certified:
            # the compiled paper-mode step protects the end-effector point against static spheres only
            self.kernels_unavailable = "the paper mode's whole-arm pair rows (safety.pair_rows) run on the Python path"
            if kernels:
                raise ValueError(f"kernels=True but the compiled path is unavailable: {self.kernels_unavailable}")
            kernels = False
        if self._certified:
            self._cert = CertifiedStep(self, self._cert_setup, cfg.on_assumption_violation)
            if kernels is None or kernels:
                self.kernels_unavailable = self._chain_unavailable
                if self.kernels_unavailable is None and self._self_pairs is not None:
                    # the compiled pair kernel writes the obstacle pairs only
                    self.kernels_unavailable = ("the self-collision rows (self_collision_pairs, safety.self_rows) "
                                                "run on the Python path")
                if self.kernels_unavailable is None:
                    from esocbf_gym.filter.certified_compiled import CertifiedFastStep

                    self._fast = CertifiedFastStep(self)
                elif kernels:
                    raise ValueError(f"kernels=True but the compiled path is unavailable: {self.kernels_unavailable}")
                else:
                    _announce_python_path(self.kernels_unavailable)
            kernels = False
        if kernels is None or kernels:
            from esocbf_gym.filter import compiled

            self.kernels_unavailable = compiled.unavailable_reason(self)
            if self.kernels_unavailable is None:
                self._fast = compiled.FastStep(self)
            elif kernels:
                raise ValueError(f"kernels=True but the compiled path is unavailable: {self.kernels_unavailable}")
            else:
                _announce_python_path(self.kernels_unavailable)

        # Per-episode state (cleared in reset).
        self._q_hold: np.ndarray | None = None
        self._warned_start = False
        self._faults = self._fault_monitor() if cfg.fault_detection else None

    # ------------------------------------------------------------------ configuration
    def set_obstacles(self, obstacles: Any) -> None:
        """Replace the obstacles (the count must stay the same; takes effect at the next reset).
        With collision spheres, or an obstacle that is not a static sphere, the rows are those of
        every (sphere, obstacle) pair (`safety.pair_rows.PairBarrier`)."""
        if obstacles is None:
            as_obstacles(obstacles)  # raises, naming it
        if self._spheres is not None or any(getattr(o, "kind", "sphere") != "sphere" for o in obstacles):
            from esocbf_gym.safety.pair_rows import PairBarrier

            if self.config.margin == "sound":
                raise ValueError("FilterConfig.margin='sound' protects the end-effector point against static spheres "
                                 "only; use margin='certified' (the default) or 'paper' for whole-arm rows")
            if getattr(self, "pair_barrier", None) is None:
                self.pair_barrier = PairBarrier(self.model, self._spheres, obstacles, self.config.k1, self.config.k2,
                                                ee_frame=getattr(self.model, "ee_frame", None),
                                                self_pairs=self._self_pairs)
            else:
                self.pair_barrier.set_obstacles(obstacles)
            self._obstacles_arg = list(obstacles)
            self._n_barrier = self.pair_barrier.n_pairs
            self.centers, self.radii = np.zeros((0, 3)), np.zeros(0)
            self.barrier = self.pair_barrier
            return
        self.pair_barrier = None
        centers, radii = as_obstacles(obstacles)
        if np.any(~np.isfinite(centers)) or np.any(~(radii > 0)):
            raise ValueError("obstacles must have finite centres and radii > 0")
        if hasattr(self, "radii") and len(radii) != len(self.radii):
            raise ValueError(f"the number of obstacles changed from {len(self.radii)} to {len(radii)}")
        self.centers, self.radii = centers, radii
        self._n_barrier = len(radii)
        self.barrier = SphereBarrier(centers, radii, self.config.k1, self.config.k2, n=self.n)
        if self.config.margin == "sound":
            self.robust_barrier = RobustSphereBarrier(centers, radii, self.config.k1, self.config.k2, self.n,
                                                      second_order_lipschitz(self._rho))

    def _lipschitz(self) -> np.ndarray | None:
        try:
            return model_lipschitz(self.model)
        except ValueError:
            if self.config.margin in ("sound", "certified"):
                raise
            return None

    def _margin_table(self, z3_0: np.ndarray) -> MarginTable:
        if self._certified:
            return zero_margin_table(self.n)  # the certified mode's robustness is in its rows
        # The table depends on the episode only through ε̄(0) (i.e. ẑ3(0)): tabulating costs
        # ~0.2 s, so it is cached per ε̄(0) instead of being rebuilt on every reset.
        eps0 = self.observer.initial_error_bound(self.config.delta)
        key = eps0.tobytes()
        table = self._table_cache.get(key)
        if table is None:
            if len(self._table_cache) >= 8:
                self._table_cache.clear()
            table = self._table_cache[key] = self._build_margin_table(eps0)
        return table

    def _build_margin_table(self, eps0: np.ndarray) -> MarginTable:
        cfg, n, T = self.config, self.n, self._horizon_steps
        if cfg.margin == "none":
            return zero_margin_table(n)
        if cfg.margin == "paper":
            if cfg.delay and cfg.delay > 0:
                m_delta = m_delta_bar(cfg.mu1, cfg.mu2, self.torque_limits)
                bound = PredictiveBound(self.omega, cfg.beta, cfg.delta, cfg.delay, m_delta=m_delta, eps0=eps0)
            else:
                bound = PaperBound(self.omega, cfg.beta, cfg.delta, eps0=eps0)
            table = paper_margin_table(bound.tabulate(self.dt, T), n)
        else:
            q_hold = sampling_hold_bound(cfg.discretization, self.dt, qdot_max=self._qd_max,
                                         qddot_max=self._qdd_max)
            bound = SoundBound(self.omega, cfg.beta, cfg.delta, cfg.delta_d, eps0_bar=eps0, q_hold=q_hold)
            return sound_error_table(bound, self.omega, self.dt, T)
        rate = min(cfg.k1, cfg.k2) if cfg.margin_rate is None else cfg.margin_rate
        return rate_limited(table, rate, self.dt)

    # ------------------------------------------------------------------ episodes and steps
    def reset(self, q0: Any) -> dict[str, Any]:
        """Start an episode at the measurement q0 ((n,) rad); returns the reset diagnostics."""
        self._fallbacks = np.zeros(len(FALLBACK_STATUSES), dtype=np.int64)
        if self._k > 0 and self._phase == "start" and not self._warned_start:
            # checked here, not in step, so that the per-step path pays nothing for it
            self._warned_start = True
            warnings.warn(
                f"ESOCBFSafetyFilter: the last episode ended after {self._k * self.dt:.3g} s still in the "
                f"filter's start phase (start={self.config.start!r}), in which the barrier is not enforced; "
                f"the margin had not decayed enough (or the nominal never met the rows) before "
                f"max_hold_time={self.config.max_hold_time:g} s. For short episodes use a faster observer "
                f"and margin envelope (e.g. configs/train_reach_filter.yaml) or a smaller max_hold_time. "
                f"(Warned once per filter.)",
                RuntimeWarning, stacklevel=3)
        q0 = self._check_q(np.array(q0, dtype=float).reshape(-1))
        if self._certified:
            # the certified start: ẑ(0) = [q_m0, 0, −M(q_m0)⁻¹u_pre], its error bounded by what is stated
            z3_0 = self._cert.reset(q0, self._prefill)
            self.observer.reset(q0, z3_init="gravity", minv_g=-z3_0)  # ẑ3(0) = z3_0
            if self._fast is not None:
                self._fast.reset(self)
            self._margins = zero_margin_table(self.n)
            self._k_peak = 0
            self._k = 0
            self._q_k = q0
            self._q_hold = q0.copy()
            self._phase = "active"
            self._hold_expired = False
            zeros = np.zeros(self.n)
            return self._with_fault(self._diag(zeros, zeros, None, "reset", 0.0), "", q0)
        if self.config.z3_init == "gravity":
            self.observer.reset(q0, z3_init="gravity")
        else:
            self.observer.reset(q0)
        self._margins = self._margin_table(self.observer.z_hat[2])
        # The start phase lasts at least until the margin stops growing: releasing at t = 0,
        # where the paper's γ(0) = 0, would face γ̇ ≫ 0 and an infeasible row a step later.
        self._k_peak = self._margins.last_growth()
        if self._fast is not None:
            self._fast.reset(self)
        self._k = 0
        self._q_k = q0
        self._q_hold = q0.copy()
        self._phase = "start" if self.config.start not in ("relaxed", "enforce") else "active"
        self._hold_expired = False
        zeros = np.zeros(self.n)
        return self._with_fault(self._diag(zeros, zeros, None, "reset", 0.0), "", q0)

    def step(self, q: Any, u_nom: Any) -> tuple[np.ndarray, dict[str, Any]]:
        """One control period: the safe torque (n,) N·m for the measurement q ((n,) rad) and the
        nominal torque u_nom ((n,) N·m), and the diagnostics (module table). The observer is
        advanced with (q, u_safe), so u_safe must be what is applied over the period."""
        mon = self._faults
        if mon is not None:
            kind = mon.check(q)
            if kind:
                return self._fault_step(kind, u_nom)
            if mon.nonfinite and not self._finite_action(u_nom):
                # a nominal fed a NaN reading this episode carries it on (filter/faults.py)
                u, diag = self._stop_step(q, u_nom)
                diag["qp_status"] = "invalid_input"
                if "fallbacks" in diag:  # counted as the fallback it is (the inner step counted its own status)
                    self._fallbacks[_FALLBACK_INDEX["invalid_input"]] += 1
                    diag["fallbacks"] = dict(zip(FALLBACK_STATUSES, self._fallbacks.tolist()))
                return u, self._with_fault(diag, "", q)
        fast = self._fast
        if fast is not None:  # the compiled path; it hands anything unusual to _python_step
            u, diag = fast.step(self, q, u_nom)
        else:
            u, diag = self._python_step(q, u_nom)
        return u, self._with_fault(diag, "", q)

    # ------------------------------------------------------------------ sensor faults (filter/faults.py)
    def _fault_monitor(self) -> FaultMonitor:
        """The reading test with v̄ = the robot's velocity limits (or the certified mode's v̄ when
        the robot states none; no jump test without either) and ε = the stated noise bound."""
        if self._certified:
            s = self._cert_setup
            v = s.v_bar if self._qd_max is None else np.maximum(self._qd_max, s.v_bar)
            eps = np.broadcast_to(s.eps, (self.n,)).copy()
            a = np.maximum(s.a_bar, s.qdd_robot)
            gv = ck.EV_FIELDS.index("gv") if (ck := _cert_kernels()) is not None else None

            def moving() -> np.ndarray:
                # the stuck test: |ẑ2| − γ_v − ā dt > 2ε/dt with the last step's certified γ_v
                f = self._fast
                e_v = f.ev[gv] if f is not None else self._cert.last["gamma_v"]
                return surely_moving(self.observer.z_hat[1], e_v, a, self.dt, eps)

            return FaultMonitor(self.n, self.dt, v, eps, moving)
        v = self._qd_max
        eps = self.config.per_joint("noise_bound", self.n)
        eps = np.full(self.n, DEFAULT_NOISE_BOUND) if eps is None else eps
        return FaultMonitor(self.n, self.dt, v, eps)

    def _with_fault(self, diag: dict[str, Any], kind: str, q: Any) -> dict[str, Any]:
        """diag with the fault keys; an accepted reading q becomes the test's reference."""
        mon = self._faults
        if mon is None:
            diag["fault"], diag["faults"] = "", 0
            return diag
        if not kind:
            if diag["qp_status"] == "reset":
                mon.reset(q)
            else:
                mon.accept(q)
        diag["fault"], diag["faults"] = kind, mon.episode
        return diag

    @staticmethod
    def _finite_action(action: Any) -> bool:
        try:
            return bool(np.all(np.isfinite(np.asarray(action, dtype=float))))
        except (TypeError, ValueError):
            return False

    def _stop_step(self, q: Any, action: Any) -> tuple[np.ndarray, dict[str, Any]]:
        """One step of the path in use with the braking torque as the nominal, u_b = G − M·brake_gain·ẑ2
        (the fallbacks' brake, here at ẑ1): the QP returns the closest torque to it that meets the
        rows, so the stop keeps the barrier and the joint-limit rows (an unfiltered brake changes the
        torque at once, by the whole disturbance compensation of the nominal: measured, a one-period
        brake at 1.4 s tripped the Panda's 10 rad/s² acceleration reflex on joint 3)."""
        if self._margins is None:
            raise RuntimeError("call reset(q0) before step()")
        z = self.observer.z_hat
        terms = self.model.compute(z[0], z[1])
        u_b = np.clip(terms.G - terms.M @ (self.config.brake_gain * z[1]), -self.torque_limits, self.torque_limits)
        fast = self._fast
        u, diag = fast.step(self, q, u_b) if fast is not None else self._python_step(q, u_b)
        try:  # the action as received, for the record
            u_nom = np.asarray(action, dtype=float).reshape(-1)
            diag["u_nom"] = u_nom.copy() if u_nom.shape == (self.n,) else np.full(self.n, np.nan)
        except (TypeError, ValueError):
            diag["u_nom"] = np.full(self.n, np.nan)
        diag["intervened"] = True
        if "certified" in diag:
            diag["certified"] = False  # the stop was not asked for by the nominal, and the bound's premise is broken
        return u, diag

    def _fault_step(self, kind: str, action: Any) -> tuple[np.ndarray, dict[str, Any]]:
        """The step of a refused reading: the stop of `_stop_step` with the observer advanced on its
        own prediction of the measurement (zero innovation) instead of the reading."""
        if self._margins is None:
            raise RuntimeError("call reset(q0) before step()")
        o = self.observer
        z1 = o.z_hat[0]
        q_sub = 2.0 * z1 - o.predict_measurement(z1)  # the reading whose z_p (eq. 22; q for the ESO) is ẑ1
        u, diag = self._stop_step(q_sub, action)
        diag["qp_status"] = "sensor_fault"
        return u, self._with_fault(diag, kind, None)

    def _python_step(self, q: Any, action: Any) -> tuple[np.ndarray, dict[str, Any]]:
        if self._margins is None:
            raise RuntimeError("call reset(q0) before step()")
        q = self._check_q(np.array(q, dtype=float).reshape(-1))
        self._q_k = q
        u_nom = self._check_action(action)
        if self._certified:
            u, status, rows, solve_time, _ = self._cert.step(q, u_nom)
            self._k += 1
            u_nom_report = u_nom if u_nom is not None else np.full(self.n, np.nan)
            return u, self._diag(u_nom_report, u, rows, status, solve_time, 0.0)
        cfg = self.config
        z = self.observer.z_hat
        z1, z2, z3 = z[0], z[1], z[2]
        # z̃1 of eq. 11, or z̄1 = z_p − ẑ1 of eq. 22 for the PESO (its ẑ1 runs l_p ahead of q)
        z1_err = self.observer.innovation(q)
        acc_drift = z3 + self._beta2_omega2 * z1_err
        m, m_dot, m_ddot, _ = self._margins.at(self._k)
        if self._sound:
            # Sound rows live on the measured q (robust.py); M(q) there is also the ESO's eq. 11 M.
            terms = self.model.compute(q, z2)
            vel_b, dist_b = self._margins.error_bounds(self._k)
            rows = self.robust_barrier.rows(terms.p, terms.J, terms.JMinv, terms.Jdot_v, z2, z3, vel_b, dist_b)
        else:
            a = z2 + self._beta1_omega * z1_err
            # kinematics at the estimate (ĥ(x̂)); M, M⁻¹ and G at the observer's measurement: the
            # M(z1) of ḡ (eq. 15) and of eq. 11 (z_p, eq. 22), one factorisation for both
            q_dyn = self.observer.predict_measurement(q) if self._dyn_at_measurement else None
            terms = self.model.compute(z1, a) if q_dyn is None else self.model.compute(z1, a, q_dyn=q_dyn)
            if self.pair_barrier is not None:  # every (sphere, obstacle) pair, at the estimate's time
                t_row = self._time_origin + self._k * self.dt + float(cfg.delay or 0.0)
                rows, w_pairs = self.pair_barrier.paper_rows(z1, a, acc_drift, terms.Minv, m, m_dot, m_ddot, t_row)
            else:
                rows = self.barrier.rows(terms.p, terms.J, terms.JMinv, terms.Jdot_v, a, acc_drift, m, m_dot, m_ddot)

        if self._phase == "start":
            self._update_phase(rows, u_nom)

        t0 = time.perf_counter()
        brake = self._brake(terms, z1, z2)
        if u_nom is None:
            u, status = brake, "invalid_input"
        elif self._phase == "start":
            if cfg.start == "hold":
                u, status = self._hold(terms, q, z2), "hold"
            else:
                u, status = np.clip(u_nom, -self.torque_limits, self.torque_limits), "pass"
        else:
            A, b = self._stack_rows(rows, terms, z2, acc_drift)
            if self.pair_barrier is not None and self._accel_rows:  # drop the pair rows the box implies
                self.pair_barrier.drop_implied(A, b, w_pairs, self._lo - acc_drift, self._hi - acc_drift)
                res = self.pair_barrier.solve(self.qp, u_nom, A, b, brake)
            else:
                res = self.qp.solve(u_nom, A, b, brake=brake)
            u, status = res.u, res.status
        solve_time = time.perf_counter() - t0

        # M⁻¹u of eq. 11/22 from the step's factor (at the measurement, or at ẑ1 with "estimate")
        minv_u = None if (self._sound and cfg.mass_matrix_at == "estimate") else terms.solve(u)
        self.observer.update(q, u, minv_u=minv_u)
        self._k += 1
        u = np.array(u, dtype=float)
        u_nom_report = u_nom if u_nom is not None else np.full(self.n, np.nan)
        return u, self._diag(u_nom_report, u, rows, status, solve_time, m)

    # ------------------------------------------------------------------ helpers
    def _check_q(self, q: np.ndarray) -> np.ndarray:
        """q if it is n finite joint positions; else ValueError naming the problem."""
        if q.shape != (self.n,):
            raise ValueError(f"observation: joint positions must have shape ({self.n},), got {q.shape}")
        if not np.all(np.isfinite(q)):
            bad = np.flatnonzero(~np.isfinite(q)).tolist()
            raise ValueError(f"observation: joint positions q[{bad}] are not finite")
        return q

    def _check_action(self, action: Any) -> np.ndarray | None:
        """Return the action as (n,) float, or None when it is invalid and on_invalid_action='safe'."""
        try:
            u = np.asarray(action, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            u = None
        problem = None
        if u is None:
            problem = f"action must be numeric, got {type(action).__name__}"
        elif u.shape != (self.n,):
            problem = f"action must have shape ({self.n},), got {np.shape(action)}"
        elif not np.all(np.isfinite(u)):
            problem = f"action has non-finite entries at {np.flatnonzero(~np.isfinite(u)).tolist()}"
        if problem is None:
            return u
        if self.config.on_invalid_action == "raise":
            raise ValueError(problem)
        return None

    def _update_phase(self, rows: Any, u_nom: np.ndarray | None) -> None:
        """Leave the start phase once Theorem 1's premise holds (ĥ > 0, ψ1 ≥ 0: x̂ ∈ Ĉ1 ∩ Ĉ2),
        the margin no longer grows, and the nominal action already meets the rows (so that the
        hand-over is bumpless); or when max_hold_time has passed (reported as hold_expired)."""
        ready = self._k >= self._k_peak and np.all(rows.h_hat > 0.0) and np.all(rows.psi1 >= 0.0)
        if ready and u_nom is not None:
            uc = np.clip(u_nom, -self.torque_limits, self.torque_limits)
            ready = bool(np.all(rows.A @ uc >= rows.b))
        if ready:
            self._phase = "active"
        elif self._k * self.dt >= self.config.max_hold_time:
            self._phase = "active"
            self._hold_expired = True

    def _stack_rows(self, rows: Any, terms: Any, z2: np.ndarray, drift: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Barrier rows, then (optionally) joint-limit rows lo ≤ M⁻¹u ≤ hi (beyond the paper).

        The estimated joint acceleration is q̈̂ = M⁻¹u + drift with drift = ẑ3 + β2ω²∘z̃1 (the
        observer's own ẑ2 dynamics, eq. 11). The box is the acceleration limit
        |q̈̂| ≤ s_a·q̈max and the velocity CBF  q̈̂ ≤ k_v (s_v·q̇max − ẑ2), q̈̂ ≥ −k_v (s_v·q̇max + ẑ2):
        with them the filter's own correction cannot drive a reflex-limited robot (Franka stops
        above q̈max or q̇max) into its stop, e.g. by letting a saturated nominal spin a joint in
        the barrier's null space."""
        if not self._accel_rows:
            return rows.A, rows.b
        K, n = rows.A.shape
        A, b, lo, hi = self._A, self._b, self._lo, self._hi
        A[:K] = rows.A
        b[:K] = rows.b
        np.negative(self._qdd_lim, out=lo)
        np.copyto(hi, self._qdd_lim)
        if self._qd_lim is not None:
            kv = self.config.velocity_limit_gain
            np.maximum(lo, -kv * (self._qd_lim + z2), out=lo)
            np.minimum(hi, kv * (self._qd_lim - z2), out=hi)
        A[K:K + n] = terms.Minv
        np.negative(terms.Minv, out=A[K + n:])
        np.subtract(lo, drift, out=b[K:K + n])
        np.subtract(drift, hi, out=b[K + n:])
        return A, b

    def _brake(self, terms: Any, z1: np.ndarray, z2: np.ndarray) -> np.ndarray:
        u = terms.G - terms.M @ (self.config.brake_gain * z2)
        return np.clip(u, -self.torque_limits, self.torque_limits)

    def _hold(self, terms: Any, q: np.ndarray, z2: np.ndarray, k: int | None = None,
              z3: np.ndarray | None = None) -> np.ndarray:
        # Critically damped PD per joint, its bandwidth kept 4x below the observer's so that
        # the lag of ẑ2 cannot destabilise it; P acts on the measured q, D on ẑ2. A PD of that
        # bandwidth alone lets a constant disturbance push the arm away (measured: 77 mm of
        # end-effector drift at ω = 150 under f_dis, 0.7 m at the paper's ω1), so once the
        # observer has converged the ESO's estimate of the non-gravity part of Δd,
        # r̂ = ẑ3 + M⁻¹G, is cancelled as well (ADRC): u = G − M(K_p e + K_d ẑ2 + s r̂), with s
        # ramping 0 → 1 between 4/ω_min and 8/ω_min after the reset.
        acc = self._hold_kp * (q - self._q_hold) + self._hold_kd * z2
        # k, z3: the step and ẑ3 of the arm being held (the batched filter holds several)
        s = min(max((self._k if k is None else k) * self.dt / self._hold_t0 - 1.0, 0.0), 1.0)
        if s > 0.0:
            acc = acc + s * ((self.observer.z_hat[2] if z3 is None else z3) + terms.Minv @ terms.G)
        u = terms.G - terms.M @ acc
        return np.clip(u, -self.torque_limits, self.torque_limits)

    def _diag(self, u_nom: np.ndarray, u: np.ndarray, rows: Any, status: str, solve_time: float,
              margin: float | None = None, last: dict[str, Any] | None = None) -> dict[str, Any]:
        if margin is None:
            margin = self._margins.at(self._k)[0] if self._margins is not None else 0.0
        K = self._n_barrier
        i = _FALLBACK_INDEX.get(status)
        if i is not None:
            self._fallbacks[i] += 1
        out = {
            "u_nom": np.array(u_nom, dtype=float),
            "u_safe": np.array(u, dtype=float),
            "intervened": bool(np.max(np.abs(u - u_nom)) > 1e-9) if np.all(np.isfinite(u_nom)) else True,
            "h_hat": rows.h_hat.copy() if rows is not None else np.full(K, np.nan),
            "psi1": rows.psi1.copy() if rows is not None else np.full(K, np.nan),
            "gamma": float(margin),
            "qp_status": status,
            "solve_time_s": float(solve_time) if self.config.report_timing else 0.0,
            "z_hat": self._z_report(),
            "phase": self._phase,
            "hold_expired": self._hold_expired,
            "t": self._k * self.dt,
            "fallbacks": dict(zip(FALLBACK_STATUSES, self._fallbacks.tolist())),
        }
        if self._cert is not None:
            c = self._fast if self._fast is not None else self._cert
            last = c.last if last is None else last
            if callable(last):  # the compiled step's state at reset
                last = self._cert.last
            out["certified"] = bool(last["certified"]) if status != "reset" else True
            out["monitor_ratio"] = float(last["ratio"])
            out["assumption_violations"] = int(c.episode_violations)
            out["bound_scale"] = float(c.kappa)
            out["error_bounds"] = {"position": np.array(last["gamma_q"]), "velocity": np.array(last["gamma_v"]),
                                   "disturbance": np.array(last["gamma_d"]), "rate": np.array(last["rate"])}
        return out

    def _z_report(self) -> np.ndarray:
        """The observer state for info: in the certified mode its ẑ3 estimates Δd' = Δd + M⁻¹G (the
        gravity is a known input there), reported as the estimate of the paper's Δd, ẑ3 − M⁻¹G."""
        z = self.observer.z_hat.copy()
        if self._cert is not None:
            z[2] -= (self._fast if self._fast is not None else self._cert).minvg
        return z

    @property
    def kernels(self) -> bool:
        """True when steps run on the compiled path (esocbf_gym.filter.compiled); see
        ``kernels_unavailable`` for why not otherwise."""
        return self._fast is not None

    # ------------------------------------------------------------------ pickling and copying
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Rebuilt from its arguments, then the episode state copied in: the compiled path's
        # buffers are views into one block, which a field-by-field copy would silently break.
        obstacles = self._obstacles_arg if self.pair_barrier is not None else list(zip(self.centers, self.radii))
        return (_restore_core, (self.model, obstacles, self._init_kwargs,
                                self._episode_state()))

    def _episode_state(self) -> dict[str, Any] | None:
        if self._margins is None:
            return None
        o = self.observer
        state = {"buf": o._buf.copy(), "obs_k": o.k, "z0": o._z0.copy(), "k": self._k,
                 "q": None if self._q_k is None else np.array(self._q_k, dtype=float),
                 "phase": self._phase, "hold_expired": self._hold_expired,
                 "q_hold": None if self._q_hold is None else self._q_hold.copy(),
                 "margins": self._margins, "k_peak": self._k_peak, "warned_start": self._warned_start,
                 "fallbacks": self._fallbacks.copy()}
        if self._faults is not None:
            state["faults"] = self._faults.state()
        if isinstance(o, PredictiveESO):
            state.update(hist=o._hist.copy(), ptr=o._ptr, zp=o._zp.copy())
        if self._cert is not None:
            state["cert"] = self._cert.state()
            if self._fast is not None:
                state["cert_fast"] = self._fast.state()
        return state

    # ------------------------------------------------------------------ benchmark support
    def _bench_parts(self) -> dict[str, Any] | None:
        """Callables timing the filter's parts on a recorded state (esocbf_gym.experiments.bench).

        ``load(rec)`` puts the inputs of one recorded step in place (untimed); each part then
        does exactly what ``step`` does for it. Parts overwrite the filter's buffers: use it on
        a filter whose episode is over. None in the certified mode (its step is timed whole).
        """
        if self._certified or self.pair_barrier is not None:
            return None
        if self._fast is not None:
            from esocbf_gym.filter.compiled import bench_parts

            return bench_parts(self._fast, self)
        st: dict[str, Any] = {}
        o = self.observer

        def clone():
            if isinstance(o, PredictiveESO):
                c = PredictiveESO(o.omega, o.beta, o.dt, o.delay, discretization=o.discretization,
                                  robot_model=self.model)
            else:
                c = ESO(o.omega, o.beta, o.dt, discretization=o.discretization, robot_model=self.model)
            c.set_state(o.z_hat)
            return c

        obs_c = clone()

        def load(r: dict[str, Any]) -> None:
            self.observer.set_state(r["z"])
            self._k = r["k"]
            self._q_k = r["q"]
            st.update(r)
            z = self.observer.z_hat
            st["z1_err"] = self.observer.innovation(r["q"])
            st["a"] = z[1] + self._beta1_omega * st["z1_err"]
            st["drift"] = z[2] + self._beta2_omega2 * st["z1_err"]
            st["q_dyn"] = self.observer.predict_measurement(r["q"]) if self._dyn_at_measurement else None
            st["terms"] = self.model.compute(z[0], st["a"], q_dyn=st["q_dyn"])
            st["margin"] = self._margins.at(r["k"])
            st["rows"] = self.barrier.rows(st["terms"].p, st["terms"].J, st["terms"].JMinv, st["terms"].Jdot_v,
                                           st["a"], st["drift"], *st["margin"][:3])
            st["Ab"] = self._stack_rows(st["rows"], st["terms"], z[1], st["drift"])

        def observer() -> None:
            obs_c.update(st["q"], st["u"], minv_u=st["terms"].solve(st["u"]))

        def bound() -> None:
            self._margins.at(st["k"])

        def model() -> None:
            z = self.observer.z_hat
            self.model.compute(z[0], st["a"], q_dyn=st["q_dyn"])

        def rows() -> None:
            t = st["terms"]
            m, md, mdd, _ = st["margin"]
            r = self.barrier.rows(t.p, t.J, t.JMinv, t.Jdot_v, st["a"], st["drift"], m, md, mdd)
            self._stack_rows(r, t, self.observer.z_hat[1], st["drift"])

        def qp() -> None:
            A, b = st["Ab"]
            t = st["terms"]
            z = self.observer.z_hat
            brake = self._brake(t, z[0], z[1])
            self.qp.solve(st["u_nom"], A, b, brake=brake)

        return {
            "order": ["observer", "bound", "model", "rows", "qp"],
            "labels": {
                "observer": "observer update (M⁻¹u from the step's factor)",
                "bound": "bound (margin look-up)",
                "model": "robot model terms (M, M⁻¹, JM⁻¹, p, J, J̇v)",
                "rows": "barrier + joint-limit rows",
                "qp": "QP solve (incl. brake torque)",
            },
            "load": load,
            "observer": observer,
            "bound": bound,
            "model": model,
            "rows": rows,
            "qp": qp,
        }


def _self_pairs_arg(pairs: Any, spheres: Any) -> np.ndarray | None:
    """The self-collision pairs as a (P, 2) int array, or None when there are none (named errors)."""
    if pairs is None:
        return None
    try:
        pr = np.asarray(pairs, dtype=np.int64)
    except (TypeError, ValueError):
        raise ValueError(f"self_collision_pairs must be a (P, 2) array of sphere indices, got {pairs!r}") from None
    if pr.size == 0:
        return None
    if pr.ndim != 2 or pr.shape[1] != 2:
        raise ValueError(f"self_collision_pairs must have shape (P, 2), got {pr.shape}")
    if spheres is None:
        raise ValueError("self_collision_pairs need collision_spheres (the pairs index into them)")
    return pr.copy()


def _restore_core(model: Any, obstacles: Any, kwargs: dict[str, Any], state: dict[str, Any] | None) -> SafetyFilterCore:
    core = SafetyFilterCore(model, obstacles, **kwargs)
    if state is None:
        return core
    o = core.observer
    np.copyto(o._buf, state["buf"])
    o.k = state["obs_k"]
    np.copyto(o._z0, state["z0"])
    if "hist" in state:
        np.copyto(o._hist, state["hist"])
        o._ptr = state["ptr"]
        np.copyto(o._zp, state["zp"])
    core._margins = state["margins"]
    core._k_peak = state["k_peak"]
    core._warned_start = state["warned_start"]
    core._fallbacks = state["fallbacks"].copy()
    if "cert" in state:
        core._cert.load(state["cert"])
    if core._fast is not None:
        core._fast.reset(core)
        if "cert_fast" in state:
            core._fast.load(state["cert_fast"])
    core._k = state["k"]
    core._q_k = state["q"]
    core._phase = state["phase"]
    core._hold_expired = state["hold_expired"]
    core._q_hold = state["q_hold"]
    if "faults" in state and core._faults is not None:
        core._faults.load(state["faults"])
    return core
