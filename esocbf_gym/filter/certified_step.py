r"""The certified mode's per-step logic (`FilterConfig.margin="certified"`, the default), used by
`SafetyFilterCore`. The theorem it implements is in ``docs/certified.md``; the pieces are pure
functions of `esocbf_gym.estimation.model_bounds` (the model's bounds over the joint box),
`esocbf_gym.estimation.certified` (the observer's error bound) and `esocbf_gym.safety.robust`
(the rows).

Per step k (measurement q_m, nominal u_nom):

1. the assumption monitor, two consequences of the assumptions: the innovation ν = q_m − ẑ1 obeys
   |ν_j| ≤ γ_q,j + ε_j (γ_q the certified bound on |q − ẑ1|, ε the noise bound), and the change of
   ẑ3 over the window T_w obeys |ẑ3(t_k) − ẑ3(t_k − T_w)| ≤ D_k T_w + γ_d(t_k) + γ_d(t_k − T_w)
   (Δd' changes at most at D_k, each estimate is within γ_d of it; this one sees a disturbance
   that changes faster than stated, which the innovation, a third derivative away, barely does);
   otherwise an assumption is broken (a faster disturbance, more noise, another delay, a model
   error): counted, warned once, and the configured reaction (inflate the bounds by the excess,
   brake, or only report);
2. the model at q_m (M, M⁻¹, p, J, J̇v) and the local bound D_k on |dΔd/dt| over the last window
   T_w and the coming period (+ the delay), from M⁻¹(q_m), the velocities the window can have seen
   (|ẑ2| + γ_v + ∫|q̈|, with the certified accelerations the filter itself allowed) and the stated
   disturbance rate;
3. the error bounds (γ_q, γ_v, γ_d) = `CertifiedBound.errors(k, D_k)`; with an input delay l_p,
   the state at t_k + l_p predicted from them and the l_p/dt torques already sent
   (`predict_over_delay`, bounds `prediction_bounds`), where the torque chosen now acts;
4. rows: two certified HOCBF rows per obstacle (`robust.certified_rows`: at the row time and at
   the end of the period, so ψ2 ≥ 0 holds between samples) and the certified joint-limit bounds
   (`robust.certified_limit_bounds`: the true |q̈| ≤ ā and |q̇| ≤ v̄ on the whole period);
5. the QP; the observer is then advanced with q_m and the torque that acts on the arm over the
   period (with a delay: the one sent l_p ago, or the prefill), its M⁻¹u held at the period's
   midpoint (`certified.midpoint_input`).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from esocbf_gym.estimation import model_bounds as mb
from esocbf_gym.estimation.certified import (
    CertifiedBound,
    ErrorBounds,
    derive_omega,
    foh_hold_bound,
    initial_error_bar,
    midpoint_input,
    prediction_bounds,
    predict_over_delay,
)
from esocbf_gym.filter.config import (
    DEFAULT_DISTURBANCE_CAP,
    DEFAULT_DISTURBANCE_FRACTION,
    DEFAULT_DISTURBANCE_RATE,
    DEFAULT_NOISE_BOUND,
    FilterConfig,
)
from esocbf_gym.safety.robust import ChainGeometry, certified_limit_bounds, certified_rows

__all__ = ["CertifiedSetup", "CertifiedStep", "resolve_assumptions"]

#: the local rate window in units of the slowest observer time constant 1/ω_min: older forcing
#: is weighted by the box's bound, whose share of the kernel is then ~1 %
WINDOW_TIME_CONSTANTS = 8.0
#: joint-limit defaults for a robot that states none (rad/s, rad/s²): the certified mode needs
#: both, and enforces them
DEFAULT_VELOCITY_LIMIT = 2.0
DEFAULT_ACCEL_LIMIT = 10.0
#: room (× q̈max) the acceleration rows always leave to the estimated acceleration: where the
#: uncertainty of q̈ leaves less below ā, the rows certify |q̈| ≤ margin + room instead (counted
#: when that exceeds the ā of the model's bounds); ā itself is raised per episode so that at rest
#: in the episode's configuration this much room is left
ACCEL_ROOM = 0.15
#: refuse an envelope whose acceleration uncertainty at rest exceeds this × q̈max everywhere
ACCEL_REFUSE = 3.0
#: the monitor's inflation beyond the observed excess
INFLATE_MARGIN = 1.5
#: the model's local terms are evaluated every LOCAL_EVERY steps on a ball large enough for the
#: windows of those steps (and again sooner if a window leaves it)
LOCAL_EVERY = 10


def resolve_assumptions(cfg: FilterConfig, tau: np.ndarray) -> dict[str, np.ndarray]:
    """The stated assumptions as (n,) arrays, the defaults filled in (units: N·m, N·m/s, rad/s, rad)."""
    n = tau.size
    f = cfg.per_joint("disturbance_bound", n)
    if f is None:
        f = np.minimum(DEFAULT_DISTURBANCE_FRACTION * tau, DEFAULT_DISTURBANCE_CAP)
    fd = cfg.per_joint("disturbance_rate", n)
    if fd is None:
        fd = DEFAULT_DISTURBANCE_RATE * f
    eps = cfg.per_joint("noise_bound", n)
    if eps is None:
        eps = np.full(n, DEFAULT_NOISE_BOUND)
    v0 = cfg.per_joint("initial_velocity", n)
    a0 = cfg.per_joint("initial_acceleration", n)
    return {"disturbance_bound": f, "disturbance_rate": fd, "noise_bound": eps, "initial_velocity": v0,
            "initial_acceleration": a0}


#: s: the obstacle rows keep priority over the robot's limits for an obstacle the arm, at its
#: present speed, reaches within this time from the certified lower bound h₋ (`within_robot_limits`);
#: 0: only for one it may already touch (h₋ ≤ 0) while moving in. On the 500 episodes of the
#: campaign envelope 0 s gave 0 reflex stops and 0 violations, 0.05 s 2 reflex stops
RELAX_HORIZON_S = 0.0

#: the fallbacks whose answer may leave the joint-limit rows (`within_robot_limits`)
_LEAVES_LIMITS = frozenset(("relaxed_limits", "relaxed", "fallback_brake"))


def within_robot_limits(qp: Any, s: "CertifiedSetup", res: Any, brake: np.ndarray, A: np.ndarray, b: np.ndarray,
                        h_lo: np.ndarray, p: np.ndarray, J: np.ndarray, centers: np.ndarray, Mr: np.ndarray,
                        d_r: np.ndarray, v_r: np.ndarray,
                        e_v: np.ndarray, e_q: np.ndarray, margin_a: np.ndarray, q_r: np.ndarray) -> Any:
    """The fallback level between ``relaxed_limits`` and ``relaxed`` (safety.qp.SafetyQP.solve_limits_hard).

    When the rows conflict, ``relaxed_limits`` keeps the obstacle rows and violates the enforced
    joint limits (accel_limit_scale·q̈max, velocity_limit_scale·q̇max) by the least amount, which can
    take a joint past the robot's own limits: a reflex stop. If its answer (or that of a deeper
    level) leaves the rows built with the robot's limits q̈max, q̇max themselves (same margins,
    `robust.certified_limit_bounds`), the step is solved again with those rows as constraints and
    the obstacle rows relaxed (status ``"relaxed_barrier"``): the arm stays within what the robot
    accepts, the obstacle rows are violated by the least amount the robot's limits force, and what
    freedom is left goes to the braking torque `brake` (N·m), not to the nominal: a stop within the
    robot's limits until the rows can hold again (following the nominal with rows that cannot hold
    would let it drive the arm where the uncertainty, and so the conflict, only grows).
    The step then carries no obstacle guarantee (it had none to give: the rows could not hold
    within the robot's limits); it is counted as a fallback.

    It is not taken for an arm moving into an obstacle it may already touch: an obstacle with
    ḣ < 0 and h₋ + T·ḣ ≤ 0, h₋ being the rows' certified lower bound of h at the row time (m²),
    ḣ = 2(p − c)ᵀJ v_r its rate at the row's velocity estimate (m²/s; p, J at the row
    configuration) and T = RELAX_HORIZON_S (0 s by default: h₋ ≤ 0), keeps the obstacle rows exact
    (level 1), at the price of a possible reflex stop. Anywhere else, an arm at rest, moving away,
    or still clear of the surface in the worst case (also one that starts too close for the rows
    to hold) keeps within the robot's limits: a choice between two fallbacks, neither of which
    carries the theorem. Returns `res` unchanged otherwise."""
    if res.status not in _LEAVES_LIMITS:
        return res
    if h_lo.size:
        hd = 2.0 * ((p[None, :] - centers) @ (J @ v_r))
        if bool(np.any((hd < 0.0) & (h_lo + RELAX_HORIZON_S * hd <= 0.0))):
            return res
    n = s.n
    lo, hi, _ = certified_limit_bounds(d_r, v_r, e_v, margin_a, s.qdd_robot, s.qd_robot, s.k_v, s.dt,
                                       ACCEL_ROOM * s.qdd_robot, q_r, e_q, s.q_lo, s.q_hi, s.k_v)
    acc = Mr @ res.u
    tol = 1e-9 * (1.0 + np.abs(acc))
    if bool(np.all(acc >= lo - tol)) and bool(np.all(acc <= hi + tol)):
        return res
    K = A.shape[0] - 2 * n
    b2 = b.copy()
    b2[K:K + n] = lo
    b2[K + n:] = -hi
    alt = qp.solve_limits_hard(brake, A, b2)
    return res if alt is None else alt


class CertifiedSetup:
    """Everything the certified mode fixes at construction: limits, assumptions, the model's bounds
    over the joint box, ω, the window, and the checks of the assumptions against the model (a
    ValueError naming the FilterConfig field that cannot be covered)."""

    def __init__(self, model: Any, cfg: FilterConfig, *, n: int, dt: float, tau: np.ndarray,
                 accel_limits: np.ndarray | None, velocity_limits: np.ndarray | None, delay: float,
                 rho: np.ndarray, joint_box: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        if cfg.discretization not in ("foh", "zoh"):
            raise ValueError("FilterConfig.discretization must be 'foh' or 'zoh' in the certified mode "
                             "(the bound does not cover the Euler discretisation)")
        if cfg.mass_matrix_at != "measured":
            raise ValueError("FilterConfig.mass_matrix_at must be 'measured' in the certified mode (its rows "
                             "live on the measured configuration)")
        if cfg.accel_limit_scale <= 0 or cfg.velocity_limit_scale <= 0:
            raise ValueError("FilterConfig.accel_limit_scale and velocity_limit_scale must be > 0 in the certified "
                             "mode: its bound needs the joint accelerations and velocities it enforces")
        self.n, self.dt, self.tau = n, float(dt), tau
        qdd = np.full(n, DEFAULT_ACCEL_LIMIT) if accel_limits is None else np.asarray(accel_limits, float)
        qd = np.full(n, DEFAULT_VELOCITY_LIMIT) if velocity_limits is None else np.asarray(velocity_limits, float)
        self.a_bar = cfg.accel_limit_scale * qdd  # the true |q̈| the rows keep (rad/s²)
        self.v_bar = cfg.velocity_limit_scale * qd  # the true |q̇| the rows keep (rad/s)
        a = resolve_assumptions(cfg, tau)
        self.f_bar, self.fdot_bar = a["disturbance_bound"], a["disturbance_rate"]
        self.eps, self.v0, self.a0 = a["noise_bound"], a["initial_velocity"], a["initial_acceleration"]
        bad = np.flatnonzero(self.f_bar >= tau)
        if bad.size:
            raise ValueError(f"FilterConfig.disturbance_bound reaches the torque limit on joints {bad.tolist()} "
                             f"({self.f_bar[bad].tolist()} >= {tau[bad].tolist()} N·m): the arm could not be held")
        bad = np.flatnonzero(self.v0 >= self.v_bar)
        if bad.size:
            raise ValueError(f"FilterConfig.initial_velocity is at or above the velocity the filter enforces on joints "
                             f"{bad.tolist()} ({self.v_bar[bad].tolist()} rad/s)")
        if delay > 0 and abs(delay / dt - round(delay / dt)) > 1e-9 * max(1.0, delay / dt):
            raise ValueError(f"FilterConfig.delay={delay!r} s is not a whole number of periods (dt = {dt} s)")
        self.L = int(round(delay / dt))
        self.delay = self.L * self.dt
        self.box = mb.model_joint_box(model) if joint_box is None else joint_box
        # the joint ranges the rows keep (the arm's reflex stop); none where the model states none
        self.q_lo, self.q_hi = mb.model_joint_limits(model) if joint_box is None else joint_box
        self.geom = ChainGeometry.from_rho(rho)
        self.k1, self.k2 = cfg.k1, cfg.k2
        self.k_v = cfg.velocity_limit_gain
        self.beta = cfg.beta
        self.discretization = cfg.discretization
        self.qdd_robot = qdd
        self.qd_robot = qd
        # ā: the accelerations the rows keep the true arm within. Start from accel_limit_scale·q̈max;
        # where the steady uncertainty of q̈ at rest (the margin) leaves less than ACCEL_ROOM·q̈max of
        # it to the estimate, raise ā to margin + ACCEL_ROOM·q̈max (a certified bound must be finite;
        # it need not be the reflex limit), recomputing what depends on ā
        base = self.a_bar.copy()
        self.disturbance_scaled = 1.0
        try:
            self._fit(model, cfg, n, base)
        except ValueError:
            if cfg.disturbance_bound is not None or cfg.disturbance_rate is not None:
                raise
            # the default disturbance (a fraction of the torque limits) cannot be certified for this
            # arm: certify the largest fraction of it that can be, and say so
            f0, fd0 = self.f_bar.copy(), self.fdot_bar.copy()
            for i in range(1, 13):
                scale = 0.5**i
                self.f_bar, self.fdot_bar, self.a_bar = f0 * scale, fd0 * scale, base.copy()
                try:
                    self._fit(model, cfg, n, base)
                except ValueError:
                    continue
                self.disturbance_scaled = scale
                warnings.warn(
                    f"ESOCBFSafetyFilter: the default disturbance envelope (FilterConfig.disturbance_bound "
                    f"{np.round(f0, 3).tolist()} N·m, disturbance_rate {np.round(fd0, 3).tolist()} N·m/s) cannot be "
                    f"certified for this arm; the certified mode covers {scale:g} × it "
                    f"({np.round(self.f_bar, 4).tolist()} N·m, {np.round(self.fdot_bar, 4).tolist()} N·m/s). State the "
                    f"disturbance in FilterConfig to choose.", RuntimeWarning, stacklevel=4)
                break
            else:
                self.f_bar, self.fdot_bar, self.a_bar = f0 * 0.0, fd0 * 0.0, base.copy()
                self._fit(model, cfg, n, base)  # raises, naming noise_bound (no disturbance left)

    def _fit(self, model: Any, cfg: FilterConfig, n: int, base: np.ndarray) -> None:
        """Configure for the current assumptions: ā raised where the steady uncertainty of q̈ at
        rest leaves the estimate less than ACCEL_ROOM·q̈max of it, then the envelope check."""
        qdd = self.qdd_robot
        self._configure(model, cfg, n)
        for _ in range(3):
            margin = self._steady_margin(0.5)
            want = np.maximum(base, margin + ACCEL_ROOM * qdd)
            if np.all(want <= self.a_bar * (1.0 + 1e-9)):
                break
            self.a_bar = np.maximum(self.a_bar, want)
            self._configure(model, cfg, n)  # everything downstream uses the final ā
        self._check_envelope(cfg, base)

    def _configure(self, model: Any, cfg: FilterConfig, n: int) -> None:
        """Everything that depends on ā: the model's bounds, ω, the window, the sampling and hold terms."""
        self.env = mb.model_envelope(model, self.box[0], self.box[1], torque_limits=self.tau, velocity_limits=self.v_bar,
                                     accel_limits=self.a_bar, disturbance_bound=self.f_bar,
                                     n_samples=cfg.envelope_samples, safety_factor=cfg.envelope_safety_factor)
        env = self.env
        # how fast Δd moves at rest in a typical configuration (what ω is tuned for and the stated
        # envelope is checked against), and the bound over the whole envelope (the window's tail)
        self.rate_rest = mb.typical_rate_at_rest(env, self.fdot_bar)
        self.rate_box = mb.rate_bound(env, self.v_bar, self.fdot_bar)
        if cfg.omega is None:
            self.omega = derive_omega(self.dt, self.rate_rest, self.a_bar, self.eps, beta=cfg.beta,
                                      velocity_weight=cfg.k1 + cfg.k2)
        else:
            self.omega = cfg.omega_for(n)
        w = self.omega
        self.window = WINDOW_TIME_CONSTANTS / float(np.min(w))
        self.W = max(1, int(math.ceil(self.window / self.dt)))
        self.q_hold, _ = foh_hold_bound(self.dt, self.a_bar, 0.0, cfg.discretization, v_max=self.v_bar)
        self.n_M = mb.mass_noise_bound(env, self.eps)  # |ΔM⁻¹(u − G)| from the noise on q (rad/s²)
        # held input: zero-mean ramp with slope S, remainder C·dt² + the noise's effect on the two M⁻¹
        self.slope_box = mb.hold_slope_bound(env, 1.0)
        self.w_rem = mb.hold_curvature_bound(env, 1.0) * self.dt**2 + 2.0 * self.n_M
        self.early_steps = max(1, int(math.ceil(12.0 / (float(np.min(w)) * self.dt))))
        self._tables: dict[bytes, CertifiedBound] = {}

    def _steady_margin(self, quantile: float) -> np.ndarray:
        """Uncertainty (rad/s²) of the true q̈ over a period at rest, at a quantile of the box's
        configurations (by |M⁻¹|ḟ̄), with the delay's prediction."""
        b = self.bound(np.zeros((3, self.n)))
        D = mb.typical_rate_at_rest(self.env, self.fdot_bar, quantile)
        err = b.errors(b.n_steps + 1, D)
        err = prediction_bounds(err, self.eps, D, 0.0, self.n_M, self.delay)
        if quantile == 0.5:
            self.steady = err
        return err.disturbance + self.n_M + D * self.dt

    def _check_envelope(self, cfg: FilterConfig, a_asked: np.ndarray) -> None:
        """Name what cannot be covered: a ValueError when the steady uncertainty of q̈ at rest exceeds
        ACCEL_REFUSE × the robot's acceleration limits even in the most favourable configuration of
        the joint box. (Where ā must exceed the robot's limits in the episode's configuration, the
        filter warns at reset: `CertifiedStep.reset`.)"""
        names = ("disturbance_rate / noise_bound" if np.any(self.fdot_bar > 0) else "noise_bound") + \
            (" / delay" if self.L else "")
        self.names = names
        self.a_asked = a_asked
        # the configuration of the box where Δd' moves fastest: the filter must be able to hold the arm
        # there (its acceleration rows feasible, and its velocity rows, which need the uncertainty of
        # q̈ over one period to stay within what the velocity limit leaves)
        margin = self._steady_margin(1.0)
        vel_room = 0.5 * (self.v_bar - self.a_bar * self.dt) / self.dt
        bad = np.flatnonzero((margin > ACCEL_REFUSE * self.qdd_robot) | (margin + ACCEL_ROOM * self.qdd_robot > vel_room))
        if bad.size:
            raise ValueError(
                f"FilterConfig.{names}: the certified bound on the joint accelerations at rest "
                f"({np.round(margin[bad], 2).tolist()} rad/s² on joints {bad.tolist()}, in the configuration of the "
                f"joint box where the disturbance moves the joints fastest) exceeds {ACCEL_REFUSE:g} × the robot's "
                f"acceleration limits ({np.round(self.qdd_robot[bad], 2).tolist()} rad/s²) or what the velocity "
                f"limits leave over one period ({np.round(vel_room[bad], 2).tolist()} rad/s²): the filter cannot "
                f"certify this envelope; state a slower disturbance, less noise or a shorter delay")
        # the bound feeds on itself: |ẑ2| + γ_v bounds the window's velocities, which set the rate
        # bound D, which sets γ_v. Its loop gain (γ_v per rad/s³ of D times D per rad/s of velocity,
        # the box's terms) must stay well below 1, or the bound grows without end
        b = self.bound(np.zeros((3, self.n)))
        wv = b.window_gain(b.n_steps + 1)[1] * self.omega  # rad/s of γ_v per rad/s³ of D
        env = self.env
        gain = np.abs(wv)[:, None] * (env.rate_v1_j + env.rate_va_j) / self.v_bar[None, :]
        rho = float(np.max(np.abs(np.linalg.eigvals(gain))))
        if rho > 0.5:
            raise ValueError(
                f"FilterConfig.disturbance_bound / accel_limit_scale: the certified bound would not settle on this "
                f"arm at dt = {self.dt:g} s: "
                f"its velocity bound feeds its rate bound with a loop gain of {rho:.3g} (must stay below 0.5; "
                f"a slow control period, a light arm or a large disturbance make it grow); state a smaller "
                f"disturbance or lower accel_limit_scale, or use margin='paper'")
        self._steady_margin(0.5)

    def episode_accel_bound(self, minv0: np.ndarray) -> np.ndarray:
        """ā of an episode starting at a configuration with M⁻¹ = minv0: accel_limit_scale·q̈max, raised to
        the steady uncertainty of q̈ at rest there + ACCEL_ROOM·q̈max where that leaves too little room,
        never above the ā the model's bounds were computed for."""
        b = self.bound(np.zeros((3, self.n)))
        D = np.abs(minv0) @ self.fdot_bar
        err = prediction_bounds(b.errors(b.n_steps + 1, D), self.eps, D, 0.0, self.n_M, self.delay)
        margin = err.disturbance + self.n_M + D * self.dt
        return np.minimum(np.maximum(self.a_asked, margin + ACCEL_ROOM * self.qdd_robot), self.a_bar)

    def bound(self, eps0_bar: np.ndarray) -> CertifiedBound:
        """The tabulated bound for an initial error ε̄(0) (cached: it depends on the episode only through it)."""
        key = np.round(eps0_bar, 15).tobytes()
        b = self._tables.get(key)
        if b is None:
            # a table holds ~0.5 MiB: keep the last one only (an env that resets to one start reuses
            # it; random starts replace it, so the heap does not grow with the episodes)
            self._tables.clear()
            # the first period extrapolates q(0) with zero slope: |q − q(0)| ≤ v0·dt + ½|q̈|dt² there
            qh_first = self.q_hold + (self.v0 * self.dt if self.discretization == "foh" else 0.0)
            b = self._tables[key] = CertifiedBound(
                self.omega, self.beta, self.dt, self.discretization, eps0_bar, noise=self.eps, q_hold=self.q_hold,
                q_hold_first=qh_first, early_steps=self.early_steps, w_slope=self.slope_box, w_rem=self.w_rem,
                w_first=self.slope_box * self.dt, rate_tail=self.rate_box, window=self.window,
                n_steps=max(2, int(round(2.0 / self.dt))))
        return b


class CertifiedStep:
    """Per-episode state and the step of the certified mode (module docstring)."""

    def __init__(self, core: Any, setup: CertifiedSetup, reaction: str) -> None:
        self.core = core
        self.s = setup
        self.reaction = reaction
        n, L, W = setup.n, setup.L, setup.W
        self.u_hist = np.zeros((max(L, 1), n))  # the L commands in flight, oldest at ptr
        # certified |q̈| bounds of the last W + 1 periods and of the L in flight; |ẑ2| + γ_v at the last samples
        self.H = W + L + 1
        self.acc_hist = np.zeros((self.H, n))
        self.z3_hist = np.zeros((self.H, n))  # ẑ3 and γ_d at the last samples (the monitor's rate test)
        self.gd_hist = np.zeros((self.H, n))
        self.vel_hist = np.zeros((self.H, n))
        self.warned = False
        self.warned_accel = False
        # the model's local terms: by the compiled kernel on the serial chain when there is one
        # (both compute paths then see the same finite differences), else from the model's methods
        self.chain_local = None
        chain = getattr(core, "_chain_params", None)
        if chain is not None:
            self.chain_local = mb.ChainLocalTerms(setup.env, chain)
        self.a_bar = setup.a_bar.copy()
        self.err_prev = ErrorBounds(np.zeros(n), np.zeros(n), np.zeros(n))
        self.last: dict[str, Any] = {"ratio": 0.0, "gamma_q": np.zeros(n), "gamma_v": np.zeros(n),
                                     "gamma_d": np.zeros(n), "rate": np.zeros(n), "certified": True,
                                     "sample_margin": np.zeros(0)}
        self.minvg = np.zeros(n)
        self.episode_violations = 0
        self.total_violations = 0
        self.accel_uncertified = 0

    # ------------------------------------------------------------------ episode
    def reset(self, q0: np.ndarray, prefill: np.ndarray | None) -> np.ndarray:
        """Start an episode at the first measurement q0; returns ẑ3(0) = −M(q0)⁻¹(u_pre − G(q0))
        (rad/s², the observer's start; ẑ3 estimates Δd' = q̈ − M⁻¹(u − G)): at rest (A3) the arm
        is in equilibrium under u_pre, the torque it receives before the first command (the delay
        prefill, G(q0) by default), so Δd'(0) = q̈(0) − M⁻¹(u_pre − G) with |q̈(0)| ≤
        initial_acceleration."""
        s, core = self.s, self.core
        model = core.model
        terms = model.compute(q0, np.zeros(s.n))
        u_pre = terms.G.copy() if prefill is None else np.asarray(prefill, float)
        self.minv_prev = terms.Minv.copy()
        self.g_prev = terms.G.copy()
        z3_0 = -(terms.Minv @ (u_pre - terms.G))
        # |Δd'(0) − ẑ3(0)| ≤ |q̈(0)| + |M(q)⁻¹(u_pre − G(q)) − M(q_m)⁻¹(u_pre − G(q_m))|
        e3 = s.a0 + s.n_M
        self.eps0 = initial_error_bar(s.omega, s.eps, s.v0, e3)
        self.bound = s.bound(self.eps0)
        self.a_bar = s.episode_accel_bound(terms.Minv)
        over = np.flatnonzero(self.a_bar > s.qdd_robot * (1.0 + 1e-9))
        if over.size and not self.warned_accel:
            self.warned_accel = True
            warnings.warn(
                f"ESOCBFSafetyFilter: with FilterConfig.{s.names} as stated, the uncertainty of the joint accelerations "
                f"in this configuration leaves too little room below accel_limit_scale × the acceleration limits on "
                f"joints {over.tolist()}: the certified mode keeps the true accelerations within "
                f"{np.round(self.a_bar[over], 2).tolist()} rad/s² there, above the robot's limits "
                f"{np.round(s.qdd_robot[over], 2).tolist()} rad/s², so its certificate does not exclude a reflex stop "
                f"on those joints. (Warned once per filter.)", RuntimeWarning, stacklevel=4)
        self.a_first = self.a_bar + e3  # what the start may need (the rows allow it, see robust.certified_limit_bounds)
        self.u_hist[:] = u_pre
        self.ptr = 0
        # no past before t = 0; the L periods of the prefill (the delay) are held at ā (A3 and A6)
        self.acc_hist[:] = 0.0
        self.acc_hist[:s.L] = self.a_bar
        self.vel_hist[:] = s.v0
        self.z3_hist[:] = 0.0
        self.gd_hist[:] = 0.0
        self.acc_ptr = s.L % self.H
        self.kappa = 1.0
        self.braking = False
        self.episode_violations = 0
        self.loc_k = -(10**9)  # no local terms yet
        self.loc_q = q0.copy()
        self.loc_r = 0.0
        self.minvg = terms.Minv @ terms.G  # to report ẑ3 as the estimate of the paper's Δd
        self.last: dict[str, Any] = {"ratio": 0.0, "gamma_q": np.zeros(s.n), "gamma_v": np.zeros(s.n),
                                     "gamma_d": np.broadcast_to(e3, (s.n,)).copy(), "rate": s.rate_rest.copy(),
                                     "certified": True, "sample_margin": np.zeros(0)}
        self.err_prev = ErrorBounds(self.eps0[0].copy(), s.omega * self.eps0[1], s.omega**2 * self.eps0[2])
        return z3_0

    # ------------------------------------------------------------------ step
    def local_rate(self, z2: np.ndarray, minv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
        """Over [t_k − T_w, t_k + dt + l_p]: the rate bound D_k (rad/s³) on |dΔd'/dt|, the jerk bound
        (rad/s³) on |q⃛| while a torque is held, the velocity bound v_loc (rad/s), and the velocity
        and acceleration scales (s, s_a) of that interval."""
        s = self.s
        ahead = s.dt + s.delay
        # |q̇| over the window: at its samples |ẑ2| + γ_v, between them within ā·dt (the rows); ahead
        # of now within the accelerations the rows allow
        v_now = np.abs(z2) + self.err_prev.velocity
        v_loc = np.maximum(np.max(self.vel_hist, axis=0), v_now) + s.a_bar * (s.dt + ahead)
        # never above the velocity limit the rows keep (A6): the bound cannot feed on itself further
        v_loc = np.minimum(v_loc, s.v_bar)
        radius = float(np.max(v_loc)) * (s.window + ahead) + float(np.max(s.eps))
        # q̈ in the Coriolis terms: ā (A6, what the rows enforce; a period where they cannot is
        # counted as uncertified rather than fed back into the bound, which would let it run away)
        sa = 1.0
        Ma = mb.local_minv_abs(s.env, minv, radius)
        # the model's terms, valid on a ball that contains the one this window can reach
        k = self.core._k
        reach = float(np.max(np.abs(self.q_now - self.loc_q))) + radius
        if k - self.loc_k >= LOCAL_EVERY or reach > self.loc_r:
            # around the measurement, with room for the next LOCAL_EVERY steps' motion
            self.loc_r = radius + float(np.max(v_loc)) * LOCAL_EVERY * s.dt + 2.0 * float(np.max(s.eps))
            self.loc_q = self.q_now.copy()
            self.loc_k = k
            if self.chain_local is not None:
                self.local = self.chain_local(self.q_now, self.loc_r)
            else:
                self.local = mb.local_terms(s.env, self.core.model, self.q_now, self.loc_r)
        loc = self.local
        return (mb.rate_bound(s.env, v_loc, s.fdot_bar, Ma, sa, loc), mb.jerk_bound(s.env, v_loc, s.fdot_bar, Ma, sa, loc),
                v_loc, float(np.max(v_loc / s.v_bar)), sa)

    def step(self, q: np.ndarray, u_nom: np.ndarray | None) -> tuple[np.ndarray, str, Any, float, dict[str, Any]]:
        import time

        s, core = self.s, self.core
        obs = core.observer
        z = obs.z_hat.copy()  # the estimates at t_k (the observer's own view changes with its update)
        z1, z2, z3 = z[0], z[1], z[2]
        k = core._k
        nu = q - z1
        terms = core.model.compute(q, z2)
        minv_m, g_m = terms.Minv.copy(), terms.G.copy()
        self.q_now = q
        D, jerk, v_loc, sv, sa = self.local_rate(z2, minv_m)
        # the sampling term over the window: the foh's extrapolation error with the certified
        # accelerations of the periods concerned (the coming one at ā)
        # (the ring holds every period of the window and the ones in flight; each entry is the
        # certified bound of its period, recorded when its torque was chosen)
        err = self.bound.errors(k, D, np.minimum(np.max(self.acc_hist, axis=0), s.a_bar) * s.dt**2)
        if self.kappa != 1.0:
            err = ErrorBounds(err.position * self.kappa, err.velocity * self.kappa, err.disturbance * self.kappa)
        ratio = float(np.max(np.abs(nu) / (err.position + s.eps)))
        if k >= s.W:
            # |Δd'(t_k) − Δd'(t_k − T_w)| ≤ D_k T_w and each ẑ3 within γ_d of it: the change of ẑ3 over
            # the window cannot exceed D_k T_w + γ_d(t_k) + γ_d(t_k − T_w) within the assumptions
            j = (self.acc_ptr - s.W) % self.H
            lhs = np.abs(z3 - self.z3_hist[j])
            ratio = max(ratio, float(np.max(lhs / (D * (s.W * s.dt) + err.disturbance + self.gd_hist[j]))))
        violated = ratio > 1.0
        if violated:
            self._violation(ratio, k)
        a_table = self.a_first if k < s.early_steps else self.a_bar  # the episode's target (pending torques' w)
        if s.L:
            pending = np.roll(self.u_hist, -self.ptr, axis=0)  # oldest first: they act over [t_k, t_k + l_p)
            q_r, v_r, w_pend = predict_over_delay(q, z2, z3, minv_m, g_m, pending, s.dt)
            # |w(q(s)) − w_k| for the pending torques: configuration change ≤ v_loc·(s − t_k)
            y = np.max(np.abs(w_pend), axis=0) + s.eps * 0.0
            P = mb.input_change_bound(s.env, y + a_table, v_loc, self.local)
            e = prediction_bounds(err, s.eps, D, P, s.n_M, s.delay)
            rterms = core.model.compute(q_r, v_r)
        else:
            q_r, v_r = q, z2
            e = ErrorBounds(s.eps, err.velocity, err.disturbance)
            rterms = terms
        Mr, Gr = rterms.Minv, rterms.G
        d_r = z3 - Mr @ Gr  # the estimate of the paper's Δd at the row configuration
        # error of the row's known part M(q_r)⁻¹(u − G(q_r)) at the true configuration: |M⁻¹(u − G)| is
        # the true acceleration minus Δd', so bounded by ā + |ẑ3| + e_d (ā: A6 of the model's bounds)
        a_env = np.maximum(s.a_bar, self.a_first) if k < s.early_steps else s.a_bar
        y_abs = a_env + np.abs(z3) + e.disturbance
        n_M = mb.input_change_bound(s.env, y_abs, e.position, self.local)
        margin_a = e.disturbance + n_M + jerk * s.dt
        # the joint-limit rows aim at the episode's ā and certify |q̈| ≤ a_cert on the coming period
        lo, hi, a_cert = certified_limit_bounds(d_r, v_r, e.velocity, margin_a, self.a_bar, s.v_bar, s.k_v, s.dt,
                                                ACCEL_ROOM * s.qdd_robot, q_r, e.position, s.q_lo, s.q_hi, s.k_v)
        if np.any(a_cert > a_env * (1.0 + 1e-12)):
            self.accel_uncertified += 1
        pairs = core.pair_barrier
        if pairs is None:
            rows = certified_rows(rterms.p, rterms.J, rterms.JMinv, rterms.Jdot_v, v_r, d_r, e.position, e.velocity,
                                  e.disturbance, centers=core.centers, radii=core.radii, k1=s.k1, k2=s.k2,
                                  geom=s.geom, a_bar=np.minimum(a_cert, a_env), jerk=jerk, n_M=n_M, dt=s.dt)
        else:  # every (sphere, obstacle) pair, each sphere with its own chain bounds, at the row time
            t_row = core._time_origin + k * s.dt + s.delay
            rows, w_pairs, _ = pairs.certified_rows(q_r, v_r, Mr, t_row, d_r=d_r, e_q=e.position, e_v=e.velocity,
                                                 e_d=e.disturbance, a_bar=np.minimum(a_cert, a_env), jerk=jerk,
                                                 n_M=n_M, dt=s.dt)
        K = rows.A.shape[0]
        A, b = core._A, core._b
        n = s.n
        A[:K] = rows.A
        b[:K] = rows.b
        A[K:K + n] = Mr
        np.negative(Mr, out=A[K + n:])
        b[K:K + n] = lo
        np.negative(hi, out=b[K + n:])
        if pairs is not None:  # drop the pair rows the acceleration rows imply (lo ≤ M(q_r)⁻¹u ≤ hi)
            pairs.drop_implied(A, b, w_pairs, lo, hi, np.array([1.0, 1.0 + s.dt * (s.k1 + s.k2)]))
        brake = core._brake(rterms, z1, z2)
        t0 = time.perf_counter()
        if u_nom is None:
            u, status = brake, "invalid_input"
        elif self.braking:
            u, status = brake, "monitor_brake"
        else:
            if pairs is None:
                res = core.qp.solve(u_nom, A, b, brake=brake)
                res = within_robot_limits(core.qp, s, res, brake, A, b, rows.h_hat, rterms.p, rterms.J, core.centers,
                                          Mr, d_r, v_r, e.velocity, e.position, margin_a, q_r)
            else:
                res = pairs.solve(core.qp, u_nom, A, b, brake)
            u, status = res.u, res.status
        solve_time = time.perf_counter() - t0
        u = np.array(u, dtype=float)
        # the torque acting on the arm over this period, and the observer's period
        if s.L:
            applied = self.u_hist[self.ptr].copy()
            self.u_hist[self.ptr] = u
            self.ptr = (self.ptr + 1) % s.L
        else:
            applied = u
        y_now = minv_m @ (applied - g_m)
        y_prev = self.minv_prev @ (applied - self.g_prev) if k > 0 else y_now
        obs.update(q, applied, minv_u=midpoint_input(y_now, y_prev))
        self.minv_prev, self.g_prev = minv_m, g_m
        self.minvg = minv_m @ g_m
        # the certified |q̈| of the period that acts when u does (for the next steps' window)
        acc = np.abs(Mr @ u + d_r) + margin_a
        self.acc_hist[self.acc_ptr] = np.minimum(acc, np.maximum(a_cert, self.a_bar))
        self.vel_hist[self.acc_ptr] = np.abs(z2) + err.velocity
        self.z3_hist[self.acc_ptr] = z3
        self.gd_hist[self.acc_ptr] = err.disturbance
        self.acc_ptr = (self.acc_ptr + 1) % self.H
        self.err_prev = err
        certified = (not violated) and status in ("unconstrained", "fast_path", "optimal") and not self.braking
        self.last = {"ratio": ratio, "gamma_q": err.position, "gamma_v": err.velocity, "gamma_d": err.disturbance,
                     "rate": D, "certified": bool(certified), "sample_margin": rows.sample_margin}
        return u, status, rows, solve_time, self.last

    # ------------------------------------------------------------------ copies (pickle, deepcopy)
    _STATE = ("eps0", "a_bar", "a_first", "minv_prev", "g_prev", "u_hist", "ptr", "acc_hist", "vel_hist", "acc_ptr",
              "z3_hist", "gd_hist",
              "kappa", "braking", "episode_violations", "total_violations", "accel_uncertified", "warned",
              "warned_accel", "loc_k", "loc_q", "loc_r", "minvg", "err_prev", "last")

    def state(self) -> dict[str, Any]:
        """The episode's state (copies), for `SafetyFilterCore`'s pickling."""
        import copy

        out = {name: copy.deepcopy(getattr(self, name)) for name in self._STATE if hasattr(self, name)}
        if hasattr(self, "local"):
            out["local"] = copy.deepcopy(self.local)
        return out

    def load(self, state: dict[str, Any]) -> None:
        for name, value in state.items():
            setattr(self, name, value)
        if "eps0" in state:
            self.bound = self.s.bound(self.eps0)

    def _violation(self, ratio: float, k: int) -> None:
        self.episode_violations += 1
        self.total_violations += 1
        if not self.warned:
            self.warned = True
            warnings.warn(
                f"ESOCBFSafetyFilter: an assumption of the certified bound is broken at step {k} (t = "
                f"{k * self.s.dt:.4g} s): the observer's innovation is {ratio:.3g} × what the bound allows "
                f"(a disturbance changing faster than FilterConfig.disturbance_rate, more noise than noise_bound, "
                f"a delay other than the stated one, or a model error). Reaction: {self.reaction!r}. "
                f"(Warned once per filter; counted in info['safety_filter']['assumption_violations'].)",
                RuntimeWarning, stacklevel=4)
        if self.reaction == "inflate":
            self.kappa = max(self.kappa, INFLATE_MARGIN * ratio * self.kappa)
        elif self.reaction == "brake":
            self.braking = True
