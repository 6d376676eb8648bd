r"""The certified mode's compiled step: `filter.certified_step.CertifiedStep.step` as two compiled
calls around the compiled QP (`filter._certified_kernels.cert_pre`, `safety._qp_kernels.qp_kernel`,
`filter._certified_kernels.cert_post`), on buffers allocated once per filter. Per episode the
Python `CertifiedStep.reset` fixes what the episode starts from (initial error, tables, ā) and
this class copies it into its buffers; from then on the buffers are the state (the ESO's own
working vector is one of them). Used by `SafetyFilterCore` when the model is a serial chain the
kernels know (`compiled.chain_source`) and numba imports; the Python path stays the reference
(tests/test_certified_compiled.py checks the two agree to 1e-12).
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from esocbf_gym.filter import _certified_kernels as ck
from esocbf_gym.filter.certified_step import within_robot_limits

#: the ev rows `within_robot_limits` reads, in its argument order
_EV_LIMITS = tuple(ck.EV_FIELDS.index(f) for f in ("d_r", "v_r", "e_v", "e_q", "margin_a", "q_r"))

__all__ = ["CertifiedFastStep"]

_F64 = np.dtype(np.float64)
_QP_STATUS = ("unconstrained", "fast_path", "optimal")


class CertifiedFastStep:
    """Compiled certified step bound to one `SafetyFilterCore` (module docstring)."""

    def __init__(self, core: Any) -> None:
        from esocbf_gym.estimation._observer_kernels import compress_step_matrix
        from esocbf_gym.filter.compiled import chain_source
        from esocbf_gym.models._chain_kernels import SerialChain, work_size
        from esocbf_gym.safety import _qp_kernels as qk

        self.qk = qk
        cert = core._cert
        s = cert.s
        env = s.env
        n, K = core.n, len(core.radii)
        self.n, self.K = n, K
        self.cert = cert
        self.P = SerialChain(*chain_source(core.model)).params
        cfg = core.config
        self.cs = np.zeros(len(ck.CS_FIELDS))
        cs = dict(zip(ck.CS_FIELDS, range(len(ck.CS_FIELDS))))
        self.cs[cs["dt"]] = s.dt
        self.cs[cs["delay"]] = s.delay
        self.cs[cs["window"]] = s.window
        self.cs[cs["k1"]] = s.k1
        self.cs[cs["k2"]] = s.k2
        self.cs[cs["k_v"]] = s.k_v
        self.cs[cs["early"]] = s.early_steps
        self.cs[cs["eps_max"]] = float(np.max(s.eps))
        self.cs[cs["use_v"]] = 1.0
        self.cs[cs["L2"]] = s.geom.L2
        self.cs[cs["h_fd"]] = cert.chain_local.step if cert.chain_local is not None else 1e-5
        from esocbf_gym.filter.certified_step import ACCEL_ROOM, INFLATE_MARGIN, LOCAL_EVERY

        self.cs[cs["local_every"]] = LOCAL_EVERY
        self.cs[cs["brake_gain"]] = cfg.brake_gain
        self.cs[cs["reaction"]] = ck.REACTIONS.index(cert.reaction)
        self.cs[cs["inflate"]] = INFLATE_MARGIN
        self.cs[cs["L"]] = s.L
        self.cs[cs["H"]] = cert.H
        self.cs[cs["W"]] = s.W
        rows = {"v_bar": s.v_bar, "a_env": s.a_bar, "fdot": s.fdot_bar, "eps": s.eps, "rate_v3": env.rate_v3,
                "jerk_v3": env.jerk_v3, "qdd_robot": s.qdd_robot, "n_M": s.n_M, "f_bar": env.f_bar,
                "lb": -core.torque_limits, "ub": core.torque_limits, "rho": s.geom.rho,
                "room": ACCEL_ROOM * s.qdd_robot, "q_lo": s.q_lo, "q_hi": s.q_hi}
        self.cv = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(rows[f], float), (n,)) for f in ck.CV_FIELDS]))
        self.minv_lip = np.ascontiguousarray(env.minv_lip)
        self.lips = np.ascontiguousarray(np.stack([env.lip_rate_v1_j, env.lip_rate_va_j, env.lip_jerk_v1_j, env.lip_mdg]))
        self.lip_mdm = np.ascontiguousarray(env.lip_mdm)
        self.rho2 = np.ascontiguousarray(s.geom.rho2)
        self.rho3 = np.ascontiguousarray(s.geom.rho3)
        self.sv = np.zeros(len(ck.SV_FIELDS))
        self.ev = np.zeros((len(ck.EV_FIELDS), n))
        L, H = s.L, cert.H
        self.u_hist = np.zeros((max(L, 1), n))
        self.acc_hist = np.zeros((H, n))
        self.vel_hist = np.zeros((H, n))
        self.z3_hist = np.zeros((H, n))
        self.gd_hist = np.zeros((H, n))
        self.z3_now = np.zeros(n)
        self.loc = [np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n, n)), np.zeros((n, n))]
        self.lscr = np.zeros((5, n, n))
        self.lscr3 = np.zeros((2, n, n, n))
        self.lvec = np.zeros((3, n))
        # model terms at the measurement and at the delay's prediction
        self.mt = [np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.zeros((3, n)), np.zeros(n), np.zeros(3),
                   np.zeros((3, n)), np.zeros(3)]
        self.rt = [np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.zeros((3, n)), np.zeros(n), np.zeros(3),
                   np.zeros((3, n)), np.zeros(3)]
        self.W = np.zeros(work_size(n))
        self.centers = np.ascontiguousarray(core.centers, float)
        self.radii = np.ascontiguousarray(core.radii, float)
        self.A = core._A
        self.b = core._b
        R = self.A.shape[0]
        self.brake = np.zeros(n)
        self.h, self.hd, self.psi1, self.smargin = (np.zeros(K) for _ in range(4))
        # whole-arm pairs (safety.pair_rows): cert_pre sees no obstacle (K = 0) and writes the joint-limit
        # rows at A[:2n]; the pair kernel then writes every pair's two rows at A[2n:]
        self.pairs = pb = core.pair_barrier
        if pb is not None:
            from esocbf_gym.models._point_kernels import point_buffers
            from esocbf_gym.safety._pair_row_kernels import certified_pair_rows_kernel

            self._pair_kernel = certified_pair_rows_kernel
            S, N = pb.r_s.size, pb.n_pairs
            self.pt = point_buffers(S, n)
            self.pt_joints = np.ascontiguousarray(pb.points.joints, np.int64)
            self.pt_offs = np.ascontiguousarray(pb.points.joint_offsets, float)
            self.pdiag = np.zeros((4, N))
            self.h, self.hd, self.psi1, self.smargin = self.pdiag
            self.psc = np.zeros((S, 8 + 3 * n))
            self.pJM = np.zeros((S, 3, n))
            self.pres = np.zeros(6)
            self.prho = np.ascontiguousarray(pb.geom.rho)
            self.pL2 = np.ascontiguousarray(pb.geom.L2)
            self.pA, self.pb_ = self.A[2 * n:], self.b[2 * n:]
            self.t0 = core._time_origin
            self.piv = np.array([ck.EV_FIELDS.index(f) for f in ("q_r", "v_r", "d_r", "e_q", "e_v", "e_d", "jerk", "n_M",
                                                                  "lo", "hi")], dtype=np.int64)
            self.pcs = np.array([s.dt, s.k1, s.k2, 1.0 if pb.prune else 0.0])
        self.tmp = np.zeros(8 * n + 4 * n + 16)
        self.p_arow = self.tmp[6 * n:7 * n]  # min(a_cert, a_env): what cert_pre passes to the point rows
        # the QP's buffers (the kernel's own layout)
        self.qp = core.qp
        self.span = np.ascontiguousarray(core.qp._span, float)
        self.u = np.zeros(n)
        self.resid = np.zeros(R)
        self.C = np.zeros((R + 2 * n, n))
        self.d = np.zeros(R + 2 * n)
        self.qpw = np.zeros(qk.qp_work_size(n, R))
        self.lb = np.ascontiguousarray(-core.torque_limits, float)
        self.ub = np.ascontiguousarray(core.torque_limits, float)
        self.feas_tol = float(core.qp.feas_tol)
        self.use_fast = bool(cfg.fast_path)
        self.max_fast = int(core.qp.fast_path_max_rows)
        # the observer: its working vector becomes ours, the one-period matrix in per-joint form
        obs = core.observer
        self.zbuf = np.zeros(6 * n)
        obs.use_buffer(self.zbuf)
        self.obs = obs
        self.F = compress_step_matrix(obs._F, n)
        self.nxt = np.zeros(3 * n)
        self.meas = np.zeros(n)
        self.minv_prev = np.zeros((n, n))
        self.w = np.zeros(n)
        self.applied = np.zeros(n)
        self.nohist = np.zeros((0, n))
        self.tab = np.zeros((2, 3, 3, n))
        self.report_timing = cfg.report_timing
        self.dt = core.dt
        self.st = core._st
        self.warned = False

    # ------------------------------------------------------------------ episode
    def reset(self, core: Any) -> None:
        """Copy the episode's start (computed by the Python CertifiedStep.reset just before) into
        the buffers."""
        c = self.cert
        s = c.s
        np.copyto(self.centers, core.centers)  # the obstacles may have moved (same count)
        np.copyto(self.radii, core.radii)
        self.tab = np.ascontiguousarray(c.bound.stacked_table())
        self.cs[ck.CS_FIELDS.index("n_tab")] = c.bound.n_steps
        ev = self.ev
        ev[:] = 0.0
        ev[ck.EV_FIELDS.index("a_ep")] = c.a_bar
        ev[ck.EV_FIELDS.index("a_first")] = c.a_first
        ev[ck.EV_FIELDS.index("g_prev")] = c.g_prev
        ev[ck.EV_FIELDS.index("err_v")] = c.err_prev.velocity
        ev[ck.EV_FIELDS.index("minvg")] = c.minvg
        ev[ck.EV_FIELDS.index("loc_q")] = c.loc_q
        ev[ck.EV_FIELDS.index("gd")] = c.last["gamma_d"]
        ev[ck.EV_FIELDS.index("D")] = c.last["rate"]
        np.copyto(self.minv_prev, c.minv_prev)
        self.u_hist[:] = c.u_hist
        self.acc_hist[:] = c.acc_hist
        self.vel_hist[:] = c.vel_hist
        self.z3_hist[:] = c.z3_hist
        self.gd_hist[:] = c.gd_hist
        sv = self.sv
        total = sv[ck.SV_FIELDS.index("total_violations")]
        unc = sv[ck.SV_FIELDS.index("accel_uncert")]
        sv[:] = 0.0
        sv[ck.SV_FIELDS.index("accel_uncert")] = unc
        sv[ck.SV_FIELDS.index("kappa")] = 1.0
        sv[ck.SV_FIELDS.index("loc_k")] = c.loc_k
        sv[ck.SV_FIELDS.index("loc_r")] = c.loc_r
        sv[ck.SV_FIELDS.index("ptr")] = c.ptr
        sv[ck.SV_FIELDS.index("acc_ptr")] = c.acc_ptr
        sv[ck.SV_FIELDS.index("total_violations")] = total

    _STATE = ("sv", "ev", "u_hist", "acc_hist", "vel_hist", "z3_hist", "gd_hist", "minv_prev", "lscr", "lscr3",
              "lvec")

    def state(self) -> dict[str, Any]:
        """The episode's buffers (copies), for `SafetyFilterCore`'s pickling."""
        out = {name: getattr(self, name).copy() for name in self._STATE}
        out["loc"] = [a.copy() for a in self.loc]
        out["warned"] = self.warned
        return out

    def load(self, state: dict[str, Any]) -> None:
        for name in self._STATE:
            np.copyto(getattr(self, name), state[name])
        for a, b in zip(self.loc, state["loc"]):
            np.copyto(a, b)
        self.warned = state["warned"]

    # ------------------------------------------------------------------ the state the core reports
    @property
    def kappa(self) -> float:
        return float(self.sv[0])

    @property
    def episode_violations(self) -> int:
        return int(self.sv[6])

    @property
    def total_violations(self) -> int:
        return int(self.sv[10])

    @property
    def accel_uncertified(self) -> int:
        return int(self.sv[7])

    @property
    def minvg(self) -> np.ndarray:
        return self.ev[ck.EV_FIELDS.index("minvg")]

    def last(self, status: str) -> dict[str, Any]:
        ev, sv = self.ev, self.sv
        violated = sv[9] > 0.0
        certified = (not violated) and status in _QP_STATUS and sv[1] == 0.0
        return {"ratio": float(sv[8]), "gamma_q": ev[6].copy(), "gamma_v": ev[7].copy(), "gamma_d": ev[8].copy(),
                "rate": ev[9].copy(), "certified": bool(certified), "sample_margin": self.smargin.copy()}

    # ------------------------------------------------------------------ the step
    def step(self, core: Any, q: Any, action: Any) -> tuple[np.ndarray, dict[str, Any]]:
        if core._margins is None:
            return core._python_step(q, action)  # raises: no reset yet
        q = core._check_q(np.array(q, dtype=float).reshape(-1))
        u_nom = core._check_action(action)
        k = self.st.k
        mt, rt = self.mt, self.rt
        code = ck.cert_pre(self.P, q, k, self.zbuf, self.cs, self.cv, self.minv_lip, self.lips, self.lip_mdm,
                           self.rho2, self.rho3, self.tab, self.sv, self.ev, self.u_hist, self.acc_hist, self.vel_hist,
                           self.z3_hist, self.gd_hist, *self.loc, self.lscr, self.lscr3, self.lvec, *mt, self.W, *rt, self.centers, self.radii,
                           self.A, self.b, self.brake, self.h, self.hd, self.psi1, self.smargin, self.tmp)
        if code == 4:
            raise np.linalg.LinAlgError("M(q) is not positive definite at the measurement or the prediction")
        if self.pairs is not None:
            self._pair_rows(k)
        if self.sv[9] > 0.0 and not self.warned:
            self.warned = True
            warnings.warn(
                f"ESOCBFSafetyFilter: an assumption of the certified bound is broken at step {k} (t = "
                f"{k * self.dt:.4g} s): the observer's innovation is {self.sv[8]:.3g} × what the bound allows "
                f"(a disturbance changing faster than FilterConfig.disturbance_rate, more noise than noise_bound, "
                f"a delay other than the stated one, or a model error). Reaction: {self.cert.reaction!r}. "
                f"(Warned once per filter; counted in info['safety_filter']['assumption_violations'].)",
                RuntimeWarning, stacklevel=4)
        t0 = time.perf_counter()
        if u_nom is None:
            np.copyto(self.u, self.brake)
            status = "invalid_input"
        elif self.sv[1] > 0.0:
            np.copyto(self.u, self.brake)
            status = "monitor_brake"
        else:
            st = self.qk.qp_kernel(u_nom, self.A, self.b, self.lb, self.ub, self.span, self.feas_tol, self.use_fast,
                                   self.max_fast, self.u, self.resid, self.C, self.d, self.qpw)
            if st < 3:
                status = _QP_STATUS[st]
            else:  # deferred: the filter's own SafetyQP (PIQP, relaxation, brake)
                if self.pairs is None:
                    res = core.qp.solve(u_nom, self.A, self.b, brake=self.brake)
                    ev = self.ev
                    tr = self.rt if self.cert.s.L else self.mt  # the model terms at the row configuration
                    res = within_robot_limits(core.qp, self.cert.s, res, self.brake, self.A, self.b, self.h, tr[5], tr[6],
                                              self.centers, tr[2], *(ev[i] for i in _EV_LIMITS))
                else:
                    res = self.pairs.solve(core.qp, u_nom, self.A, self.b, self.brake, limits_first=True)
                np.copyto(self.u, res.u)
                status = res.status
        solve_time = time.perf_counter() - t0
        Minv, G = mt[2], mt[4]
        RM = rt[2] if self.cert.s.L else Minv
        np.copyto(self.z3_now, self.zbuf[2 * self.n:3 * self.n])  # ẑ3 at t_k, before the observer's period
        ck.cert_post(self.u, q, k, self.P, self.F, self.zbuf, self.nxt, self.meas, Minv, G, self.minv_prev, RM,
                     self.cs, self.sv, self.ev, self.u_hist, self.acc_hist, self.vel_hist, self.z3_hist, self.gd_hist,
                     self.z3_now, self.w, self.applied, self.W, self.nohist)
        self.obs.k += 1
        u = self.u.copy()
        self.st.q = q
        self.st.k = k + 1
        un = u_nom if u_nom is not None else np.full(self.n, np.nan)
        return u, core._diag(un, u, _Rows(self.h, self.psi1), status, solve_time, 0.0, last=self.last(status))


    def _pair_rows(self, k: int) -> None:
        """Every (sphere, obstacle) pair's certified rows at the row configuration and time that
        cert_pre fixed (safety._pair_row_kernels, the Python path's `PairBarrier.certified_rows`)."""
        pb = self.pairs
        obs = pb.obstacles
        par = obs.at(self.t0 + k * self.pcs[0] + self.cert.s.delay) if obs.time_varying else obs.par
        p, J, Jd, Wp = self.pt
        pb.n_pruned = self._pair_kernel(self.P, self.pt_joints, self.pt_offs, p, J, Jd, Wp,
                                        self.rt[2] if self.cert.s.L else self.mt[2], self.ev, self.piv, self.p_arow,
                                        self.pcs, pb.sphere, pb.obstacle, pb.r_s, obs.kind, par, self.prho, self.pL2,
                                        self.pA, self.pb_, self.pdiag, self.psc, self.pJM, self.pres)


class _Rows:
    __slots__ = ("h_hat", "psi1")

    def __init__(self, h: np.ndarray, psi1: np.ndarray) -> None:
        self.h_hat, self.psi1 = h, psi1
