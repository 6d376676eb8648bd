"""The compiled per-step path of `ESOCBFSafetyFilter` (``kernels=True``, the default when numba
is installed and the configuration allows it).

Same arithmetic as the filter's Python path, in three compiled calls per step
(`esocbf_gym._kernels`): ``pre_kernel`` (innovation, margin at step k, model terms at (ẑ1, a),
barrier + joint-limit rows, braking torque, start-phase tests), ``qp_step`` (box projection,
exact one-row sweep, exact dual active set; anything it cannot certify goes to the filter's own
`SafetyQP`, i.e. PIQP / relaxation / brake), and ``obs_step`` (ESO / predictive-ESO period with
M(q_k)⁻¹u from a second mass matrix at the measurement, or from the factor at ẑ1 with
``mass_matrix_at="estimate"``). The buffers are views of one arena, so `info` and the start
phase read exactly what the kernels wrote.

Used when: numba imports, the robot model is a `PinocchioRobotModel` of a serial revolute chain
(the model terms are then evaluated from Pinocchio's parameters by `_kernels.SerialChain`,
checked against Pinocchio to ~1e-14 in tests/test_batched.py), the margin mode is "paper" or
"none" (the sound mode's robust rows live in robust.py and stay on the Python path), and the
observer is the project's ESO / PredictiveESO.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from esocbf_gym.robot_model import ModelTerms

_STATUS = {0: "unconstrained", 1: "fast_path", 2: "optimal"}


def unavailable_reason(filt: Any) -> str | None:
    """Why the compiled path cannot serve this filter (None: it can)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return "numba is not installed"
    from esocbf_gym.observer import ESO
    from esocbf_gym.robot_model import PinocchioRobotModel

    if not isinstance(filt.model, PinocchioRobotModel):
        return "the robot model is not a PinocchioRobotModel"
    if filt.config.margin not in ("paper", "none"):
        return f"margin={filt.config.margin!r} uses the Python rows (robust.py)"
    if type(filt.observer).__name__ not in ("ESO", "PredictiveESO") or not isinstance(filt.observer, ESO):
        return "custom observer"
    return None


class FastStep:
    """Compiled per-step path bound to one filter (built by the filter's constructor)."""

    def __init__(self, filt: Any) -> None:
        from esocbf_gym import _kernels as kn

        self.kn = kn
        model = filt.model
        self.chain = kn.SerialChain(model.pinocchio_model, model._fid)
        n, K = filt.n, len(filt.radii)
        R = filt._A.shape[0] if filt._accel_rows else K
        self.n, self.K, self.R = n, K, R
        shapes = kn.arena_shapes(n, K, R)
        self.off = kn.offsets(shapes, kn.ARENA_FIELDS)
        self.X = np.zeros(int(self.off[-1]))
        self.V = kn.views(self.X, shapes, kn.ARENA_FIELDS, self.off)
        cshapes = kn.const_shapes(n)
        self.coff = kn.offsets(cshapes, kn.CONST_FIELDS)
        self.offs = np.concatenate((self.off, self.coff))
        self.Cst = np.zeros(int(self.coff[-1]))
        C = kn.views(self.Cst, cshapes, kn.CONST_FIELDS, self.coff)
        cfg = filt.config
        C["ca"][:] = filt._beta1_omega
        C["cd"][:] = filt._beta2_omega2
        C["lb"][:] = -filt.torque_limits
        C["ub"][:] = filt.torque_limits
        C["span"][:] = filt.qp._span
        use_q = 1.0 if filt._accel_rows else 0.0
        use_v = 0.0
        if filt._accel_rows:
            C["qlim"][0] = filt._qdd_lim
            if filt._qd_lim is not None:
                C["qlim"][1] = filt._qd_lim
                use_v = 1.0
        C["scal"][:] = (cfg.k1, cfg.k2, cfg.brake_gain, filt.qp.feas_tol, 1.0 if cfg.fast_path else 0.0,
                        filt.qp.fast_path_max_rows, cfg.velocity_limit_gain, use_q, use_v)
        V = self.V
        self.terms = ModelTerms(M=V["M"], M_chol=(V["L"], True), Minv=V["Minv"], JMinv=V["JMinv"], G=V["G"],
                                p=V["p"], J=V["J"], Jdot_v=V["Jdv"])
        self.A, self.b = V["A"], V["b"]
        self.h, self.psi1 = V["h"], V["psi1"]
        self.mode = 2 if cfg.mass_matrix_at == "estimate" else 0
        self.mtab = np.zeros((1, 3 + n))
        self.nohist = np.zeros((0, n))
        obs = filt.observer
        self.peso = getattr(obs, "delay_steps", 0) > 0
        self.lo, self.hi = C["lb"], C["ub"]
        self.P = self.chain.params
        self.obs = obs
        self.qp = filt.qp
        self.report_timing = cfg.report_timing
        self.start_hold = cfg.start == "hold"
        # the spec's q_from_obs is obs[..., joint_position_slice]: read the slice directly
        spec = getattr(filt.env.unwrapped, "safety_spec", None)
        qf = filt._q_from_obs
        self.q_slice = spec.joint_position_slice if (spec is not None and getattr(qf, "__func__", None)
                                                     is type(spec).q_from_obs) else None

    def reset(self, filt: Any) -> None:
        """Per-episode data: the margin table as one (T, 3 + n) array."""
        t = filt._margins
        T = t.m.shape[0]
        tab = np.zeros((T, 3 + self.n))
        tab[:, 0], tab[:, 1], tab[:, 2] = t.m, t.m_dot, t.m_ddot
        tab[:, 3:] = t.vel_bound
        self.mtab = tab
        np.copyto(self.V["cen"], filt.centers)
        np.copyto(self.V["rad"], filt.radii)

    def warmup(self) -> None:
        """Compile (or load from the cache) every kernel once."""
        self.V["rad"][:] = 1.0
        self.kn.pre_kernel(self.P, self.X, self.Cst, self.offs, self.obs._buf.copy(), self.nohist, 0, self.mtab, 0)
        self.kn.qp_step(self.X, self.Cst, self.offs, self.n)
        buf = self.obs._buf.copy()
        self.kn.obs_step(self.obs._F, buf, self.X, self.offs, self.P, self.nohist, 0, 0)
        self.X[:] = 0.0

    # ------------------------------------------------------------------ the step
    def step(self, filt: Any, action: Any):
        n = self.n
        # cheap acceptance of the usual action (float64 (n,), finite: a·a is finite), else the
        # filter's full check with its error messages
        if type(action) is np.ndarray and action.dtype == np.float64 and action.shape == (n,) \
                and math.isfinite(action.dot(action)):
            u_nom = action
        else:
            u_nom = filt._check_action(action)
            if u_nom is None:
                return None  # invalid action: the Python path handles the policy
        kn, V, obs = self.kn, self.V, self.obs
        np.copyto(V["q"], filt._q_k)
        np.copyto(V["u_nom"], u_nom)
        if self.peso:
            hist, ptr = obs._hist, obs._ptr
        else:
            hist, ptr = self.nohist, 0
        k = filt._k
        flags = kn.pre_kernel(self.P, self.X, self.Cst, self.offs, obs._buf, hist, ptr, self.mtab, k)
        if flags & 4:
            return None  # M(ẑ1) not positive definite: the Python path reports it
        if filt._phase == "start":
            ready = k >= filt._k_peak and (flags & 3) == 3
            if ready:
                filt._phase = "active"
            elif k * filt.dt >= filt.config.max_hold_time:
                filt._phase = "active"
                filt._hold_expired = True
        u = V["u"]
        t0 = time.perf_counter()
        if filt._phase == "start":
            if self.start_hold:
                np.copyto(u, filt._hold(self.terms, filt._q_k, obs.z_hat[1]))
                status = "hold"
            else:
                np.minimum(u_nom, self.hi, out=u)
                np.maximum(u, self.lo, out=u)
                status = "pass"
        else:
            st = kn.qp_step(self.X, self.Cst, self.offs, n)
            if st == 9:
                res = self.qp.solve(u_nom, self.A, self.b, brake=V["brake"])
                np.copyto(u, res.u)
                status = res.status
            else:
                status = _STATUS[st]
        solve_time = time.perf_counter() - t0
        u_out = u.copy()
        out = filt.env.step(u_out)
        o, reward, terminated, truncated, info = out
        q_next = self._q(filt, o)
        p = kn.obs_step(obs._F, obs._buf, self.X, self.offs, self.P, hist, ptr, self.mode)
        if p < 0:
            raise np.linalg.LinAlgError("M(q) is not positive definite at the measurement")
        if self.peso:
            obs._ptr = int(p)
            np.copyto(obs._zp, V["meas"])
        obs.k += 1
        filt._q_k = q_next
        filt._k = k + 1
        info["safety_filter"] = {
            "u_nom": V["u_nom"].copy(),
            "u_safe": u_out.copy(),
            "intervened": bool(V["mvals"][3] > 1e-9),
            "h_hat": self.h.copy(),
            "psi1": self.psi1.copy(),
            "gamma": float(V["mvals"][0]),
            "qp_status": status,
            "solve_time_s": float(solve_time) if self.report_timing else 0.0,
            "z_hat": obs._z.copy(),
            "phase": filt._phase,
            "hold_expired": filt._hold_expired,
            "t": filt._k * filt.dt,
        }
        return filt._observation(o), reward, terminated, truncated, info

    def _q(self, filt: Any, obs: Any) -> np.ndarray:
        """filt._extract_q with a cheap test for the usual case (a finite float64 vector)."""
        if self.q_slice is not None and type(obs) is np.ndarray and obs.dtype == np.float64 and obs.ndim == 1:
            q = obs[self.q_slice]
            if q.shape == (self.n,) and math.isfinite(q.dot(q)):
                return q
        return filt._extract_q(obs)


def finite_vector(x: Any, n: int) -> np.ndarray | None:
    """x as an (n,) float64 array if it is one and finite (cheap test), else None."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,):
        if math.isfinite(float(x.dot(x))):
            return x
    return None


def bench_parts(fs: FastStep, filt: Any) -> dict[str, Any]:
    """esocbf_gym.bench: the compiled path's parts, each one call as the step makes it."""
    kn, V, X, off = fs.kn, fs.V, fs.X, fs.off
    obs = fs.obs
    n = fs.n
    st: dict[str, Any] = {}
    scratch = obs._buf.copy()
    nxt = np.zeros(3 * n)
    hist = fs.nohist if not fs.peso else obs._hist.copy()
    mv = np.zeros(3)
    C = kn.views(fs.Cst, kn.const_shapes(n), kn.CONST_FIELDS, fs.coff)
    qlim = np.zeros((3, n))
    if C["scal"][7] > 0:
        qlim[:2] = C["qlim"]
        qlim[2, 0], qlim[2, 1] = C["scal"][6], C["scal"][8]
    else:
        qlim = qlim[:0]
    zero = np.zeros(n)

    def load(r: dict[str, Any]) -> None:
        obs.set_state(r["z"])
        np.copyto(obs._qprev, r["qprev"])
        filt._k = r["k"]
        st.update(r)
        np.copyto(V["q"], r["q"])
        np.copyto(V["u_nom"], r["u_nom"])
        kn.pre_kernel(fs.P, X, fs.Cst, fs.offs, obs._buf, hist, 0, fs.mtab, r["k"])
        np.copyto(V["u"], r["u"])
        st["A"], st["b"] = V["A"].copy(), V["b"].copy()

    def observer_measured() -> None:
        kn.obs_step(obs._F, scratch, X, fs.offs, fs.P, hist, 0, 0)

    def observer_estimate() -> None:
        kn.obs_step(obs._F, scratch, X, fs.offs, fs.P, hist, 0, 2)

    def bound() -> None:
        kn.margin_at(fs.mtab, st["k"], mv)

    def model() -> None:
        kn.chain_terms(fs.P, obs._buf[:n], V["a"], V["M"], V["L"], V["Minv"], V["JMinv"], V["G"], V["p"], V["J"],
                       V["Jdv"], V["W"])

    def rows() -> None:
        m = V["mvals"]
        kn.rows_kernel(V["p"], V["J"], V["JMinv"], V["Jdv"], V["Minv"], V["a"], V["drift"], V["cen"],
                       V["rad"], m[0], m[1], m[2], C["scal"][0], C["scal"][1], C["rob_w"], zero, V["A"], V["b"],
                       V["h"], V["hd"], V["psi1"], V["l2"], V["e"], V["reff"], qlim, obs._buf[n:2 * n])

    def pre() -> None:
        kn.pre_kernel(fs.P, X, fs.Cst, fs.offs, obs._buf, hist, 0, fs.mtab, st["k"])

    def qp() -> None:
        s = kn.qp_step(X, fs.Cst, fs.offs, n)
        if s == 9:
            fs.qp.solve(V["u_nom"], fs.A, fs.b, brake=V["brake"])

    return {
        "order": ["observer_measured", "observer_estimate", "bound", "model", "rows", "pre", "qp"],
        "labels": {
            "observer_measured": "observer update, M⁻¹u at measured q (2nd mass matrix)",
            "observer_estimate": "observer update, M⁻¹u from the factor at ẑ1",
            "bound": "bound (margin look-up)",
            "model": "robot model terms (M, chol, M⁻¹, JM⁻¹, G, p, J, J̇v)",
            "rows": "barrier + joint-limit rows",
            "pre": "fused call: innovation + margin + model + rows + brake",
            "qp": "QP solve",
        },
        "load": load, "observer_measured": observer_measured, "observer_estimate": observer_estimate,
        "bound": bound, "model": model, "rows": rows, "pre": pre, "qp": qp,
    }
