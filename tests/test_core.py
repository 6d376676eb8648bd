"""`SafetyFilterCore`: the filter without Gymnasium, and the wrapper as an adapter over it."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import esocbf_gym  # noqa: F401
from esocbf_gym import ESOCBFSafetyFilter, SafetyFilterCore
from esocbf_gym.agents import PIDController
from esocbf_gym.envs.spec import MODEL_PATH, PANDA_Q0, PANDA_TORQUE_LIMITS

ROOT = Path(__file__).resolve().parents[1]


def _example():
    spec = importlib.util.spec_from_file_location("plain_mujoco_loop", ROOT / "examples" / "plain_mujoco_loop.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_plain_mujoco_loop_example_is_safe_where_the_nominal_is_not():
    ex = _example()
    unf = ex.run(filtered=False)
    filt = ex.run(filtered=True)
    assert unf["violations"] > 100 and unf["min_distance_m"] < -0.01  # the nominal drives through the sphere
    assert filt["violations"] == 0 and filt["min_distance_m"] > 0.0
    assert filt["interventions"] > 0


@pytest.mark.parametrize("kernels", [True, False])
def test_wrapper_equals_the_core_driven_by_hand(kernels):
    """The wrapper adds nothing to the filter's arithmetic: the same torques as a core stepped
    with the measured q of each observation."""
    env = ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"), kernels=kernels)
    plain = gym.make("esocbf_gym/PandaObstacle-v0")
    spec = plain.unwrapped.safety_spec
    core = SafetyFilterCore(env.model, [(o.center, o.radius) for o in spec.obstacles],
                            torque_limits=spec.torque_limits, dt=spec.dt, accel_limits=spec.qdd_max,
                            velocity_limits=spec.qd_max, kernels=kernels)
    pid_a, pid_b = PIDController.from_env(env), PIDController.from_env(plain)
    obs_a, _ = env.reset(seed=3)
    obs_b, _ = plain.reset(seed=3)
    core.reset(obs_b[spec.joint_position_slice])
    for _ in range(2500):  # through the start phase into the QP-active encounter
        a, _ = pid_a.predict(obs_a)
        b, _ = pid_b.predict(obs_b)
        obs_a, *_, info = env.step(a)
        u, diag = core.step(obs_b[spec.joint_position_slice].copy(), b)
        obs_b, *_ = plain.step(u)
        np.testing.assert_array_equal(info["safety_filter"]["u_safe"], u)
        assert info["safety_filter"]["qp_status"] == diag["qp_status"]
    np.testing.assert_array_equal(env.observer.z_hat, core.observer.z_hat)
    assert env.core.kernels is kernels


def test_core_checks_its_inputs():
    model = esocbf_gym.PinocchioRobotModel.from_mjcf(MODEL_PATH, "ee")
    with pytest.raises(ValueError, match=r"obstacles\[0\]: the centre must be 3 numbers"):
        SafetyFilterCore(model, [((0.3, 0.0), 0.02)], torque_limits=PANDA_TORQUE_LIMITS, dt=1e-3)
    with pytest.raises(ValueError, match="torque_limits must be 7"):
        SafetyFilterCore(model, [((0.3, 0.0, 0.4), 0.02)], torque_limits=[1.0, 2.0], dt=1e-3)
    with pytest.raises(ValueError, match="dt must be a positive number"):
        SafetyFilterCore(model, [((0.3, 0.0, 0.4), 0.02)], torque_limits=PANDA_TORQUE_LIMITS, dt=0.0)
    core = SafetyFilterCore(model, [((0.3, 0.0, 0.4), 0.02)], torque_limits=PANDA_TORQUE_LIMITS, dt=1e-3)
    with pytest.raises(RuntimeError, match="reset"):
        core.step(PANDA_Q0, np.zeros(7))
    core.reset(PANDA_Q0)
    # a non-finite reading is a sensor fault by default (tests/test_faults.py); without the test it raises
    strict = SafetyFilterCore(model, [((0.3, 0.0, 0.4), 0.02)], torque_limits=PANDA_TORQUE_LIMITS, dt=1e-3,
                              fault_detection=False)
    strict.reset(PANDA_Q0)
    with pytest.raises(ValueError, match=r"q\[\[2\]\] are not finite"):
        strict.step(np.array([0, 0, np.nan, 0, 0, 0, 0.0]), np.zeros(7))
    with pytest.raises(ValueError, match="action must have shape"):
        core.step(np.array(PANDA_Q0), np.zeros(3))
    u, diag = core.step(np.array(PANDA_Q0), np.zeros(7))
    assert u.shape == (7,) and diag["t"] == pytest.approx(1e-3)
    assert core.step(np.array([0, 0, np.nan, 0, 0, 0, 0.0]), np.zeros(7))[1]["qp_status"] == "sensor_fault"
