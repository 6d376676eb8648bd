"""A user's own arm with no FilterConfig: the defaults derived from the robot (esocbf_gym.filter.defaults),
the start-overlap check, the input checks' messages, and a 10-episode subset of the arm3 campaign."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import esocbf_gym  # noqa: F401  (registers the envs)
from esocbf_gym import ESOCBFSafetyFilter, MuJoCoRobotModel, PinocchioRobotModel
from esocbf_gym.envs.arm3 import ARM3_JOINTS, ARM3_Q0, ARM3_XML, Arm3ObstacleEnv
from esocbf_gym.estimation.model_bounds import model_joint_box
from esocbf_gym.filter.defaults import christoffel, coriolis_speed, decoupled_acceleration, derive_limits, sample_box

ROOT = Path(__file__).resolve().parents[1]
TAU = np.array([40.0, 40.0, 20.0])
F_BAR = np.minimum(0.25 * TAU, 9.0)  # the certified mode's default disturbance bound


def _model(env=None):
    return MuJoCoRobotModel(ARM3_XML if env is None else env.unwrapped.model, list(ARM3_JOINTS), ee_site="ee")


def _wrap(env, obstacle, **kw):
    return ESOCBFSafetyFilter(env, robot_model=_model(env), obstacles=[obstacle], torque_limits=TAU, dt=1e-3,
                              q_from_obs=lambda o: o, **kw)


# ------------------------------------------------------------------ the derivation, numerically
def test_christoffel_symbols_give_mujocos_coriolis_torque():
    m = mujoco.MjModel.from_xml_path(ARM3_XML)
    m.opt.gravity[:] = 0.0  # qfrc_bias is then c(q, q̇) alone
    d = mujoco.MjData(m)
    model = _model()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, v = rng.uniform(-2.0, 2.0, 3), rng.uniform(-3.0, 3.0, 3)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        gam = christoffel(model.mass_matrix, q)
        np.testing.assert_allclose(np.einsum("ibc,b,c->i", gam, v, v), d.qfrc_bias, rtol=1e-6, atol=1e-8)


def test_decoupled_acceleration_is_what_the_torque_box_gives_everywhere():
    model = _model()
    s = sample_box(model, *model_joint_box(model), n_samples=64)
    a = decoupled_acceleration(s.M, s.G, TAU, F_BAR)
    for j in range(3):
        # u = M e_j a + G + f for the worst f (|f| = f̄, sign of the rest): within the box at a_j ...
        need = np.abs(s.M[:, :, j] * a[j]) + np.abs(s.G) + F_BAR
        assert np.all(need <= TAU * (1 + 1e-12))
        # ... and not 1 % beyond it, somewhere in the samples
        need = np.abs(s.M[:, :, j] * 1.01 * a[j]) + np.abs(s.G) + F_BAR
        assert np.any(need > TAU)


def test_decoupled_acceleration_names_a_torque_box_that_cannot_hold_the_arm():
    model = _model()
    s = sample_box(model, *model_joint_box(model), n_samples=16)
    with pytest.raises(ValueError, match=r"torque_limits / FilterConfig.disturbance_bound: on joints \[1\]"):
        decoupled_acceleration(s.M, s.G, np.array([40.0, 9.5, 20.0]), F_BAR)


def test_coriolis_speed_keeps_the_velocity_torques_within_the_disturbance_bound():
    model = _model()
    box = model_joint_box(model)
    s = sample_box(model, *box, n_samples=64)
    # the sampled sup alone is not a bound over the continuum (measured: 1.7 % beyond it at
    # configurations 64 samples did not see); the derivation's safety factor (A7) is part of it
    raw = coriolis_speed(s.gamma_sum, F_BAR)
    _, qd, _ = derive_limits(model, box, TAU, F_BAR)
    v = float(qd[0])
    assert v == pytest.approx(coriolis_speed(sample_box(model, *box).gamma_sum * 1.25, F_BAR))
    assert v < raw
    m = mujoco.MjModel.from_xml_path(ARM3_XML)
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(300):  # configurations the samples did not see, every sign pattern at |q̇_j| = v
        d.qpos[:] = rng.uniform(box[0], box[1])
        d.qvel[:] = v * np.where(rng.random(3) < 0.5, -1.0, 1.0)
        mujoco.mj_forward(m, d)
        worst = max(worst, float(np.max(np.abs(d.qfrc_bias) / np.min(F_BAR))))
    assert 0.2 < worst <= 1.0 + 1e-9  # within the bound, and the bound is not vacuous


# ------------------------------------------------------------------ the wrapper with no FilterConfig
def test_no_config_on_a_three_joint_arm_derives_and_records_every_default():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no Python-path announcement, no scaled-down disturbance
        env = _wrap(Arm3ObstacleEnv(), ((0.45, 0.25, 0.05), 0.05))
    assert env.kernels and env.config.margin == "certified" and env.config.omega is None
    lines = dict(line.split(": ", 1) for line in env.config.derivation)
    assert {"disturbance_bound", "disturbance_rate", "noise_bound", "accel_limits", "velocity_limits", "omega",
            "enforced joint limits"} <= set(lines)
    assert "the torque box [40.0, 40.0, 20.0] N·m" in lines["accel_limits"]
    assert "Coriolis" in lines["velocity_limits"] and "dt = 0.001 s" in lines["omega"]
    setup = env.core._cert_setup
    assert np.all(setup.qdd_robot > 20.0) and np.all(setup.v_bar > 1.0)  # what the derivation gave, not constants
    qdd, qd, _ = derive_limits(_model(), model_joint_box(_model()), TAU, F_BAR)
    np.testing.assert_allclose(setup.v_bar, 0.9 * qd)  # velocity_limit_scale × the derived speed
    np.testing.assert_allclose(setup.qdd_robot, qdd)
    assert f"{env.omega[0]:.5g}" in lines["omega"]
    # the record is written with the config, and read back as a plain list of text lines
    again = type(env.config).from_dict(env.config.to_dict())
    assert again.derivation == env.config.derivation


def test_no_config_arm3_keeps_a_nominal_that_drives_through_the_obstacle_out():
    """A PD through the sphere: 100+ violation steps unfiltered, none filtered."""

    def run(filtered: bool) -> tuple[int, float]:
        env = Arm3ObstacleEnv(episode_duration=2.0)
        model = _model(env)
        if filtered:
            env = _wrap(env, ((0.45, 0.25, 0.05), 0.05))
        obs, _ = env.reset(seed=0)
        q0, viol, h_min = obs.copy(), 0, np.inf
        for k in range(2000):
            s = min(k * 1e-3 / 1.5, 1.0)
            q_ref = q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * np.array([1.0, 0.0, 0.0])
            obs, _, _, _, info = env.step(np.clip(model.gravity(obs) + 400.0 * (q_ref - obs), -TAU, TAU))
            viol += info["cost"] > 0
            h_min = min(h_min, float(info["h_true"][0]))
        return viol, h_min

    assert run(False)[0] > 100
    viol, h_min = run(True)
    assert viol == 0 and h_min > 0


# ------------------------------------------------------------------ an obstacle at the start
def _inside_start(offset=(0.01, 0.0, 0.0), radius=0.03):
    p0 = _model().ee_position(np.asarray(ARM3_Q0))
    return tuple(p0 + np.asarray(offset)), radius


@pytest.mark.parametrize("kw", [{}, dict(margin="paper", start="hold", omega=60.0, k1=10.0, k2=5.0, mu1=0.01,
                                         mu2=10.0)], ids=["certified", "paper-hold"])
def test_an_obstacle_over_the_start_is_reported_and_the_arm_driven_out(kw):
    c, r = _inside_start()
    env = Arm3ObstacleEnv(obstacle_center=c, obstacle_radius=r, episode_duration=1.0)
    model = _model(env)
    f = _wrap(env, (c, r), **kw)
    with pytest.warns(RuntimeWarning, match=re.escape("starts inside or at the surface of obstacle 0 (centre")) as rec:
        obs, _ = f.reset(seed=0)
    msg = str(rec[0].message)
    assert "20 mm inside it" in msg and ("start phase (start='hold') is skipped" in msg) == ("start" in kw)
    assert f.start_overlap and f.start_overlap[0][0] == 0
    hs = []
    for _ in range(300):  # a nominal that holds the arm where it is
        obs, _, _, _, info = f.step(model.gravity(obs))
        hs.append(float(info["h_true"][0]))
        assert info["safety_filter"]["phase"] == "active"
    hs = np.array(hs)
    out = int(np.argmax(hs >= 0.0))
    assert hs[0] < 0 and hs[out] >= 0 and out * 1e-3 < 0.1  # out within 0.1 s
    assert np.all(hs[out:] >= 0.0)  # and it stays out
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once per filter
        f.reset(seed=1)
    assert f.start_overlap


def test_an_obstacle_within_the_noise_margin_of_the_start_is_reported():
    c, r = _inside_start(offset=(0.03 + 1e-6, 0.0, 0.0), radius=0.03)  # the point 1 µm outside the sphere
    f = _wrap(Arm3ObstacleEnv(obstacle_center=c, obstacle_radius=r), (c, r))
    with pytest.warns(RuntimeWarning, match=r"0\.001 mm from its surface, within the .* mm the position noise bound"):
        f.reset(seed=0)


def test_a_clear_start_is_not_reported():
    f = _wrap(Arm3ObstacleEnv(), ((0.45, 0.25, 0.05), 0.05))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f.reset(seed=0)
    assert f.start_overlap == []


# ------------------------------------------------------------------ input checks and their messages
@pytest.mark.parametrize("obstacles, message", [
    ([((0.5, 0.0), 0.03)], "obstacles[0]: the centre must be 3 numbers (x, y, z in m), got 2"),
    ([((0.5, 0.0, 0.5), 0.03), ((0.5, 0.0, 0.5, 1.0), 0.03)],
     "obstacles[1]: the centre must be 3 numbers (x, y, z in m), got 4"),
    ([((0.5, 0.0, 0.5), "big")], "obstacles[0] must be (centre (3 numbers, m), radius (m)), got"),
    ([0.5], "obstacles[0] must be (centre, radius), got 0.5"),
    ([], "obstacles must contain at least one (center, radius)"),
    ([((0.5, 0.0, 0.5), -0.03)], "obstacles must have finite centres and radii > 0"),
    ([((0.5, np.nan, 0.5), 0.03)], "obstacles must have finite centres and radii > 0"),
])
def test_obstacle_shapes_are_checked_with_a_message(obstacles, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        ESOCBFSafetyFilter(Arm3ObstacleEnv(), robot_model=_model(), obstacles=obstacles, dt=1e-3,
                           q_from_obs=lambda o: o)


def test_dt_is_checked_against_a_gymnasium_mujoco_envs_period():
    env = gym.make("Pusher-v5")
    from esocbf_gym.adapters.gymnasium_mujoco import PUSHER_JOINTS

    model = MuJoCoRobotModel(env.unwrapped.model, list(PUSHER_JOINTS), ee_body="tips_arm")
    with pytest.raises(ValueError, match=re.escape("dt = 0.001 s, but the env steps 0.05 s per action "
                                                   "(env.unwrapped.dt); pass the env's control period")):
        ESOCBFSafetyFilter(env, robot_model=model, obstacles=[((0.5, 0.0, 0.0), 0.05)], dt=1e-3,
                           torque_limits=[2.0] * 7, q_from_obs=lambda o: o[:7])


def test_torque_limits_are_checked_against_the_action_box_per_joint():
    with pytest.raises(ValueError, match=re.escape("torque_limits exceed the env's action box on joints [2]: [25.0] "
                                                   "N·m against [[-20.0], [20.0]]")):
        ESOCBFSafetyFilter(Arm3ObstacleEnv(), robot_model=_model(), obstacles=[((0.5, 0.0, 0.5), 0.03)], dt=1e-3,
                           torque_limits=[40.0, 40.0, 25.0], q_from_obs=lambda o: o)


def test_a_control_period_too_slow_for_the_certified_mode_is_named():
    env = gym.make("Pusher-v5")
    from esocbf_gym.adapters.gymnasium_mujoco import PUSHER_JOINTS

    model = MuJoCoRobotModel(env.unwrapped.model, list(PUSHER_JOINTS), ee_body="tips_arm")
    with pytest.raises(ValueError, match=re.escape("dt = 0.05 s is too slow a control period for the certified "
                                                   "mode")):
        ESOCBFSafetyFilter(env, robot_model=model, obstacles=[((0.5, 0.0, 0.0), 0.05)], dt=0.05,
                           torque_limits=[2.0] * 7, q_from_obs=lambda o: o[:7])


def test_paper_mode_without_omega_on_another_arm_says_what_to_state():
    with pytest.raises(ValueError, match=re.escape("FilterConfig.omega is None and the robot has 3 joints: "
                                                   "margin='paper' takes the paper's 7-joint ω1 by default; state "
                                                   "omega")):
        _wrap(Arm3ObstacleEnv(), ((0.45, 0.25, 0.05), 0.05), margin="paper", start="pass")


def test_a_pinocchio_model_of_the_geom_mass_arm_takes_mujocos_inertias_and_is_accepted():
    pin = PinocchioRobotModel.from_mjcf(ARM3_XML, "ee")
    env = ESOCBFSafetyFilter(Arm3ObstacleEnv(), robot_model=pin, obstacles=[((0.45, 0.25, 0.05), 0.05)], dt=1e-3,
                             torque_limits=TAU, q_from_obs=lambda o: o)
    assert env.model_check is not None and env.model_check.ok and env.kernels


# ------------------------------------------------------------------ the campaign on the arm
def test_arm3_campaign_subset_no_config_has_no_violating_episode(tmp_path):
    from esocbf_gym.experiments.campaign import load_spec, run_campaign

    spec = load_spec(ROOT / "configs" / "campaigns" / "arm3.yaml")
    result = run_campaign(spec, tmp_path / "arm3", episodes=10, progress=False)
    rows = {(r["filter"], r["nominal"]): r for r in result["figures"]}
    assert result["env_id"] == "esocbf_gym/Arm3Obstacle-v0"
    for nominal in ("pid", "jitter"):
        none, default = rows[("none", nominal)], rows[("default", nominal)]
        assert none["completed"] == default["completed"] == 10
        assert none["violating_episodes"] >= 7  # the nominal does drive through the sphere
        assert default["violating_episodes"] == 0 and default["crashes"] == 0 and default["rejected"] == 0
        assert default["min_clearance_min_m"] > 0
    # the default filter ran with no FilterConfig, its derivation recorded with the results
    cfg = result["spec"]["filters"]["default"]["config_at_run_time"]
    assert cfg["omega"] is None and any(line.startswith("accel_limits: ") for line in cfg["derivation"])


def test_campaign_env_entry_point_is_checked():
    from esocbf_gym.experiments.campaign import SpecError, load_spec, spec_from_dict

    spec = load_spec(ROOT / "configs" / "campaigns" / "arm3.yaml")
    assert spec.env == "esocbf_gym.experiments.campaign_arm3:ARM3"
    base = {"episodes": 1, "seed": 0, "episode_duration": 1.0, "filters": {"none": {"type": "none"}},
            "sets": {"s": {}}}
    with pytest.raises(SpecError, match=re.escape("env: cannot load 'esocbf_gym.nothing:X' as module:attr")):
        spec_from_dict({**base, "env": "esocbf_gym.nothing:X"})
    with pytest.raises(SpecError, match=re.escape("env: 'esocbf_gym.io:atomic_write_text' has no 'env_id'")):
        spec_from_dict({**base, "env": "esocbf_gym.io:atomic_write_text"})
    with pytest.raises(SpecError, match=re.escape("nominals[0] must be one of ['jitter', 'pid'], got 'ppo'")):
        spec_from_dict({**base, "env": "esocbf_gym.experiments.campaign_arm3:ARM3", "nominals": ["ppo"]})
