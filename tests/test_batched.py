"""Compiled hot path (esocbf_gym.filter._kernels / _fastpath) and the batched filter: the same numbers
as the reference implementations (Pinocchio, PIQP, the filter's Python path)."""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import esocbf_gym  # noqa: F401
from esocbf_gym import ESOCBFSafetyFilter, FilterConfig
from esocbf_gym.agents import PIDController
from esocbf_gym.models.robot_model import PinocchioRobotModel

pytest.importorskip("numba")
from esocbf_gym.filter import _kernels as kn  # noqa: E402
from esocbf_gym.filter.batched import BatchedSafetyFilter  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from conftest import SCENARIOS, make_scenario_filter  # noqa: E402
from test_qp import LB, N, TAU, UB, _rel_err, assert_kkt, piqp_reference  # noqa: E402


def test_serial_chain_matches_pinocchio(panda_model):
    rm = panda_model
    ch = kn.SerialChain(rm.pinocchio_model, rm._fid)
    rng = np.random.default_rng(0)
    for _ in range(300):
        q = rng.uniform(-2.8, 2.8, 7)
        v = rng.normal(0, 2, 7)
        o, t = ch.compute(q, v), rm.compute(q, v)
        for a, b in ((o.M, t.M), (o.Minv, t.Minv), (o.JMinv, t.JMinv), (o.G, t.G), (o.p, t.p), (o.J, t.J),
                     (o.Jdv, t.Jdot_v)):
            assert _rel_err(a, b) <= 1e-10
        u = rng.normal(0, 20, 7)
        assert _rel_err(ch.solve_mass(q, u), rm.solve_mass(q, u)) <= 1e-10


def test_split_terms_take_the_dynamics_at_q_dyn_and_the_kinematics_at_q(panda_model):
    # the filter's model call: p, J, J̇v at ẑ1, M, M⁻¹, G at the measurement (eqs. 11 and 15's M(z1))
    rm = panda_model
    ch = kn.SerialChain(rm.pinocchio_model, rm._fid)
    rng = np.random.default_rng(3)
    for _ in range(100):
        q, qd = rng.uniform(-2.8, 2.8, 7), rng.uniform(-2.8, 2.8, 7)
        v = rng.normal(0, 2, 7)
        kin, dyn = rm.compute(q, v).copy(), rm.compute(qd, v).copy()
        t = rm.compute(q, v, q_dyn=qd)
        o = ch.compute(q, v, q_dyn=qd)
        for got in ((o.M, o.Minv, o.G, o.p, o.J, o.Jdv, o.JMinv), (t.M, t.Minv, t.G, t.p, t.J, t.Jdot_v, t.JMinv)):
            for x, ref in zip(got, (dyn.M, dyn.Minv, dyn.G, kin.p, kin.J, kin.Jdot_v, kin.J @ dyn.Minv)):
                assert _rel_err(x, ref) <= 1e-10
        u = rng.normal(0, 20, 7)
        assert _rel_err(t.solve(u), np.linalg.solve(dyn.M, u)) <= 1e-10


@pytest.mark.parametrize("kernels", [True, False])
@pytest.mark.parametrize("delay", [0.0, 0.005])
def test_filter_takes_the_mass_matrix_at_the_measurement(panda_model, kernels, delay):
    # ḡ = [0; M(z1)⁻¹] of eq. 15 with z1 = q (z_p with a delay, eq. 22): the rows' M⁻¹ and the
    # observer's input term use M at the measurement, the barrier's kinematics ẑ1
    from esocbf_gym.filter.config import PAPER_PRESET

    env = ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", action_delay=delay),
                             FilterConfig.from_dict(PAPER_PRESET), kernels=kernels)
    assert env.kernels is kernels
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    rm = panda_model
    for _ in range(400):
        q_k, z = env._q_k.copy(), env.observer.z_hat.copy()
        meas = env.observer.predict_measurement(q_k)
        obs, *_ = env.step(pid.predict(obs)[0])
    terms = env.core._fast.terms if kernels else env.model._terms
    assert np.max(np.abs(z[0] - meas)) > 1e-6  # the two points differ
    np.testing.assert_allclose(terms.M, rm.mass_matrix(meas), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(terms.J, rm.ee_jacobian(z[0]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(terms.G, rm.gravity(meas), rtol=1e-12, atol=1e-12)


_MIXED_AXES_MJCF = """<mujoco model="mixed_axes">
  <compiler angle="radian"/>
  <default><joint armature="0.05" damping="0"/></default>
  <worldbody>
    <body name="l1" pos="0.1 0 0.3" quat="0.96 0.2 0.1 0.17">
      <inertial pos="0.02 0.01 0.1" mass="2.0" diaginertia="0.02 0.03 0.01"/>
      <joint name="j1" type="hinge" axis="1 0 0"/>
      <body name="l2" pos="0 0.05 0.25" quat="0.9 -0.3 0.2 0.25">
        <inertial pos="0 0.03 0.12" quat="0.8 0.2 0.4 0.4" mass="1.5" diaginertia="0.01 0.02 0.015"/>
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <body name="l3" pos="0.03 0 0.2">
          <inertial pos="0.05 0 0.05" mass="1.0" diaginertia="0.005 0.004 0.006"/>
          <joint name="j3" type="hinge" axis="0.6 0 0.8"/>
          <body name="l4" pos="0 0 0.15" quat="0.7 0.7 0.1 0">
            <inertial pos="0 0 0.04" mass="0.5" diaginertia="0.002 0.002 0.001"/>
            <joint name="j4" type="hinge" axis="0 0 1"/>
            <site name="ee" pos="0.02 0.01 0.09"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_serial_chain_matches_pinocchio_for_x_y_and_unaligned_axes(tmp_path):
    # the Panda's joints are all Pinocchio RZ (the chain's fast branch): check the general one
    path = tmp_path / "mixed.xml"
    path.write_text(_MIXED_AXES_MJCF)
    rm = PinocchioRobotModel.from_mjcf(path, "ee")
    kinds = [rm.pinocchio_model.joints[i].shortname() for i in range(1, rm.pinocchio_model.njoints)]
    assert {"JointModelRX", "JointModelRY", "JointModelRZ"} <= set(kinds) and len(set(kinds)) == 4
    ch = kn.SerialChain(rm.pinocchio_model, rm._fid)
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = rng.uniform(-3.0, 3.0, 4)
        v = rng.normal(0, 2, 4)
        o, t = ch.compute(q, v), rm.compute(q, v)
        for a, b in ((o.M, t.M), (o.Minv, t.Minv), (o.JMinv, t.JMinv), (o.G, t.G), (o.p, t.p), (o.J, t.J),
                     (o.Jdv, t.Jdot_v)):
            assert _rel_err(a, b) <= 1e-10


def test_kernel_modules_share_one_cache_stamp(tmp_path):
    # numba reuses a cached kernel after checking only its own file, but the object code holds
    # every kernel it calls from the other modules: all of them must carry one shared stamp
    import ast
    import importlib

    from esocbf_gym import _numba

    pkg = Path(_numba.__file__).resolve().parent
    importers = set()
    for path in pkg.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        if any(isinstance(node, ast.ImportFrom) and node.module == "esocbf_gym._numba" for node in ast.walk(tree)):
            importers.add(path.relative_to(pkg).as_posix())
    assert importers | {"_numba.py"} == set(_numba.KERNEL_MODULES)
    assert _numba.CACHE_LOCATOR is not None
    digest = _numba.sources_digest(_numba.KERNEL_FILES)
    n_cached = 0
    for rel in _numba.KERNEL_MODULES:
        mod = importlib.import_module("esocbf_gym." + rel[:-3].replace("/", "."))
        for obj in vars(mod).values():
            cache = getattr(getattr(obj, "_cache", None), "_impl", None)
            if getattr(obj, "__module__", None) == mod.__name__ and cache is not None:
                assert isinstance(cache.locator, _numba.CACHE_LOCATOR), (rel, obj)
                assert cache.locator.get_source_stamp()[1] == digest
                n_cached += 1
    assert n_cached >= 20
    # the digest follows every file's content
    files = [tmp_path / f"m{i}.py" for i in range(3)]
    for f in files:
        f.write_text("x = 1\n")
    d0 = _numba.sources_digest(map(str, files))
    files[2].write_text("x = 2\n")
    assert _numba.sources_digest(map(str, files)) != d0
    files[2].write_text("x = 1\n")
    assert _numba.sources_digest(map(str, files)) == d0
    assert _numba.sources_digest([str(tmp_path / "missing.py")]) is None


def _filter_like_problem(rng, k, accel):
    """Rows like the filter's: K barrier rows of varied scale, optionally the 2n joint-limit rows
    lo ≤ M⁻¹u ≤ hi of a random SPD M, often active; feasible by construction."""
    n = N
    u_nom = rng.normal(size=n) * TAU * rng.choice([0.3, 1.0, 2.0])
    A = rng.normal(size=(k, n)) * rng.choice([1e-3, 1e-1, 1.0, 30.0])
    uc = np.clip(u_nom, LB, UB)
    x_feas = rng.uniform(-0.6, 0.6, n) * TAU
    gx, g = A @ x_feas, A @ uc
    b = np.minimum(gx - rng.uniform(-0.2, 0.8, k) * np.maximum(0.0, gx - g), gx)
    if accel:
        Q = rng.normal(size=(n, n))
        Minv = np.linalg.inv(Q @ Q.T / n + np.diag(rng.uniform(0.05, 2, n)))
        acc = Minv @ x_feas
        if rng.random() < 0.5:
            lo, hi = acc - rng.uniform(0, 2, n), acc + rng.uniform(0, 2, n)
        else:
            lim = np.abs(acc) * rng.uniform(1.0, 3.0, n) + rng.uniform(0, 5, n)
            lo, hi = -lim, lim
        A = np.vstack([A, Minv, -Minv])
        b = np.concatenate([b, lo, -hi])
    return u_nom, A, b


def test_compiled_qp_matches_piqp_on_12000_filter_shaped_problems(compiled_kernels):
    kn = compiled_kernels
    rng = np.random.default_rng(0)
    ref = piqp_reference()
    span = 1.0 + TAU
    counts = {}
    worst = 0.0
    for it in range(12_000):
        u_nom, A, b = _filter_like_problem(rng, (1, 2, 10)[it % 3], it % 4 != 0)
        R = A.shape[0]
        u, resid = np.zeros(N), np.zeros(R)
        st = kn.qp_kernel(u_nom, np.ascontiguousarray(A), b, LB, UB, span, 1e-9, True, 4, u, resid,
                          np.zeros((R + 2 * N, N)), np.zeros(R + 2 * N), np.zeros(kn.qp_work_size(N, R)))
        counts[st] = counts.get(st, 0) + 1
        if st == kn.QP_DEFER:
            continue  # handed to SafetyQP (PIQP) by the caller
        u_ref, refine = ref(u_nom, A, b, LB, UB)
        assert u_ref is not None
        err = _rel_err(u, u_ref)
        if err > 1e-8:
            err = _rel_err(u, refine())
        assert err <= 1e-8, (it, st, err)
        worst = max(worst, err)
        if it % 20 == 0:
            assert_kkt(u, u_nom, A, b, LB, UB, tol=1e-8)
    # the exact paths settle (nearly) everything; PIQP is the exception
    assert counts.get(kn.QP_OPTIMAL, 0) > 5000 and counts.get(kn.QP_FAST, 0) > 500
    assert counts.get(kn.QP_DEFER, 0) <= 0.01 * 12_000


# The compiled path and the batched filter against the Python path on recorded scenario runs
# (conftest.SCENARIOS, each run once per session): the paper scenario through its QP-active
# window, the sound preset, the predictive ESO, the hold start, and with fast_path=False the
# hand-over of every active step from the compiled QP to SafetyQP.
def _covers(run, statuses):
    seen = set(run.status)
    assert statuses <= seen, seen


@pytest.mark.parametrize("name", ["paper", "estimate"])  # mass_matrix_at "measured" / "estimate"
def test_compiled_filter_equals_python_path_on_the_paper_scenario(scenario_run, name):
    py, k = scenario_run(name, False), scenario_run(name, True)
    assert k.kernels and len(py.status) == len(k.status) == SCENARIOS[name][3]
    assert py.status == k.status
    _covers(k, {"fast_path", "optimal", "unconstrained", "pass"})
    assert k.status[-1] == "unconstrained" and 9 not in k.codes  # past the window, no hand-over to SafetyQP
    np.testing.assert_allclose(k.u, py.u, rtol=0, atol=1e-8)


def test_compiled_sound_mode_equals_python_path_on_the_paper_scenario(scenario_run):
    # the sound preset (robust rows on the measured q, robust.py) on the compiled path
    py, k = scenario_run("sound", False), scenario_run("sound", True)
    assert k.kernels and len(py.status) == len(k.status) == SCENARIOS["sound"][3]
    _covers(k, {"pass", "fast_path", "unconstrained"})
    assert k.status[-1] == "unconstrained"
    assert (py.status, py.phase) == (k.status, k.phase)
    np.testing.assert_allclose(k.u, py.u, rtol=0, atol=1e-8)
    np.testing.assert_allclose(k.h, py.h, rtol=0, atol=1e-12)
    np.testing.assert_allclose(k.psi1, py.psi1, rtol=0, atol=1e-10)
    np.testing.assert_allclose(k.z, py.z, rtol=0, atol=1e-9)


def test_compiled_path_with_predictive_eso_equals_python_path(scenario_run):
    py, k = scenario_run("peso", False), scenario_run("peso", True)
    assert k.kernels and len(py.status) == len(k.status)
    np.testing.assert_allclose(k.u, py.u, rtol=0, atol=1e-8)
    np.testing.assert_allclose(k.z, py.z, rtol=0, atol=1e-9)


def test_compiled_path_with_the_hold_start_equals_python_path(scenario_run):
    # start="hold": the hold torque is computed in Python between the compiled call and the
    # observer period (FastStep._rare, then obs_step), which the default start never exercises
    py, k = scenario_run("hold", False), scenario_run("hold", True)
    assert k.kernels and len(py.status) == len(k.status)
    assert "hold" in k.status and "active" in k.phase
    assert (py.status, py.phase) == (k.status, k.phase)
    np.testing.assert_allclose(k.u, py.u, rtol=0, atol=1e-8)
    np.testing.assert_allclose(k.z, py.z, rtol=0, atol=1e-9)


def test_compiled_path_hands_uncertified_qps_to_safety_qp(scenario_run):
    # fast_path=False: the compiled QP certifies nothing beyond the box projection and hands
    # every active step to SafetyQP (code 9, FastStep._rare), then runs the observer period
    py, k = scenario_run("deferred", False), scenario_run("deferred", True)
    assert k.kernels and len(py.status) == len(k.status)
    n_active = sum(s in ("fast_path", "optimal") for s in k.status)
    assert n_active > 100 and k.codes.count(9) == n_active
    assert (py.status, py.phase) == (k.status, k.phase)
    np.testing.assert_allclose(k.u, py.u, rtol=0, atol=1e-8)
    np.testing.assert_allclose(k.z, py.z, rtol=0, atol=1e-9)


@pytest.mark.parametrize(("name", "lag", "n_steps", "statuses", "codes"), [
    # three environments in different phases at once: env 2 starts while env 0 is in its
    # unconstrained active phase, env 0's QP window meets env 1's start phase and hand-over
    pytest.param("paper", (0, 1500, 3000), 6100, {"fast_path", "optimal", "unconstrained", "pass"}, {0, 1, 2, 10},
                 id="paper"),
    pytest.param("sound", (0, 700), 5600, {"fast_path", "unconstrained", "pass"}, {0, 1, 10}, id="sound"),
    # the batched filter's hand-overs to Python: SafetyQP (9) and the hold torque (11)
    pytest.param("deferred", (0, 300, 600), 1500, {"pass", "optimal"}, {9, 10}, id="deferred"),
    # the hold torque of environment i with its own step count and ẑ3 (the disturbance ramp)
    pytest.param("hold", (0, 300), 1500, {"hold", "optimal"}, {11}, id="hold"),
])
def test_batched_filter_equals_single_filters(scenario_run, name, lag, n_steps, statuses, codes):
    # every environment starts from seed 0, so each one's single-filter run is the recorded
    # Python-path run, shifted by its lag
    ref = scenario_run(name, False)
    env_kw = SCENARIOS[name][0]
    n_envs = len(lag)
    bf = BatchedSafetyFilter(make_scenario_filter(name), n_envs)
    envs = [gym.make("esocbf_gym/PandaObstacle-v0", **env_kw).unwrapped for _ in range(n_envs)]
    pids = [PIDController.from_env(e) for e in envs]
    obs = np.zeros((n_envs, 7))
    for i in range(n_envs):
        obs[i], _ = envs[i].reset(seed=0)
        bf.reset_env(i, obs[i])
    got_u = np.full((n_envs, n_steps, 7), np.nan)
    got_s = [[None] * n_steps for _ in range(n_envs)]
    seen_codes = set()
    for step in range(n_steps):
        mask = np.array([step >= lg for lg in lag])
        u_nom = np.zeros((n_envs, 7))
        for i in np.flatnonzero(mask):
            u_nom[i], _ = pids[i].predict(obs[i])
        u = bf.filter(u_nom, mask).copy()
        seen_codes.update(bf.status[mask].tolist())
        for i in np.flatnonzero(mask):
            obs[i], *_ = envs[i].step(u[i])
        bf.advance(obs, mask)
        info = bf.info()
        for i in np.flatnonzero(mask):
            got_u[i, step - lag[i]] = u[i]
            got_s[i][step - lag[i]] = (info["qp_status"][i], info["phase"][i])
    for i, lg in enumerate(lag):
        T = n_steps - lg
        assert got_s[i][:T] == list(zip(ref.status[:T], ref.phase[:T])), i
        np.testing.assert_allclose(got_u[i, :T], ref.u[:T], rtol=0, atol=1e-8, err_msg=f"environment {i}")
    seen = set(ref.status[:n_steps])
    assert statuses <= seen, seen
    assert codes <= seen_codes, seen_codes


def test_kernels_flag():
    env = gym.make("esocbf_gym/PandaObstacle-v0")
    assert not ESOCBFSafetyFilter(env, kernels=False).kernels
    sound_yaml = Path(__file__).parent.parent / "configs" / "sound.yaml"
    assert ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"), config=str(sound_yaml)).kernels
    kw = {"mass_matrix_at": "estimate"}
    sound_est = ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"), config=str(sound_yaml), **kw)
    assert not sound_est.kernels and "Python path" in sound_est.kernels_unavailable
    with pytest.raises(ValueError, match="unavailable"):
        ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"), config=str(sound_yaml), kernels=True, **kw)
