r"""The ESO-CBF safety QP (paper eq. 21) with an exact fast path and never-raising fallbacks.

Problem, in torque u (N·m), for K barrier rows ``A u ≥ b`` (from :mod:`esocbf_gym.safety.barriers`):

    minimise ‖u − u_nom‖²   subject to   A u ≥ b,   lb ≤ u ≤ ub.                   (eq. 21)

qpsolvers form: ``P = 2I, q = −2 u_nom, G = −A, h = −b``, box ``lb, ub``. Backends receive it
shifted to the step from the box projection, ``x = u − clip(u_nom)`` (same minimiser, better
scaled objective; see :mod:`esocbf_gym.safety.qp_backends`), and their answer is refined by an exact
active-set polish (:func:`polish_active_set`).

Solve order of :meth:`SafetyQP.solve` (each step only when the previous one does not settle it):

1. ``"unconstrained"`` — the box projection ``clip(u_nom)`` satisfies every row. It is then the
   exact optimum (it minimises the cost over the box alone), also when u_nom is outside the box.
2. ``"fast_path"`` — exact solver of the one-row-plus-box problem (:func:`project_one_row_box`)
   for a violated row; if its solution satisfies all other rows it is the exact optimum of the
   full problem (a relaxation's optimum that is feasible for the full convex problem is
   optimal; with one active row — the usual case — the binding row is always violated at
   ``clip(u_nom)``, so trying the violated rows finds it).
3. ``"optimal"`` — a general solver: PIQP's native dense API (setup once, ``update`` per call),
   any other qpsolvers backend through a prebuilt :class:`qpsolvers.Problem`, or for
   ``solver="fast"``/``"exact"`` an exact least-distance solver built on NNLS (Lawson–Hanson).
4. The QP is infeasible (or the backend failed). The rows come in two classes: the first
   ``priority_rows`` are barrier rows (the obstacles), the rest limit rows (joint velocity and
   acceleration bounds); without ``priority_rows`` all rows are one class. In the slack problems
   every row is first divided by its norm ‖a_j‖, so a slack is the row's violation in N·m (the
   torque distance to its half-space) whatever the row's own units (m²/s² for a barrier row,
   rad/s² for an acceleration row): the classes are compared in one unit.

   a. ``"relaxed_limits"`` — the limit rows get slacks, the barrier rows stay constraints:
      ``min ‖u − u_nom‖² + w‖s‖²  s.t.  A_B u ≥ b_B,  A_L u + s ≥ b_L,  s ≥ 0,  lb ≤ u ≤ ub``.
      Taken when the barrier rows alone are feasible with the box; the obstacle rows then hold
      exactly and only the joint limits are violated (by the least amount, weighted by w).
   b. ``"relaxed"`` — the barrier rows themselves conflict with the box: every row gets a slack,
      the limit rows' scaled by :data:`LIMIT_SLACK_SCALE` so that a barrier row's violation
      costs (1/LIMIT_SLACK_SCALE)² times more than a limit row's of the same size. Always
      feasible; for a large weight w it minimises the barrier rows' violation first.
5. ``"fallback_brake"`` — even that failed (exception or NaN): the caller's braking torque
   (e.g. ``−K_d ẑ2 + Ĝ``), clipped to the box.

The caller may add a level between 4a and 4b with :meth:`SafetyQP.solve_limits_hard`: the
barrier rows get the slacks and the limit rows (possibly wider ones, e.g. the robot's own
limits instead of the enforced ones) are constraints, status ``"relaxed_barrier"``. The
certified filter takes it when the answer of 4a would drive a joint past the robot's limits.

Every step that leaves the exact problem (4a, 4b, 5, and invalid input) has one of the
:data:`FALLBACK_STATUSES`; the filter counts each per episode.

``"invalid_input"`` — NaN/inf in ``u_nom``, ``A`` or ``b``: the braking torque as in 5, without
any solve (the caller decides the policy for invalid nominal actions).

Feasibility (paper Remark 1). The box plus one HOCBF row is feasible iff
``max_{lb ≤ u ≤ ub} aᵀu = Σ_i max(a_i ub_i, a_i lb_i) ≥ b``, an exact O(n) check
(:func:`box_row_max`). A row failing it makes the whole QP infeasible, so the solver skips the
backend (which would only report failure) and goes straight to the relaxed problem. For K ≥ 2
rows that each pass, the intersection can still be empty; the backend then reports it.

Layout (as qpsolvers): the exact projection math in :mod:`esocbf_gym.safety.projection`, the
backends behind :func:`esocbf_gym.safety.qp_backends.make_backend`, and here the solve order,
the fallbacks and the result (the public names of both modules stay importable from here).

Solver failures never raise during an episode (they become statuses); ``strict=True`` raises
:class:`esocbf_gym.exceptions.QPSolverError` instead, and configuration errors raise at
construction (:class:`esocbf_gym.exceptions.SolverNotAvailableError`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from esocbf_gym.exceptions import QPSolverError, SolverNotAvailableError  # noqa: F401 (kept importable here)
from esocbf_gym.safety.projection import (
    _box_span,
    _one_row_box,
    _row_scale,
    _rows_box_max,
    box_row_max,
    ldp_project,
    polish_active_set,
    project_one_row_box,
)
from esocbf_gym.safety.qp_backends import (
    BUILTIN_SOLVERS,
    PIP_PACKAGES,
    PIQP_DEFAULT_SETTINGS,
    QPBackend,
    make_backend,
    validate_solver,
)

__all__ = [
    "BUILTIN_SOLVERS",
    "PIP_PACKAGES",
    "PIQP_DEFAULT_SETTINGS",
    "QPResult",
    "QPStatus",
    "FALLBACK_STATUSES",
    "LIMIT_SLACK_SCALE",
    "QP_STATUSES",
    "SafetyQP",
    "box_row_max",
    "ldp_project",
    "polish_active_set",
    "project_one_row_box",
    "solve_safety_qp",
]

FloatArray = NDArray[np.float64]


class QPStatus:
    """String constants of :attr:`QPResult.status` (plain ``str`` values)."""

    UNCONSTRAINED = "unconstrained"
    FAST_PATH = "fast_path"
    OPTIMAL = "optimal"
    RELAXED_LIMITS = "relaxed_limits"
    RELAXED_BARRIER = "relaxed_barrier"
    RELAXED = "relaxed"
    FALLBACK_BRAKE = "fallback_brake"
    INVALID_INPUT = "invalid_input"


QP_STATUSES: tuple[str, ...] = (
    QPStatus.UNCONSTRAINED,
    QPStatus.FAST_PATH,
    QPStatus.OPTIMAL,
    QPStatus.RELAXED_LIMITS,
    QPStatus.RELAXED_BARRIER,
    QPStatus.RELAXED,
    QPStatus.FALLBACK_BRAKE,
    QPStatus.INVALID_INPUT,
)

def _normalised_rows(A: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The rows A u ≥ b divided by ‖A_i‖, so that a row's slack is its violation in N·m; a zero
    row is not changed by u and stays zero (0 ≥ 0 leaves the slack problems)."""
    norms = np.sqrt(np.einsum("ij,ij->i", A, A))
    inv = np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0)
    return A * inv[:, None], b * inv


#: the statuses of a step that left the exact problem, in the order of the fallback levels
FALLBACK_STATUSES: tuple[str, ...] = (
    QPStatus.RELAXED_LIMITS,
    QPStatus.RELAXED_BARRIER,
    QPStatus.RELAXED,
    QPStatus.FALLBACK_BRAKE,
    QPStatus.INVALID_INPUT,
)

#: scale of a limit row in the all-slack problem (level 4b): a barrier row's violation of
#: x N·m costs as much as a limit row's of x / LIMIT_SLACK_SCALE N·m
LIMIT_SLACK_SCALE = 0.01


@dataclass(slots=True)
class QPResult:
    """Outcome of one safety-QP solve.

    Attributes:
        u: (n,) torque to apply, N·m; always finite and inside the box.
        status: one of :data:`QP_STATUSES`.
        solver: what produced ``u``: ``"clip"`` (box projection), ``"fast_path"``, the backend
            name (``"piqp"``, ``"daqp"``, …), ``"ldp"`` (built-in exact solver) or ``"brake"``.
        solve_time_s: wall time of the whole :meth:`SafetyQP.solve` call (perf_counter), s.
        iterations: backend iterations when reported, 0 for the closed-form paths, else None.
        slack: remaining constraint violation ``max(0, max_j (b_j − A_j u))``, in the units of
            b (m²/s² for HOCBF rows); ~0 unless ``status`` is relaxed/fallback/invalid.
        active: (K,) bool mask of rows holding with equality (or violated) at ``u``.
        intervened: ``‖u − u_nom‖ > intervene_tol`` (box clipping counts as an intervention).
        message: why a fallback was taken (backend status or exception text), else "".
    """

    u: FloatArray
    status: str
    solver: str
    solve_time_s: float
    iterations: int | None
    slack: float
    active: NDArray[np.bool_]
    intervened: bool
    message: str = field(default="")



# ============================================================================================
# the solver object
# ============================================================================================
class SafetyQP:
    r"""Preallocated safety QP of eq. 21 for ``n`` inputs and ``n_rows`` barrier rows.

    Args:
        n: input dimension (joints).
        n_rows: number of constraint rows K (≥ 0), fixed for the object's life.
        lb, ub: torque box (N·m), scalars or (n,); ``lb ≤ ub``.
        solver: a qpsolvers backend name (``qpsolvers.available_solvers``), or ``"fast"`` /
            ``"exact"`` (synonyms) for the built-in exact solvers only: the one-row fast path
            (always on for these names), then the NNLS least-distance solver.
        fast_path: try the exact one-row solver before the backend.
        slack_weight: w of the relaxed problem ``‖u − u_nom‖² + w‖s‖²``.
        piqp_api: ``"auto"`` (default) or ``"native"`` use PIQP's dense solver directly (set
            up once, updated in place; scripts/bench_qp.py shows it is faster than qpsolvers'
            ``solve_problem``, which rebuilds the solver each call); ``"qpsolvers"`` routes
            PIQP through qpsolvers like every other backend.
        solver_options: settings forwarded to the backend (PIQP settings attributes, or
            qpsolvers ``solve_problem`` keyword arguments).
        strict: raise :class:`QPSolverError` instead of relaxing/braking on backend failure.
        brake: default braking torque used when :meth:`solve` gets none (zeros if None).
        feas_tol: row j counts as satisfied when ``A_j u − b_j ≥ −feas_tol·s_j`` with the row
            scale ``s_j = Σ_i |A_ji| (1 + max(|lb_i|, |ub_i|)) + |b_j|``.
        accept_tol: violation (relative to ``s_j``, and to the box size for bounds) above which
            a backend's "solved" answer is rejected.
        active_tol: ``A_j u − b_j ≤ active_tol·s_j`` marks row j active.
        intervene_tol: N·m threshold of :attr:`QPResult.intervened`.
        fast_path_max_rows: at most this many violated rows are tried by the fast path.
        polish: refine backend answers with :func:`polish_active_set` (exact when the
            backend's active set is right; otherwise the backend answer is kept).
        priority_rows: the first ``priority_rows`` rows are barrier rows, relaxed only after
            the others (module doc, step 4); None (default): all rows are one class.

    Attributes:
        backend: the backend set up for this problem shape
            (:func:`esocbf_gym.safety.qp_backends.make_backend`; None without rows).

    Raises:
        SolverNotAvailableError: unknown or not-installed solver (message lists
            ``qpsolvers.available_solvers`` and the pip command).
        ValueError: bad dimensions, box or weights.
    """

    def __init__(
        self,
        n: int,
        n_rows: int,
        lb: ArrayLike,
        ub: ArrayLike,
        solver: str = "piqp",
        fast_path: bool = True,
        slack_weight: float = 1e6,
        *,
        piqp_api: str = "auto",
        solver_options: dict[str, Any] | None = None,
        strict: bool = False,
        brake: ArrayLike | None = None,
        feas_tol: float = 1e-9,
        accept_tol: float = 1e-6,
        active_tol: float = 1e-6,
        intervene_tol: float = 1e-6,
        fast_path_max_rows: int = 4,
        polish: bool = True,
        priority_rows: int | None = None,
    ) -> None:
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        if int(n_rows) != n_rows or n_rows < 0:
            raise ValueError(f"n_rows must be a nonnegative integer, got {n_rows!r}")
        self.n, self.n_rows = int(n), int(n_rows)
        if priority_rows is not None and not (int(priority_rows) == priority_rows and 0 <= priority_rows <= n_rows):
            raise ValueError(f"priority_rows must be an integer in [0, n_rows={n_rows}] or None, got {priority_rows!r}")
        self.priority_rows = None if priority_rows is None else int(priority_rows)
        # the limit rows' scale in the all-slack problem, and the barrier rows' mask of level 4a
        self._class_scale = np.ones(self.n_rows)
        self._hard = None
        if self.priority_rows is not None and 0 < self.priority_rows < self.n_rows:
            self._class_scale[self.priority_rows:] = LIMIT_SLACK_SCALE
            self._hard = np.zeros(self.n_rows, dtype=bool)
            self._hard[: self.priority_rows] = True
            # solve_limits_hard: the limit rows as constraints, or weighted first
            self._limits = ~self._hard
            self._limits_first_scale = np.where(self._limits, 1.0, LIMIT_SLACK_SCALE)
        w = float(slack_weight)
        if not math.isfinite(w) or w <= 0:
            raise ValueError(f"slack_weight must be finite and > 0, got {slack_weight!r}")
        if piqp_api not in ("auto", "native", "qpsolvers"):
            raise ValueError(f"piqp_api must be 'auto', 'native' or 'qpsolvers', got {piqp_api!r}")
        for name, tol in (
            ("feas_tol", feas_tol),
            ("accept_tol", accept_tol),
            ("active_tol", active_tol),
            ("intervene_tol", intervene_tol),
        ):
            if not (math.isfinite(tol) and tol >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {tol!r}")
        self.slack_weight = w
        self.fast_path = bool(fast_path)
        self.strict = bool(strict)
        self.feas_tol, self.accept_tol = float(feas_tol), float(accept_tol)
        self.active_tol, self.intervene_tol = float(active_tol), float(intervene_tol)
        self.fast_path_max_rows = max(1, int(fast_path_max_rows))
        self.polish = bool(polish)
        self.solver_options = dict(solver_options or {})
        self.solver = validate_solver(solver)
        self.piqp_api = piqp_api
        self.lb = np.empty(self.n)
        self.ub = np.empty(self.n)
        self._set_box_arrays(lb, ub)
        self._default_brake = np.zeros(self.n) if brake is None else self._vec("brake", brake)
        self._uc = np.empty(self.n)
        self._build_backend()

    # ---------------------------------------------------------------------------- set-up
    def _vec(self, name: str, value: ArrayLike) -> FloatArray:
        arr = np.array(np.broadcast_to(np.asarray(value, dtype=float), (self.n,)))
        if np.any(np.isnan(arr)):
            raise ValueError(f"{name} must not contain NaN")
        return arr

    def _set_box_arrays(self, lb: ArrayLike, ub: ArrayLike) -> None:
        try:
            lo, hi = self._vec("lb", lb), self._vec("ub", ub)
        except ValueError as exc:
            raise ValueError(f"lb/ub: expected scalars or shape ({self.n},): {exc}") from None
        if np.any(lo > hi):
            raise ValueError(f"lb must be <= ub elementwise, got lb={lo}, ub={hi}")
        self.lb[:], self.ub[:] = lo, hi
        self._lbl, self._ubl = self.lb.tolist(), self.ub.tolist()
        span = self._span = _box_span(self.lb, self.ub)
        self._lb_accept = self.lb - self.accept_tol * span
        self._ub_accept = self.ub + self.accept_tol * span

    def set_box(self, lb: ArrayLike, ub: ArrayLike) -> None:
        """Change the torque box (validated; backend data updated)."""
        self._set_box_arrays(lb, ub)
        self._build_backend()

    def _build_backend(self) -> None:
        self.backend: QPBackend | None = make_backend(
            self.solver, self.n, self.n_rows, self.lb, self.ub, self.slack_weight,
            piqp_api=self.piqp_api, options=self.solver_options,
        )  # fmt: skip

    # ---------------------------------------------------------------------------- solve
    def solve(
        self,
        u_nom: ArrayLike,
        A: ArrayLike,
        b: ArrayLike,
        brake: ArrayLike | None = None,
    ) -> QPResult:
        """Solve eq. 21 for this step; never raises for solver failures (see module doc).

        Args:
            u_nom: (n,) nominal torque, N·m.
            A: (K, n) rows ``L_ḡL_f̄ĥ``; b: (K,) right-hand sides (``A u ≥ b``).
            brake: (n,) braking torque for the fallback statuses (clipped to the box);
                defaults to the constructor's ``brake``.

        Raises:
            ValueError: wrong shapes (a programming error, not a solver failure).
            QPSolverError: only with ``strict=True``, when the backend fails.
        """
        t_start = time.perf_counter()
        u_nom = np.asarray(u_nom, dtype=float)
        A = np.asarray(A, dtype=float)
        b = np.asarray(b, dtype=float)
        n, k = self.n, self.n_rows
        self._check_shapes(u_nom, A, b)
        # one finiteness test for all inputs: NaN and ±inf propagate through the sums
        if not math.isfinite(float(u_nom.sum()) + float(A.sum()) + float(b.sum())):
            return self._brake_result(
                QPStatus.INVALID_INPUT, u_nom, A, b, brake, t_start, "non-finite u_nom, A or b"
            )

        uc = np.maximum(u_nom, self.lb, out=self._uc)
        np.minimum(uc, self.ub, out=uc)
        if k == 0:
            return self._result(uc.copy(), QPStatus.UNCONSTRAINED, "clip", 0, u_nom, b[:0], b[:0],
                                t_start)  # fmt: skip
        rs = _row_scale(A, b, self._span)
        tol = rs * self.feas_tol
        resid = A @ uc
        resid -= b
        if (resid >= -tol).all():
            return self._result(uc.copy(), QPStatus.UNCONSTRAINED, "clip", 0, u_nom, resid, rs,
                                t_start)  # fmt: skip

        message = ""
        infeasible = False
        if self.fast_path or self.solver in BUILTIN_SOLVERS:
            u, resid_u, infeasible = self._fast(u_nom, A, b, resid, tol)
            if u is not None:
                return self._result(u, QPStatus.FAST_PATH, "fast_path", 0, u_nom, resid_u, rs,
                                    t_start)  # fmt: skip
        if not infeasible:
            row_gap = _rows_box_max(A, self.lb, self.ub) - b
            infeasible = bool((row_gap < -tol).any())
        if not infeasible:
            try:
                u, iters, name, message = self._backend(u_nom, A, b)
            except Exception as exc:  # backend bugs must not end an episode
                if self.strict:
                    raise QPSolverError(f"{self.solver} raised: {exc!r}") from exc
                u, iters, name, message = None, None, self.solver, f"backend raised: {exc!r}"
            if u is not None:
                return self._result(u, QPStatus.OPTIMAL, name, iters, u_nom, A @ u - b, rs,
                                    t_start)  # fmt: skip
            if self.strict:
                raise QPSolverError(f"{self.solver} failed: {message}")
        else:
            bad = np.flatnonzero(_rows_box_max(A, self.lb, self.ub) - b < -tol).tolist()
            message = f"rows {bad} infeasible with the box (Remark 1 check)"

        # the slack problems on rows normalised to N·m (module doc, step 4)
        An, bn = _normalised_rows(A, b)
        hard = self._hard
        if hard is not None and not bool((_rows_box_max(A[hard], self.lb, self.ub) - b[hard] < -tol[hard]).any()):
            try:
                u, iters, name, msg_r = self._relaxed(u_nom, An, bn, hard)
            except Exception as exc:
                u, iters, name, msg_r = None, None, self.solver, f"limit-relaxed QP raised: {exc!r}"
            if u is not None:
                r = A @ u - b
                if (r[hard] >= -self.accept_tol * rs[hard]).all():
                    return self._result(u, QPStatus.RELAXED_LIMITS, name, iters, u_nom, r, rs,
                                        t_start, message)  # fmt: skip
                msg_r = "barrier rows not met by the limit-relaxed answer"
            message = f"{message}; {msg_r}" if message else msg_r
        sc = self._class_scale
        try:
            u, iters, name, msg_r = self._relaxed(u_nom, An * sc[:, None], bn * sc)
        except Exception as exc:
            u, iters, name, msg_r = None, None, self.solver, f"relaxed QP raised: {exc!r}"
        if u is not None:
            return self._result(u, QPStatus.RELAXED, name, iters, u_nom, A @ u - b, rs,
                                t_start, message)  # fmt: skip
        if self.strict:
            raise QPSolverError(f"relaxed QP failed: {msg_r}; {message}")
        return self._brake_result(
            QPStatus.FALLBACK_BRAKE, u_nom, A, b, brake, t_start, f"{message}; {msg_r}"
        )

    __call__ = solve

    def _check_shapes(self, u_nom: FloatArray, A: FloatArray, b: FloatArray) -> None:
        n, k = self.n, self.n_rows
        if u_nom.shape != (n,) or A.shape != (k, n) or b.shape != (k,):
            raise ValueError(
                f"expected u_nom {(n,)}, A {(k, n)}, b {(k,)}; got {u_nom.shape}, {A.shape}, "
                f"{b.shape}"
            )

    def _exact_backend(self) -> QPBackend:
        """The built-in exact (LDP) backend for this problem's size and box, made on first use."""
        be = getattr(self, "_exact", None)
        if be is None:
            be = self._exact = make_backend("exact", self.n, self.n_rows, self.lb, self.ub, self.slack_weight)
        return be

    def solve_limits_hard(self, u_nom: ArrayLike, A: ArrayLike, b: ArrayLike) -> QPResult | None:
        """The levels for rows whose limit class must win (the caller's limit rows are the
        robot's own limits): the limit rows (those after ``priority_rows``) are constraints and
        the barrier rows get slacks, their violations in N·m as in 4a,

        ``min ‖u − u_nom‖² + w‖s‖²  s.t.  A_B u + s ≥ b_B,  A_L u ≥ b_L,  s ≥ 0,  lb ≤ u ≤ ub``,

        status ``"relaxed_barrier"``; when the limit rows themselves conflict with the box, the
        all-slack problem of 4b with the classes' weights swapped (a limit row's violation costs
        (1/LIMIT_SLACK_SCALE)² times a barrier row's), status ``"relaxed"``. None when the
        SafetyQP has no row classes, the input is not finite, or no backend answers. Never
        raises for a solver failure."""
        t_start = time.perf_counter()
        if self._hard is None:
            return None
        u_nom = np.asarray(u_nom, dtype=float)
        A = np.asarray(A, dtype=float)
        b = np.asarray(b, dtype=float)
        self._check_shapes(u_nom, A, b)
        if not math.isfinite(float(u_nom.sum()) + float(A.sum()) + float(b.sum())):
            return None
        limits = self._limits
        rs = _row_scale(A, b, self._span)
        np.maximum(u_nom, self.lb, out=self._uc)
        np.minimum(self._uc, self.ub, out=self._uc)
        An, bn = _normalised_rows(A, b)
        if not bool((_rows_box_max(A[limits], self.lb, self.ub) - b[limits] < -rs[limits] * self.feas_tol).any()):
            ans = self._relaxed_any(u_nom, An, bn, limits, A, b, rs)
            if ans is not None:
                return self._result(ans[0], QPStatus.RELAXED_BARRIER, ans[2], ans[1], u_nom, A @ ans[0] - b, rs,
                                    t_start, "barrier rows relaxed within the limit rows")
        sc = self._limits_first_scale
        ans = self._relaxed_any(u_nom, An * sc[:, None], bn * sc, None, A, b, rs)
        if ans is None:
            return None
        return self._result(ans[0], QPStatus.RELAXED, ans[2], ans[1], u_nom, A @ ans[0] - b, rs, t_start,
                            "every row relaxed, the limit rows first in weight")

    def _relaxed_any(self, u_nom: FloatArray, An: FloatArray, bn: FloatArray, hard: NDArray[np.bool_] | None,
                     A: FloatArray, b: FloatArray, rs: FloatArray) -> tuple[FloatArray, int | None, str] | None:
        """(u, iterations, solver) of the slack problem on the normalised rows, from the configured
        backend or else the exact projection (LDP): the limit rows can form a narrow band in u
        (lo ≤ M⁻¹u ≤ hi), where an interior-point solver may call a feasible problem infeasible.
        ``hard`` rows must hold to ``accept_tol``."""
        for be in (self.backend, self._exact_backend()):
            try:
                ans = be.solve_relaxed(u_nom, An, bn, self._uc, hard)
            except Exception:  # backend bugs must not end an episode
                continue
            if ans.u is None or not math.isfinite(float(ans.u.sum())):
                continue
            if hard is not None and not ((A[hard] @ ans.u - b[hard]) >= -self.accept_tol * rs[hard]).all():
                continue
            return ans.u, ans.iterations, be.name
        return None

    # ---------------------------------------------------------------------------- paths
    def _fast(
        self, u_nom: FloatArray, A: FloatArray, b: FloatArray, resid: FloatArray, tol: FloatArray
    ) -> tuple[FloatArray | None, FloatArray | None, bool]:
        """Exact one-row solutions for the violated rows; (u, A u − b, infeasible)."""
        violated = np.flatnonzero(resid < -tol)
        if violated.size > 1:
            # most violated (by distance to the hyperplane) first: the likeliest binding row
            dist = -resid[violated] / np.maximum(np.sqrt(np.einsum("ij,ij->i", A[violated],
                                                                   A[violated])), 1e-300)
            violated = violated[np.argsort(-dist, kind="stable")]
        u0 = u_nom.tolist()
        for j in violated[: self.fast_path_max_rows].tolist():
            ul = _one_row_box(u0, A[j].tolist(), float(b[j]), self._lbl, self._ubl)
            if ul is None:
                return None, None, True  # row j alone is infeasible with the box (Remark 1)
            u = np.array(ul)
            r = A @ u
            r -= b
            if (r >= -tol).all():
                return u, r, False
        return None, None, False

    def _backend(
        self, u_nom: FloatArray, A: FloatArray, b: FloatArray
    ) -> tuple[FloatArray | None, int | None, str, str]:
        """The backend's answer to eq. 21, checked (``_accept``) and polished; (u, iterations,
        solver name, message)."""
        be = self.backend
        ans = be.solve(u_nom, A, b, self._uc)
        if ans.u is None:
            return None, ans.iterations, be.name, ans.message
        u = self._accept(ans.u, A, b)
        if ans.exact:
            return u, ans.iterations, be.name, ""
        if ans.cut_short:
            # usable only if the polish proves it optimal
            u = None if u is None else self._polish(u, u_nom, A, b)
            return u, ans.iterations, be.name, "" if u is not None else ans.message
        if u is None:
            return None, ans.iterations, be.name, f"{be.name}: answer not finite or infeasible"
        if self.polish:
            polished = self._polish(u, u_nom, A, b)
            if polished is not None:
                u = polished
        return u, ans.iterations, be.name, ""

    def _relaxed(
        self, u_nom: FloatArray, A: FloatArray, b: FloatArray, hard: NDArray[np.bool_] | None = None
    ) -> tuple[FloatArray | None, int | None, str, str]:
        """The slack problem of step 4 on the given (normalised) rows; ``hard`` rows get no slack."""
        n, k = self.n, self.n_rows
        if hard is None and (self.fast_path or self.solver in BUILTIN_SOLVERS):
            # The slack problem in y = √w s is the projection of (u_nom, 0) onto
            # {A u + y/√w ≥ b, lb ≤ u ≤ ub, y ≥ 0}: one row of it plus its box is exactly the
            # fast path's problem in n + 1 variables (always feasible).
            sw = math.sqrt(self.slack_weight)
            u0 = np.concatenate((u_nom, [0.0]))
            lb1 = np.concatenate((self.lb, [0.0]))
            ub1 = np.concatenate((self.ub, [np.inf]))
            resid = A @ self._uc - b
            tol = self.feas_tol * _row_scale(A, b, self._span)
            for j in np.argsort(resid, kind="stable")[: self.fast_path_max_rows]:
                if resid[j] >= -tol[j]:
                    break
                x = project_one_row_box(u0, np.append(A[j], 1.0 / sw), float(b[j]), lb1, ub1)
                if x is not None:
                    others = np.arange(k) != j
                    if np.all((A[others] @ x[:n] - b[others]) >= -tol[others]):
                        return x[:n], 0, "fast_path", ""
        be = self.backend
        ans = be.solve_relaxed(u_nom, A, b, self._uc, hard)
        return ans.u, ans.iterations, be.name, ans.message

    def _polish(
        self, u: FloatArray, u_nom: FloatArray, A: FloatArray, b: FloatArray
    ) -> FloatArray | None:
        return polish_active_set(
            u, u_nom, A, b, self.lb, self.ub, span=self._span,
            row_scale=_row_scale(A, b, self._span),
        )  # fmt: skip

    def _accept(self, u: FloatArray | None, A: FloatArray, b: FloatArray) -> FloatArray | None:
        """Backend answer if finite and feasible to ``accept_tol``, clipped into the box."""
        if u is None or not math.isfinite(float(u.sum())):
            return None
        if (u < self._lb_accept).any() or (u > self._ub_accept).any():
            return None
        r = A @ u
        r -= b
        if (r < -self.accept_tol * _row_scale(A, b, self._span)).any():
            return None
        return np.minimum(np.maximum(u, self.lb), self.ub)

    # ---------------------------------------------------------------------------- results
    def _result(
        self,
        u: FloatArray,
        status: str,
        solver: str,
        iterations: int | None,
        u_nom: FloatArray,
        resid: FloatArray,
        rs: FloatArray,
        t_start: float,
        message: str = "",
    ) -> QPResult:
        """Package ``u`` with ``resid = A u − b`` and the row scales ``rs`` (_row_scale)."""
        worst = -float(resid.min()) if resid.size else 0.0
        slack = worst if worst > 0.0 else 0.0
        if not math.isfinite(worst):
            slack = math.inf  # non-finite A or b: the violation is unknown
        active = resid <= self.active_tol * rs
        d = u - u_nom
        dev2 = float(d @ d)
        intervened = not (dev2 <= self.intervene_tol**2)  # NaN u_nom counts as intervened
        return QPResult(
            u=u,
            status=status,
            solver=solver,
            solve_time_s=time.perf_counter() - t_start,
            iterations=iterations,
            slack=slack,
            active=active,
            intervened=intervened,
            message=message,
        )

    def _brake_result(
        self,
        status: str,
        u_nom: FloatArray,
        A: FloatArray,
        b: FloatArray,
        brake: ArrayLike | None,
        t_start: float,
        message: str,
    ) -> QPResult:
        u = self._default_brake if brake is None else np.asarray(brake, dtype=float)
        if u.shape != (self.n,) or not np.all(np.isfinite(u)):
            message += "; brake torque invalid, using the default brake"
            u = self._default_brake
        u = np.clip(u, self.lb, self.ub)
        with np.errstate(invalid="ignore", over="ignore"):
            resid = A @ u - b
            rs = _row_scale(A, b, self._span)
            return self._result(u, status, "brake", None, u_nom, resid, rs, t_start, message)


def solve_safety_qp(
    u_nom: ArrayLike,
    A: ArrayLike,
    b: ArrayLike,
    lb: ArrayLike,
    ub: ArrayLike,
    solver: str = "piqp",
    *,
    brake: ArrayLike | None = None,
    **kwargs: Any,
) -> QPResult:
    """One-shot safety QP of eq. 21 (``min ‖u − u_nom‖² s.t. A u ≥ b, lb ≤ u ≤ ub``).

    Convenience wrapper that builds a :class:`SafetyQP` per call (set-up cost included); use
    the class directly on a control loop. ``kwargs`` go to :class:`SafetyQP`.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    u_nom = np.asarray(u_nom, dtype=float)
    b = np.atleast_1d(np.asarray(b, dtype=float))
    if A.size == 0:
        A = A.reshape(0, u_nom.shape[0])
    qp = SafetyQP(u_nom.shape[0], A.shape[0], lb, ub, solver=solver, **kwargs)
    return qp.solve(u_nom, A, b, brake=brake)
