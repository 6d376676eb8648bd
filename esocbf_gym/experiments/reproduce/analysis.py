"""Per-run analysis (`_analyse`): safety and barrier metrics, the simulator's true lumped
uncertainty Δd, the observer errors against the paper's γ (eqs. 20, 26) and the sound bound, and
the Cartesian estimate error against the margin the filter used."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from esocbf_gym.experiments.reproduce.cases import Case

_STATUSES = ("unconstrained", "fast_path", "optimal", "relaxed_limits", "relaxed", "fallback_brake", "invalid_input", "pass",
             "hold", "reset")


def _analyse(case: Case, filt: Any, stats: Any, arrays: dict[str, np.ndarray], extra: dict[str, np.ndarray],
             spec: Any, base_env: Any) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Per-run metrics and the arrays saved to the run's npz."""
    from esocbf_gym.models.robot_model import PinocchioRobotModel

    dt = float(spec.dt)
    N = int(len(arrays.get("t", [])))
    n = int(spec.n_joints)
    model = PinocchioRobotModel.from_mjcf(spec.model_path, spec.ee_frame)
    c = spec.obstacle_centers[0]
    r = float(spec.obstacle_radii[0])
    m: dict[str, Any] = {"steps": N}
    series: dict[str, np.ndarray] = {
        "center": np.asarray(c, float), "radius": np.array(r), "dt": np.array(dt),
        "reference_p": np.asarray(base_env.reference.p, float) if hasattr(base_env, "reference") else np.zeros((0, 3)),
    }
    if N == 0:
        return m, series
    t = np.asarray(arrays["t"], float)
    q, qd = np.asarray(arrays["q_true"], float), np.asarray(arrays["qd_true"], float)
    p = np.asarray(arrays["ee_pos_true"], float)
    f = extra["f_dis"]
    dist = np.linalg.norm(p - c, axis=1) - r
    series.update(t=t, q_true=q, qd_true=qd, ee_pos_true=p, h_true=np.asarray(arrays["h_true"], float),
                  u_applied=np.asarray(arrays["u_applied"], float), f_dis=f, p_ref=extra["p_ref"],
                  dist=dist, active=extra["active"], intervened=extra["intervened"])

    # True lumped uncertainty at the state after step i: Δd = M⁻¹(−C q̇ − G − f_dis(t_i+1)).
    import pinocchio as pin

    pm = model.pinocchio_model
    pdata = pm.createData()
    f_next = np.vstack([f[1:], f[-1:]])
    dd = np.empty((N, n))
    for k in range(N):
        nle = pin.nonLinearEffects(pm, pdata, q[k], qd[k])
        dd[k] = model.solve_mass(q[k], -(np.asarray(nle) + f_next[k]))
    series["dd_true"] = dd
    if N > 1:
        rate = np.abs(np.diff(dd, axis=0)) / dt
        kmax = int(np.argmax(rate.max(axis=1)))
        m["dd_rate_max"] = float(rate.max())
        m["dd_rate_max_t"] = float(t[kmax])
        m["dd_rate_max_joint"] = int(np.argmax(rate[kmax])) + 1
        m["dd_rate_max_per_joint"] = rate.max(axis=0)
        m["dd_rate_max_after_1s"] = float(rate[t[1:] > 1.0].max()) if np.any(t[1:] > 1.0) else float("nan")
    m["dd_abs_max"] = float(np.abs(dd).max())

    kmin = int(np.argmin(dist))
    m["t_min_distance"] = float(t[kmin])
    cost = np.asarray(arrays["cost"], float)
    m["first_violation_t"] = float(t[np.argmax(cost > 0)]) if np.any(cost > 0) else None
    st = [str(s) for s in arrays.get("qp_status", [])]
    m["status_counts"] = {s: int(sum(1 for x in st if x == s)) for s in _STATUSES if any(x == s for x in st)}
    m["relaxed_steps"] = m["status_counts"].get("relaxed", 0)
    m["brake_steps"] = m["status_counts"].get("fallback_brake", 0) + m["status_counts"].get("invalid_input", 0)
    m["max_u_arm"] = float(max(stats.max_abs_u[:4])) if stats.max_abs_u else float("nan")
    m["max_u_wrist"] = float(max(stats.max_abs_u[4:])) if stats.max_abs_u else float("nan")
    if "qp_status" in arrays:
        series["status"] = np.array([_STATUSES.index(s) if s in _STATUSES else -1 for s in st], np.int8)
    if "z_hat" not in arrays:
        return m, series

    z = np.asarray(arrays["z_hat"], float)
    hh = np.asarray(arrays["h_hat"], float)[:, 0]
    psi = np.asarray(arrays["psi1"], float)[:, 0]
    gamma = np.asarray(arrays["gamma"], float)
    series.update(z_hat=z, h_hat=hh, psi1=psi, margin=gamma, u_nom=np.asarray(arrays["u_nom"], float),
                  u_safe=np.asarray(arrays["u_safe"], float))
    act = extra["active"]
    m["release_t"] = float(t[np.argmax(act)]) if np.any(act) else None
    m["min_h_hat_active"] = float(np.nanmin(hh[act])) if np.any(act) else None
    m["min_psi1_active"] = float(np.nanmin(psi[act])) if np.any(act) else None
    m["neg_h_hat_active"] = int(np.sum(hh[act] < 0)) if np.any(act) else 0
    m["neg_psi1_active"] = int(np.sum(psi[act] < 0)) if np.any(act) else 0
    m["margin_at_min_distance"] = float(gamma[kmin])
    iv = extra["intervened"] & act
    m["first_intervention_t"] = float(t[np.argmax(iv)]) if np.any(iv) else None
    m["margin_at_first_intervention"] = float(gamma[np.argmax(iv)]) if np.any(iv) else None
    if case.controller != "eso_cbf" or filt is None:
        return m, series

    # ---------------- observer errors and bounds (ESO-CBF only)
    from esocbf_gym.estimation.bounds import (BoundMonitor, PaperBound, PredictiveBound, SoundBound, m_delta_bar,
                                   sampling_hold_bound)

    cfg = filt.config
    L = int(round((cfg.delay or 0.0) / dt))
    M = N - L
    if M <= 0:
        return m, series
    err = np.stack([q[L:] - z[:M, 0], qd[L:] - z[:M, 1], dd[L:] - z[:M, 2]], axis=1)  # (M, 3, n)
    series["err"] = err.astype(np.float32)
    series["lag_steps"] = np.array(L)
    te = t[:M]
    for row, key in enumerate(("q", "qd", "dd")):
        a = np.abs(err[:, row])
        m[f"err_{key}_peak"] = float(a.max())
        m[f"err_{key}_max_after_3s"] = float(a[te >= 3.0].max()) if np.any(te >= 3.0) else None
        m[f"err_{key}_max_1_3s"] = float(a[(te >= 1.0) & (te < 3.0)].max()) if np.any((te >= 1.0) & (te < 3.0)) else None
    # convergence of the paper's component (Fig. 4(d)/6(d)) during the rest before the reference
    # moves: the last time |error| is above 5 % of its peak
    j = case.error_component - 1
    t_rest = float(case.env_kwargs.get("reference_start", 3.0))
    rest = te < t_rest
    ec = np.abs(err[rest, 2, j])
    above = np.flatnonzero(ec > 0.05 * ec.max()) if ec.size else np.array([], int)
    m["err_dd_comp_t_conv"] = float(te[rest][above[-1]]) if above.size else 0.0
    w = (te >= 2.0) & (te < 3.0)
    m["err_dd_comp_std_2_3s"] = float(np.std(err[w, 2, j])) if np.any(w) else None
    # step-to-step fluctuation (insensitive to slow transients): std of the first difference / √2
    m["err_dd_comp_jitter_2_3s"] = float(np.std(np.diff(err[w, 2, j])) / math.sqrt(2)) if np.sum(w) > 2 else None
    m["err_dd_comp_rms_after_3s"] = float(np.sqrt(np.mean(err[te >= 3.0, 2, j] ** 2))) if np.any(te >= 3.0) else None

    omega = filt.omega
    eps0 = filt.observer.initial_error_bound(cfg.delta)
    T = N + 1
    if cfg.delay and cfg.delay > 0:
        paper_bound = PredictiveBound(omega, cfg.beta, cfg.delta, cfg.delay,
                                      m_delta=m_delta_bar(cfg.mu1, cfg.mu2, filt.torque_limits), eps0=eps0)
    else:
        paper_bound = PaperBound(omega, cfg.beta, cfg.delta, eps0=eps0)
    tables = {"paper": paper_bound.tabulate(dt, T)}
    dd_sound = cfg.delta_d if cfg.margin == "sound" else case.delta_d
    if (L == 0 and dd_sound is not None and cfg.discretization in ("foh", "zoh")):
        q_hold = sampling_hold_bound(cfg.discretization, dt, qdot_max=spec.qd_max, qddot_max=spec.qdd_max)
        sb = SoundBound(omega, cfg.beta, cfg.delta, dd_sound, eps0_bar=eps0, q_hold=q_hold)
        tables["sound"] = sb.tabulate(dt, T)
        m["sound_delta_d"] = float(dd_sound)
        m["sound_position_inf"] = sb.position_inf
    mon = BoundMonitor(tables, horizon=N + 1, lag_steps=L)
    for k in range(N):
        mon.record(q[k], qd[k], z[k], k=k + 1)
    frac = mon.fraction_within()
    arr = mon.arrays()
    series["paper_gamma"] = arr["paper.gamma"].astype(np.float32)
    series["state_err_norm"] = arr["err"].astype(np.float32)
    m["paper_within_gamma"] = frac["paper"]["gamma"]
    out_idx = np.flatnonzero(arr["err"] > arr["paper.gamma"])
    m["paper_first_exceed_t"] = float(arr["k"][out_idx[0]] * dt) if out_idx.size else None
    m["paper_max_ratio"] = frac["paper"]["max_ratio_gamma"]
    m["paper_within_gamma_after_release"] = None
    if m.get("release_t") is not None:
        kk = arr["k"] * dt >= m["release_t"]
        if np.any(kk):
            m["paper_within_gamma_after_release"] = float(np.mean(arr["err"][kk] <= arr["paper.gamma"][kk]))
    if "sound" in tables:
        ws = mon.within("sound")
        m["sound_within_position"] = float(np.mean(ws["position"]))
        m["sound_max_ratio_position"] = frac["sound"]["max_ratio_position"]
        series["sound_position"] = arr["sound.pos"].astype(np.float32)
        series["pos_err"] = arr["pos_err"].astype(np.float32)
        # the same bound in metres: ‖p(q) − p(ẑ1)‖ ≤ Σ_k ρ_k |q_k − ẑ1,k| (margins.joint_lipschitz)
        from esocbf_gym.safety.margins import model_lipschitz

        rho = model_lipschitz(model)
        cart_bound = arr["sound.pos"] @ rho
        series["sound_cart_bound"] = cart_bound.astype(np.float32)
        m["sound_cart_bound_peak"] = float(cart_bound.max())
        m["sound_cart_bound_inf"] = float(sb.position_inf @ rho)

    # Cartesian estimate error vs the margin the filter used (metres).
    pz = np.array([model.ee_position(z[k, 0]) for k in range(M)])
    cart = np.linalg.norm(p[L:] - pz, axis=1)
    series["cart_err"] = cart.astype(np.float32)
    m["cart_within_margin"] = float(np.mean(cart <= gamma[:M]))
    m["cart_err_at_min_distance"] = float(cart[min(kmin, M - 1)])
    near = (dist[:M] < 0.02) & act[:M]
    m["cart_err_max_near_obstacle"] = float(cart[near].max()) if np.any(near) else None
    m["cart_err_max_after_release"] = None
    m["cart_excess_max"] = float(np.max(cart - gamma[:M]))
    if m.get("release_t") is not None:
        kk = te >= m["release_t"]
        if np.any(kk):
            m["cart_err_max_after_release"] = float(cart[kk].max())
            m["cart_within_margin_after_release"] = float(np.mean(cart[kk] <= gamma[:M][kk]))
    return m, series
