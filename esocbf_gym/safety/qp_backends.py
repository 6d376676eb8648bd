r"""Backends of the safety QP behind one function, :func:`make_backend`: the built-in exact
solver, PIQP's native dense API and any other qpsolvers backend, each set up once for a fixed
number of inputs n, rows K and torque box.

Every backend answers the same two problems (:class:`QPBackend`):

* eq. 21, ``min ‖u − u_nom‖² s.t. A u ≥ b, lb ≤ u ≤ ub`` (:meth:`QPBackend.solve`), and
* its slack relaxation ``min ‖u − u_nom‖² + w‖s‖² s.t. A u + s ≥ b, s ≥ 0, lb ≤ u ≤ ub``
  (:meth:`QPBackend.solve_relaxed`), which is always feasible.

The interior-point backends receive them in qpsolvers form (``P = 2I, q = 2(uc − u_nom),
G = −A, h = A uc − b``) shifted to the step from the box projection, ``x = u − uc`` with
``uc = clip(u_nom)``: the same minimiser, but the objective at the optimum is O(‖x‖²) rather than
‖u‖² − 2u_nomᵀu ~ 1e4 (N·m)², and an interior-point solver's accuracy in x is about √(duality
gap), so the shift gains digits for free. The built-in ``"fast"`` / ``"exact"`` solver is the
exact least-distance projection :func:`esocbf_gym.safety.projection.ldp_project`.

A backend's answer is a candidate only: :class:`esocbf_gym.safety.qp.SafetyQP` checks it against
its acceptance tolerance, polishes it and chooses the fallbacks.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from esocbf_gym.exceptions import SolverNotAvailableError
from esocbf_gym.safety.projection import _rows_box_max, ldp_project

__all__ = [
    "BUILTIN_SOLVERS",
    "PIP_PACKAGES",
    "PIQP_DEFAULT_SETTINGS",
    "BackendAnswer",
    "LeastDistanceBackend",
    "PiqpDenseBackend",
    "QPBackend",
    "QpsolversBackend",
    "make_backend",
    "validate_solver",
]

FloatArray = NDArray[np.float64]

#: pip package providing each common qpsolvers backend (for error messages).
PIP_PACKAGES: dict[str, str] = {
    "piqp": "piqp",
    "osqp": "osqp",
    "proxqp": "proxsuite",
    "clarabel": "clarabel",
    "quadprog": "quadprog",
    "daqp": "daqp",
    "cvxopt": "cvxopt",
    "highs": "highspy",
    "ecos": "ecos",
    "scs": "scs",
    "qpalm": "qpalm",
    "qpoases": "qpoases",
    "gurobi": "gurobipy",
    "mosek": "mosek",
}

#: solver names that use only the built-in exact solvers (no qpsolvers backend).
BUILTIN_SOLVERS = frozenset({"fast", "exact"})

#: PIQP settings used unless ``solver_options`` overrides them. PIQP's own default stops at a
#: duality gap *relative* to the objective (1e-9 · |obj|); a purely absolute 1e-9 (N·m)² gap
#: costs ~1-2 more iterations and removes the ~1e-5..1e-3 N·m errors seen when u_nom is far
#: outside the box (measured on 3000 random one-row problems: max error 1e-5 N·m, no failures).
PIQP_DEFAULT_SETTINGS: dict[str, Any] = {"eps_duality_gap_abs": 1e-9, "eps_duality_gap_rel": 0.0}


class BackendAnswer(NamedTuple):
    """One backend call's outcome.

    Attributes:
        u: (n,) torque, N·m, not yet checked against the rows; None when the backend gave none.
        iterations: backend iterations when reported (0 for the built-in solver), else None.
        message: why there is no answer (backend status), else "".
        exact: a finite exact method produced ``u`` (nothing to polish).
        cut_short: the backend stopped at its iteration limit: ``u`` is usable only if the
            active-set polish certifies it (``message`` says why otherwise).
    """

    u: FloatArray | None
    iterations: int | None
    message: str = ""
    exact: bool = False
    cut_short: bool = False


class QPBackend:
    """A backend set up for n inputs, K rows and the box ``lb ≤ u ≤ ub`` (see module doc).

    ``name`` is what :attr:`esocbf_gym.safety.qp.QPResult.solver` reports for its answers.
    """

    name: str

    def solve(self, u_nom: FloatArray, A: FloatArray, b: FloatArray, uc: FloatArray) -> BackendAnswer:
        """eq. 21 for ``u_nom`` (n,), ``A`` (K, n), ``b`` (K,); ``uc = clip(u_nom)``."""
        raise NotImplementedError

    def solve_relaxed(self, u_nom: FloatArray, A: FloatArray, b: FloatArray, uc: FloatArray,
                      hard: NDArray[np.bool_] | None = None) -> BackendAnswer:
        """The slack relaxation; its ``u`` is clipped into the box. Rows where ``hard`` is True
        get no slack (they stay constraints; the problem can then be infeasible)."""
        raise NotImplementedError


class LeastDistanceBackend(QPBackend):
    """The built-in exact solver (``solver="fast"`` / ``"exact"``): least-distance programming
    by NNLS on the rows and the box stacked as one system (:func:`ldp_project`)."""

    name = "ldp"

    def __init__(self, n: int, k: int, lb: FloatArray, ub: FloatArray, slack_weight: float) -> None:
        self.n, self.k = n, k
        self.lb, self.ub = lb, ub
        self._sw = math.sqrt(slack_weight)

    def _stacked(self, A: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Rows and box as one system ``G u ≥ h`` (infinite bounds dropped)."""
        eye = np.eye(self.n)
        lo, hi = np.isfinite(self.lb), np.isfinite(self.ub)
        G = np.vstack((A, eye[lo], -eye[hi]))
        h = np.concatenate((b, self.lb[lo], -self.ub[hi]))
        return G, h

    def solve(self, u_nom, A, b, uc):
        u = ldp_project(u_nom, *self._stacked(A, b))
        return BackendAnswer(u, 0, "" if u is not None else "ldp: infeasible", exact=True)

    def solve_relaxed(self, u_nom, A, b, uc, hard=None):
        # the slack problem in y = √w s is a projection of (u_nom, 0) too; a hard row's slack is
        # pinned to 0 by the extra row −y ≥ 0
        n, k, sw = self.n, self.k, self._sw
        G, h = self._stacked(A, b)
        pins = np.flatnonzero(hard) if hard is not None else np.zeros(0, int)
        Gr = np.zeros((G.shape[0] + k + pins.size, n + k))
        Gr[: G.shape[0], :n] = G
        Gr[:k, n:] = np.eye(k) / sw
        Gr[G.shape[0] : G.shape[0] + k, n:] = np.eye(k)
        Gr[G.shape[0] + k + np.arange(pins.size), n + pins] = -1.0
        hr = np.concatenate((h, np.zeros(k + pins.size)))
        x = ldp_project(np.concatenate((u_nom, np.zeros(k))), Gr, hr)
        if x is None or not np.all(np.isfinite(x)):
            return BackendAnswer(None, 0, "ldp: relaxed problem failed")
        return BackendAnswer(np.clip(x[:n], self.lb, self.ub), 0)


class _ShiftedBackend(QPBackend):
    """The shifted qpsolvers-form data of both problems (module doc), preallocated and updated
    in place on every call; subclasses hand them to their solver."""

    def __init__(self, solver: str, n: int, k: int, lb: FloatArray, ub: FloatArray, slack_weight: float,
                 options: dict[str, Any]) -> None:
        self.name = solver
        self.n, self.k = n, k
        self.lb, self.ub = lb, ub
        self.options = dict(options)
        self._c = np.zeros(n)
        self._G = np.zeros((k, n), order="F")
        self._h = np.zeros(k)
        self._xl = lb.copy()
        self._xu = ub.copy()
        # relaxed problem in (x, s): rows −A x − s ≤ A uc − b, 0 ≤ s ≤ s_max
        self._c_r = np.zeros(n + k)
        self._G_r = np.zeros((k, n + k), order="F")
        self._G_r[:, n:] = -np.eye(k)
        self._h_r = np.zeros(k)
        self._lb_r = np.concatenate((lb, np.zeros(k)))
        self._ub_r = np.concatenate((ub, np.zeros(k)))
        self._P = np.asfortranarray(2.0 * np.eye(n))
        self._P_r = np.asfortranarray(np.diag(np.concatenate((np.full(n, 2.0), np.full(k, 2.0 * slack_weight)))))

    def _shift(self, u_nom, A, b, uc) -> None:
        np.subtract(uc, u_nom, out=self._c)
        self._c *= 2.0
        np.negative(A, out=self._G)
        np.matmul(A, uc, out=self._h)
        self._h -= b
        np.subtract(self.lb, uc, out=self._xl)
        np.subtract(self.ub, uc, out=self._xu)

    def _shift_relaxed(self, u_nom, A, b, uc, hard=None) -> None:
        n = self.n
        # The slack s_j never exceeds the violation at the worst box point, and a finite upper
        # bound keeps backends without infinite-bound support happy; a hard row's is 0.
        s_max = np.maximum(0.0, b + _rows_box_max(-A, self.lb, self.ub))
        if hard is not None:
            s_max[hard] = 0.0
        np.subtract(uc, u_nom, out=self._c_r[:n])
        self._c_r[:n] *= 2.0
        self._G_r[:, :n] = -A
        np.matmul(A, uc, out=self._h_r)
        self._h_r -= b
        np.subtract(self.lb, uc, out=self._lb_r[:n])
        np.subtract(self.ub, uc, out=self._ub_r[:n])
        self._ub_r[n:] = s_max


class PiqpDenseBackend(_ShiftedBackend):
    """PIQP's native dense solver, one for each problem: set up once, ``update`` per call
    (scripts/bench_qp.py: faster than qpsolvers' ``solve_problem``, which rebuilds it each call).
    ``options`` are PIQP settings attributes; the main QP adds :data:`PIQP_DEFAULT_SETTINGS`."""

    def __init__(self, n, k, lb, ub, slack_weight, options) -> None:
        super().__init__("piqp", n, k, lb, ub, slack_weight, options)
        import piqp

        self.main = piqp.DenseSolver()
        self.relaxed = piqp.DenseSolver()
        # our absolute-gap default only for the main QP: the relaxed objective carries
        # w‖s‖² (~1e10 for w = 1e6), where PIQP's relative gap is the right criterion
        for solver, opts in ((self.main, {**PIQP_DEFAULT_SETTINGS, **self.options}), (self.relaxed, self.options)):
            solver.settings.verbose = False
            for key, value in opts.items():
                if not hasattr(solver.settings, key):
                    raise ValueError(f"solver_options: PIQP has no setting {key!r}")
                setattr(solver.settings, key, value)
        self.main.setup(self._P, self._c, None, None, self._G, None, self._h, self._xl, self._xu)
        self.relaxed.setup(self._P_r, self._c_r, None, None, self._G_r, None, self._h_r, self._lb_r, self._ub_r)

    def solve(self, u_nom, A, b, uc):
        self._shift(u_nom, A, b, uc)
        solver = self.main
        solver.update(c=self._c, G=self._G, h_u=self._h, x_l=self._xl, x_u=self._xu)
        status = solver.solve()
        iters = int(solver.result.info.iter)
        if status.name == "PIQP_MAX_ITER_REACHED":
            return BackendAnswer(uc + solver.result.x, iters, f"piqp: {status.name}", cut_short=True)
        if status.name != "PIQP_SOLVED":
            return BackendAnswer(None, iters, f"piqp: {status.name}")
        return BackendAnswer(uc + solver.result.x, iters)

    def solve_relaxed(self, u_nom, A, b, uc, hard=None):
        self._shift_relaxed(u_nom, A, b, uc, hard)
        solver = self.relaxed
        solver.update(c=self._c_r, G=self._G_r, h_u=self._h_r, x_l=self._lb_r, x_u=self._ub_r)
        status = solver.solve()
        iters = int(solver.result.info.iter)
        x = np.array(solver.result.x, copy=True)
        # the relaxed problem is always feasible: an iterate cut short by the iteration
        # limit is still a better answer than braking
        usable = status.name in ("PIQP_SOLVED", "PIQP_MAX_ITER_REACHED")
        if not usable or not np.all(np.isfinite(x)):
            return BackendAnswer(None, iters, f"piqp relaxed: {status.name}")
        return BackendAnswer(np.clip(uc + x[: self.n], self.lb, self.ub), iters)


class QpsolversBackend(_ShiftedBackend):
    """Any qpsolvers backend through prebuilt :class:`qpsolvers.Problem` objects, refilled in
    place per call. ``options`` are ``solve_problem`` keyword arguments (for ``"piqp"`` the main
    QP adds :data:`PIQP_DEFAULT_SETTINGS`)."""

    def __init__(self, solver, n, k, lb, ub, slack_weight, options) -> None:
        super().__init__(solver, n, k, lb, ub, slack_weight, options)
        from qpsolvers import Problem

        self._options_main = dict(self.options)
        if solver == "piqp":
            self._options_main = {**PIQP_DEFAULT_SETTINGS, **self.options}
        self.problem = Problem(
            np.array(self._P), self._c.copy(), np.array(self._G), self._h.copy(),
            lb=self._xl.copy(), ub=self._xu.copy(),
        )  # fmt: skip
        self.problem_relaxed = Problem(
            np.array(self._P_r), self._c_r.copy(), np.array(self._G_r), self._h_r.copy(),
            lb=self._lb_r.copy(), ub=self._ub_r.copy(),
        )  # fmt: skip

    def solve(self, u_nom, A, b, uc):
        from qpsolvers import solve_problem  # looked up per call (tests replace it)

        self._shift(u_nom, A, b, uc)
        pr = self.problem
        pr.q[:] = self._c
        pr.G[:] = self._G
        pr.h[:] = self._h
        pr.lb[:] = self._xl
        pr.ub[:] = self._xu
        sol = solve_problem(pr, solver=self.name, **self._options_main)
        iters = _iterations(sol)
        if not sol.found or sol.x is None:
            return BackendAnswer(None, iters, f"{self.name}: not solved")
        return BackendAnswer(uc + np.asarray(sol.x, dtype=float), iters)

    def solve_relaxed(self, u_nom, A, b, uc, hard=None):
        from qpsolvers import solve_problem

        self._shift_relaxed(u_nom, A, b, uc, hard)
        pr = self.problem_relaxed
        pr.q[:] = self._c_r
        pr.G[:] = self._G_r
        pr.h[:] = self._h_r
        pr.lb[:] = self._lb_r
        pr.ub[:] = self._ub_r
        sol = solve_problem(pr, solver=self.name, **self.options)
        iters = _iterations(sol)
        if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
            return BackendAnswer(None, iters, f"{self.name} relaxed: not solved")
        x = np.asarray(sol.x, dtype=float)
        return BackendAnswer(np.clip(uc + x[: self.n], self.lb, self.ub), iters)


def make_backend(
    solver: str,
    n: int,
    k: int,
    lb: FloatArray,
    ub: FloatArray,
    slack_weight: float,
    *,
    piqp_api: str = "auto",
    options: dict[str, Any] | None = None,
) -> QPBackend | None:
    """The backend for a solver name checked by :func:`validate_solver`, set up for n inputs,
    k rows and the box ``lb ≤ u ≤ ub`` (N·m; the arrays are kept, not copied); None for k = 0
    (the box projection is then the answer). ``piqp_api="auto"``/``"native"`` take PIQP's dense
    API for ``"piqp"``, ``"qpsolvers"`` routes it through qpsolvers like any other backend.

    Raises:
        ValueError: an option PIQP does not have.
    """
    if k == 0:
        return None
    options = dict(options or {})
    if solver in BUILTIN_SOLVERS:
        return LeastDistanceBackend(n, k, lb, ub, slack_weight)
    if solver == "piqp" and piqp_api in ("auto", "native"):
        return PiqpDenseBackend(n, k, lb, ub, slack_weight, options)
    return QpsolversBackend(solver, n, k, lb, ub, slack_weight, options)


def _iterations(sol: Any) -> int | None:
    """Iteration count from a qpsolvers Solution when the backend reports one (PIQP does)."""
    extras = getattr(sol, "extras", None)
    info = extras.get("info") if isinstance(extras, dict) else None
    it = getattr(info, "iter", None)
    return int(it) if it is not None else None


def _known_qpsolvers_names() -> list[str]:
    import qpsolvers.solvers as s

    names = {x[: -len("_solve_qp")] for x in getattr(s, "__all__", []) if x.endswith("_solve_qp")}
    return sorted(names | set(PIP_PACKAGES))


def validate_solver(solver: str) -> str:
    """The normalised solver name (lower case), a built-in one or an installed qpsolvers backend.

    Raises:
        SolverNotAvailableError: unknown or not installed (the message lists
            ``qpsolvers.available_solvers`` and the pip command).
    """
    if not isinstance(solver, str) or not solver:
        raise SolverNotAvailableError(f"solver must be a non-empty string, got {solver!r}")
    name = solver.strip().lower()
    if name in BUILTIN_SOLVERS:
        return name
    import qpsolvers

    available = list(qpsolvers.available_solvers)
    if name in available:
        return name
    known = _known_qpsolvers_names()
    if name in known:
        pkg = PIP_PACKAGES.get(name)
        how = f"pip install {pkg}" if pkg else f"pip install qpsolvers[{name}]"
        raise SolverNotAvailableError(
            f"QP solver {solver!r} is not installed. Installed qpsolvers backends "
            f"(qpsolvers.available_solvers): {available}; built-in: {sorted(BUILTIN_SOLVERS)}. "
            f"Install it with: {how}  (or: pip install qpsolvers[{name}])"
        )
    raise SolverNotAvailableError(
        f"unknown QP solver {solver!r}. Installed qpsolvers backends "
        f"(qpsolvers.available_solvers): {available}; built-in: {sorted(BUILTIN_SOLVERS)}; "
        f"other qpsolvers names: {[k for k in known if k not in available]}. "
        f"Install a backend with e.g.: pip install qpsolvers[piqp]  (or pip install piqp)"
    )
