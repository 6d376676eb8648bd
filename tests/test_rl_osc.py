"""The end-effector target interface (operational-space nominal), the intervention penalty and the
applied-action report, each against an independent computation."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import esocbf_gym  # noqa: F401  (registers the envs)
from esocbf_gym.experiments.rl_wrappers import (ActionRepeat, AppliedAction, EndEffectorTargetOSC,
                                                InterventionPenalty, normalized_correction,
                                                operational_space_acceleration)


def _random_spd(rng, n):
    a = rng.standard_normal((n, n))
    return a @ a.T + n * np.eye(n)


def test_operational_space_acceleration_tracks_the_task_and_keeps_the_null_space_out():
    rng = np.random.default_rng(3)
    for _ in range(5):
        M = _random_spd(rng, 7)
        J = rng.standard_normal((3, 7))
        xdd = rng.standard_normal(3)
        null = rng.standard_normal(7)
        qdd = operational_space_acceleration(np.linalg.inv(M), J, xdd, null, damping=0.0)
        np.testing.assert_allclose(J @ qdd, xdd, atol=1e-9)  # the task acceleration is the command
        # The null-space part is what is left of q̈_null after removing its task component in the
        # M-metric: it minimises ‖q̈ − q̈_null‖_M subject to J q̈ = ẍ (Lagrange conditions).
        lam = np.linalg.solve(J @ np.linalg.solve(M, J.T), xdd - J @ null)
        np.testing.assert_allclose(qdd, null + np.linalg.solve(M, J.T @ lam), atol=1e-9)


class _ShiftFilter(gym.Wrapper):
    """Stands in for the filter: applies u + du and reports it as the filter does."""

    def __init__(self, env, du):
        super().__init__(env)
        self.du = np.asarray(du, dtype=np.float64)

    def step(self, action):
        u_safe = np.asarray(action, dtype=np.float64) + self.du
        obs, r, term, trunc, info = self.env.step(u_safe)
        info = dict(info)
        info["safety_filter"] = {"u_nom": np.asarray(action, dtype=np.float64), "u_safe": u_safe,
                                 "intervened": bool(np.any(self.du != 0))}
        return obs, r, term, trunc, info


def test_osc_reaches_an_end_effector_target_against_the_default_disturbance():
    env = EndEffectorTargetOSC(gym.make("esocbf_gym/PandaReach-v0"))
    env.reset(seed=4)
    offset = np.array([0.05, -0.08, 0.06])
    for _ in range(2000):
        _, _, term, trunc, info = env.step(offset)
        assert not term, info.get("reflex")
    target = env.initial_ee + offset
    # the true end-effector point (not the controller's estimate), after 2 s
    assert np.linalg.norm(info["ee_pos_true"] - target) < 0.02
    np.testing.assert_allclose(info["applied_action"], offset)  # no filter: the action itself


def test_osc_reports_the_applied_torque_as_a_setpoint_shift():
    du = np.array([0.0, 3.0, 0.0, -2.0, 0.0, 0.5, 0.0])
    base = gym.make("esocbf_gym/PandaReach-v0")
    env = EndEffectorTargetOSC(_ShiftFilter(base, du))
    obs, _ = env.reset(seed=1)
    q = np.asarray(base.unwrapped.safety_spec.q_from_obs(obs), dtype=np.float64)
    a = np.array([0.02, 0.01, -0.03])
    _, _, _, _, info = env.step(a)
    # Independent: MuJoCo's mass matrix and Jacobian of the site at the measured q (step 0).
    m, d = base.unwrapped.model, mujoco.MjData(base.unwrapped.model)
    d.qpos[:7] = q
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_makeM(m, d)
    mujoco.mj_fullM(m, d, M)
    jp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, None, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ee"))
    expected = a + jp[:, :7] @ np.linalg.solve(M[:7, :7], du) / env.kp
    np.testing.assert_allclose(info["applied_action"], expected, rtol=2e-3, atol=1e-7)


def test_intervention_penalty_is_the_normalised_correction():
    du = np.array([1.0, -2.0, 0.0, 4.0, 0.0, 0.0, 0.5])
    base = gym.make("esocbf_gym/PandaReach-v0")
    tl = np.asarray(base.unwrapped.safety_spec.torque_limits, dtype=np.float64)
    plain = _ShiftFilter(gym.make("esocbf_gym/PandaReach-v0"), du)
    pen = InterventionPenalty(_ShiftFilter(base, du), weight=2.5)
    plain.reset(seed=0)
    pen.reset(seed=0)
    u = np.zeros(7)
    _, r0, *_ = plain.step(u)
    _, r1, _, _, info = pen.step(u)
    expected = 2.5 * float(np.sqrt(np.sum((du / tl) ** 2)))
    assert info["intervention_penalty"] == pytest.approx(expected, rel=1e-12)
    assert r0 - r1 == pytest.approx(expected, rel=1e-9)
    assert normalized_correction(du, np.zeros(7), tl) == pytest.approx(expected / 2.5)
    with pytest.raises(ValueError, match="weight"):
        InterventionPenalty(base, weight=-1.0)
    with pytest.raises(ValueError, match="filter"):
        p = InterventionPenalty(gym.make("esocbf_gym/PandaReach-v0"), 1.0)
        p.reset(seed=0)
        p.step(u)


def test_applied_action_is_rescaled_like_the_action_and_averaged_over_the_repeat():
    from gymnasium.wrappers import RescaleAction

    env = AppliedAction(RescaleAction(ActionRepeat(EndEffectorTargetOSC(gym.make("esocbf_gym/PandaReach-v0")), 5),
                                      -1.0, 1.0))
    env.reset(seed=0)
    a = np.array([0.5, -0.25, 1.0])
    _, _, _, _, info = env.step(a)
    np.testing.assert_allclose(info["applied_action"], a, atol=1e-12)  # unfiltered: what was proposed


def test_osc_rejects_bad_arguments():
    base = gym.make("esocbf_gym/PandaReach-v0")
    with pytest.raises(ValueError, match="offset_range"):
        EndEffectorTargetOSC(base, offset_range=0.0)
    with pytest.raises(ValueError, match="bandwidth"):
        EndEffectorTargetOSC(base, bandwidth=-1.0)
    with pytest.raises(ValueError, match="null_bandwidth"):
        EndEffectorTargetOSC(base, null_bandwidth=(1.0, 2.0))
    with pytest.raises(gym.error.ResetNeeded):
        EndEffectorTargetOSC(base).step(np.zeros(3))


def test_velocity_mode_moves_the_setpoint_at_the_commanded_velocity_and_stops_at_zero():
    env = EndEffectorTargetOSC(gym.make("esocbf_gym/PandaReach-v0"), mode="velocity", max_speed=0.15, max_accel=0.5)
    assert np.allclose(env.action_space.high, 0.15)
    env.reset(seed=2)
    sp0 = env.target_of(np.zeros(3))
    v = np.array([0.1, 0.0, -0.05])
    for _ in range(1000):  # 1 s: 0.22 s to reach the speed at 0.5 m/s², then constant
        _, _, term, _, info = env.step(v)
        assert not term
    t_acc = np.linalg.norm(v) / 0.5
    expected = sp0 + v * (1.0 - t_acc / 2)  # ramp then constant speed
    np.testing.assert_allclose(info["osc"]["setpoint"], expected, atol=2e-3)
    for _ in range(1500):  # zero command: the setpoint stops, the arm settles on it
        _, _, term, _, info = env.step(np.zeros(3))
        assert not term
    sp_end = info["osc"]["setpoint"]
    _, _, _, _, info = env.step(np.zeros(3))
    np.testing.assert_allclose(info["osc"]["setpoint"], sp_end, atol=1e-12)
    assert np.linalg.norm(info["ee_pos_true"] - sp_end) < 0.02
