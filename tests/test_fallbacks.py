"""The QP's fallback levels (esocbf_gym.safety.qp, step 4): genuinely infeasible problems driven
through each level, checked against the solutions worked out by hand, on every backend; and the
filter's per-episode counters."""

from __future__ import annotations

import numpy as np
import pytest

from esocbf_gym.safety.qp import FALLBACK_STATUSES, LIMIT_SLACK_SCALE, QPStatus, SafetyQP

BACKENDS = [("piqp", "auto"), ("piqp", "qpsolvers"), ("fast", "auto")]


def _qp(solver: str, api: str, n_rows: int, priority_rows: int | None, fast_path: bool = True) -> SafetyQP:
    return SafetyQP(2, n_rows, -1.0, 1.0, solver=solver, piqp_api=api, fast_path=fast_path,
                    priority_rows=priority_rows)


# A barrier row u0 ≥ 0.5 and a limit row u0 ≤ 0.2 on the box [-1, 1]²: each feasible with the
# box, not together.
A_CONFLICT = np.array([[1.0, 0.0], [-1.0, 0.0]])
B_CONFLICT = np.array([0.5, -0.2])


@pytest.mark.parametrize("solver,api", BACKENDS)
def test_feasible_rows_are_solved_exactly(solver, api):
    qp = _qp(solver, api, 2, 1)
    r = qp.solve(np.zeros(2), np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([0.5, 0.3]))
    assert r.status in (QPStatus.FAST_PATH, QPStatus.OPTIMAL)
    np.testing.assert_allclose(r.u, [0.5, 0.3], atol=1e-7)


@pytest.mark.parametrize("solver,api", BACKENDS)
def test_limit_rows_are_relaxed_before_the_barrier_rows(solver, api):
    qp = _qp(solver, api, 2, 1)
    r = qp.solve(np.array([0.0, 0.4]), A_CONFLICT, B_CONFLICT)
    # the barrier row holds exactly; the limit row is violated by the least the barrier row allows
    assert r.status == QPStatus.RELAXED_LIMITS
    np.testing.assert_allclose(r.u, [0.5, 0.4], atol=1e-6)
    assert r.slack == pytest.approx(0.3, abs=1e-6)


@pytest.mark.parametrize("solver,api", BACKENDS)
def test_one_class_compromises_between_the_rows(solver, api):
    # without row classes both rows are relaxed alike: the answer splits the conflict
    qp = _qp(solver, api, 2, None)
    r = qp.solve(np.zeros(2), A_CONFLICT, B_CONFLICT)
    assert r.status == QPStatus.RELAXED
    assert r.u[0] == pytest.approx(0.35, abs=1e-4)


@pytest.mark.parametrize("solver,api", BACKENDS)
def test_a_barrier_row_infeasible_with_the_box_is_violated_least(solver, api):
    # u0 ≥ 1.5 cannot hold in the box: every row relaxed, the barrier row weighted
    # (1/LIMIT_SLACK_SCALE)² times more, so u0 goes to the box edge despite the limit row u0 ≤ 0.2
    qp = _qp(solver, api, 2, 1)
    r = qp.solve(np.zeros(2), A_CONFLICT, np.array([1.5, -0.2]))
    assert r.status == QPStatus.RELAXED
    # stationarity in u0 on [-1, 1]: the barrier's pull w (1.5 − u0) outweighs the limit's w s² (u0 − 0.2)
    assert r.u[0] == pytest.approx(1.0, abs=1e-6)
    assert r.u[1] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("solver,api", BACKENDS)
def test_the_classes_compare_in_one_unit(solver, api):
    # the same half-spaces written in other units give the same answer (rows normalised to N·m)
    qp = _qp(solver, api, 2, 1)
    ref = qp.solve(np.array([0.0, 0.4]), A_CONFLICT, B_CONFLICT)
    scale = np.array([1e-3, 50.0])
    r = qp.solve(np.array([0.0, 0.4]), A_CONFLICT * scale[:, None], B_CONFLICT * scale)
    assert r.status == ref.status == QPStatus.RELAXED_LIMITS
    np.testing.assert_allclose(r.u, ref.u, atol=1e-6)
    r2 = qp.solve(np.zeros(2), A_CONFLICT * scale[:, None], np.array([1.5, -0.2]) * scale)
    assert r2.status == QPStatus.RELAXED and r2.u[0] == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("solver,api", BACKENDS)
def test_limit_slack_scale_sets_the_trade_off(solver, api):
    # the all-slack level with a weight small enough for an interior optimum: the barrier row
    # u0 ≥ 1.5 (infeasible in the box) and the limit row u0 ≤ 0.2, rows of unit norm:
    # minimise u0² + w (1.5 − u0)² + w s² (u0 − 0.2)²  (s = LIMIT_SLACK_SCALE), closed form
    w = 1.0
    qp = SafetyQP(2, 2, -1.0, 1.0, solver=solver, piqp_api=api, slack_weight=w, priority_rows=1)
    r = qp.solve(np.zeros(2), A_CONFLICT, np.array([1.5, -0.2]))
    s2 = LIMIT_SLACK_SCALE**2
    assert r.status == QPStatus.RELAXED
    assert r.u[0] == pytest.approx((w * 1.5 + w * s2 * 0.2) / (1.0 + w + w * s2), abs=1e-5)
    # one class: both rows weighted alike
    one = SafetyQP(2, 2, -1.0, 1.0, solver=solver, piqp_api=api, slack_weight=w)
    assert one.solve(np.zeros(2), A_CONFLICT, np.array([1.5, -0.2])).u[0] == pytest.approx(1.7 / 3.0, abs=1e-5)


@pytest.mark.parametrize("solver,api", [("piqp", "auto"), ("piqp", "qpsolvers")])
def test_a_failing_relaxation_brakes(solver, api):
    qp = _qp(solver, api, 2, 1, fast_path=False)

    def fail(*args, **kwargs):
        raise RuntimeError("backend down")

    qp.backend.solve_relaxed = fail
    brake = np.array([0.25, -0.5])
    # the barrier row infeasible with the box: past level 4a to the backend's all-slack problem
    r = qp.solve(np.zeros(2), A_CONFLICT, np.array([1.5, -0.2]), brake=brake)
    assert r.status == QPStatus.FALLBACK_BRAKE
    np.testing.assert_allclose(r.u, brake)
    assert "backend down" in r.message


def test_priority_rows_is_checked():
    with pytest.raises(ValueError, match="priority_rows"):
        SafetyQP(2, 2, -1.0, 1.0, priority_rows=3)
    with pytest.raises(ValueError, match="priority_rows"):
        SafetyQP(2, 2, -1.0, 1.0, priority_rows=-1)


def test_fallback_statuses_are_in_level_order():
    assert FALLBACK_STATUSES == ("relaxed_limits", "relaxed", "fallback_brake", "invalid_input")


# ------------------------------------------------------------------------------ through the filter
@pytest.mark.parametrize("kernels", [True, False])
def test_the_filter_counts_each_fallback_per_episode(panda_model, kernels):
    """The certified default on the Panda with a torque box too small to hold the arm against
    gravity: the joint-limit rows (|q̈| ≤ ā) conflict with the box while the far obstacle's rows do
    not, so the steps are relaxed_limits; an invalid nominal is braked (invalid_input); every one is
    counted in info["safety_filter"]["fallbacks"], and the counters restart with the episode."""
    from esocbf_gym import SafetyFilterCore

    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    tau = np.full(7, 2.0)
    core = SafetyFilterCore(panda_model, [(np.array([0.9, 0.6, 0.9]), 0.05)], torque_limits=tau, dt=0.001,
                            accel_limits=np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]),
                            velocity_limits=np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]),
                            kernels=kernels, on_invalid_action="safe")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        d0 = core.reset(q0)
    assert d0["fallbacks"] == dict.fromkeys(FALLBACK_STATUSES, 0)
    seen: dict[str, int] = {}
    q = q0.copy()
    with warnings.catch_warnings():
        # the measurement is held still while the box cannot hold the arm: the monitor reports it
        warnings.simplefilter("ignore", RuntimeWarning)
        for k in range(30):
            action = np.full(7, np.nan) if k == 20 else np.zeros(7)
            u, d = core.step(q, action)
            seen[d["qp_status"]] = seen.get(d["qp_status"], 0) + 1
            assert np.all(np.abs(u) <= tau + 1e-9)
    assert seen.get("invalid_input", 0) == 1, seen
    assert seen.get("relaxed_limits", 0) > 0, seen
    counted = d["fallbacks"]
    for name in FALLBACK_STATUSES:
        assert counted[name] == seen.get(name, 0), (name, counted, seen)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        core.reset(q0)
    _, d = core.step(q0, np.zeros(7))
    assert sum(d["fallbacks"].values()) == int(d["qp_status"] in FALLBACK_STATUSES)
