"""Tests of the MuJoCo Panda environments (esocbf_gym.envs)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import esocbf_gym  # noqa: F401  (registers the environments)
from esocbf_gym.envs import (
    MODEL_PATH,
    PANDA_Q0,
    PANDA_TORQUE_LIMITS,
    PAPER_DISTURBANCE,
    PAPER_OBSTACLE_CENTER,
    PandaObstacleEnv,
    PandaReachEnv,
    SafetySpec,
    make_disturbance,
)

IDS = ["esocbf_gym/PandaObstacle-v0", "esocbf_gym/PandaReach-v0"]
INFO_KEYS = {"cost", "h_true", "t", "applied_torque", "action_clipped", "f_dis", "ee_pos_true", "q_true", "qd_true", "reflex"}


def _hold_torque(env: gym.Env) -> np.ndarray:
    """G(q) at the current true state: keeps the arm roughly still for a few steps."""
    base = env.unwrapped
    return base.data.qfrc_bias[:7].copy()


# ----------------------------------------------------------------------------- API conformance
@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unnormalised torque box / unbounded obs are deliberate
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id: str) -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sb3_checker.check_env(env.unwrapped, warn=False)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_spaces_and_info(env_id: str) -> None:
    env = gym.make(env_id)
    base = env.unwrapped
    assert env.action_space.dtype == np.float64
    np.testing.assert_array_equal(env.action_space.high, PANDA_TORQUE_LIMITS)
    np.testing.assert_array_equal(env.action_space.low, -PANDA_TORQUE_LIMITS)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float64 and obs.shape == env.observation_space.shape
    assert INFO_KEYS <= info.keys()
    np.testing.assert_allclose(obs[base.safety_spec.joint_position_slice], PANDA_Q0)  # noiseless
    obs, reward, terminated, truncated, info = env.step(_hold_torque(env))
    assert INFO_KEYS <= info.keys()
    assert isinstance(reward, float) and not terminated and not truncated
    # h_true / cost are the true-state barrier of the spec's obstacles.
    spec = base.safety_spec
    h = min(o.h(info["ee_pos_true"]) for o in spec.obstacles)
    assert info["h_true"] == pytest.approx(h, abs=1e-15)
    assert info["cost"] == (1.0 if h < 0 else 0.0)
    # The observed q never equals the true velocity vector: velocities are not observed.
    assert not np.any(np.isin(info["qd_true"][np.abs(info["qd_true"]) > 1e-12], obs))
    env.close()


def test_obstacle_defaults_match_paper() -> None:
    env = PandaObstacleEnv()
    spec = env.safety_spec
    assert isinstance(spec, SafetySpec)
    assert os.path.isabs(spec.model_path) and os.path.isfile(spec.model_path)
    assert spec.model_path == MODEL_PATH
    assert spec.ee_frame == "ee" and spec.n_joints == 7 and spec.dt == 0.001
    assert len(spec.obstacles) == 1
    np.testing.assert_array_equal(spec.obstacles[0].center, PAPER_OBSTACLE_CENTER)
    assert spec.obstacles[0].radius == 0.02
    np.testing.assert_array_equal(spec.qdd_max, [15, 7.5, 10, 12.5, 15, 20, 20])
    np.testing.assert_array_equal(spec.qd_max, [2.175] * 4 + [2.61] * 3)
    assert spec.action_delay == 0.0 and spec.action_delay_steps == 0
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(info["ee_pos_true"], [0.430, 0.0, 0.611], atol=1e-3)
    assert env.max_episode_steps == 7500
    # Frozen and read-only: a filter cannot corrupt the env's spec by accident.
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.dt = 0.002  # type: ignore[misc]
    with pytest.raises(ValueError):
        spec.torque_limits[0] = 1.0
    np.testing.assert_array_equal(spec.q_from_obs(obs), obs[:7])
    # The default disturbance is the paper's, switched on smoothly.
    f = env._disturbance
    np.testing.assert_array_equal(f(1.0), PAPER_DISTURBANCE)
    assert np.all(f(0.0) == 0.0)


# ----------------------------------------------------------------------------- determinism
def _rollout(env: gym.Env, seed: int, n: int) -> list:
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(1)
    out = [obs, info["h_true"]]
    for _ in range(n):
        a = _hold_torque(env) + rng.normal(0.0, 0.5, 7)
        obs, r, term, trunc, info = env.step(a)
        out += [obs, r, info["qd_true"], info["f_dis"]]
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_bit_identical(env_id: str) -> None:
    kwargs = dict(
        observation_noise=1e-5,
        disturbance={"type": "random_walk", "step_std": 0.05, "bound": 1.0, "offset": [6, 6, 6, 6, 2, 2, 2]},
    )
    a = _rollout(gym.make(env_id, **kwargs), 7, 200)
    b = _rollout(gym.make(env_id, **kwargs), 7, 200)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    c = _rollout(gym.make(env_id, **kwargs), 8, 200)
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


# ----------------------------------------------------------------------------- delay, clipping
@pytest.mark.parametrize("prefill", ["zero", "gravity"])
def test_action_delay_is_exact(prefill: str) -> None:
    delay_steps = 7
    env = PandaObstacleEnv(action_delay=delay_steps * 0.001, delay_prefill=prefill, reflexes=False)
    assert env.safety_spec.action_delay_steps == delay_steps
    env.reset(seed=0)
    impulse_at = 3
    applied = []
    for k in range(20):
        a = np.zeros(7)
        if k == impulse_at:
            a[:] = np.arange(1, 8)
        applied.append(env.step(a)[4]["applied_torque"])
    applied = np.array(applied)
    prefill_torque = env.safety_spec.delay_prefill
    if prefill == "zero":
        assert np.all(prefill_torque == 0)
    else:
        assert np.abs(prefill_torque).max() > 1.0  # G(q0): the arm is held at rest
    np.testing.assert_array_equal(applied[:delay_steps], np.tile(prefill_torque, (delay_steps, 1)))
    expected = np.zeros_like(applied)
    expected[:delay_steps] = prefill_torque
    expected[impulse_at + delay_steps] = np.arange(1, 8)
    np.testing.assert_array_equal(applied, expected)


def test_clipping_reported() -> None:
    env = PandaObstacleEnv(reflexes=False)
    env.reset(seed=0)
    a = np.array([100.0, -200.0, 0, 0, 13.0, 0, -1.0])
    info = env.step(a)[4]
    assert info["action_clipped"] is True
    np.testing.assert_array_equal(info["applied_torque"], [87, -87, 0, 0, 12, 0, -1])
    info = env.step(np.zeros(7))[4]
    assert info["action_clipped"] is False


# ----------------------------------------------------------------------------- dynamics (eq. 7)
@pytest.mark.parametrize(
    "disturbance",
    [PAPER_DISTURBANCE, {"type": "sinusoid", "amplitude": 3.0, "frequency": 5.0, "phase": 0.3, "offset": 1.0}],
)
def test_dynamics_match_mj_inverse(disturbance) -> None:
    """u - f_dis equals MuJoCo's inverse-dynamics torque at the finite-difference acceleration."""
    env = PandaObstacleEnv(disturbance=disturbance, disturbance_ramp=0.0, reflexes=False)
    _, info = env.reset(seed=0)
    m = env.model
    d_inv = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    worst = 0.0
    for k in range(300):
        q, qd = info["q_true"], info["qd_true"]
        a = _hold_torque(env) + rng.normal(0, 2.0, 7)
        _, _, _, _, info = env.step(a)
        f_expected = make_disturbance(disturbance, 7, 0.001)(k * 0.001)
        np.testing.assert_allclose(info["f_dis"], f_expected, rtol=0, atol=1e-12)
        qacc = (info["qd_true"] - qd) / env.dt
        # semi-implicit Euler: q_{k+1} = q_k + dt qd_{k+1}
        np.testing.assert_allclose(info["q_true"], q + env.dt * info["qd_true"], rtol=0, atol=1e-12)
        d_inv.qpos[:] = q
        d_inv.qvel[:] = qd
        d_inv.qacc[:] = qacc
        mujoco.mj_inverse(m, d_inv)
        lhs = info["applied_torque"] - info["f_dis"]
        worst = max(worst, float(np.abs(d_inv.qfrc_inverse - lhs).max()))
    assert worst < 1e-8, worst


def test_pinocchio_model_agrees_with_mujoco() -> None:
    pin = pytest.importorskip("pinocchio")
    pmodel = pin.buildModelFromMJCF(MODEL_PATH)
    pdata = pmodel.createData()
    fid = pmodel.getFrameId("ee")
    assert fid < len(pmodel.frames)
    env = PandaObstacleEnv()
    m = env.model
    d = mujoco.MjData(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ee")
    rng = np.random.default_rng(0)
    lo, hi = env.safety_spec.q_min, env.safety_spec.q_max
    Mm = np.zeros((7, 7))
    jac = np.zeros((3, 7))
    for _ in range(20):
        q = rng.uniform(lo, hi)
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, Mm)
        mujoco.mj_jacSite(m, d, jac, None, site)
        Mp = pin.crba(pmodel, pdata, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        np.testing.assert_allclose(Mp, Mm, rtol=0, atol=1e-9)
        pin.framesForwardKinematics(pmodel, pdata, q)
        np.testing.assert_allclose(pdata.oMf[fid].translation, d.site_xpos[site], rtol=0, atol=1e-9)
        Jp = pin.computeFrameJacobian(pmodel, pdata, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        np.testing.assert_allclose(Jp, jac, rtol=0, atol=1e-9)
        # gravity vector too: the PID's feed-forward uses Pinocchio
        np.testing.assert_allclose(pin.computeGeneralizedGravity(pmodel, pdata, q), d.qfrc_bias, atol=1e-9)


# ----------------------------------------------------------------------------- reflexes, limits
def test_reflex_stop_and_time_limit() -> None:
    env = PandaObstacleEnv()  # zero torque: the arm falls, joint accelerations exceed q''max
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.zeros(7))
    assert terminated and not truncated
    assert "acceleration" in info["reflex"] and "rad/s^2" in info["reflex"]
    assert reward < -4000 * 0.1  # the rest of the episode is charged
    env = PandaObstacleEnv(reflexes=False, episode_duration=0.01)
    env.reset(seed=0)
    for k in range(10):
        obs, reward, terminated, truncated, info = env.step(np.zeros(7))
        assert not terminated and info["reflex"] is None
    assert truncated and info["t"] == pytest.approx(0.01)


def test_velocity_reflex() -> None:
    env = PandaObstacleEnv(disturbance=None)
    env.reset(seed=0)
    env.data.qvel[6] = 3.0  # beyond 2.61 rad/s
    info = env.step(_hold_torque(env))[4]
    assert info["reflex"] is not None and "joint 7 velocity" in info["reflex"]


# ----------------------------------------------------------------------------- bad arguments
BAD_KWARGS = [
    (dict(disturbance=[1.0, 2.0]), "disturbance"),
    (dict(disturbance=[np.nan] * 7), "disturbance"),
    (dict(disturbance={"type": "boom"}), "disturbance"),
    (dict(disturbance={"type": "sinusoid", "amplitude": 1.0}), "disturbance"),
    (dict(disturbance={"type": "constant", "value": 1.0, "extra": 2}), "disturbance"),
    (dict(disturbance_ramp=-1.0), "disturbance_ramp"),
    (dict(action_delay=-0.001), "action_delay"),
    (dict(action_delay=0.0015), "action_delay"),
    (dict(action_delay=float("nan")), "action_delay"),
    (dict(delay_prefill="hold"), "delay_prefill"),
    (dict(obstacle_center=[0.1, 0.2]), "obstacle_center"),
    (dict(obstacle_center=[[0.1, 0.2, 0.3, 0.4]]), "obstacle_center"),
    (dict(obstacle_center=[np.nan, 0, 0]), "obstacle_center"),
    (dict(obstacle_radius=-0.02), "obstacle_radius"),
    (dict(obstacle_radius=0.0), "obstacle_radius"),
    (dict(obstacle_center=[[0.3, 0, 0.5], [0.4, 0, 0.5]], obstacle_radius=[0.02, 0.03, 0.04]), "obstacle_radius"),
    (dict(observation_noise=-1e-3), "observation_noise"),
    (dict(observation_noise=float("inf")), "observation_noise"),
    (dict(torque_limits=[87.0] * 6), "torque_limits"),
    (dict(torque_limits=[87.0] * 6 + [-1.0]), "torque_limits"),
    (dict(torque_limits=[87.0] * 6 + [np.nan]), "torque_limits"),
    (dict(reflexes="yes"), "reflexes"),
    (dict(episode_duration=0.0), "episode_duration"),
    (dict(render_mode="rgb"), "render_mode"),
]


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize(("kwargs", "match"), BAD_KWARGS, ids=[m + str(i) for i, (_, m) in enumerate(BAD_KWARGS)])
def test_bad_constructor_arguments(env_id: str, kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(goal=[0.1, 0.2]), "goal"),
        (dict(goal_distance=(0.3, 0.1)), "goal_distance"),
        (dict(success_threshold=0.0), "success_threshold"),
        (dict(effort_weight=-1.0), "effort_weight"),
    ],
)
def test_bad_reach_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PandaReachEnv(**kwargs)


def test_bad_obstacle_env_arguments() -> None:
    with pytest.raises(ValueError, match="reference_via"):
        PandaObstacleEnv(reference_via=[0.1, 0.2])
    with pytest.raises(ValueError, match="reference_duration"):
        PandaObstacleEnv(reference_duration=0.0)


@pytest.mark.parametrize("env_id", IDS)
def test_bad_actions(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action.*finite.*\\[2\\]"):
        a = np.zeros(7)
        a[2] = np.nan
        env.unwrapped.step(a)
    with pytest.raises(ValueError, match="action must have shape"):
        env.unwrapped.step(np.zeros(6))
    with pytest.raises(ValueError, match="action must have shape"):
        env.unwrapped.step(np.zeros((1, 7)))


# ----------------------------------------------------------------------------- obstacles, reference
def test_multiple_obstacles() -> None:
    centers = [[0.43, 0.0, 0.611], [0.3, 0.0, 0.5]]
    env = PandaObstacleEnv(obstacle_center=centers, obstacle_radius=[0.01, 0.02])
    _, info = env.reset(seed=0)
    assert len(env.safety_spec.obstacles) == 2
    assert info["cost"] == 1.0  # starts inside the first sphere
    assert info["h_true"] == pytest.approx(env.safety_spec.obstacles[0].h(info["ee_pos_true"]))
    env = PandaObstacleEnv(obstacle_center=centers, obstacle_radius=0.005)
    np.testing.assert_array_equal(env.safety_spec.obstacle_radii, [0.005, 0.005])


def test_reference_passes_through_obstacle() -> None:
    env = PandaObstacleEnv()
    ref = env.reference
    T = env.max_episode_steps + 1
    assert ref.times.shape == (T,) and ref.p.shape == (T, 3) and ref.q.shape == (T, 7)
    assert ref.qd.shape == ref.qdd.shape == (T, 7)
    # The Cartesian path starts at p(q0), passes through the obstacle centre, ends beyond it.
    np.testing.assert_allclose(ref.p[0], env.reset(seed=0)[1]["ee_pos_true"], atol=1e-12)
    assert np.min(np.linalg.norm(ref.p - PAPER_OBSTACLE_CENTER, axis=1)) < 1e-3
    assert np.linalg.norm(ref.goal - PAPER_OBSTACLE_CENTER) > 0.05
    # Joint reference realises the Cartesian one and is kinematically consistent.
    m, d = env.model, mujoco.MjData(env.model)
    for k in range(0, T, 97):
        d.qpos[:] = ref.q[k]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(d.site("ee").xpos, ref.p[k], atol=1e-8)
    dt = ref.dt
    np.testing.assert_allclose(np.gradient(ref.q, dt, axis=0)[1:-1], ref.qd[1:-1], atol=1e-5)
    np.testing.assert_allclose(np.gradient(ref.qd, dt, axis=0)[1:-1], ref.qdd[1:-1], atol=1e-3)
    # Starts and ends at rest, well inside the robot's limits.
    assert np.all(ref.qd[0] == 0) and np.abs(ref.qd[-1]).max() < 1e-12
    assert np.all(np.abs(ref.qd) < 0.5 * env.safety_spec.qd_max)
    assert np.all(np.abs(ref.qdd) < 0.2 * env.safety_spec.qdd_max)
    s = ref.at(1.2345)
    np.testing.assert_allclose(s.q, 0.5 * (ref.q[1234] + ref.q[1235]), atol=1e-9)
    np.testing.assert_array_equal(ref.at(100.0).q, ref.q[-1])
    with pytest.raises(ValueError):
        ref.q[0, 0] = 1.0  # shared between environments: read-only


def test_reach_randomisation() -> None:
    env = PandaReachEnv()
    lay = env.safety_spec.obs_layout
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        spec = env.safety_spec
        p0 = info["ee_pos_true"]
        goal = obs[lay["goal"]]
        np.testing.assert_array_equal(goal, info["goal"])
        assert 0.18 - 1e-12 <= np.linalg.norm(goal - p0) <= 0.30 + 1e-12
        c = obs[lay["obstacle_centers"]]
        r = obs[lay["obstacle_radii"]][0]
        np.testing.assert_array_equal(c, spec.obstacles[0].center)
        assert r == spec.obstacles[0].radius == 0.04
        # Obstacle sits on (or within half a radius of) the straight start-goal segment ...
        axis = (goal - p0) / np.linalg.norm(goal - p0)
        along = (c - p0) @ axis
        lateral = np.linalg.norm((c - p0) - along * axis)
        assert lateral <= 0.5 * r + 1e-12 and 0 < along < np.linalg.norm(goal - p0)
        # ... while start and goal are outside it.
        assert np.linalg.norm(c - p0) > r and np.linalg.norm(c - goal) > r
        assert info["cost"] == 0.0 and info["is_success"] is False
        np.testing.assert_allclose(obs[lay["ee"]], p0)
        np.testing.assert_allclose(obs[lay["goal_delta"]], goal - p0)
    # options pin one episode; reaching the goal reports success
    obs, info = env.reset(seed=0, options={"goal": p0, "obstacle_center": [0.1, 0.1, 0.2]})
    assert info["distance"] < 1e-12 and info["is_success"] is True
    np.testing.assert_array_equal(env.safety_spec.obstacles[0].center, [0.1, 0.1, 0.2])
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"gaol": p0})


def test_disturbance_forms() -> None:
    n, dt = 7, 0.001
    assert np.all(make_disturbance(2.5, n, dt)(0.3) == 2.5)
    assert np.all(make_disturbance(None, n, dt)(0.3) == 0.0)
    sin = make_disturbance({"type": "sinusoid", "amplitude": 2.0, "frequency": 1.0}, n, dt)
    np.testing.assert_allclose(sin(0.25), 2.0)
    rw = make_disturbance({"type": "random_walk", "step_std": 1.0, "bound": 0.5, "offset": 3.0}, n, dt)
    rw.reset(np.random.default_rng(0))
    vals = np.array([rw(k * dt).copy() for k in range(2000)])
    assert np.all(np.abs(vals - 3.0) <= 0.5 + 1e-12) and vals.std() > 0.01
    both = make_disturbance([{"type": "constant", "value": 1.0}, {"type": "constant", "value": 2.0}], n, dt)
    assert np.all(both(0.0) == 3.0)
    ramped = make_disturbance(PAPER_DISTURBANCE, n, dt, ramp=0.5)
    np.testing.assert_allclose(ramped(0.25), 0.5 * PAPER_DISTURBANCE)
    np.testing.assert_array_equal(ramped(0.5), PAPER_DISTURBANCE)
    fn = make_disturbance(lambda t: np.full(7, t), n, dt)
    assert fn(2.0)[0] == 2.0
    with pytest.raises(ValueError, match="disturbance"):
        make_disturbance(lambda t: np.zeros(3), n, dt)


# ----------------------------------------------------------------------------- rendering
@pytest.mark.parametrize("env_id", IDS)
def test_render_rgb_array(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    try:
        img = env.render()
    except Exception as exc:  # no usable GL backend on this machine
        env.close()
        if os.environ.get("CI"):  # CI installs libegl1/libgl1: rendering must work there
            raise
        pytest.skip(f"offscreen rendering unavailable: {exc}")
    assert isinstance(img, np.ndarray) and img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert img.std() > 0  # not a blank frame
    env.close()
    assert env.unwrapped._renderer is None
