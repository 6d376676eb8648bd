r"""The certified error bound of the sampled ESO: start, sensor noise, sampling, held input, delay.

This module gives, at every control step k, per-joint bounds

    |q(t_k) − ẑ1_k| ≤ γ_q,   |q̇(t_k) − ẑ2_k| ≤ γ_v,   |Δd(t_k) − ẑ3_k| ≤ γ_d

for the observer that the filter runs in its certified mode: the ESO of eq. 11, discretised
exactly over the period with a first-order hold of the measured q ("foh") or a zero-order hold
("zoh"), driven by the torque that acts on the arm over the period (with an input delay, the
torque the filter sent l_p earlier), with the held input corrected to the period's midpoint
(`midpoint_input`). `esocbf_gym.safety.robust` turns these bounds into the barrier rows;
``docs/certified.md`` states the theorem the two together implement.

Assumptions (units; all stated once in `FilterConfig`, checked against the model at construction)
--------------------------------------------------------------------------------------------------
| | assumption | unit |
|---|---|---|
| A1 | the plant is M(q)q̈ + c(q, q̇) + G(q) + f(t) = u(t − l_p) with the model's M, c, G; f continuous | – |
| A2 | \|f_j(t)\| ≤ f̄_j and \|ḟ_j(t)\| ≤ ḟ̄_j | N·m, N·m/s |
| A3 | at reset \|q̇(0)\| ≤ v0 and the first measurement is the configuration (up to the noise) | rad/s |
| A4 | measurement q_k = q(t_k) + n_k with \|n_k\| ≤ ε | rad |
| A5 | the input delay l_p is known (a whole number of periods), and the torque before the first command | s, N·m |
| A6 | \|q̇\| ≤ v̄ and \|q̈\| ≤ ā on every period (the filter's certified joint-limit rows enforce them) | rad/s, rad/s² |
| A7 | the model tensors of `model_bounds.model_envelope` bound the model over the joint box | – |

Error dynamics. Per joint, with ε = [z̃1, z̃2/ω, z̃3/ω²] and the observer run exactly on its held
inputs, the error obeys the continuous-time system

    ε' = ωβε − ωβ̄ e_s(t) + η2 e_w(t)/ω + η d(t)/ω²,

where d = dΔd/dt, e_s = (the signal the observer sees) − q(t) and e_w = M(q(t))⁻¹u − (the input it
uses). It is linear, so its solution is the sum of the responses to each forcing, and each is
bounded by its worst case (variation of constants, |∫e^{A(t−s)}b f(s)ds| ≤ sup|f|·∫|e^{As}b|ds):

| forcing | enters via | magnitude | part of the bound |
|---|---|---|---|
| initial error | e^{ωβt}ε(0) | ε̄(0): [ε, v0/ω, e3/ω²], e3 = `initial_disturbance_error` | transient |
| dΔd/dt | η, continuous | D_k (local, last T_w) and D̄ (older): `model_bounds.rate_bound` | window + tail |
| foh extrapolation of q | β̄, continuous | ā·dt² (ā·dt² + v0·dt in the first period) | sampling |
| noise n_k | β̄ through the two foh taps, discrete | ε: exact ℓ1 norm of the sampled response | noise |
| held M⁻¹u, zero-mean ramp | η2, discrete per-period pattern (s − dt/2) | S = \|d/dt M⁻¹u\| | hold slope |
| held M⁻¹u, remainder | η2, continuous | C·dt² + 2·(noise on M): `hold_curvature_bound`, `mass_noise_bound` | hold remainder |

The discrete parts are evaluated exactly at the samples: ẑ_{k} = Φ^k ẑ_0 + Σ_m Φ^{k−1−m} (Γ·inputs_m),
so the response to a bounded input sequence is bounded by Σ_m |Φ^m g| times the bound (the ℓ1 norm
of the sampled impulse response; attained by a sign pattern, see the tests).

The local rate window: the forcing d(s) at lags σ = t − s ≤ T_w is bounded by D_k computed from
the configuration and velocity *now* (q moved at most V_loc·T_w in the window), older forcing by
the box's D̄; so φ(t_k) = base_k + win_k ∘ D_k with win_k = K_η(min(ωt_k, ωT_w))/ω³. Everything in
base_k and win_k is tabulated once per ε̄(0) (`CertifiedBound`), D_k is a few vector operations
per step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from esocbf_gym.estimation.bounds import ETA, ETA2, _AbsIntegral, _ExpBeta
from esocbf_gym.estimation.observer import check_beta, check_omega, discretize

__all__ = [
    "CertifiedBound",
    "ErrorBounds",
    "midpoint_input",
    "noise_response_l1",
    "pattern_response_l1",
    "first_period_response",
    "foh_hold_bound",
    "prediction_bounds",
    "predict_over_delay",
    "derive_omega",
    "initial_error_bar",
]

FloatArray = NDArray[np.float64]


def _nonneg(a: ArrayLike, n: int, name: str) -> FloatArray:
    x = np.broadcast_to(np.asarray(a, float), (n,)).astype(float)
    if not np.all(np.isfinite(x)) or np.any(x < 0):
        raise ValueError(f"{name} must be finite and >= 0 (scalar or ({n},)), got {a!r}")
    return x


def midpoint_input(y_now: FloatArray, y_prev: FloatArray) -> FloatArray:
    """The held observer input of a period (rad/s²): w(q(t)) = M(q(t))⁻¹(u − G(q(t))) extrapolated
    from its values at the last two samples to the period's midpoint, 1.5·y_now − 0.5·y_prev, with
    y_now = M(q_k)⁻¹(u − G(q_k)), y_prev = M(q_{k−1})⁻¹(u − G(q_{k−1})) for the torque u acting over
    the period. Holding y_now instead leaves an error of up to |dw/dt|·dt whose mean the ESO absorbs
    into ẑ3 with unit gain; at the midpoint only a zero-mean ramp and a second-order remainder are
    left (module docstring)."""
    return 1.5 * y_now - 0.5 * y_prev


def foh_hold_bound(dt: float, a_max: ArrayLike, v0: ArrayLike = 0.0, discretization: str = "foh",
                   v_max: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
    """(q_hold, q_hold_first) in rad: bound on |q(t) − y(t)| over a period, y the signal the
    sampled observer assumes between the noise-free samples. "foh": y extrapolates the last two
    samples, |q − y| ≤ ½ā s(s + dt) ≤ ā·dt² (Taylor); in the first period y = q(0) (zero slope),
    |q − y| ≤ v0·dt + ½ā·dt². "zoh": y = q_k, |q − y| ≤ v̄·dt (needs v_max)."""
    a = np.asarray(a_max, float)
    if discretization == "foh":
        return a * dt**2, np.asarray(v0, float) * dt + 0.5 * a * dt**2 + 0.0 * a
    if discretization == "zoh":
        if v_max is None:
            raise ValueError("foh_hold_bound('zoh') needs v_max (rad/s)")
        v = np.asarray(v_max, float) * dt + 0.0 * a
        return v, v
    raise ValueError(f"no certified sampling bound for discretization {discretization!r} (use 'foh' or 'zoh')")


def _eps_scale(omega: FloatArray) -> FloatArray:
    """(3, n) [1, ω, ω²]: z̃ = scale ∘ ε."""
    return np.stack([np.ones_like(omega), omega, omega**2])


def _powers(omega: FloatArray, beta: tuple[float, float, float], dt: float, T: int) -> FloatArray:
    """Φ^m, m = 0..T−1, in z coordinates, (T, n, 3, 3): Φ = e^{A_o dt} = S e^{ωβ dt} S⁻¹ with
    S = diag(1, ω, ω²) (closed form of bounds._ExpBeta, vectorised over m)."""
    ex = _ExpBeta(beta)
    E = ex.mat(np.arange(T)[:, None] * (omega[None, :] * dt))  # (T, n, 3, 3), ε coordinates
    sc = _eps_scale(omega).T  # (n, 3)
    return E * sc[None, :, :, None] / sc[None, :, None, :]


def _apply_powers(P: FloatArray, v: FloatArray) -> FloatArray:
    """Φ^m v for every m: (T, n, 3) from P (T, n, 3, 3) and v (n, 3)."""
    return np.einsum("tjrc,jc->tjr", P, v)


def _period_kernels(omega: FloatArray, beta: tuple[float, float, float], dt: float) -> tuple[FloatArray, FloatArray]:
    """(g_1, g_s), each (n, 3): ∫₀^dt e^{A_o(dt−s)}B ds and ∫₀^dt e^{A_o(dt−s)}B s ds (Van Loan)."""
    import scipy.linalg

    from esocbf_gym.estimation.observer import observer_matrices

    A, _, B = observer_matrices(omega, beta)
    n = omega.size
    aug = np.zeros((n, 5, 5))
    aug[:, :3, :3] = A
    aug[:, :3, 3] = B  # z' = A z + B x4, x4' = x5, x5' = 0: from x5(0) = 1, x4 = s
    aug[:, 3, 4] = 1.0
    E = scipy.linalg.expm(aug * dt)
    return E[:, :3, 3].copy(), E[:, :3, 4].copy()


def noise_response_l1(omega: ArrayLike, beta: ArrayLike, dt: float, discretization: str, n_steps: int) -> FloatArray:
    """N_k (n_steps + 1, 3, n), z-units per rad of noise: the largest |ẑ_k − ẑ_k^{noise-free}| over
    noise sequences with |n_m| ≤ 1 (m = 0..k−1; the first one is also q_{−1}, as the ESO's reset
    makes it). Exact: ẑ_k ∋ Σ_i c_i n_{k−1−i} with c_0 = a, c_i = Φ^i a + Φ^{i−1} b, a = Γ_q + Γ_r/dt,
    b = −Γ_r/dt (the two taps of the foh, b = 0 for the zoh), and the oldest one collects Φ^{k−1} b
    as well, so N_k = Σ_{i<k−1} |c_i| + |c_{k−1} + Φ^{k−1} b| (rows ẑ1 rad, ẑ2 rad/s, ẑ3 rad/s²
    per rad)."""
    w = check_omega(omega)
    b_ = check_beta(beta)
    n = w.size
    _, Gq, Gr, _ = discretize(w, b_, dt, discretization)
    a_vec, b_vec = Gq + Gr / dt, -Gr / dt
    T = int(n_steps)
    out = np.zeros((T + 1, 3, n))
    if T == 0:
        return out
    P = _powers(w, b_, dt, T)
    Pa, Pb = _apply_powers(P, a_vec), _apply_powers(P, b_vec)  # (T, n, 3)
    c = Pa.copy()
    c[1:] += Pb[:-1]
    cs = np.cumsum(np.abs(c), axis=0)  # Σ_{i≤m} |c_i|
    last = np.abs(c + Pb)  # |c_m + Φ^m b|
    tot = cs - np.abs(c) + last  # k = m + 1
    out[1:] = np.swapaxes(tot, 1, 2)
    return out


def pattern_response_l1(omega: ArrayLike, beta: ArrayLike, dt: float, pattern: str, n_steps: int) -> FloatArray:
    """R_k (n_steps + 1, 3, n), z-units per unit amplitude: the largest response at the samples of
    the error dynamics to an η2 (ẑ2-equation) forcing that repeats a fixed shape p(s) on every
    period with an amplitude of at most 1 per period (signs free): R_k = Σ_{m<k} |Φ^m g|,
    g = ∫₀^dt e^{A_o(dt−s)} B p(s) ds. ``pattern``: "ramp" (p = s − dt/2, per unit slope, rad/s³)
    or "hold" (p = 1, per rad/s²)."""
    w = check_omega(omega)
    b_ = check_beta(beta)
    g1, gs = _period_kernels(w, b_, dt)
    if pattern == "ramp":
        g = gs - 0.5 * dt * g1
    elif pattern == "hold":
        g = g1
    else:
        raise ValueError(f"pattern must be 'ramp' or 'hold', got {pattern!r}")
    T = int(n_steps)
    out = np.zeros((T + 1, 3, w.size))
    if T:
        out[1:] = np.swapaxes(np.cumsum(np.abs(_apply_powers(_powers(w, b_, dt, T), g)), axis=0), 1, 2)
    return out


def first_period_response(omega: ArrayLike, beta: ArrayLike, dt: float, n_steps: int) -> FloatArray:
    """(n_steps + 1, 3, n): |Φ^{k−1} g_1| for k ≥ 1 — the response at the samples to an η2 forcing of
    unit size in the first period only (z-units per rad/s²)."""
    w = check_omega(omega)
    b_ = check_beta(beta)
    g1, _ = _period_kernels(w, b_, dt)
    T = int(n_steps)
    out = np.zeros((T + 1, 3, w.size))
    if T:
        out[1:] = np.swapaxes(np.abs(_apply_powers(_powers(w, b_, dt, T), g1)), 1, 2)
    return out


def initial_error_bar(omega: ArrayLike, noise: ArrayLike, v0: ArrayLike, e3: ArrayLike) -> FloatArray:
    """ε̄(0) (3, n) for the certified start ẑ(0) = [q_m0, 0, −M⁻¹G(q_m0)]: |z̃1(0)| ≤ ε (the first
    measurement's noise), |z̃2(0)| ≤ v0, |z̃3(0)| ≤ e3 (`model_bounds.initial_disturbance_error`)."""
    w = check_omega(omega)
    n = w.size
    return np.stack([_nonneg(noise, n, "noise"), _nonneg(v0, n, "v0") / w, _nonneg(e3, n, "e3") / w**2])


@dataclass(frozen=True, slots=True)
class ErrorBounds:
    """Per-joint bounds at one step: |q − ẑ1| ≤ position (rad), |q̇ − ẑ2| ≤ velocity (rad/s),
    |Δd − ẑ3| ≤ disturbance (rad/s²)."""

    position: FloatArray
    velocity: FloatArray
    disturbance: FloatArray


class CertifiedBound:
    """φ_k = base_k + win_k ∘ D_k on the control grid (module docstring).

    Parameters
    ----------
    omega, beta : observer bandwidth per joint (rad/s) and shape.
    dt : control period (s). discretization : "foh" or "zoh" (how the ESO holds q).
    eps0_bar : ε̄(0) (3, n), `initial_error_bar`.
    noise : ε (rad, per joint).
    q_hold, q_hold_first : `foh_hold_bound` (rad): the sampling term, and its value in the first
        ``early_steps`` periods (a larger acceleration may be allowed there, see the filter); like the
        rate, q_hold holds for forcing older than the window, and within the window a local value
        (`hold_window_gain`, per rad) may replace it.
    early_steps : number of periods that use q_hold_first (≥ 1).
    w_slope : S (rad/s³): bound on |d/dt M⁻¹u| over a period (the zero-mean ramp left by the
        midpoint input); w_rem : bound (rad/s²) on the remainder of the held input (curvature ·dt²
        plus the measurement noise's effect on M⁻¹u); w_first : bound (rad/s²) on the held input's
        error in the very first period (no previous M⁻¹ to extrapolate from).
    rate_tail : D̄ (rad/s³), bound on |dΔd/dt| anywhere in the envelope (forcing older than the window).
    window : T_w (s), the window of the local rate bound D_k.
    n_steps : table length (steps); beyond it the limits (the transient has decayed by then).
    """

    def __init__(self, omega: ArrayLike, beta: ArrayLike, dt: float, discretization: str, eps0_bar: ArrayLike, *,
                 noise: ArrayLike = 0.0, q_hold: ArrayLike = 0.0, q_hold_first: ArrayLike | None = None,
                 early_steps: int = 1, w_slope: ArrayLike = 0.0, w_rem: ArrayLike = 0.0,
                 w_first: ArrayLike = 0.0, rate_tail: ArrayLike = 0.0, window: float = 0.05,
                 n_steps: int = 10000) -> None:
        self.omega = w = check_omega(omega)
        self.beta = check_beta(beta)
        n = self.n = w.size
        self.dt = float(dt)
        if not (self.dt > 0 and np.isfinite(self.dt)):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        if discretization not in ("foh", "zoh"):
            raise ValueError(f"the certified bound covers discretization 'foh' or 'zoh', got {discretization!r}")
        self.discretization = discretization
        e0 = np.asarray(eps0_bar, float)
        if e0.shape != (3, n) or np.any(e0 < 0) or not np.all(np.isfinite(e0)):
            raise ValueError(f"eps0_bar must be a finite non-negative (3, {n}) array")
        self.eps0_bar = e0.copy()
        self.noise = _nonneg(noise, n, "noise")
        self.q_hold = _nonneg(q_hold, n, "q_hold")
        self.q_hold_first = self.q_hold.copy() if q_hold_first is None else _nonneg(q_hold_first, n, "q_hold_first")
        self.early_steps = max(1, int(early_steps))
        self.w_slope = _nonneg(w_slope, n, "w_slope")
        self.w_rem = _nonneg(w_rem, n, "w_rem")
        self.w_first = _nonneg(w_first, n, "w_first")
        self.rate_tail = _nonneg(rate_tail, n, "rate_tail")
        self.window = float(window)
        if not (self.window > 0):
            raise ValueError(f"window must be > 0 (s), got {window!r}")
        T = self.n_steps = max(2, int(n_steps))
        ex = _ExpBeta(self.beta)
        scale = _eps_scale(w)  # z = scale ∘ ε
        t = np.arange(T + 1) * self.dt
        tau = t[:, None] * w[None, :]  # (T+1, n)
        E = ex.mat(tau)  # (T+1, n, 3, 3)
        base = np.einsum("tjrc,cj->trj", np.abs(E), self.eps0_bar)  # transient, ε-units

        def K(b: FloatArray, tt: FloatArray) -> FloatArray:
            """∫₀^τ |[e^{βσ}b]| dσ at τ = tt (T+1, n) → (T+1, 3, n)."""
            ai = _AbsIntegral(ex, b)
            return np.swapaxes(ai(np.maximum(tt, 0.0)), 1, 2), ai.limit

        # dΔd/dt: window (per unit D) and tail (D̄)
        tw = self.window * w
        Kw, _ = K(ETA, np.minimum(tau, tw[None, :]))
        Kt, lim_eta = K(ETA, tau)
        Kw_inf, _ = K(ETA, np.broadcast_to(tw, (1, n)))
        win = Kw / w**3
        base += np.maximum(Kt - Kw, 0.0) * (self.rate_tail / w**3)
        # sampling (foh extrapolation): F = ω q_hold on β̄; the first periods with q_hold_first
        bb = np.array(self.beta)
        Kb, lim_b = K(bb, tau)
        te = self.early_steps * self.dt * w
        Kb_old, _ = K(bb, tau - te[None, :])
        Kbw, _ = K(bb, np.minimum(tau, tw[None, :]))
        Kbw_inf, _ = K(bb, np.broadcast_to(tw, (1, n)))
        # the box's q_hold for forcing older than the window; the window's own value is supplied per step
        base += (Kb - Kbw) * self.q_hold + (Kb - Kb_old) * np.maximum(self.q_hold_first - self.q_hold, 0.0)
        self._hwin = Kbw
        self._hwin_inf = Kbw_inf[0]
        # held input remainder: F = w_rem/ω on η2
        K2, lim_2 = K(ETA2, tau)
        base += K2 * (self.w_rem / w**2)
        # discrete parts (z-units → ε-units)
        disc = noise_response_l1(w, self.beta, self.dt, discretization, T) * self.noise
        disc += pattern_response_l1(w, self.beta, self.dt, "ramp", T) * self.w_slope
        disc += first_period_response(w, self.beta, self.dt, T) * self.w_first
        base += disc / scale
        self._base = base
        self._win = win
        # beyond the table: the continuous forcings' limits (τ → ∞, the window saturated), the
        # discrete sums at the table's end (their terms decay like the transient, gone by then)
        tail = (np.maximum(lim_eta[:, None] - Kw_inf[0], 0.0) * (self.rate_tail / w**3)
                + np.maximum(lim_b[:, None] - Kbw_inf[0], 0.0) * self.q_hold + lim_2[:, None] * (self.w_rem / w**2)
                + disc[-1] / scale + base[-1] * 0.0)
        self._base_inf = np.maximum(tail, base[-1])
        self._win_inf = Kw_inf[0] / w**3
        for a in (self._base, self._win, self._base_inf, self._win_inf, self._hwin, self._hwin_inf):
            a.setflags(write=False)
        self._scale = scale

    # ------------------------------------------------------------------ look-ups
    def base(self, k: int) -> FloatArray:
        """base_k (3, n), ε-units (the bound with D_k = 0)."""
        return self._base[k] if 0 <= k <= self.n_steps else self._base_inf

    def window_gain(self, k: int) -> FloatArray:
        """win_k (3, n): ε-units per rad/s³ of the local rate bound D_k."""
        return self._win[k] if 0 <= k <= self.n_steps else self._win_inf

    def hold_window_gain(self, k: int) -> FloatArray:
        """(3, n): ε-units per rad of the sampling term over the window (its box value q_hold is in
        base_k for older forcing)."""
        return self._hwin[k] if 0 <= k <= self.n_steps else self._hwin_inf

    def phi(self, k: int, rate_local: ArrayLike, hold_local: ArrayLike | None = None) -> FloatArray:
        """φ_k (3, n) in ε-units for the local rate bound D_k (rad/s³, per joint) and the local
        sampling term (rad, per joint; default the box's q_hold) over the window."""
        h = self.q_hold if hold_local is None else np.asarray(hold_local, float)
        return self.base(k) + self.window_gain(k) * np.asarray(rate_local, float) + self.hold_window_gain(k) * h

    def errors(self, k: int, rate_local: ArrayLike, hold_local: ArrayLike | None = None) -> ErrorBounds:
        """The per-joint bounds on |z̃1|, |z̃2|, |z̃3| at step k (rad, rad/s, rad/s²)."""
        z = self.phi(k, rate_local, hold_local) * self._scale
        return ErrorBounds(z[0], z[1], z[2])

    def stacked_table(self) -> FloatArray:
        """(n_steps + 2, 3, 3, n) in z-units (rad, rad/s, rad/s²): [k, 0] = base_k, [k, 1] = win_k (per
        rad/s³), [k, 2] = the hold window gain (per rad); row n_steps + 1 holds the limits beyond the
        table. The layout the compiled path reads."""
        s = self._scale
        T = self.n_steps
        out = np.empty((T + 2, 3, 3, self.n))
        out[:T + 1, 0] = self._base * s
        out[:T + 1, 1] = self._win * s
        out[:T + 1, 2] = self._hwin * s
        out[T + 1, 0] = self._base_inf * s
        out[T + 1, 1] = self._win_inf * s
        out[T + 1, 2] = self._hwin_inf * s
        return out


def prediction_bounds(err: ErrorBounds, noise: ArrayLike, rate: ArrayLike, slope: ArrayLike,
                      mass_err: ArrayLike, delay: float) -> ErrorBounds:
    """Bounds on the state at t_k + l_p predicted by `predict_over_delay` (per joint):

    with |Δd'(s) − ẑ3| ≤ γ_d + D·(s − t_k), |w(q(s)) − w_k| ≤ n_M + S·(s − t_k) for the known part
    w = M⁻¹(u_i − G) of each pending torque (``slope`` S, `model_bounds.input_change_bound` per unit
    time) and |q_m − q| ≤ ε, integrating q̈ twice over the delay l gives

        e_d = γ_d + D·l,
        e_v = γ_v + (γ_d + n_M)·l + ½(D + S)·l²,
        e_q = ε + γ_v·l + ½(γ_d + n_M)·l² + ⅙(D + S)·l³.

    With l = 0 the bounds are (ε, γ_v, γ_d) (the rows then use the measurement itself)."""
    l = float(delay)
    e = np.asarray(noise, float)
    D = np.asarray(rate, float)
    S = np.asarray(slope, float)
    nm = np.asarray(mass_err, float)
    return ErrorBounds(
        e + err.velocity * l + 0.5 * (err.disturbance + nm) * l**2 + (D + S) * l**3 / 6.0,
        err.velocity + (err.disturbance + nm) * l + 0.5 * (D + S) * l**2,
        err.disturbance + D * l,
    )


def predict_over_delay(q_m: FloatArray, v_hat: FloatArray, d_hat: FloatArray, minv: FloatArray,
                       gravity: FloatArray, u_pending: FloatArray, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(q_p, v_p, w): the configuration (rad) and velocity (rad/s) at t_k + L·dt predicted from the
    measurement q_m, the estimates ẑ2, ẑ3 (of Δd') and the L torques u_pending (L, n) that will act
    over [t_k, t_k + L·dt) (oldest first), with M⁻¹ and G held at q_k: exact double integration of
    the piecewise-constant acceleration a_i = M⁻¹(u_i − G) + ẑ3; w (L, n) = M⁻¹(u_i − G)."""
    L = u_pending.shape[0]
    if L == 0:
        return q_m.copy(), v_hat.copy(), np.zeros((0, q_m.size))
    w = (u_pending - gravity) @ minv.T
    acc = w + d_hat  # (L, n)
    l = L * dt
    # q(l) = q + v l + Σ_i a_i dt (l − (i + ½) dt)
    c = dt * (l - (np.arange(L) + 0.5) * dt)
    return q_m + v_hat * l + c @ acc, v_hat + dt * acc.sum(axis=0), w


_OMEGA_CACHE: dict[bytes, FloatArray] = {}


def derive_omega(dt: float, rate: ArrayLike, a_max: ArrayLike, noise: ArrayLike, *,
                 beta: ArrayLike = (3.0, 3.0, 1.0), velocity_weight: float = 0.0,
                 omega_max: float | None = None, omega_min: float = 10.0, grid_size: int = 48) -> FloatArray:
    """Per-joint ω (rad/s) that minimises the steady bound on |Δd − ẑ3| plus ``velocity_weight``
    (s) times the one on |q̇ − ẑ2|, for the period dt, the rate bound D (rad/s³), the acceleration
    bound ā (rad/s²) and the noise bound ε (rad):

        γ_d(ω) = c_d·D/ω + c_s·ω²·ā·dt² + c_n(ω·dt)·ω²·ε,   γ_v(ω) likewise with ω⁻², ω, ω,

    c_d, c_s the limits of this module's continuous kernels (exact, independent of ω in scaled
    time) and c_n the exact ℓ1 norm of the sampled noise response: the ESO's lag behind a changing
    Δd shrinks with ω while the sampling and noise terms grow with ω² (the observer differentiates
    q twice). Minimised over a geometric grid, capped at ``omega_max`` (default 0.5/dt)."""
    b_ = check_beta(beta)
    D, A, e = (np.asarray(x, float).reshape(-1) for x in np.broadcast_arrays(
        np.asarray(rate, float), np.asarray(a_max, float), np.asarray(noise, float)))
    key = np.concatenate([D, A, e, b_, [dt, velocity_weight, -1.0 if omega_max is None else omega_max,
                                         omega_min, grid_size]]).tobytes()
    if key in _OMEGA_CACHE:
        return _OMEGA_CACHE[key].copy()
    cap = 0.5 / float(dt) if omega_max is None else float(omega_max)
    if not (cap > omega_min > 0):
        if omega_max is None and omega_min > 0:
            raise ValueError(f"dt = {dt:g} s is too slow a control period for the certified mode: its observer "
                             f"needs ω above {omega_min:g} rad/s and below 0.5/dt = {cap:g} rad/s; state omega, or "
                             f"use margin='paper'")
        raise ValueError(f"need omega_max > omega_min > 0, got {cap}, {omega_min}")
    grid = np.geomspace(omega_min, cap, int(grid_size))
    ex = _ExpBeta(b_)
    lim_eta = _AbsIntegral(ex, ETA).limit        # ε-units per (D/ω²)·(1/ω)
    lim_b = _AbsIntegral(ex, np.array(b_)).limit  # ε-units per q_hold
    # z̃2 = ω ε2, z̃3 = ω² ε3
    cd_v, cd_d = lim_eta[1] / grid**2, lim_eta[2] / grid
    cs_v, cs_d = lim_b[1] * grid, lim_b[2] * grid**2
    T = int(np.ceil(40.0 / (grid.min() * dt)))  # the sampled response has decayed by e^-40
    N = noise_response_l1(grid, b_, dt, "foh", T)[-1]  # (3, G), z-units per rad
    hold = A * dt**2
    gd = cd_d[:, None] * D + cs_d[:, None] * hold + N[2][:, None] * e
    gv = cd_v[:, None] * D + cs_v[:, None] * hold + N[1][:, None] * e
    out = grid[np.argmin(gd + float(velocity_weight) * gv, axis=0)]
    if len(_OMEGA_CACHE) >= 64:
        _OMEGA_CACHE.clear()
    _OMEGA_CACHE[key] = out
    return out.copy()
