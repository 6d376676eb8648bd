"""Tests of the safety QP (eq. 21): KKT conditions, fast path vs PIQP, fallbacks, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import nnls

import qpsolvers
from esocbf_gym.safety import qp as qpmod
from esocbf_gym.exceptions import QPSolverError, SolverNotAvailableError
from esocbf_gym.safety.qp_backends import LeastDistanceBackend, PiqpDenseBackend, QpsolversBackend
from esocbf_gym.safety.qp import (
    QP_STATUSES,
    QPResult,
    SafetyQP,
    box_row_max,
    ldp_project,
    polish_active_set,
    project_one_row_box,
    solve_safety_qp,
)

N = 7
TAU = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])  # Panda torque limits, N·m
LB, UB = -TAU, TAU


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def assert_kkt(u, u_nom, A, b, lb, ub, tol=1e-8):
    """KKT of min ‖u − u_nom‖² s.t. A u ≥ b, lb ≤ u ≤ ub, multipliers recovered by NNLS.

    Stationarity 2(u − u_nom) − Aᵀλ − μ_lb + μ_ub = 0 with λ, μ ≥ 0 supported on the active
    set only (so complementarity holds by construction), and primal feasibility.
    """
    scale_b = 1.0 + np.abs(b)
    r = A @ u - b
    assert np.all(r >= -tol * scale_b), f"row violation {r.min()}"
    assert np.all(u >= lb - tol) and np.all(u <= ub + tol), "box violation"
    act_rows = np.abs(r) <= 1e-7 * scale_b
    act_lb = np.abs(u - lb) <= 1e-7 * (1 + np.abs(lb))
    act_ub = np.abs(u - ub) <= 1e-7 * (1 + np.abs(ub))
    eye = np.eye(u.size)
    C = np.hstack([A[act_rows].T, eye[:, act_lb], -eye[:, act_ub]])
    d = 2.0 * (u - u_nom)
    if C.shape[1] == 0:
        assert np.linalg.norm(d) <= tol * (1 + np.linalg.norm(u_nom))
        return
    lam, res = nnls(C, d)
    assert res <= tol * (1.0 + np.linalg.norm(d)), f"stationarity residual {res}"
    assert np.all(lam >= 0)


def piqp_reference():
    """Independent PIQP dense solver with tight tolerances: min ‖u − u0‖², A u ≥ b, box.

    Written separately from SafetyQP on purpose. Unit rows and the shift x = u − clip(u0)
    leave the minimiser unchanged but make PIQP's tolerances meaningful (rows of norm 1e-3
    and 30 look alike; the objective at the optimum is O(‖x‖²), not ~1e4). A purely
    absolute duality gap of 1e-11 then gives ~1e-10 accuracy in u on most problems (~1e-7
    on near-degenerate ones); the few problems where PIQP hits its iteration limit with
    residuals and gap already below 1e-9 are accepted. Returns (u_raw, refine): ``refine()``
    polishes PIQP's answer on PIQP's own active set (``polish_active_set``: kept only if it
    passes every KKT condition to 1e-9, which makes it the exact optimum; else u_raw). It is
    lazy because most raw answers already agree to 1e-8.
    """
    import piqp

    solvers = {}

    def solve(u0, A, b, lb, ub):
        k = A.shape[0]
        nrm = np.linalg.norm(A, axis=1)
        An, bn = A / nrm[:, None], b / nrm
        z = np.clip(u0, lb, ub)
        c, G, h = 2 * (z - u0), np.asfortranarray(-An), An @ z - bn
        xl, xu = lb - z, ub - z
        s = solvers.get(k)
        if s is None:
            s = solvers[k] = piqp.DenseSolver()
            s.settings.eps_abs = 1e-10
            s.settings.eps_rel = 0.0
            s.settings.eps_duality_gap_abs = 1e-11
            s.settings.eps_duality_gap_rel = 0.0
            s.settings.max_iter = 100
            s.setup(np.asfortranarray(2 * np.eye(u0.size)), c, None, None, G, None, h, xl, xu)
        else:
            s.update(c=c, G=G, h_u=h, x_l=xl, x_u=xu)
        status = s.solve()
        info = s.result.info
        ok = status.name == "PIQP_SOLVED" or (
            status.name == "PIQP_MAX_ITER_REACHED"
            and max(info.primal_res, info.dual_res, abs(info.duality_gap)) < 1e-9
        )
        if not ok:
            return None, lambda: None
        u = z + s.result.x

        def refine():
            polished = polish_active_set(u, u0, A, b, lb, ub)
            return u if polished is None else polished

        return u, refine

    return solve


def _rel_err(u, v):
    return float(np.max(np.abs(u - v)) / (1.0 + np.max(np.abs(v))))


def random_one_row_problems(rng, count, n=N):
    """Feasible one-row-plus-box problems whose row is violated at clip(u_nom) (vectorised)."""
    u_nom = rng.normal(0, 1, (count, n)) * TAU * rng.choice([0.3, 1.0, 2.0], (count, 1))
    a = rng.normal(size=(count, n)) * rng.choice([1e-3, 1.0, 30.0], (count, 1))
    # some exact zeros in a (joints the row does not depend on)
    a[rng.random((count, n)) < 0.1] = 0.0
    a[np.all(a == 0, axis=1), 0] = 1.0
    uc = np.clip(u_nom, LB, UB)
    g_c = np.einsum("ij,ij->i", a, uc)
    g_max = np.sum(np.maximum(a * UB, a * LB), axis=1)
    frac = rng.uniform(0.0, 1.0, count) ** 2  # from just-violated to nearly box-infeasible
    b = g_c + frac * (g_max - g_c) + 1e-9 * np.abs(g_max - g_c)
    b = np.minimum(b, g_max)
    return u_nom, a, b


# --------------------------------------------------------------------------------------------
# the one-row exact solver
# --------------------------------------------------------------------------------------------
def test_fast_path_matches_piqp_on_10000_random_one_row_problems():
    rng = np.random.default_rng(0)
    count = 10_000
    u_nom, a, b = random_one_row_problems(rng, count)
    ref = piqp_reference()
    qp = SafetyQP(N, 1, LB, UB, solver="piqp")
    max_err = 0.0
    n_fast = 0
    for i in range(count):
        res = qp.solve(u_nom[i], a[i : i + 1], b[i : i + 1])
        assert res.status in ("fast_path", "unconstrained")
        n_fast += res.status == "fast_path"
        u_raw, refine = ref(u_nom[i], a[i : i + 1], b[i : i + 1], LB, UB)
        assert u_raw is not None
        err = _rel_err(res.u, u_raw)
        assert err <= 1e-7, (i, err, res.u, u_raw)
        if err > 1e-8:
            err = _rel_err(res.u, refine())
        max_err = max(max_err, err)
        assert err <= 1e-8, (i, err, res.u, u_raw)
        assert a[i] @ res.u >= b[i] - 1e-9 * (1 + abs(b[i]))
        assert np.all(res.u >= LB) and np.all(res.u <= UB)
    assert n_fast >= 0.99 * count


def test_fast_path_satisfies_kkt_exactly():
    rng = np.random.default_rng(1)
    u_nom, a, b = random_one_row_problems(rng, 500)
    for i in range(500):
        u = project_one_row_box(u_nom[i], a[i], float(b[i]), LB, UB)
        assert_kkt(u, u_nom[i], a[i : i + 1], b[i : i + 1], LB, UB, tol=1e-10)


def test_one_row_solver_edge_cases():
    a = np.array([1.0, 0.0, -2.0])
    lb, ub = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    # row already satisfied: clip(u0) returned
    u0 = np.array([3.0, 0.5, -3.0])
    np.testing.assert_array_equal(project_one_row_box(u0, a, 2.0, lb, ub), [1.0, 0.5, -1.0])
    # infeasible with the box: max aᵀu = 1 + 2 = 3
    assert box_row_max(a, lb, ub) == 3.0
    assert project_one_row_box(np.zeros(3), a, 3.0 + 1e-9, lb, ub) is None
    # exactly at the feasibility limit: the maximising vertex
    u = project_one_row_box(np.zeros(3), a, 3.0, lb, ub)
    np.testing.assert_allclose(u, [1.0, 0.0, -1.0], atol=1e-12)
    # unbounded box components and a fixed component (lb = ub)
    lb2, ub2 = np.array([-np.inf, 0.5, -1.0]), np.array([np.inf, 0.5, 1.0])
    a2 = np.array([1.0, 3.0, 1.0])
    u = project_one_row_box(np.zeros(3), a2, 10.0, lb2, ub2)
    assert_kkt(u, np.zeros(3), a2[None], np.array([10.0]), lb2, ub2, tol=1e-12)
    assert box_row_max(a2, lb2, ub2) == np.inf
    # all-zero row: feasible iff b <= 0
    assert project_one_row_box(np.zeros(3), np.zeros(3), 1.0, lb, ub) is None
    np.testing.assert_array_equal(project_one_row_box(np.zeros(3), np.zeros(3), -1.0, lb, ub),
                                  np.zeros(3))  # fmt: skip


# --------------------------------------------------------------------------------------------
# multi-row problems
# --------------------------------------------------------------------------------------------
def random_multi_row(rng, k, count):
    """Random problems with k rows; a mix of fast-path-able and multi-active cases."""
    out = []
    for _ in range(count):
        u_nom = rng.normal(size=N) * TAU * rng.choice([0.3, 1.0, 2.0])
        A = rng.normal(size=(k, N))
        uc = np.clip(u_nom, LB, UB)
        x_feas = rng.uniform(-0.5, 0.5, N) * TAU  # a strictly feasible interior point
        # rows keep x_feas feasible; those with A x_feas > A uc cut off clip(u_nom) when w < 1
        gx, gc = A @ x_feas, A @ uc
        w = rng.uniform(0.0, 1.0, k)
        b = gx - w * np.maximum(0.0, gx - gc) - rng.uniform(0, 1, k) * rng.choice([0.0, 1.0], k)
        out.append((u_nom, A, b))
    return out


@pytest.mark.parametrize("k", [2, 5, 10])
def test_multi_row_solutions_satisfy_kkt_and_match_reference(k):
    rng = np.random.default_rng(10 + k)
    ref = piqp_reference()
    qps = {name: SafetyQP(N, k, LB, UB, solver=name) for name in ("piqp", "exact", "daqp")}
    statuses = {name: {} for name in qps}
    for u_nom, A, b in random_multi_row(rng, k, 200):
        u_raw, refine = ref(u_nom, A, b, LB, UB)
        assert u_raw is not None
        u_ref = refine()
        for name, qp in qps.items():
            res = qp.solve(u_nom, A, b)
            statuses[name][res.status] = statuses[name].get(res.status, 0) + 1
            assert res.status in ("unconstrained", "fast_path", "optimal"), res
            # backend answers are exact after the active-set polish, so 1e-8 holds for all
            err = np.max(np.abs(res.u - u_ref)) / (1 + np.max(np.abs(u_ref)))
            assert err <= 1e-8, (name, res.status, err)
            assert_kkt(res.u, u_nom, A, b, LB, UB, tol=1e-8)
    # the general solver (step 3) must have been exercised, and for few rows the fast path too
    for name in qps:
        assert statuses[name].get("optimal", 0) >= 10, statuses
        if k == 2:
            assert statuses[name].get("fast_path", 0) >= 30, statuses


def test_fast_path_on_multi_row_problems_matches_piqp():
    """Multi-row problems built so that exactly one row binds (step 2 applies)."""
    rng = np.random.default_rng(3)
    ref = piqp_reference()
    qp = SafetyQP(N, 6, LB, UB, solver="piqp")
    count = 0
    u_nom_all, a_all, b_all = random_one_row_problems(rng, 2000)
    for i in range(2000):
        u1 = project_one_row_box(u_nom_all[i], a_all[i], float(b_all[i]), LB, UB)
        others = rng.normal(size=(5, N))
        # other rows satisfied at the one-row optimum, some with small margins
        b_others = others @ u1 - rng.uniform(0, 1, 5) * rng.choice([1e-3, 1.0, 100.0], 5)
        A = np.vstack([others[:2], a_all[i], others[2:]])
        b = np.concatenate([b_others[:2], [b_all[i]], b_others[2:]])
        res = qp.solve(u_nom_all[i], A, b)
        if res.status == "unconstrained":
            continue
        assert res.status == "fast_path", res
        count += 1
        u_raw, refine = ref(u_nom_all[i], A, b, LB, UB)
        # raw interior-point answers lose accuracy when inactive rows pass within ~1e-5 of
        # the optimum; the polished reference is exact
        assert _rel_err(res.u, u_raw) <= 1e-4, i
        assert _rel_err(res.u, u_raw if _rel_err(res.u, u_raw) <= 1e-8 else refine()) <= 1e-8, i
        assert_kkt(res.u, u_nom_all[i], A, b, LB, UB, tol=1e-10)
    assert count >= 1900


def test_native_piqp_equals_qpsolvers_piqp():
    rng = np.random.default_rng(4)
    for k in (1, 4):
        native = SafetyQP(N, k, LB, UB, solver="piqp", fast_path=False, piqp_api="native")
        viaqps = SafetyQP(N, k, LB, UB, solver="piqp", fast_path=False, piqp_api="qpsolvers")
        assert isinstance(native.backend, PiqpDenseBackend) and isinstance(viaqps.backend, QpsolversBackend)
        n_opt = 0
        for u_nom, A, b in random_multi_row(rng, k, 200):
            r1, r2 = native.solve(u_nom, A, b), viaqps.solve(u_nom, A, b)
            assert r1.status == r2.status
            n_opt += r1.status == "optimal"
            np.testing.assert_allclose(r1.u, r2.u, rtol=0, atol=1e-8 * (1 + np.abs(r2.u).max()))
        assert n_opt >= 80
        # the relaxed problem too
        A = np.ones((k, N))
        b = np.full(k, 1e4) + np.arange(k)
        r1, r2 = native.solve(np.zeros(N), A, b), viaqps.solve(np.zeros(N), A, b)
        assert r1.status == r2.status == "relaxed"
        np.testing.assert_allclose(r1.u, r2.u, atol=1e-6)


def test_ldp_project_against_piqp_and_infeasible():
    rng = np.random.default_rng(5)
    ref = piqp_reference()
    for _ in range(100):
        u0 = rng.normal(size=N) * 50
        A = rng.normal(size=(3, N))
        b = A @ np.clip(u0, LB, UB) + rng.uniform(0, 20, 3)
        G = np.vstack([A, np.eye(N), -np.eye(N)])
        h = np.concatenate([b, LB, -UB])
        u = ldp_project(u0, G, h)
        u_ref = ref(u0, A, b, LB, UB)[1]()
        if u_ref is None:
            continue
        np.testing.assert_allclose(u, u_ref, atol=1e-8 * (1 + np.abs(u_ref).max()))
    G = np.array([[1.0, 0.0], [-1.0, 0.0]])
    assert ldp_project(np.zeros(2), G, np.array([1.0, 0.0])) is None  # x ≥ 1 and x ≤ 0


# --------------------------------------------------------------------------------------------
# statuses and fallbacks
# --------------------------------------------------------------------------------------------
def test_unconstrained_returns_box_projection():
    qp = SafetyQP(N, 2, LB, UB)
    u_nom = np.array([100.0, 0, 0, 0, -20.0, 0, 0])
    A = np.zeros((2, N))
    A[0, 1] = 1.0
    b = np.array([-1.0, -1.0])
    res = qp.solve(u_nom, A, b)
    assert res.status == "unconstrained" and res.solver == "clip"
    np.testing.assert_array_equal(res.u, np.clip(u_nom, LB, UB))
    assert res.intervened and res.slack == 0.0 and res.iterations == 0
    assert not res.active.any()
    res = qp.solve(np.zeros(N), A, b)
    assert not res.intervened
    assert isinstance(res, QPResult) and res.solve_time_s > 0


def test_zero_rows():
    res = solve_safety_qp(np.full(N, 100.0), np.zeros((0, N)), np.zeros(0), LB, UB)
    assert res.status == "unconstrained"
    np.testing.assert_array_equal(res.u, UB)


@pytest.mark.parametrize("solver", ["piqp", "daqp", "exact"])
@pytest.mark.parametrize("fast_path", [True, False])
def test_infeasible_problem_is_relaxed_and_minimises_violation(solver, fast_path):
    rng = np.random.default_rng(6)
    for _ in range(20):
        a = rng.normal(size=N)
        gmax = box_row_max(a, LB, UB)
        b = np.array([gmax + rng.uniform(1.0, 100.0)])
        u_nom = rng.normal(size=N) * 30
        res = solve_safety_qp(u_nom, a[None], b, LB, UB, solver=solver, fast_path=fast_path)
        assert res.status == "relaxed", res
        assert np.all(res.u >= LB) and np.all(res.u <= UB)
        # the least possible violation is b − max_box aᵀu; w = 1e6 gets within ~1/w of it
        s_min = b[0] - gmax
        assert s_min <= res.slack + 1e-9
        assert res.slack <= s_min * (1 + 1e-5) + 1e-6, (res.slack, s_min)
        assert res.active[0] and res.intervened


def test_jointly_infeasible_rows_are_relaxed():
    # u_0 ≥ 50 and u_0 ≤ 40: each row alone is feasible with the box, together they are not
    A = np.zeros((2, N))
    A[0, 0], A[1, 0] = 1.0, -1.0
    b = np.array([50.0, -40.0])
    for solver in ("piqp", "daqp", "exact"):
        res = solve_safety_qp(np.zeros(N), A, b, LB, UB, solver=solver)
        assert res.status == "relaxed", (solver, res)
        assert res.u[0] == pytest.approx(45.0, abs=1e-3)  # splits the violation evenly
        assert res.slack == pytest.approx(5.0, abs=1e-3)


class _Boom:
    """Stand-in for a backend that raises on every call."""

    def __init__(self, *a, **k):
        pass

    def __getattr__(self, name):
        def fail(*a, **k):
            raise RuntimeError("backend exploded")

        return fail


def _two_active_rows():
    A = np.zeros((2, N))
    A[0, :2] = [1.0, 1.0]
    A[1, :2] = [1.0, -1.0]
    return np.zeros(N), A, np.array([10.0, 10.0])  # optimum u = (10, 0, ...), both active


def test_failing_native_backend_gives_fallback_brake_without_raising():
    qp = SafetyQP(N, 2, LB, UB, solver="piqp")
    qp.backend.main = _Boom()
    qp.backend.relaxed = _Boom()
    u_nom, A, b = _two_active_rows()
    brake = np.array([200.0, -1.0, 0, 0, 0, 0, 0])
    res = qp.solve(u_nom, A, b, brake=brake)
    assert res.status == "fallback_brake" and res.solver == "brake"
    np.testing.assert_array_equal(res.u, np.clip(brake, LB, UB))
    assert "exploded" in res.message


def test_failing_backend_main_only_gives_relaxed():
    qp = SafetyQP(N, 2, LB, UB, solver="piqp")
    qp.backend.main = _Boom()
    u_nom, A, b = _two_active_rows()
    res = qp.solve(u_nom, A, b)
    assert res.status == "relaxed"
    np.testing.assert_allclose(res.u[:2], [10.0, 0.0], atol=1e-4)


def test_failing_qpsolvers_backend_gives_fallback_brake(monkeypatch):
    qp = SafetyQP(N, 2, LB, UB, solver="daqp", fast_path=False)

    def boom(*a, **k):
        raise RuntimeError("daqp exploded")

    monkeypatch.setattr(qpsolvers, "solve_problem", boom)
    u_nom, A, b = _two_active_rows()
    res = qp.solve(u_nom, A, b)  # no brake given: the default (zeros) is used
    assert res.status == "fallback_brake"
    np.testing.assert_array_equal(res.u, np.zeros(N))
    assert res.slack == pytest.approx(10.0)


def test_backend_returning_nan_or_failure_is_not_trusted(monkeypatch):
    class FakeSol:
        found = True
        x = np.full(N, np.nan)
        extras: dict = {}

    monkeypatch.setattr(qpsolvers, "solve_problem", lambda *a, **k: FakeSol())
    qp = SafetyQP(N, 2, LB, UB, solver="daqp", fast_path=False)
    u_nom, A, b = _two_active_rows()
    res = qp.solve(u_nom, A, b, brake=np.ones(N))
    assert res.status == "fallback_brake"
    np.testing.assert_array_equal(res.u, np.ones(N))


def test_strict_mode_raises_qp_solver_error():
    qp = SafetyQP(N, 2, LB, UB, solver="piqp", strict=True)
    qp.backend.main = _Boom()
    u_nom, A, b = _two_active_rows()
    with pytest.raises(QPSolverError, match="exploded"):
        qp.solve(u_nom, A, b)


@pytest.mark.parametrize("where", ["u_nom", "A", "b"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_inputs_give_invalid_input(where, bad):
    qp = SafetyQP(N, 2, LB, UB)
    u_nom, A, b = _two_active_rows()
    {"u_nom": u_nom, "A": A, "b": b}[where].flat[0] = bad
    brake = np.full(N, 3.0)
    res = qp.solve(u_nom, A, b, brake=brake)
    assert res.status == "invalid_input" and res.solver == "brake"
    np.testing.assert_array_equal(res.u, brake)
    assert np.all(np.isfinite(res.u))
    # a bad brake falls back to the default one, still without raising
    res = qp.solve(u_nom, A, b, brake=np.full(N, np.nan))
    assert res.status == "invalid_input" and np.all(np.isfinite(res.u))


def test_wrong_shapes_raise_value_error():
    qp = SafetyQP(N, 2, LB, UB)
    with pytest.raises(ValueError, match="expected"):
        qp.solve(np.zeros(N), np.zeros((1, N)), np.zeros(1))


def test_statuses_are_the_documented_strings():
    assert set(QP_STATUSES) == {
        "unconstrained", "optimal", "fast_path", "relaxed_limits", "relaxed_barrier", "relaxed",
        "fallback_brake", "invalid_input"
    }  # fmt: skip


# --------------------------------------------------------------------------------------------
# construction
# --------------------------------------------------------------------------------------------
def test_unknown_solver_error_lists_available_and_pip_install():
    with pytest.raises(SolverNotAvailableError) as info:
        SafetyQP(N, 1, LB, UB, solver="no_such_solver")
    msg = str(info.value)
    assert "pip install" in msg and "no_such_solver" in msg
    for name in qpsolvers.available_solvers:
        assert name in msg
    assert isinstance(info.value, ValueError)


def test_known_but_missing_solver_names_its_pip_package():
    missing = [s for s in ("osqp", "proxqp", "clarabel", "quadprog") if s not in qpsolvers.available_solvers]
    if not missing:
        pytest.skip("all probe solvers installed")
    name = missing[0]
    with pytest.raises(SolverNotAvailableError, match=f"pip install {qpmod.PIP_PACKAGES[name]}"):
        SafetyQP(N, 1, LB, UB, solver=name)


def test_fast_and_exact_names_need_no_backend():
    for name in ("fast", "exact", "FAST"):
        qp = SafetyQP(N, 2, LB, UB, solver=name)
        assert isinstance(qp.backend, LeastDistanceBackend)  # no qpsolvers / PIQP object
        u_nom, A, b = _two_active_rows()
        res = qp.solve(u_nom, A, b)
        assert res.status == "optimal" and res.solver == "ldp"
        np.testing.assert_allclose(res.u[:2], [10.0, 0.0], atol=1e-10)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(n=0, n_rows=1, lb=-1, ub=1), "n must"),
        (dict(n=3, n_rows=-1, lb=-1, ub=1), "n_rows"),
        (dict(n=3, n_rows=1, lb=1, ub=-1), "lb must be <= ub"),
        (dict(n=3, n_rows=1, lb=np.zeros(2), ub=1), "lb/ub"),
        (dict(n=3, n_rows=1, lb=-1, ub=1, slack_weight=0.0), "slack_weight"),
        (dict(n=3, n_rows=1, lb=-1, ub=1, piqp_api="other"), "piqp_api"),
        (dict(n=3, n_rows=1, lb=-1, ub=1, solver_options={"nope": 1}), "nope"),
    ],
)
def test_constructor_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SafetyQP(**kwargs)


def test_solver_options_reach_piqp_and_set_box():
    qp = SafetyQP(N, 1, LB, UB, solver="piqp", solver_options={"eps_abs": 1e-10, "max_iter": 77})
    assert qp.backend.main.settings.eps_abs == 1e-10 and qp.backend.main.settings.max_iter == 77
    qp.set_box(-1.0, 1.0)
    res = qp.solve(np.full(N, 5.0), np.zeros((1, N)), np.array([-1.0]))
    np.testing.assert_array_equal(res.u, np.ones(N))
