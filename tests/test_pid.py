"""Tests of the nominal PID controller (esocbf_gym.agents) on PandaObstacle-v0."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import esocbf_gym  # noqa: F401  (registers the environments)
from esocbf_gym.agents import PIDController, PolicyPredictor
from esocbf_gym.envs import PandaObstacleEnv


def _run(env: gym.Env, pid: PIDController) -> dict:
    obs, info = env.reset(seed=0)
    pid.reset()
    h, err, u, t = [], [], [], []
    terminated = truncated = False
    while not (terminated or truncated):
        action, _ = pid.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        h.append(info["h_true"])
        err.append(info["tracking_error"])
        u.append(info["applied_torque"])
        t.append(info["t"])
    return {
        "terminated": terminated,
        "reflex": info["reflex"],
        "h": np.array(h),
        "err": np.array(err),
        "u": np.array(u),
        "t": np.array(t),
    }


def _motion_rmse(env: gym.Env, r: dict) -> float:
    ref = env.unwrapped.reference
    sel = (r["t"] >= ref.t_start) & (r["t"] <= ref.t_end)
    return float(np.sqrt(np.mean(r["err"][sel] ** 2)))


def test_unfiltered_pid_tracks_into_the_obstacle() -> None:
    """The premise of the benchmark: good tracking without a filter violates the constraint."""
    env = gym.make("esocbf_gym/PandaObstacle-v0")
    pid = PIDController.from_env(env)
    r = _run(env, pid)
    assert not r["terminated"], r["reflex"]  # no reflex stop over the whole 5 s episode
    assert len(r["h"]) == 7500
    violations = int(np.sum(r["h"] < 0))
    assert violations > 100  # the end effector passes through the sphere, not just grazes it
    assert r["h"].min() < -0.9 * 0.02**2  # ... close to its centre
    assert _motion_rmse(env, r) < 1e-3  # m, during the motion
    assert np.sqrt(np.mean(r["err"] ** 2)) < 5e-3  # m, including the disturbance onset
    limits = env.unwrapped.safety_spec.torque_limits
    assert np.all(np.abs(r["u"]) <= limits)
    assert np.abs(r["u"]).max(axis=0)[:4].max() < 0.5 * limits[0]  # far from saturation


def test_decoupled_pid_with_paper_delay() -> None:
    """With l_p = 15 ms (paper section VI) the decoupled PID still tracks without a reflex."""
    env = gym.make(
        "esocbf_gym/PandaObstacle-v0",
        action_delay=0.015,
        disturbance_ramp=1.0,
        reference_start=1.0,
        episode_duration=5.0,
    )
    pid = PIDController.from_env(env, decoupled=True)
    r = _run(env, pid)
    assert not r["terminated"], r["reflex"]
    assert np.sum(r["h"] < 0) > 50
    assert _motion_rmse(env, r) < 5e-3


def test_predict_signature_and_state() -> None:
    env = PandaObstacleEnv()
    pid = PIDController.from_env(env)
    assert isinstance(pid, PolicyPredictor)
    obs, _ = env.reset(seed=0)
    a1, state = pid.predict(obs)
    assert a1.shape == (7,) and state is None
    sentinel = (np.zeros(1),)
    _, state = pid.predict(obs, state=sentinel, episode_start=np.array([False]))
    assert state is sentinel
    # reset() and episode_start both restart the controller: same output as the first call.
    pid.reset()
    np.testing.assert_array_equal(pid.predict(obs)[0], a1)
    pid.predict(obs + 0.01)
    np.testing.assert_array_equal(pid.predict(obs, episode_start=np.array([True]))[0], a1)
    # At rest at q0 with zero error the command is the gravity feed-forward G(q_ref(0)).
    np.testing.assert_allclose(a1, pid.gravity_table[0], atol=1e-12)


def test_batched_predict_matches_single() -> None:
    env = PandaObstacleEnv()
    obs, _ = env.reset(seed=0)
    single = PIDController.from_env(env)
    batched = PIDController.from_env(env)
    rng = np.random.default_rng(0)
    for _ in range(5):
        o = obs + rng.normal(0, 1e-3, 7)
        a, _ = single.predict(o)
        ab, _ = batched.predict(np.stack([o, obs]))
        assert ab.shape == (2, 7)
        np.testing.assert_allclose(ab[0], a, rtol=0, atol=1e-12)


def test_velocity_hooks() -> None:
    env = PandaObstacleEnv()
    obs, _ = env.reset(seed=0)
    vel = np.linspace(-0.1, 0.1, 7)
    # velocity_index: the estimate is read from the (augmented) observation, not differenced.
    pid_idx = PIDController.from_env(env, velocity_index=slice(7, 14), clip=False, gravity_feedforward=False)
    u_idx, _ = pid_idx.predict(np.concatenate([obs, vel]))
    kp, ki, kd = pid_idx.kp, pid_idx.ki, pid_idx.kd
    e = pid_idx.q_ref[0] - obs
    np.testing.assert_allclose(u_idx, kp * e + ki * e * env.dt + kd * (pid_idx.qd_ref[0] - vel), atol=1e-12)
    # set_velocity_estimate: one-shot override with the same effect.
    pid_set = PIDController.from_env(env, clip=False, gravity_feedforward=False)
    pid_set.set_velocity_estimate(vel)
    np.testing.assert_allclose(pid_set.predict(obs)[0], u_idx, atol=1e-12)
    # Default: filtered finite difference of the measured positions.
    pid_fd = PIDController.from_env(env, clip=False, gravity_feedforward=False)
    pid_fd.predict(obs)
    u2, _ = pid_fd.predict(obs + vel * env.dt)
    alpha = pid_fd._alpha
    e2 = pid_fd.q_ref[1] - (obs + vel * env.dt)
    integ = (pid_fd.q_ref[0] - obs + e2) * env.dt
    expected = kp * e2 + ki * integ + kd * (pid_fd.qd_ref[1] - alpha * vel)
    np.testing.assert_allclose(u2, expected, atol=1e-9)


def test_from_env_requires_reference() -> None:
    env = gym.make("esocbf_gym/PandaReach-v0")
    with pytest.raises(ValueError, match="reference"):
        PIDController.from_env(env)


def test_bad_gains() -> None:
    env = PandaObstacleEnv()
    with pytest.raises(ValueError, match="kp"):
        PIDController.from_env(env, kp=[1.0, 2.0])
    with pytest.raises(ValueError, match="kd"):
        PIDController.from_env(env, kd=-1.0)
