r"""Defaults derived from the robot, for an arm that states no limits of its own.

`ESOCBFSafetyFilter` on an env without a ``safety_spec`` (a user's own arm: ``robot_model=``,
``obstacles=``, ``torque_limits=``, ``dt=``, ``q_from_obs=``) and no `FilterConfig` must be safe
without hand tuning. The certified mode (docs/certified.md) already derives ω from dt, the model's
bounds over the joint box and the stated assumptions (`estimation.certified.derive_omega`); what
an arm of its own does not state are the joint limits its rows enforce (assumption A6). They are
derived here from the model over its joint box, the torque limits and the stated disturbance:

* **acceleration** q̈max_j (rad/s²): the acceleration the torque box gives joint j alone in every
  configuration of the box, gravity and the stated disturbance held,

      q̈max_j = min_q min_i (τ_i − |G_i(q)| − f̄_i) / |M_ij(q)|

  (`decoupled_acceleration`): q̈ = a e_j needs u = M e_j a + G + f, within the box while
  |M_ij a| ≤ τ_i − |G_i| − f̄_i for every i. A limit the actuators cannot reach would certify
  nothing; one they always reach keeps the filter's acceleration rows feasible where it brakes.
* **velocity** q̇max_j (rad/s): the speed up to which the velocity-dependent torques are no larger
  than the stated disturbance, in every configuration of the box,

      q̇max = sqrt(min_i f̄_i / max_q max_i Σ_bc |Γ_i,bc(q)|)   (the same for every joint)

  (`coriolis_speed`; Γ the Christoffel symbols of M, c_i = Σ_bc Γ_i,bc q̇_b q̇_c): the lumped
  uncertainty the observer tracks then stays on the scale of the assumption A2 it is sized for.

Both come out of sampled sups (the same sampling as `model_bounds.model_envelope`, A7), each
tightened by its safety factor (acceleration ÷ (1 + factor), the Coriolis sup × (1 + factor)).
`derive_limits` returns them with a record of what each was derived from, which the wrapper puts
in the resolved `FilterConfig.derivation`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["BoxSamples", "christoffel", "sample_box", "decoupled_acceleration", "coriolis_speed", "derive_limits", "derive_limits_for",
           "derivation_lines", "resolved_config", "start_overlap"]

#: central-difference step (rad) of ∂M/∂q for the Christoffel symbols
_FD_STEP = 1e-5


class BoxSamples:
    """M(q) (N, n, n) kg·m², G(q) (N, n) N·m and Σ_bc |Γ_i,bc(q)| (N, n) kg·m² at N configurations
    of the joint box: its centre and N − 1 uniform draws (seeded)."""

    def __init__(self, Q: np.ndarray, M: np.ndarray, G: np.ndarray, gamma_sum: np.ndarray) -> None:
        self.Q, self.M, self.G, self.gamma_sum = Q, M, G, gamma_sum


def christoffel(mass: Any, q: np.ndarray, h: float = _FD_STEP) -> np.ndarray:
    """Γ_i,bc(q) = ½(∂_c M_ib + ∂_b M_ic − ∂_i M_bc) (n, n, n) kg·m², ∂M by central differences of
    ``mass``: the Coriolis and centrifugal torque is c_i(q, q̇) = Σ_bc Γ_i,bc q̇_b q̇_c."""
    n = q.size
    dM = np.empty((n, n, n))  # dM[a] = ∂M/∂q_a
    for a in range(n):
        e = np.zeros(n)
        e[a] = h
        dM[a] = (np.asarray(mass(q + e), float) - np.asarray(mass(q - e), float)) / (2.0 * h)
    return 0.5 * (np.transpose(dM, (1, 2, 0)) + np.transpose(dM, (1, 0, 2)) - dM)


def sample_box(model: Any, q_min: np.ndarray, q_max: np.ndarray, n_samples: int = 192, seed: int = 0) -> BoxSamples:
    """The model's M, G and Coriolis sums at the box's centre and ``n_samples`` uniform draws."""
    lo, hi = np.asarray(q_min, float), np.asarray(q_max, float)
    rng = np.random.default_rng(seed)
    pad = 2.0 * _FD_STEP
    Q = np.vstack([0.5 * (lo + hi), rng.uniform(lo + pad, hi - pad, size=(int(n_samples), lo.size))])
    M = np.array([np.asarray(model.mass_matrix(q), float) for q in Q])
    G = np.array([np.asarray(model.gravity(q), float) for q in Q])
    C = np.array([np.abs(christoffel(model.mass_matrix, q)).sum(axis=(1, 2)) for q in Q])
    return BoxSamples(Q, M, G, C)


def decoupled_acceleration(M: np.ndarray, G: np.ndarray, tau: np.ndarray, f_bar: np.ndarray) -> np.ndarray:
    """min over the samples of min_i (τ_i − |G_i| − f̄_i)/|M_ij| per joint j (rad/s²): the acceleration
    the torque box gives joint j alone everywhere, gravity and the disturbance held. ValueError
    naming the joints where the torque cannot even hold the arm against gravity and the disturbance."""
    tau, f_bar = np.asarray(tau, float), np.asarray(f_bar, float)
    room = tau[None, :] - np.abs(G) - f_bar[None, :]  # (N, i)
    worst = room.min(axis=0)
    bad = np.flatnonzero(worst <= 0.0)
    if bad.size:
        raise ValueError(
            f"torque_limits / FilterConfig.disturbance_bound: on joints {bad.tolist()} the torque limits "
            f"{tau[bad].tolist()} N·m do not exceed gravity plus the stated disturbance somewhere in the joint box "
            f"(least room {np.round(worst[bad], 3).tolist()} N·m): the arm cannot be held there")
    absM = np.abs(M)  # (N, i, j)
    with np.errstate(divide="ignore"):
        ratio = np.where(absM > 1e-12, room[:, :, None] / np.maximum(absM, 1e-300), np.inf)
    return ratio.min(axis=(0, 1))


def coriolis_speed(gamma_sum: np.ndarray, f_bar: np.ndarray) -> float:
    """sqrt(min_i f̄_i / max over samples and i of Σ_bc |Γ_i,bc|) (rad/s): below this joint speed
    (every joint), |c_i(q, q̇)| ≤ f̄_i everywhere in the box; +inf when the model has no Coriolis terms."""
    top = float(np.max(gamma_sum))
    f_min = float(np.min(f_bar))
    if top <= 0.0:
        return float("inf")
    return float(np.sqrt(f_min / top))


def derive_limits(model: Any, box: tuple[np.ndarray, np.ndarray], tau: np.ndarray, f_bar: np.ndarray, *,
                  n_samples: int = 192, safety_factor: float = 0.25, need_accel: bool = True,
                  need_velocity: bool = True) -> tuple[np.ndarray | None, np.ndarray | None, dict[str, str]]:
    """(q̈max (n,) rad/s² or None, q̇max (n,) rad/s or None, record): the limits not stated, derived as
    the module docstring says, and for each a line saying from what."""
    record: dict[str, str] = {}
    if not (need_accel or need_velocity):
        return None, None, record
    lo, hi = (np.asarray(b, float) for b in box)
    s = sample_box(model, lo, hi, n_samples)
    f = 1.0 + float(safety_factor)
    box_txt = f"the joint box [{np.round(lo, 3).tolist()}, {np.round(hi, 3).tolist()}] rad ({s.Q.shape[0]} configurations)"
    qdd = qd = None
    if need_accel:
        qdd = decoupled_acceleration(s.M, s.G, tau, f_bar) / f
        record["accel_limits"] = (
            f"{np.round(qdd, 3).tolist()} rad/s²: the acceleration the torque box {np.round(tau, 3).tolist()} N·m gives "
            f"each joint alone in every configuration of {box_txt}, gravity and the disturbance bound "
            f"{np.round(f_bar, 3).tolist()} N·m held, ÷ {f:g}")
    if need_velocity:
        v = coriolis_speed(s.gamma_sum * f, f_bar)
        if not np.isfinite(v):
            # no velocity-dependent torques: the speed at which the acceleration limit takes a joint
            # across half its range
            a = qdd if qdd is not None else decoupled_acceleration(s.M, s.G, tau, f_bar) / f
            qd = np.sqrt(a * 0.5 * (hi - lo))
            why = "the model has no Coriolis terms: the speed the acceleration limit reaches over half the joint range"
        else:
            qd = np.full(lo.size, v)
            why = (f"the speed up to which the Coriolis and centrifugal torques (sup over {box_txt}, × {f:g}) stay "
                   f"within the disturbance bound {np.round(f_bar, 3).tolist()} N·m")
        record["velocity_limits"] = f"{np.round(qd, 3).tolist()} rad/s: {why}"
    return qdd, qd, record


def derive_limits_for(model: Any, cfg: Any, tau: np.ndarray, *, need_accel: bool, need_velocity: bool
                      ) -> tuple[np.ndarray | None, np.ndarray | None, dict[str, str]]:
    """`derive_limits` for a filter of config ``cfg`` on ``model`` with torque limits ``tau`` (N·m): the
    joint box of the model (`model_bounds.model_joint_box`), the disturbance bound the certified mode
    states (`certified_step.resolve_assumptions`), the config's sampling and safety factor."""
    from esocbf_gym.estimation.model_bounds import model_joint_box
    from esocbf_gym.filter.certified_step import resolve_assumptions

    f_bar = resolve_assumptions(cfg, np.asarray(tau, float))["disturbance_bound"]
    return derive_limits(model, model_joint_box(model), np.asarray(tau, float), f_bar,
                         n_samples=cfg.envelope_samples, safety_factor=cfg.envelope_safety_factor,
                         need_accel=need_accel, need_velocity=need_velocity)


def _r(x: Any) -> list[float]:
    return [float(f"{v:.5g}") for v in np.asarray(x, float).reshape(-1)]


def derivation_lines(core: Any, cfg: Any, limits_record: dict[str, str]) -> tuple[str, ...]:
    """One line "name: value: from what" per default the certified filter ``core`` derived."""
    from esocbf_gym.filter.config import (
        DEFAULT_DISTURBANCE_CAP,
        DEFAULT_DISTURBANCE_FRACTION,
        DEFAULT_DISTURBANCE_RATE,
        DEFAULT_NOISE_BOUND,
    )

    s = getattr(core, "_cert_setup", None)
    if s is None or cfg.margin != "certified":
        return ()
    lines = []
    scaled = float(getattr(s, "disturbance_scaled", 1.0))
    tail = "" if scaled == 1.0 else (f", × {scaled:g}: the largest fraction of it the certified bound covers on "
                                     f"this arm (warned)")
    if cfg.disturbance_bound is None:
        lines.append(f"disturbance_bound: {_r(s.f_bar)} N·m: min({DEFAULT_DISTURBANCE_FRACTION:g} × the torque limits "
                     f"{_r(core.torque_limits)} N·m, {DEFAULT_DISTURBANCE_CAP:g} N·m){tail}")
    if cfg.disturbance_rate is None:
        lines.append(f"disturbance_rate: {_r(s.fdot_bar)} N·m/s: {DEFAULT_DISTURBANCE_RATE:g}/s × the disturbance "
                     f"bound (it may switch on within {1.0 / DEFAULT_DISTURBANCE_RATE:g} s){tail}")
    if cfg.noise_bound is None:
        lines.append(f"noise_bound: {_r(s.eps)} rad: the default {DEFAULT_NOISE_BOUND:g} rad (5σ of 1e-5 rad "
                     f"Gaussian position noise)")
    for name in ("accel_limits", "velocity_limits"):
        if name in limits_record:
            lines.append(f"{name}: {limits_record[name]}")
    lines.append(f"enforced joint limits: |q̇| ≤ {_r(s.v_bar)} rad/s (velocity_limit_scale × the velocity limits), "
                 f"|q̈| ≤ {_r(s.a_bar)} rad/s² (accel_limit_scale × the acceleration limits, raised where the "
                 f"uncertainty of q̈ at rest leaves less room)")
    if cfg.omega is None:
        lines.append(f"omega: {_r(s.omega)} rad/s: estimation.certified.derive_omega for dt = {s.dt:g} s, the rate of "
                     f"Δd at rest {_r(s.rate_rest)} rad/s³ (the disturbance rate through M⁻¹, median over the joint "
                     f"box), the enforced accelerations and the noise bound, |q̇ − ẑ2| weighted by k1 + k2 = "
                     f"{cfg.k1 + cfg.k2:g} s")
    return tuple(lines)


def resolved_config(core: Any, cfg: Any, limits_record: dict[str, str]) -> Any:
    """``cfg`` with its ``derivation`` record: what the filter derived and from what. The fields keep
    what was given (None stays None, so that a copy of the config derives again for its own arm)."""
    lines = derivation_lines(core, cfg, limits_record)
    return cfg.replace(derivation=lines if lines else None)


def start_overlap(model: Any, q0: np.ndarray, centers: np.ndarray, radii: np.ndarray, noise: np.ndarray
                  ) -> list[tuple[int, str]]:
    """The obstacles whose sphere holds the end-effector point p(q0), or lies within the point's
    uncertainty Σ_j |J_j(q0)| ε_j (m) from the position noise bound ε (rad): [(index, what)]."""
    p = np.asarray(model.ee_position(q0), float)
    J = np.asarray(model.ee_jacobian(q0), float)
    margin = float(np.sum(np.linalg.norm(J, axis=0) * np.asarray(noise, float)))
    out = []
    for i, (c, r) in enumerate(zip(np.asarray(centers, float), np.asarray(radii, float))):
        d = float(np.linalg.norm(p - c)) - float(r)
        if d < 0.0:
            h = float(np.sum((p - c) ** 2) - r * r)
            out.append((i, f"the end-effector point is {-d * 1e3:.4g} mm inside it (h(q0) = {h:.3g} m²)"))
        elif d < margin:
            out.append((i, f"the end-effector point is {d * 1e3:.4g} mm from its surface, within the "
                           f"{margin * 1e3:.3g} mm the position noise bound allows"))
    return out
