"""ESOCBFSafetyFilter: construction, info contract, input handling, episode state, and the
paper scenario's safety claims."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import esocbf_gym  # noqa: F401  (registers the envs)
from esocbf_gym import ESOCBFSafetyFilter, FilterConfig
from esocbf_gym.agents import PIDController
from esocbf_gym.experiments.evaluation import rollout
from esocbf_gym.exceptions import SolverNotAvailableError
from esocbf_gym.models.robot_model import PinocchioRobotModel

CONTRACT_KEYS = {"u_nom", "u_safe", "intervened", "h_hat", "psi1", "gamma", "qp_status", "solve_time_s", "z_hat"}
PAPER_OMEGAS = [(20, 10, 20, 10, 5, 5, 5), (25, 15, 25, 15, 10, 10, 10), (30, 20, 30, 20, 15, 15, 15),
                (35, 25, 35, 25, 20, 20, 20)]
SOUND = FilterConfig.from_yaml(Path(__file__).resolve().parents[1] / "configs" / "sound.yaml")
# the paper's construction (eq. 28, start "pass", ω1, k = 10, 5), the default before the certified mode
from esocbf_gym.filter.config import PAPER_PRESET  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from helpers import FaultyObservation, nan_at_joint_2  # noqa: E402

PAPER = FilterConfig.from_dict(PAPER_PRESET)
PAPER_DELTAS = [(203.0, 87.0, 12.0), (189.0, 80.0, 10.0), (178.0, 75.0, 8.0), (167.0, 70.0, 5.0)]


def _filtered(env_kwargs=None, config=None, **overrides):
    env = gym.make("esocbf_gym/PandaObstacle-v0", **(env_kwargs or {}))
    return ESOCBFSafetyFilter(env, config, **overrides)


def _short(**env_kwargs):
    # A short scenario (reference motion without the 3 s rest) for fast tests of the mechanics.
    kw = dict(reference_start=0.5, reference_duration=1.0, episode_duration=1.0)
    kw.update(env_kwargs)
    return kw


def test_info_has_exactly_the_contract_keys_and_cost_passes_through():
    env = _filtered(_short())
    obs, info = env.reset(seed=0)
    assert CONTRACT_KEYS <= set(info["safety_filter"])
    pid = PIDController.from_env(env)
    for _ in range(20):
        action, _ = pid.predict(obs)
        obs, _, _, _, info = env.step(action)
        sf = info["safety_filter"]
        assert CONTRACT_KEYS <= set(sf)
        assert sf["z_hat"].shape == (3, 7)
        assert sf["u_safe"].shape == (7,) and np.all(np.isfinite(sf["u_safe"]))
        assert np.all(np.abs(sf["u_safe"]) <= env.torque_limits + 1e-12)
        assert info["cost"] in (0.0, 1.0)
    # the env's own cost is passed through unchanged
    raw = env.unwrapped
    assert info["cost"] == (1.0 if raw.h_true() < 0 else 0.0)


def test_constructed_from_env_alone_matches_spec():
    env = _filtered()
    spec = env.unwrapped.safety_spec
    np.testing.assert_array_equal(env.torque_limits, spec.torque_limits)
    assert env.dt == spec.dt
    np.testing.assert_allclose(env.centers[0], spec.obstacles[0].center)
    assert env.config.delay == 0.0
    assert type(env.observer).__name__ == "ESO"
    # the certified default: an ESO on the applied torque and the prediction over the env's delay
    delayed = _filtered({"action_delay": 0.015})
    assert type(delayed.observer).__name__ == "ESO" and delayed.core._cert_setup.L == 15
    # the paper's construction: the predictive ESO of eq. 22
    delayed = _filtered({"action_delay": 0.015}, config=PAPER)
    assert type(delayed.observer).__name__ == "PredictiveESO"
    assert delayed.observer.delay_steps == 15


def test_paper_scenario_unfiltered_violates_filtered_does_not():
    env = gym.make("esocbf_gym/PandaObstacle-v0")
    pid = PIDController.from_env(env)
    raw, _ = rollout(env, pid, seed=0)
    assert raw.violations > 0
    fenv = _filtered()
    stats, rec = rollout(fenv, PIDController.from_env(fenv), seed=0, record=True)
    assert stats.violations == 0, stats
    assert stats.reflex == "", stats.reflex
    assert stats.steps == 7500
    assert stats.interventions > 0
    assert stats.fallback_steps == 0
    # once active, ĥ of the estimate never goes below zero (Theorem 1's invariance)
    active = np.array(rec["qp_status"]) != "pass"
    assert np.all(rec["h_hat"][active] > -1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("omega", PAPER_OMEGAS, ids=[f"omega{i + 1}" for i in range(4)])
@pytest.mark.parametrize("delta", PAPER_DELTAS, ids=[f"delta{i + 1}" for i in range(4)])
def test_every_paper_omega_delta_is_safe(omega, delta):
    d, big, small = delta
    limits = [big] * 4 + [small] * 3
    env = _filtered({"torque_limits": limits}, config=PAPER, omega=omega, delta=d)
    stats, _ = rollout(env, PIDController.from_env(env), seed=0)
    assert stats.violations == 0, stats
    assert stats.reflex == "", stats.reflex


def test_action_delay_with_predictive_eso_is_safe():
    env = _filtered({"action_delay": 0.015}, config=PAPER, omega=(20, 10, 20, 5, 5, 10, 10))
    stats, _ = rollout(env, PIDController.from_env(env), seed=0)
    assert stats.violations == 0, stats
    assert stats.reflex == "", stats.reflex


@pytest.mark.slow
@pytest.mark.parametrize(
    "env_kwargs",
    [
        {"obstacle_center": [0.30, 0.02, 0.47], "reference_via": [0.30, 0.02, 0.47]},
        {"obstacle_radius": 0.04},
        {"disturbance": [9.0, 9.0, 9.0, 9.0, 3.0, 3.0, 3.0]},
        {"disturbance": {"type": "sinusoid", "amplitude": [3.0] * 4 + [1.0] * 3, "frequency": 0.5}},
        {"action_delay": 0.010},
    ],
    ids=["moved-obstacle", "bigger-obstacle", "1.5x-disturbance", "sinusoid", "delay-10ms"],
)
def test_safe_within_assumptions(env_kwargs):
    # The certified default carries the guarantee, input delay included (the paper's margin
    # decays to 0 and is not sound: it shows small violations in some of these cases).
    env = _filtered(env_kwargs)
    stats, _ = rollout(env, PIDController.from_env(env), seed=1)
    assert stats.violations == 0, stats
    assert stats.reflex == "", stats.reflex


def test_sound_mode_paper_scenario():
    env = _filtered(config=SOUND)
    stats, rec = rollout(env, PIDController.from_env(env), seed=0, record=True)
    assert stats.violations == 0 and stats.reflex == "", stats
    assert stats.interventions > 0
    # the robust rows keep the true h itself non-negative (they act on the measured q)
    assert np.all(rec["h_true"] >= 0)


def test_invalid_actions():
    env = _filtered(_short())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(6))
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.array([np.nan] + [0.0] * 6))
    safe = _filtered(_short(), on_invalid_action="safe")
    safe.reset(seed=0)
    _, _, _, _, info = safe.step(np.full(7, np.inf))
    sf = info["safety_filter"]
    assert sf["qp_status"] == "invalid_input"
    assert np.all(np.isfinite(sf["u_safe"]))


def test_nan_observation_names_the_field():
    env = _filtered(_short())
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"q\[\[2\]\]"):
        env._extract_q(np.array([0, 0, np.nan, 0, 0, 0, 0.0]))


def _NaNAt(env, at):
    """Puts NaN into joint 2 of the observation returned by step number ``at``."""
    return FaultyObservation(env, at, nan_at_joint_2)


@pytest.mark.parametrize("kernels", [False, True])
def test_nan_observation_mid_episode_is_returned_then_rejected_before_use(kernels):
    # with the sensor-fault test off (by default a NaN reading brakes instead: tests/test_faults.py)
    if kernels:
        pytest.importorskip("numba")
    inner = _NaNAt(gym.make("esocbf_gym/PandaObstacle-v0", **_short()), at=3)
    inner.unwrapped.safety_spec  # the spec's q slice is read through the NaN wrapper
    env = ESOCBFSafetyFilter(inner, kernels=kernels, fault_detection=False)
    assert env.kernels is kernels
    obs, _ = env.reset(seed=0)
    pid = PIDController.from_env(env)
    for _ in range(3):
        action, _ = pid.predict(obs)
        obs, *_ = env.step(action)
    assert np.isnan(obs[2])  # returned as the env gave it
    z_before = env.observer.z_hat.copy()
    with pytest.raises(ValueError, match=r"q\[\[2\]\] are not finite"):
        env.step(pid.predict(obs)[0])
    np.testing.assert_array_equal(env.observer.z_hat, z_before)  # nothing computed from it


def test_unstable_predictive_eso_is_refused_at_construction():
    # ω = 40 rad/s with l_p = 15 ms: ω·l_p = 0.6 > 0.41, the PESO of eq. 22 diverges
    env_kw = _short(action_delay=0.015)
    with pytest.raises(ValueError, match=r"omega / delay.*unstable on joints \[0, 1, 2, 3, 4, 5, 6\]"):
        _filtered(env_kw, config=PAPER, omega=40.0)
    with pytest.warns(RuntimeWarning, match="stability limit"):
        env = _filtered(env_kw, config=PAPER, omega=40.0, allow_unstable_predictor=True)
    assert env.observer.delay_steps == 15
    _filtered(env_kw, config=PAPER)  # the paper's ω1 (≤ 20 rad/s) is stable at 15 ms


def test_filter_keeps_its_own_copy_of_the_measurement():
    env = _filtered(_short())
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.zeros(7))
    q = env._q_k.copy()
    obs[:] = 123.0  # a caller editing its observation in place
    np.testing.assert_array_equal(env._q_k, q)


@pytest.mark.parametrize(
    "overrides, field",
    [({"omega": -1.0}, "omega"), ({"beta": (1, 1, 2)}, "beta"), ({"k1": 0}, "k1"), ({"margin": "tight"}, "margin"),
     ({"margin": "sound"}, "delta_d"), ({"omegaa": 3}, "omegaa"), ({"start": "later"}, "start"),
     ({"k2": True}, "k2")],
)
def test_invalid_config_fails_at_construction(overrides, field):
    with pytest.raises(ValueError, match=field):
        _filtered(_short(), **overrides)


def test_unknown_solver_names_pip():
    with pytest.raises(SolverNotAvailableError, match="pip install"):
        _filtered(_short(), solver="osqp_not_a_solver")


def test_yaml_config_strict(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text("omega: [20, 10, 20, 10, 5, 5, 5]\ndelta: 189\n")
    cfg = FilterConfig.from_yaml(p)
    assert cfg.delta == 189.0
    p.write_text("omega: 20\ndeltaa: 1\n")
    with pytest.raises(ValueError, match="deltaa"):
        FilterConfig.from_yaml(p)


def test_reset_clears_episode_state_and_filters_share_nothing():
    a, b = _filtered(_short()), _filtered(_short())
    pa, pb = PIDController.from_env(a), PIDController.from_env(b)
    s1, r1 = rollout(a, pa, seed=3, record=True)
    # run b differently, then compare a second episode of a with the first
    rollout(b, pb, seed=4, max_steps=50)
    s2, r2 = rollout(a, pa, seed=3, record=True)
    assert s1 == s2
    np.testing.assert_array_equal(r1["z_hat"], r2["z_hat"])
    assert a.observer is not b.observer and a.qp is not b.qp
    obs, info = a.reset(seed=0)
    assert info["safety_filter"]["t"] == 0.0
    # the certified start: at rest (ẑ2 = 0) with Δd's gravity prior −M(q0)⁻¹G(q0)
    np.testing.assert_allclose(info["safety_filter"]["z_hat"][1], 0.0)
    np.testing.assert_allclose(info["safety_filter"]["z_hat"][2], -a.model.solve_mass(obs, a.model.gravity(obs)),
                               rtol=1e-10, atol=1e-10)


def test_observe_estimates_extends_observation_space():
    env = _filtered(_short(), observe_estimates=True, report_timing=False)
    assert env.observation_space.shape == (21,)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, *_ = env.step(np.zeros(7))
    np.testing.assert_array_equal(obs[7:14], env.observer.z_hat[1])
    from gymnasium.utils.env_checker import check_env

    check_env(env, skip_render_check=True)


def test_infeasible_qp_falls_back_without_exception():
    # Torque limits so small that no row can be met once the obstacle is close: relaxed QP.
    env = _filtered(_short(obstacle_center=[0.43, 0.0, 0.575], reference_via=[0.43, 0.0, 0.575],
                           torque_limits=[87, 87, 87, 87, 12, 12, 12]), start="relaxed", margin="none",
                    accel_limit_scale=0.0)
    env.qp.set_box(-np.full(7, 1e-3), np.full(7, 1e-3))
    env.reset(seed=0)
    statuses = set()
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.zeros(7))
        statuses.add(info["safety_filter"]["qp_status"])
        assert np.all(np.isfinite(info["safety_filter"]["u_safe"]))
        if term or trunc:
            break
    assert statuses & {"relaxed", "fallback_brake", "unconstrained", "fast_path", "optimal"}


def test_foreign_env_needs_its_arguments():
    env = gym.make("Pendulum-v1")
    with pytest.raises(ValueError, match="robot_model"):
        ESOCBFSafetyFilter(env)
    from esocbf_gym.envs.spec import MODEL_PATH

    model = PinocchioRobotModel.from_mjcf(MODEL_PATH, "ee")
    with pytest.raises(ValueError, match="obstacles"):
        ESOCBFSafetyFilter(env, robot_model=model)
    with pytest.raises(ValueError, match="torque_limits"):
        ESOCBFSafetyFilter(env, robot_model=model, obstacles=[([0.3, 0, 0.5], 0.02)])


def test_sound_yaml_matches_the_code_preset():
    from esocbf_gym.filter.config import SOUND_PRESET

    assert SOUND == FilterConfig.from_dict(SOUND_PRESET)


def test_hold_keeps_the_arm_in_place_under_the_disturbance():
    env = _filtered(config=PAPER.replace(omega=(150.0,), start="hold", max_hold_time=10.0))
    _, info = env.reset(seed=0)
    ps = []
    for _ in range(1000):
        _, _, term, _, info = env.step(np.zeros(7))
        assert not term, info.get("reflex")
        assert info["safety_filter"]["qp_status"] == "hold"
        ps.append(info["ee_pos_true"])
    drift = np.linalg.norm(np.array(ps) - ps[0], axis=1)
    assert drift.max() < 0.01  # measured 6.6 mm (77 mm without the ESO disturbance compensation)
    assert drift[-1] < 1e-3


def test_episode_ending_in_the_start_phase_warns_once_at_the_next_reset():
    # A 0.3 s episode is far shorter than the ≈ 2.3 s the paper margin (ω1) needs to decay: the
    # filter never leaves its start phase, i.e. never enforces the barrier; the user is told once.
    env = _filtered(dict(episode_duration=0.3), config=PAPER)
    for episode in range(3):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            obs, _ = env.reset(seed=episode)
        msgs = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
        assert len([m for m in msgs if "start phase" in m]) == (1 if episode == 1 else 0), msgs
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(np.zeros(7))
            done = term or trunc
        assert info["safety_filter"]["phase"] == "start"
    relaxed = _filtered(dict(episode_duration=0.3), config=PAPER, start="relaxed")
    relaxed.reset(seed=0)
    for _ in range(5):
        relaxed.step(np.zeros(7))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        relaxed.reset(seed=1)
