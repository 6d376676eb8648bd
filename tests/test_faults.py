"""Sensor faults of the joint-position readings (esocbf_gym.filter.faults): the pure test against a
hand computation, then every fault class through the wrapper on both compute paths and through the
vector filter (certified and paper mode): the status, the brake, the counters, no exception, the
reading not fed to the observer, and recovery once the fault has cleared."""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import esocbf_gym  # noqa: F401
from esocbf_gym import ESOCBFSafetyFilter
from esocbf_gym.agents import PIDController
from esocbf_gym.filter.config import PAPER_PRESET, FilterConfig
from esocbf_gym.filter.faults import (
    JUMP_SLACK,
    REANCHOR_PERIODS,
    FaultMonitor,
    jump_limit,
    reading_fault,
    reading_faults,
)
from esocbf_gym.filter.vector import ESOCBFVectorFilter

sys.path.insert(0, str(Path(__file__).resolve().parent))
from helpers import FaultyObservation, nan_at_joint_2  # noqa: E402

QP_STATUSES = {"unconstrained", "fast_path", "optimal"}
PAPER = FilterConfig.from_dict(PAPER_PRESET)
# a fused-batch mode with its rows from the first step: the paper's start="pass" passes the nominal,
# and so the brake, unfiltered while its slow observer converges, and its margin rises to metres
# at the start (docs/certified.md); margin "none" keeps the paper's observer and rows without it
PAPER_ROWS = PAPER.replace(margin="none", start="relaxed", z3_init="gravity")


# ------------------------------------------------------------------ the pure test
def test_jump_limit_is_the_reach_of_two_readings():
    v, eps, dt = np.array([2.0, 0.5]), np.array([1e-5, 3e-5]), 1e-3
    np.testing.assert_allclose(jump_limit(v, dt, eps), [1.25 * 2e-3 + 2e-5, 1.25 * 5e-4 + 6e-5], rtol=1e-15)
    np.testing.assert_allclose(jump_limit(v, dt, eps, 3), [3 * 1.25 * 2e-3 + 2e-5, 3 * 1.25 * 5e-4 + 6e-5])
    many = jump_limit(v, dt, eps, np.array([1, 4]))
    assert many.shape == (2, 2)
    np.testing.assert_allclose(many[1], jump_limit(v, dt, eps, 4), rtol=1e-15)
    assert JUMP_SLACK == 0.25
    assert np.all(jump_limit(None, dt, eps) > 1e299)  # no velocity bound: no jump test


def test_reading_fault_kinds():
    ref, lim = np.zeros(3), np.full(3, 1e-3)
    assert reading_fault([0.0, 5e-4, -1e-3], ref, lim) == ""  # a list, at the limit exactly
    assert reading_fault(np.zeros((1, 3)), ref, lim) == ""  # any shape with n entries
    assert reading_fault(np.zeros(4), ref, lim) == "shape"
    assert reading_fault("abc", ref, lim) == "shape"
    assert reading_fault(None, ref, lim) == "shape"
    assert reading_fault([0.0, np.nan, 0.0], ref, lim) == "non_finite"
    assert reading_fault([0.0, 0.0, -np.inf], ref, lim) == "non_finite"
    assert reading_fault([0.0, 0.0, 1.0001e-3], ref, lim) == "jump"
    # a joint without a velocity bound is never a jump, an infinite reading still is refused
    big = jump_limit(None, 1e-3, np.zeros(3))
    assert reading_fault([1e3, 0.0, 0.0], ref, big) == "" and reading_fault([np.inf, 0, 0], ref, big) == "non_finite"


def test_reading_faults_agrees_with_one_at_a_time():
    rng = np.random.default_rng(0)
    q = rng.normal(0.0, 2e-3, (200, 7))
    q[rng.random((200, 7)) < 0.01] = np.nan
    q[rng.random((200, 7)) < 0.01] = np.inf
    ref = rng.normal(0.0, 1e-3, (200, 7))
    lim = jump_limit(np.full(7, 2.0), 1e-3, np.full(7, 5e-5), rng.integers(1, 4, 200))
    got = reading_faults(q, ref, lim)
    want = [reading_fault(q[i], ref[i], lim[i]) for i in range(200)]
    assert got.tolist() == want
    assert {"", "jump", "non_finite"} <= set(want)


def test_fault_monitor_counts_and_recovers():
    mon = FaultMonitor(2, 1e-3, np.array([1.0, 1.0]), np.array([0.0, 0.0]))
    mon.reset(np.zeros(2))
    step = 1.25e-3  # the reach of one period
    assert mon.check(np.array([0.9 * step, 0.0])) == ""
    mon.accept(np.array([0.9 * step, 0.0]))
    assert mon.check(np.array([np.nan, 0.0])) == "non_finite" and mon.episode == 1 and mon.nonfinite == 1
    # two periods since the last accepted reading: twice the reach
    assert mon.check(np.array([0.9 * step + 1.9 * step, 0.0])) == ""
    mon.accept([0.9 * step + 1.9 * step, 0.0])
    assert mon.periods == 1
    assert mon.check(np.array([0.0, 0.0])) == "jump" and mon.episode == 2
    state = mon.state()
    mon.reset(np.zeros(2))
    assert mon.episode == 0 and mon.nonfinite == 0 and mon.total == 2
    mon.load(state)
    assert mon.episode == 2 and mon.periods == 2


def test_fault_monitor_yields_to_a_persistent_jump():
    """A reading that stays out of reach (a joint faster than v̄, or an offset) is accepted after
    REANCHOR_PERIODS refusals in a row, so the test cannot lock out; NaN never is."""
    mon = FaultMonitor(1, 1e-3, np.array([1.0]), np.array([0.0]))
    mon.reset(np.zeros(1))
    kinds = [mon.check(np.array([0.5])) for _ in range(REANCHOR_PERIODS + 1)]
    assert kinds == ["jump"] * REANCHOR_PERIODS + [""] and mon.reanchored == 1
    mon.accept(np.array([0.5]))
    assert mon.check(np.array([0.5])) == "" and mon.periods == 1
    assert [mon.check(np.array([np.nan])) for _ in range(3 * REANCHOR_PERIODS)] == ["non_finite"] * 30


# ------------------------------------------------------------------ through the wrapper
def _short(**kw):
    out = dict(reference_start=0.1, reference_duration=0.6, episode_duration=0.5)
    out.update(kw)
    return out


def _inf(o):
    o[5] = -np.inf
    return o


def _shape(o):
    return o[:5]


def _jump(o):
    o[3] += 0.05
    return o


FAULTS = {"non_finite": nan_at_joint_2, "inf": _inf, "shape": _shape, "jump": _jump}
KIND = {"non_finite": "non_finite", "inf": "non_finite", "shape": "shape", "jump": "jump"}


def _filtered(bad, at, kernels, config=None, **env_kw):
    if kernels:
        pytest.importorskip("numba")
    env = ESOCBFSafetyFilter(FaultyObservation(gym.make("esocbf_gym/PandaObstacle-v0", **_short(**env_kw)), at, bad),
                             config, kernels=kernels)
    assert env.kernels is kernels
    return env


def _run(env, steps, seed=0):
    """PID on the clean observations; returns the per-step info["safety_filter"] and the torque box."""
    pid = PIDController.from_env(env)
    obs, info = env.reset(seed=seed)
    assert info["safety_filter"]["fault"] == "" and info["safety_filter"]["faults"] == 0
    out = []
    for _ in range(steps):
        action, _ = pid.predict(obs)
        _, _, te, tr, info = env.step(action)
        obs = info["clean_obs"]
        out.append(info["safety_filter"])
        if te or tr:
            break
    return out


@pytest.mark.parametrize("kernels", [True, False])
@pytest.mark.parametrize("name", list(FAULTS))
def test_each_fault_brakes_is_counted_and_clears(name, kernels):
    at = 150
    env = _filtered(FAULTS[name], at, kernels)
    sfs = _run(env, 260)
    assert len(sfs) == 260  # no exception, no reflex stop
    tau = env.torque_limits
    # the observation of step `at` is read by step at + 1
    before, fault, after = sfs[:at], sfs[at], sfs[at + 1:]
    assert all(s["qp_status"] in QP_STATUSES and s["fault"] == "" and s["faults"] == 0 for s in before)
    assert fault["qp_status"] == "sensor_fault" and fault["fault"] == KIND[name] and fault["faults"] == 1
    assert fault["intervened"] and not fault["certified"]
    u = fault["u_safe"]
    assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= tau + 1e-12)
    # recovery: the next reading is accepted and the filter runs its QP again; the count stays
    assert all(s["qp_status"] in QP_STATUSES and s["fault"] == "" and s["faults"] == 1 for s in after)
    assert env.reset(seed=1)[1]["safety_filter"]["faults"] == 0


@pytest.mark.parametrize("kernels", [True, False])
def test_the_fault_step_brakes(kernels):
    """Early in the episode the arm is at rest and no row is active: the fault step's torque is the
    braking torque G − M·brake_gain·ẑ2 at ẑ1, computed here from the model's own M and G."""
    at = 3
    env = _filtered(nan_at_joint_2, at, kernels)
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(at):
        obs, *_, info = env.step(pid.predict(obs)[0])
    z = env.observer.z_hat.copy()
    _, _, _, _, info = env.step(pid.predict(info["clean_obs"])[0])
    sf = info["safety_filter"]
    assert sf["qp_status"] == "sensor_fault"
    M, G = env.model.mass_matrix(z[0]), env.model.gravity(z[0])
    u_b = np.clip(G - M @ (env.config.brake_gain * z[1]), -env.torque_limits, env.torque_limits)
    np.testing.assert_allclose(sf["u_safe"], u_b, rtol=0, atol=1e-9)


@pytest.mark.parametrize("config", [None, PAPER, PAPER.replace(delay=0.005)], ids=["certified", "paper", "peso"])
def test_the_bad_reading_is_not_fed_to_the_observer(config):
    """Two copies of one filter given two different refused readings continue identically: nothing of
    the reading reaches the observer or the torque."""
    kw = {"action_delay": 0.005} if config is not None and config.delay else {}
    env = _filtered(lambda o: o, 10**9, True, config, **kw)
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(120):
        obs, *_ = env.step(pid.predict(obs)[0])
    action = pid.predict(obs)[0]
    twins = [copy.deepcopy(env) for _ in range(2)]
    bad = [nan_at_joint_2(obs.copy()), _jump(obs.copy())]
    outs = []
    for twin, b in zip(twins, bad):
        twin._q_k = twin._raw_q(b)  # the filter's copy of the reading, as env.step stores it
        _, _, _, _, info = twin.step(action)
        outs.append(info["safety_filter"])
    assert [o["qp_status"] for o in outs] == ["sensor_fault"] * 2
    assert [o["fault"] for o in outs] == ["non_finite", "jump"]
    np.testing.assert_array_equal(outs[0]["u_safe"], outs[1]["u_safe"])
    np.testing.assert_array_equal(twins[0].observer.z_hat, twins[1].observer.z_hat)


def test_compiled_and_python_paths_agree_through_a_fault():
    envs = [_filtered(_jump, 100, k) for k in (True, False)]
    runs = [_run(e, 200) for e in envs]
    assert runs[0][100]["qp_status"] == runs[1][100]["qp_status"] == "sensor_fault"
    for a, b in zip(*runs):
        assert a["qp_status"] == b["qp_status"] and a["faults"] == b["faults"]
        np.testing.assert_allclose(a["u_safe"], b["u_safe"], rtol=1e-9, atol=1e-9)


def test_nan_action_after_a_nan_reading_brakes_instead_of_raising():
    """A PID fed the NaN reading outputs NaN from then on (its velocity filter keeps it): the filter
    brakes for the rest of the episode instead of raising on_invalid_action's ValueError."""
    env = _filtered(nan_at_joint_2, 50, True)
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    statuses = []
    for _ in range(120):
        action, _ = pid.predict(obs)  # the PID sees the faulty observation
        obs, _, te, tr, info = env.step(action)
        statuses.append(info["safety_filter"]["qp_status"])
        assert np.all(np.isfinite(info["safety_filter"]["u_safe"]))
    assert statuses[50] == "sensor_fault" and set(statuses[51:]) == {"invalid_input"}
    # a NaN action in an episode without a NaN reading is still the caller's error
    env.reset(seed=0)
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.full(7, np.nan))


@pytest.mark.parametrize("kernels", [True, False])
def test_stuck_reading_of_a_moving_joint_is_refused(kernels):
    """A joint that reads its last value again while it surely moves (certified mode: |ẑ2| − γ_v − ā dt
    > 2ε/dt) is refused from its first repeated reading, for as long as it stays stuck and the
    estimate says it moves; the test recovers on its own once the reading moves again."""
    joint, t0, dur = 1, 0.33, 0.03
    if kernels:
        pytest.importorskip("numba")
    env = ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **_short(
        sensor_faults={"stuck": {"joint": joint, "t": t0, "duration": dur}})), kernels=kernels)
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    sfs, faults_env, q_true = [], [], []
    for _ in range(450):
        obs, _, te, tr, info = env.step(pid.predict(obs)[0])
        sfs.append(info["safety_filter"])
        faults_env.append(info["sensor_fault"])
        q_true.append(env.unwrapped.data.qpos[:7].copy())
        assert not te
        if tr:
            break
    stuck = [k for k, f in enumerate(faults_env) if ("stuck", joint) in f]
    assert len(stuck) == round(dur / 1e-3)
    speed = abs(q_true[stuck[0]][joint] - q_true[stuck[0] - 1][joint]) / 1e-3
    assert speed > 0.3  # rad/s: well above 2ε/dt = 0.1 rad/s plus the bounds, so the test applies
    # the first stuck reading is a new value (accepted); the next ones repeat it (read one step later)
    assert sfs[stuck[0] + 1]["fault"] == ""
    assert sfs[stuck[1] + 1]["fault"] == "stuck" and sfs[stuck[1] + 1]["qp_status"] == "sensor_fault"
    refused = [k for k in range(len(sfs)) if sfs[k]["fault"]]
    assert refused[0] == stuck[1] + 1 and refused == list(range(refused[0], refused[0] + len(refused)))
    assert refused[-1] <= stuck[-1] + 1 + 5  # recovered within a few periods of the release
    assert all(s["qp_status"] != "sensor_fault" for s in sfs[refused[-1] + 1:])
    assert sfs[-1]["faults"] == len(refused) and env.core._faults.reanchored == 0  # a stuck reading never re-anchors


def test_stuck_reading_at_rest_is_accepted():
    """A joint at rest may read the same value twice: no stuck test there."""
    env = ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **_short(
        reference_start=0.4, disturbance=None, sensor_faults={"stuck": {"joint": 1, "t": 0.05, "duration": 0.1}})))
    sfs = _run_plain(env, 200)
    assert all(s["fault"] == "" for s in sfs) and sfs[-1]["qp_status"] in QP_STATUSES


def _run_plain(env, steps):
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    out = []
    for _ in range(steps):
        obs, _, te, tr, info = env.step(pid.predict(obs)[0])
        out.append(info["safety_filter"])
    return out


def test_fault_detection_off_restores_the_error():
    env = ESOCBFSafetyFilter(FaultyObservation(gym.make("esocbf_gym/PandaObstacle-v0", **_short()), 5, nan_at_joint_2),
                             fault_detection=False)
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, *_, info = env.step(pid.predict(obs)[0])
    with pytest.raises(ValueError, match=r"q\[\[2\]\] are not finite"):
        env.step(pid.predict(info["clean_obs"])[0])
    with pytest.raises(ValueError, match="fault_detection must be true or false"):
        FilterConfig(fault_detection="yes")


# ------------------------------------------------------------------ through the vector filter
def _vector(config, at, bad):
    def make(i):
        def thunk():
            env = gym.make("esocbf_gym/PandaObstacle-v0", episode_duration=0.3)
            return FaultyObservation(env, at, bad) if i == 1 else FaultyObservation(env, 10**9, bad)
        return thunk

    return ESOCBFVectorFilter(gym.vector.SyncVectorEnv([make(0), make(1)]), config)


@pytest.mark.parametrize("config", [None, PAPER_ROWS], ids=["certified", "paper"])
@pytest.mark.parametrize("name", ["non_finite", "jump"])
def test_vector_filter_brakes_the_faulty_env_only(config, name):
    at = 40
    env = _vector(config, at, FAULTS[name])
    obs, info = env.reset(seed=0)
    assert list(info["safety_filter"]["faults"]) == [0, 0]
    base = env.template.model.gravity(env.template.unwrapped.q0)
    rng = np.random.default_rng(0)
    sfs = []
    for _ in range(80):
        # torques around gravity (the paper's slow observer trips a reflex under larger random torques)
        obs, _, te, tr, info = env.step(base[None, :] + rng.normal(0, 0.3 if config is None else 0.02, (2, 7)))
        assert not te.any()
        sfs.append(info["safety_filter"])
        assert np.all(np.isfinite(info["safety_filter"]["u_safe"]))
    assert sfs[at]["qp_status"][1] == "sensor_fault" and sfs[at]["fault"][1] == KIND[name]
    assert sfs[at]["qp_status"][0] != "sensor_fault" and sfs[at]["fault"][0] == ""
    assert [list(s["faults"]) for s in sfs[at:]] == [[0, 1]] * (80 - at)
    assert all(s["qp_status"][1] != "sensor_fault" for s in sfs[at + 1:])  # recovered


def test_batched_filter_matches_the_single_filter_through_a_fault():
    """Paper mode (BatchedSafetyFilter): the faulty sub-env's torques equal those of one
    ESOCBFSafetyFilter given the same readings and actions."""
    at = 40
    venv = _vector(PAPER_ROWS, at, nan_at_joint_2)
    single = ESOCBFSafetyFilter(FaultyObservation(gym.make("esocbf_gym/PandaObstacle-v0", episode_duration=0.3), at, nan_at_joint_2),
                                PAPER_ROWS, kernels=True)
    venv.reset(seed=[0, 1])
    single.reset(seed=1)
    base = single.model.gravity(single.unwrapped.q0)
    rng = np.random.default_rng(1)
    for k in range(80):
        a = base[None, :] + rng.normal(0, 0.02, (2, 7))
        _, _, _, _, vi = venv.step(a)
        _, _, _, _, si = single.step(a[1])
        assert vi["safety_filter"]["qp_status"][1] == si["safety_filter"]["qp_status"]
        np.testing.assert_allclose(vi["safety_filter"]["u_safe"][1], si["safety_filter"]["u_safe"],
                                   rtol=1e-9, atol=1e-9)
    assert si["safety_filter"]["faults"] == 1


def test_vector_filter_brakes_on_nan_actions_after_a_nan_reading():
    env = _vector(None, 20, nan_at_joint_2)
    env.reset(seed=0)
    base = env.template.model.gravity(env.template.unwrapped.q0)
    a = np.tile(base, (2, 1))
    for k in range(40):
        if k > 20:
            a[1] = np.nan  # the nominal of env 1 carries the NaN reading on
        _, _, _, _, info = env.step(a)
    assert info["safety_filter"]["qp_status"][1] == "invalid_input"
    assert np.all(np.isfinite(info["safety_filter"]["u_safe"]))
    a[0] = np.nan  # env 0 never had a NaN reading: still an error
    with pytest.raises(ValueError, match="not finite"):
        env.step(a)


def test_a_pickled_filter_keeps_its_fault_state():
    import pickle

    env = _filtered(nan_at_joint_2, 20, True)
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(21):
        obs, *_, info = env.step(pid.predict(obs)[0])
        obs = info["clean_obs"]
    assert info["safety_filter"]["faults"] == 1
    clone = pickle.loads(pickle.dumps(env))
    mon, cmon = env.core._faults, clone.core._faults
    assert (cmon.episode, cmon.nonfinite, cmon.periods) == (mon.episode, mon.nonfinite, mon.periods)
    np.testing.assert_array_equal(cmon.ref, mon.ref)
    a = pid.predict(obs)[0]
    np.testing.assert_array_equal(env.step(a)[4]["safety_filter"]["u_safe"], clone.step(a)[4]["safety_filter"]["u_safe"])
