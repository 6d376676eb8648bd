"""`BatchedSafetyFilter`: the ESO-CBF filter for N environments in one process.

Every environment has its own observer state, margin-table position, start phase and obstacles;
the arithmetic is that of `ESOCBFSafetyFilter`'s compiled path (`esocbf_gym.filter._kernels`), looped
over environments inside two compiled calls per step (model + rows + QP for all N, then the
observer period for all N), so the Python overhead is paid once per batch instead of once per
environment. QPs the compiled solver cannot certify go, per environment, to the template
filter's `SafetyQP` (PIQP, relaxation, brake), exactly like the single filter.

It is configured from a *template*: a `SafetyFilterCore`, or an `ESOCBFSafetyFilter` (any one of
the environments wrapped with the wanted config): model, torque box, limits, gains and margin tables are taken from it.
`esocbf_gym.filter.vector.ESOCBFVectorFilter` uses it for Gymnasium vector environments.

Arrays: q, u_nom, u are (N, n) in rad / N·m; statuses are strings as in `info["safety_filter"]`.

Readings are tested as by the single filter (`esocbf_gym.filter.faults`, `FilterConfig.fault_detection`):
in `advance`, a refused reading of environment i is replaced by its observer's prediction of the
measurement, and the next `filter` filters the braking torque there instead of its nominal
(status "sensor_fault"); after a non-finite reading, a non-finite nominal of that environment is
replaced the same way for the rest of its episode (status "invalid_input").

>>> import gymnasium as gym, numpy as np, esocbf_gym
>>> from esocbf_gym.filter.batched import BatchedSafetyFilter
>>> tmpl = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"))
>>> bf = BatchedSafetyFilter(tmpl, 4)
>>> q0 = np.tile(tmpl.unwrapped.q0, (4, 1))
>>> for i in range(4): bf.reset_env(i, q0[i])
>>> u = bf.filter(np.zeros((4, 7)))          # (4, 7) safe torques for the current q
>>> bf.advance(q0)                          # observer period with the applied u, then new q
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

__all__ = ["BatchedSafetyFilter"]

_NAMES = {0: "unconstrained", 1: "fast_path", 2: "optimal", 10: "pass", 11: "hold"}


class BatchedSafetyFilter:
    """ESO-CBF safety filter for ``n_envs`` environments (see module doc).

    Parameters
    ----------
    template : SafetyFilterCore or ESOCBFSafetyFilter whose compiled path is available
        (``template.kernels``).
    n_envs : number of environments N.
    """

    def __init__(self, template: Any, n_envs: int) -> None:
        if getattr(getattr(template, "core", template), "_certified", False):
            raise ValueError("BatchedSafetyFilter fuses the paper, sound and none margins; the certified mode "
                             "(the default) runs per environment: esocbf_gym.filter.certified_batch.CertifiedBatch")
        if not getattr(template, "kernels", False):
            raise ValueError("BatchedSafetyFilter needs the compiled path: "
                             f"{getattr(template, 'kernels_unavailable', 'not an ESOCBFSafetyFilter')}")
        if int(n_envs) != n_envs or n_envs < 1:
            raise ValueError(f"n_envs must be a positive integer, got {n_envs!r}")
        # the filter itself: a SafetyFilterCore, or the core of an ESOCBFSafetyFilter
        template = getattr(template, "core", template)
        fs = template._fast
        self.template = template
        self.kn = fs.kn
        self.N = N = int(n_envs)
        self.n = n = fs.n
        self.K = fs.K
        self.P, self.Cst, self.offs = fs.P, fs.Cst, fs.offs
        self.X = np.zeros((N, fs.X.size))
        self.V = [self.kn.views(self.X[i], self.kn.arena_shapes(n, fs.K, fs.R), self.kn.ARENA_FIELDS, fs.off)
                  for i in range(N)]
        obs = template.observer
        self.F = fs.F  # the joint-wise (3n, 6) form when the observer is decoupled
        self.Z = np.zeros((N, obs._buf.size))
        L = getattr(obs, "delay_steps", 0)
        self.H = np.zeros((N, L, n))
        self.ptr = np.zeros(N, dtype=np.int64)
        self.k = np.zeros(N, dtype=np.int64)
        self.k_peak = np.zeros(N, dtype=np.int64)
        self.phase = np.zeros(N, dtype=np.int64)
        self.expired = np.zeros(N, dtype=np.int64)
        self.flags = np.zeros(N, dtype=np.int64)
        self.status = np.zeros(N, dtype=np.int64)
        self.tab_idx = np.zeros(N, dtype=np.int64)
        self._tables: list[Any] = []
        self._tabs = np.zeros((0, 1, 3 + 2 * n))
        self.mode = fs.mode
        cfg = template.config
        self.start_hold = cfg.start == "hold"
        self.start_relaxed = cfg.start == "relaxed"
        self.dt = float(template.dt)
        self.max_hold_time = float(cfg.max_hold_time)
        # (N, n) views of the per-environment arenas
        self.q = self._stack("q")
        self.u_nom = self._stack("u_nom")
        self.u = self._stack("u")
        self.solve_time_s = 0.0
        self._ready = np.zeros(N, dtype=bool)
        self._mask = np.ones(N, dtype=bool)
        self.q_hold = np.zeros((N, n))
        self.statuses = np.full(N, "reset", dtype=object)
        # the reading test (filter/faults.py): last accepted readings, periods since, kinds, counts
        self._fmon = template._faults
        self.fault_ref = np.zeros((N, n))
        self.fault_periods = np.ones(N, dtype=np.int64)
        self.fault = np.full(N, "", dtype=object)  # of the reading the last filter() used
        self._next_fault = np.full(N, "", dtype=object)  # of the readings advance() received
        self.faults = np.zeros(N, dtype=np.int64)
        self.nonfinite = np.zeros(N, dtype=np.int64)

    def _stack(self, name: str) -> np.ndarray:
        """(N, …) strided view of one arena field over all environments."""
        v0 = self.V[0][name]
        start = v0.__array_interface__["data"][0] - self.X.__array_interface__["data"][0]
        return np.lib.stride_tricks.as_strided(
            self.X.reshape(-1)[start // 8:], shape=(self.N,) + v0.shape,
            strides=(self.X.strides[0],) + v0.strides, writeable=True)

    # ------------------------------------------------------------------ episodes
    def reset_env(self, i: int, q0: np.ndarray, obstacles: Any = None) -> None:
        """Start a new episode of environment i at the measurement q0 (rad); obstacles as for
        `ESOCBFSafetyFilter` ([(centre, radius)] or Obstacle objects; default: unchanged, or the
        template's at the first reset). The count must stay the template's."""
        t = self.template
        q0 = np.asarray(q0, dtype=float).reshape(-1)
        if q0.shape != (self.n,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 of environment {i} must be {self.n} finite joint positions, got {q0!r}")
        obs = t.observer
        if t.config.z3_init == "gravity":
            obs.reset(q0, z3_init="gravity")
        else:
            obs.reset(q0)
        np.copyto(self.Z[i], obs._buf)
        if self.H.shape[1]:
            self.H[i] = q0
        self.ptr[i] = 0
        table = t._margin_table(obs.z_hat[2])
        self.tab_idx[i] = self._table_index(table)
        self.k_peak[i] = table.last_growth()
        self.k[i] = 0
        self.phase[i] = 1 if self.start_relaxed else 0
        self.expired[i] = 0
        V = self.V[i]
        if obstacles is not None:
            from esocbf_gym.filter.core import as_obstacles

            c, r = as_obstacles(obstacles)
            if c.shape[0] != self.K:
                raise ValueError(f"environment {i}: the number of obstacles changed from {self.K} to {c.shape[0]}")
            np.copyto(V["cen"], c)
            np.copyto(V["rad"], r)
        elif not self._ready[i]:
            np.copyto(V["cen"], t.centers)
            np.copyto(V["rad"], t.radii)
        self._ready[i] = True
        np.copyto(V["q"], q0)
        self.q_hold[i] = q0
        self.statuses[i] = "reset"
        self.fault_ref[i] = q0
        self.fault_periods[i] = 1
        self.fault[i] = self._next_fault[i] = ""
        self.faults[i] = self.nonfinite[i] = 0

    def _table_index(self, table: Any) -> int:
        for j, tb in enumerate(self._tables):
            if tb is table:
                return j
        from esocbf_gym.filter.compiled import margin_rows

        tab = margin_rows(table, self.n)
        T = tab.shape[0]
        if self._tabs.shape[0] and self._tabs.shape[1] != T:
            raise ValueError("margin tables of different lengths")
        self._tables.append(table)
        self._tabs = np.concatenate((self._tabs.reshape(-1, T, tab.shape[1]), tab[None]), axis=0) \
            if self._tabs.shape[0] else tab[None].copy()
        return len(self._tables) - 1

    # ------------------------------------------------------------------ the step
    def filter(self, u_nom: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Safe torques (N, n) for the nominal torques (N, n) at the current measurements.

        ``mask`` (N,) bool: environments to filter (others are left untouched, e.g. those a
        vector env is about to reset). Returns the arena's (N, n) view: copy it to keep it.
        """
        u_nom = np.asarray(u_nom, dtype=float)
        if u_nom.shape != (self.N, self.n):
            raise ValueError(f"u_nom must have shape ({self.N}, {self.n}), got {u_nom.shape}")
        mask = np.ones(self.N, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        stop = np.zeros(self.N, dtype=bool)
        if self._fmon is not None:  # filter/faults.py: refused readings, and nominals that carry a NaN reading on
            new = mask & (self._next_fault != "")
            self.fault[mask] = self._next_fault[mask]
            self._next_fault[mask] = ""
            self.faults[new] += 1
            self.nonfinite[new & (self.fault == "non_finite")] += 1
            invalid = ~np.isfinite(u_nom).all(axis=1) & (self.nonfinite > 0)
            stop = mask & ((self.fault != "") | invalid)
        if not np.isfinite(u_nom[~stop]).all():
            bad = np.flatnonzero(~stop & ~np.isfinite(u_nom).all(axis=1)).tolist()
            raise ValueError(f"u_nom of environments {bad} is not finite")
        if not self._ready.all():
            raise RuntimeError(f"reset_env() first for environments {np.flatnonzero(~self._ready).tolist()}")
        self._mask = mask
        self.u_nom[:] = u_nom
        for i in np.flatnonzero(stop).tolist():
            self.u_nom[i] = self._brake_nominal(i)
        t0 = time.perf_counter()
        self.kn.batch_pre_qp(self.P, self.X, self.Cst, self.offs, self.Z, self.H, self.ptr, self._tabs, self.tab_idx,
                             self.k, self.k_peak, self.phase, self.expired, self.dt, self.max_hold_time,
                             self.start_hold, mask, self.flags, self.status)
        st = self.status
        for i in np.flatnonzero(mask & ((st == 9) | (st == 11) | (st == 12))).tolist():
            self._python_path(i)
        self.solve_time_s = (time.perf_counter() - t0) / max(1, int(mask.sum()))
        names = self.statuses
        for i in np.flatnonzero(mask).tolist():
            s = int(st[i])
            if s in _NAMES:
                names[i] = _NAMES[s]
        for i in np.flatnonzero(stop).tolist():
            names[i] = "sensor_fault" if self.fault[i] else "invalid_input"
            self.u_nom[i] = u_nom[i]  # reported as received
        return self.u

    def _brake_nominal(self, i: int) -> np.ndarray:
        """The braking torque G − M·brake_gain·ẑ2 at ẑ1 of environment i (clipped), the nominal of a
        stop (`SafetyFilterCore._stop_step`)."""
        t, n = self.template, self.n
        z1, z2 = self.Z[i, :n], self.Z[i, n:2 * n]
        terms = t.model.compute(z1, z2)
        return np.clip(terms.G - terms.M @ (t.config.brake_gain * z2), -t.torque_limits, t.torque_limits)

    def _python_path(self, i: int) -> None:
        t, V, s = self.template, self.V[i], int(self.status[i])
        if s == 12:
            raise np.linalg.LinAlgError(f"environment {i}: M is not positive definite")
        if s == 11:
            terms = t._fast.terms.__class__(M=V["M"], M_chol=(V["L"], True), Minv=V["Minv"], JMinv=V["JMinv"],
                                            G=V["G"], p=V["p"], J=V["J"], Jdot_v=V["Jdv"])
            t._q_hold = self.q_hold[i]
            n = self.n
            np.copyto(V["u"], t._hold(terms, V["q"], self.Z[i, n:2 * n], k=int(self.k[i]), z3=self.Z[i, 2 * n:3 * n]))
            self.statuses[i] = "hold"
            return
        res = t.qp.solve(V["u_nom"], V["A"], V["b"], brake=V["brake"])
        np.copyto(V["u"], res.u)
        self.statuses[i] = res.status

    def advance(self, q_next: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Observer period with the torques returned by the last :meth:`filter` (they must be the
        ones applied), then the new measurements q_next (N, n) (rad)."""
        mask = self._mask if mask is None else np.asarray(mask, dtype=bool)
        bad = self.kn.batch_obs(self.F, self.Z, self.X, self.offs, self.P, self.H, self.ptr, self.mode, mask)
        if bad:
            raise np.linalg.LinAlgError("M(q) is not positive definite at a measurement")
        self.k[mask] += 1
        q_next = np.asarray(q_next, dtype=float)
        if self._fmon is None:
            if not np.isfinite(q_next[mask]).all():
                raise ValueError("observation: joint positions are not finite")
            self.q[mask] = q_next[mask]
            return
        self._test_readings(q_next, mask)

    def _test_readings(self, q_next: np.ndarray, mask: np.ndarray) -> None:
        """The reading test (filter/faults.py) of the environments in mask: accepted readings
        become the measurements, refused ones are replaced by the observer's prediction."""
        from esocbf_gym.filter.faults import REANCHOR_PERIODS, jump_limit, reading_faults

        mon = self._fmon
        if q_next.shape != (self.N, self.n):
            raise ValueError(f"observation: joint positions must have shape ({self.N}, {self.n}), got {q_next.shape}")
        lim = jump_limit(mon.velocity_bound, self.dt, mon.noise_bound, self.fault_periods)
        kinds = reading_faults(q_next, self.fault_ref, lim)
        kinds[~mask] = ""
        kinds[(kinds == "jump") & (self.fault_periods > REANCHOR_PERIODS)] = ""  # the test yields (faults.py)
        self._next_fault[mask] = kinds[mask]
        bad = kinds != ""
        ok = mask & ~bad
        self.q[ok] = q_next[ok]
        self.fault_ref[ok] = q_next[ok]
        self.fault_periods[ok] = 1
        n = self.n
        for i in np.flatnonzero(bad).tolist():
            # the reading whose z_p (eq. 22; q itself for the ESO) equals ẑ1
            self.q[i] = self.H[i, self.ptr[i]] if self.H.shape[1] else self.Z[i, :n]
            self.fault_periods[i] += 1

    # ------------------------------------------------------------------ diagnostics
    def z_hat(self) -> np.ndarray:
        """(N, 3, n) observer states (a copy)."""
        return self.Z[:, :3 * self.n].reshape(self.N, 3, self.n).copy()

    def info(self) -> dict[str, Any]:
        """`info["safety_filter"]` of the last step as arrays over environments."""
        h = self._stack("h").copy()
        psi = self._stack("psi1").copy()
        mv = self._stack("mvals")
        d = np.abs(self.u - self.u_nom).max(axis=1)
        return {
            "u_nom": self.u_nom.copy(), "u_safe": self.u.copy(), "intervened": d > 1e-9, "h_hat": h, "psi1": psi,
            "gamma": mv[:, 0].copy(), "qp_status": self.statuses.copy(),
            "solve_time_s": np.full(self.N, self.solve_time_s if self.template.config.report_timing else 0.0),
            "z_hat": self.z_hat(), "phase": np.where(self.phase == 1, "active", "start").astype(object),
            "hold_expired": self.expired.astype(bool), "t": self.k * self.dt,
            "fault": self.fault.copy(), "faults": self.faults.copy(),
        }
