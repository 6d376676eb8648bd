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
    assert FALLBACK_STATUSES == ("relaxed_limits", "relaxed_barrier", "relaxed", "fallback_brake", "invalid_input")


# ------------------------------------------------------------------------------ the limit rows first
@pytest.mark.parametrize("solver,api", BACKENDS)
def test_limits_hard_relaxes_the_barrier_row(solver, api):
    # the same conflict, the limit class winning: u0 stays at the limit row's 0.2, the barrier row
    # u0 ≥ 0.5 is violated by 0.3, u1 keeps its nominal
    qp = _qp(solver, api, 2, 1)
    r = qp.solve_limits_hard(np.array([0.0, 0.4]), A_CONFLICT, B_CONFLICT)
    assert r.status == QPStatus.RELAXED_BARRIER
    np.testing.assert_allclose(r.u, [0.2, 0.4], atol=1e-6)
    assert r.slack == pytest.approx(0.3, abs=1e-6)


@pytest.mark.parametrize("solver,api", BACKENDS)
def test_limits_hard_with_infeasible_limit_rows_weighs_them_first(solver, api):
    # the limit row u0 ≥ 1.5 cannot hold in the box [-1, 1]: every row relaxed, the limit row now
    # weighted (1/LIMIT_SLACK_SCALE)² times the barrier row u0 ≤ 0.2, so u0 goes to the box edge
    qp = _qp(solver, api, 2, 1)
    A = np.array([[-1.0, 0.0], [1.0, 0.0]])  # barrier: −u0 ≥ −0.2; limit: u0 ≥ 1.5
    r = qp.solve_limits_hard(np.zeros(2), A, np.array([-0.2, 1.5]))
    assert r.status == QPStatus.RELAXED
    assert r.u[0] == pytest.approx(1.0, abs=1e-6)
    assert r.u[1] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("solver,api", [("piqp", "auto"), ("piqp", "qpsolvers")])
def test_limits_hard_takes_the_exact_projection_when_the_backend_fails(solver, api):
    qp = _qp(solver, api, 2, 1, fast_path=False)

    def fail(*args, **kwargs):
        raise RuntimeError("backend down")

    qp.backend.solve_relaxed = fail
    r = qp.solve_limits_hard(np.array([0.0, 0.4]), A_CONFLICT, B_CONFLICT)
    assert r.status == QPStatus.RELAXED_BARRIER and r.solver == "ldp"
    np.testing.assert_allclose(r.u, [0.2, 0.4], atol=1e-6)


def test_limits_hard_needs_row_classes_and_finite_input():
    assert _qp("piqp", "auto", 2, None).solve_limits_hard(np.zeros(2), A_CONFLICT, B_CONFLICT) is None
    qp = _qp("piqp", "auto", 2, 1)
    assert qp.solve_limits_hard(np.array([np.nan, 0.0]), A_CONFLICT, B_CONFLICT) is None
    with pytest.raises(ValueError, match="expected u_nom"):
        qp.solve_limits_hard(np.zeros(3), A_CONFLICT, B_CONFLICT)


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


@pytest.mark.parametrize("kernels", [True, False])
def test_the_robot_limits_win_over_the_obstacle_rows_when_they_cannot_both_hold(panda_model, kernels):
    """At rest 20 mm from an obstacle with a 14 ms input delay, the certified rows grow with the
    bound's start transient until they cannot hold within the enforced joint limits; keeping them
    exactly (relaxed_limits) would drive joints past the robot's own q̈max (a reflex stop). The
    filter then keeps the rows built with the robot's limits and relaxes the obstacle rows
    (relaxed_barrier): every answer accelerates the held arm within q̈max, and each fallback is
    counted."""
    from esocbf_gym import SafetyFilterCore

    qdd_max = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    p0 = panda_model.ee_position(q0)
    radius = 0.03
    center = p0 + np.array([0.0, 0.0, -1.0]) * (radius + 0.02)  # the surface 20 mm below the point
    core = SafetyFilterCore(panda_model, [(center, radius)], torque_limits=np.array([87.0] * 4 + [12.0] * 3),
                            dt=0.001, accel_limits=qdd_max,
                            velocity_limits=np.array([2.175] * 4 + [2.61] * 3), kernels=kernels, delay=0.014)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        core.reset(q0)
        g = panda_model.gravity(q0)
        minv = np.linalg.inv(panda_model.compute(q0, np.zeros(7)).M)
        seen: dict[str, int] = {}
        for _ in range(40):
            u, d = core.step(q0, g)
            seen[d["qp_status"]] = seen.get(d["qp_status"], 0) + 1
            assert np.all(np.abs(minv @ (u - g)) <= qdd_max), (d["qp_status"], minv @ (u - g))
    assert seen.get("relaxed_barrier", 0) > 0, seen
    for name in FALLBACK_STATUSES:
        assert d["fallbacks"][name] == seen.get(name, 0), (name, d["fallbacks"], seen)


def test_an_approaching_arm_keeps_the_obstacle_rows(panda_model, monkeypatch):
    """`within_robot_limits` relaxes the obstacle rows for the robot's limits except for an arm
    moving into an obstacle it may reach within RELAX_HORIZON_S (0 s: one it may already touch,
    h₋ ≤ 0), with ḣ = 2(p − c)ᵀJ v_r; there the level-1 answer stands (a possible reflex stop
    rather than a relaxed obstacle row)."""
    from types import SimpleNamespace

    from esocbf_gym import SafetyFilterCore
    from esocbf_gym.filter import certified_step
    from esocbf_gym.filter.certified_step import within_robot_limits

    qdd_max = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    t = panda_model.compute(q0, np.zeros(7))
    center = t.p + np.array([0.0, 0.0, -0.05])
    core = SafetyFilterCore(panda_model, [(center, 0.03)], torque_limits=np.array([87.0] * 4 + [12.0] * 3), dt=0.001,
                            accel_limits=qdd_max, velocity_limits=np.array([2.175] * 4 + [2.61] * 3), kernels=False)
    s = core._cert.s
    calls = []

    class StubQP:
        def solve_limits_hard(self, u_nom, A, b):
            calls.append(b.copy())
            return SimpleNamespace(status="relaxed_barrier", u=np.zeros(7))

    n = 7
    A = np.vstack([np.zeros((2, n)), t.Minv, -t.Minv])
    b = np.zeros(2 + 2 * n)
    level1 = SimpleNamespace(status="relaxed_limits", u=np.full(7, 80.0))  # far past every q̈max
    clear = np.array([0.05**2 - 0.03**2])  # h₋ > 0: clear of the surface in the worst case
    touching = np.array([-1e-5])  # h₋ ≤ 0: it may touch
    # the velocity that moves the point straight at the obstacle's centre at 0.5 m/s
    v_in = np.linalg.lstsq(t.J, np.array([0.0, 0.0, -0.5]), rcond=None)[0]
    hd = 2.0 * (t.p - center) @ (t.J @ v_in)
    assert hd < 0 and clear[0] + 0.05 * hd < 0  # it would reach the obstacle within 50 ms
    args = (t.p, t.J, center[None, :], t.Minv, np.zeros(n))
    rest = (np.full(n, 0.1), np.full(n, 1e-4), np.full(n, 5.0), q0)

    def call(res, h_lo, v):
        return within_robot_limits(StubQP(), s, res, np.zeros(n), A, b, h_lo, *args, v, *rest)

    assert certified_step.RELAX_HORIZON_S == 0.0
    assert call(level1, touching, v_in) is level1 and not calls  # moving into it: level 1 stands
    assert call(level1, touching, -v_in).status == "relaxed_barrier"  # moving away
    assert call(level1, clear, v_in).status == "relaxed_barrier"  # clear of it in the worst case
    monkeypatch.setattr(certified_step, "RELAX_HORIZON_S", 0.05)
    assert call(level1, clear, v_in) is level1  # reached within the horizon
    assert len(calls) == 2
    # the robot-limit rows replace the enforced ones: wider than ā by q̈max − ā where neither
    # the velocity nor the position rows bind (at rest, mid-range)
    lo = calls[0][2:2 + n]
    assert np.all(lo < 0) and np.all(-lo <= qdd_max)
    # an answer already within the robot's limits is kept as it is
    # (holding the arm at rest: u = G with the disturbance estimate d_r = −M⁻¹G of the paper's Δd)
    calm = SimpleNamespace(status="relaxed_limits", u=t.G.copy())
    held = (t.p, t.J, center[None, :], t.Minv, -t.Minv @ t.G)
    assert within_robot_limits(StubQP(), s, calm, np.zeros(n), A, b, clear, *held, np.zeros(n), *rest) is calm
