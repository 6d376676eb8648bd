"""Self-collision rows (safety.self_rows): the difference point's bounds, the paper rows against finite
differences of MuJoCo positions along a trajectory, the certified rows against sampled true states
and their inter-sample bound, the option reaching the filter from the env's safety_spec, and a PID
whose reference folds the hand into link1 held out by the filter (unfiltered: in contact)."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import esocbf_gym
from esocbf_gym.agents import PIDController
from esocbf_gym.envs.spec import MODEL_PATH, panda_collision_spheres
from esocbf_gym.models.points import PinocchioPointSet
from esocbf_gym.models.robot_model import PinocchioRobotModel
from esocbf_gym.safety.pair_rows import PairBarrier, PairGeometry
from esocbf_gym.safety.self_rows import difference_geometry

sys.path.insert(0, str(Path(__file__).resolve().parent))
from helpers import assert_a_copy_steps_as_the_original, true_period_states  # noqa: E402

# a straight reference from p(q0) to a goal next to link1: its joint-space IK path ends with the hand's
# spheres 3 cm inside link1's (h_self = -0.0066 m²); the only obstacle is far from the arm
FOLD = dict(safety_geometry="arm", self_collision=True, reference_goal=(0.06, 0.0, 0.30),
            reference_via=(0.06, 0.0, 0.30), obstacle_center=(0.6, -0.6, 1.2), obstacle_radius=0.05)
FOLD_SHORT = dict(FOLD, reference_start=1.0, reference_duration=2.5, episode_duration=4.0)


@pytest.fixture(scope="module")
def arm():
    sp = panda_collision_spheres()
    model = PinocchioRobotModel.from_mjcf(MODEL_PATH, "ee")
    pb = PairBarrier(model, sp, [((0.6, -0.6, 1.2), 0.05)], 10.0, 5.0, self_pairs=sp.self_pairs)
    mj = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    bids = np.array([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, b) for b in sp.bodies])
    q_fold = gym.make("esocbf_gym/PandaObstacle-v0", **FOLD).unwrapped.reference.q[-1].copy()
    return dict(sp=sp, model=model, pb=pb, mj=mj, data=mujoco.MjData(mj), bids=bids, q_fold=q_fold)


def _mj_centres(arm, q):
    """World centres (S, 3) of every sphere from MuJoCo's kinematics (independent of Pinocchio)."""
    d = arm["data"]
    d.qpos[:7] = q
    mujoco.mj_kinematics(arm["mj"], d)
    b = arm["bids"]
    return d.xpos[b] + np.einsum("sij,sj->si", d.xmat[b].reshape(-1, 3, 3), arm["sp"].centers)


def _mj_h(arm, q):
    """(P,) ‖p_a − p_b‖² − (r_a + r_b)² of the self pairs from MuJoCo's positions (the env's formula)."""
    X = _mj_centres(arm, q)
    pr, r = arm["sp"].self_pairs, arm["sp"].radii
    e = X[pr[:, 0]] - X[pr[:, 1]]
    return np.einsum("ij,ij->i", e, e) - (r[pr[:, 0]] + r[pr[:, 1]]) ** 2


def _near_contact(arm, rng):
    """Configurations around the end of FOLD's reference (the hand inside link1's spheres)."""
    return arm["q_fold"] + rng.normal(0.0, 0.08, 7)


def test_the_difference_points_bounds_hold_at_random_configurations(arm):
    """‖∂d/∂q_i‖ ≤ ρ_d,i and ‖∂²d/∂q_i∂q_j‖ ≤ ρ2_d,ij for d = p_a − p_b, from MuJoCo finite differences."""
    sp, pb = arm["sp"], arm["pb"]
    sr = pb.self_rows
    geom = sr.geom
    assert geom.rho.shape == (len(sp.self_pairs), 7)
    pr = sp.self_pairs
    rng = np.random.default_rng(0)
    eps = 1e-6

    def d_of(q):
        X = _mj_centres(arm, q)
        return X[pr[:, 0]] - X[pr[:, 1]]

    def jac(q):
        return np.stack([(d_of(q + eps * e) - d_of(q - eps * e)) / (2 * eps) for e in np.eye(7)], axis=2)

    worst1 = worst2 = 0.0
    for _ in range(8):
        q = rng.uniform(-2.5, 2.5, 7)
        Jd = jac(q)  # (P, 3, n)
        worst1 = max(worst1, float(np.max(np.linalg.norm(Jd, axis=1) / np.maximum(geom.rho, 1e-300))))
        assert np.all(np.linalg.norm(Jd, axis=1) <= geom.rho + 1e-7)
        for b in (0, 3, 5):
            e = np.zeros(7)
            e[b] = 1e-4
            d2 = (jac(q + e) - jac(q - e)) / 2e-4
            assert np.all(np.linalg.norm(d2, axis=1) <= geom.rho2[:, :, b] + 1e-5)
            worst2 = max(worst2, float(np.max(np.linalg.norm(d2, axis=1) / np.maximum(geom.rho2[:, :, b], 1e-300))))
    assert 0.3 < worst1 <= 1.0 and worst2 <= 1.0  # sound, and not vacuous
    # the bounds are the sums of the two spheres' (one of them static on link0: zero)
    g = PairGeometry.from_rho(PinocchioPointSet(arm["model"], sp.bodies, sp.centers).chain_lipschitz())
    ref = difference_geometry(g, pr[:, 0], pr[:, 1])
    np.testing.assert_allclose(geom.rho, ref.rho, atol=1e-12)
    np.testing.assert_allclose(geom.L2, ref.L2, atol=1e-12)


def test_paper_self_rows_against_finite_differences_along_a_trajectory(arm):
    """h, ḣ and ḧ of every self pair along q(s) = q + v s + ½ acc s² (acc = M⁻¹u + drift) against
    central differences of MuJoCo's positions; the torque row A = ∇hᵀJ_d M⁻¹ against the gradient."""
    pb = arm["pb"]
    N = pb.n_obstacle_pairs
    rng = np.random.default_rng(1)
    k1, k2 = 10.0, 5.0
    ds = 1e-4
    for _ in range(5):
        q = _near_contact(arm, rng)
        a = rng.normal(0.0, 0.5, 7)
        drift = rng.normal(0.0, 1.0, 7)
        u = rng.normal(0.0, 5.0, 7)
        Minv = arm["model"].compute(q, a).Minv.copy()
        acc = Minv @ u + drift
        rows, w = pb.paper_rows(q, a, drift, Minv, 0.0, 0.0, 0.0, 0.0)
        assert rows.A.shape[0] == N + pb.n_self_pairs == w.shape[0]
        A, b = rows.A[N:], rows.b[N:]
        h, hd = rows.h_hat[N:], rows.h_hat_dot[N:]
        np.testing.assert_allclose(A, w[N:] @ Minv, atol=1e-12)
        hs = [_mj_h(arm, q + a * s + 0.5 * acc * s * s) for s in (-ds, 0.0, ds)]
        np.testing.assert_allclose(h, hs[1], atol=1e-12)
        np.testing.assert_allclose(hd, (hs[2] - hs[0]) / (2 * ds), atol=1e-7)
        hdd = A @ u - b - (k1 + k2) * hd - k1 * k2 * h
        hdd_fd = (hs[2] - 2 * hs[1] + hs[0]) / ds**2
        np.testing.assert_allclose(hdd, hdd_fd, atol=2e-4 * max(1.0, float(np.max(np.abs(hdd_fd)))))
        # w = ∂h/∂q (the row before M⁻¹)
        grad = np.stack([(_mj_h(arm, q + 1e-6 * e) - _mj_h(arm, q - 1e-6 * e)) / 2e-6 for e in np.eye(7)], axis=1)
        np.testing.assert_allclose(w[N:], grad, atol=1e-7)
        # the obstacle pairs' rows are unchanged by the self rows that follow them
        alone = PairBarrier(arm["model"], arm["sp"], [((0.6, -0.6, 1.2), 0.05)], k1, k2)
        r0, _ = alone.paper_rows(q, a, drift, Minv, 0.0, 0.0, 0.0, 0.0)
        np.testing.assert_array_equal(rows.A[:N], r0.A)
        np.testing.assert_array_equal(rows.b[:N], r0.b)
    # the margin enters the summed radius once: ĥ = ‖d‖² − (r_a + r_b + m)²
    rows_m, _ = pb.paper_rows(q, a, drift, Minv, 0.01, 0.0, 0.0, 0.0)
    R = pb.self_rows.R
    np.testing.assert_allclose(rows_m.h_hat[N:], hs[1] + R**2 - (R + 0.01) ** 2, atol=1e-12)


def _cert_case(arm, rng):
    q_r = _near_contact(arm, rng)
    v_r = rng.normal(0.0, 0.4, 7)
    d_r = rng.normal(0.0, 0.5, 7)
    e_q, e_v, e_d = np.full(7, 2e-3), np.full(7, 0.02), np.full(7, 0.3)
    n_M = np.full(7, 0.05)
    u = rng.normal(0.0, 3.0, 7)
    Minv = arm["model"].compute(q_r, v_r).Minv.copy()
    a_nom = Minv @ u + d_r
    a_bar = np.abs(a_nom) + e_d + n_M + 0.5
    jerk = np.full(7, 5.0)
    dt = 1e-3
    rows, w, aux = arm["pb"].certified_rows(q_r, v_r, Minv, 0.0, d_r=d_r, e_q=e_q, e_v=e_v, e_d=e_d, a_bar=a_bar,
                                            jerk=jerk, n_M=n_M, dt=dt)
    return dict(q_r=q_r, v_r=v_r, d_r=d_r, e_q=e_q, e_v=e_v, e_d=e_d, n_M=n_M, u=u, a_nom=a_nom, a_bar=a_bar,
                jerk=jerk, dt=dt, rows=rows, w=w, aux=aux, Minv=Minv)


def _self_G(arm, q, v, acc):
    """G = ∇hᵀd̈ = 2dᵀ(J_d q̈ + J̇_d q̇) of every self pair (the part of ḧ the certified rows bound),
    from a Pinocchio point set of every sphere (the static ones included)."""
    sp = arm["sp"]
    pts = arm.setdefault("all_pts", PinocchioPointSet(arm["model"], sp.bodies, sp.centers))
    t = pts.compute(q, v)
    a, b = sp.self_pairs[:, 0], sp.self_pairs[:, 1]
    d = t.p[a] - t.p[b]
    dd = (t.J[a] - t.J[b]) @ acc + t.Jdot_v[a] - t.Jdot_v[b]
    return 2.0 * np.einsum("ij,ij->i", d, dd)


def test_certified_self_rows_bound_sampled_true_states(arm):
    """With the state anywhere in its error box: h ≥ h₋, ḣ ≥ ḣ₋, ḧ ≥ G ≥ G₋(u) for every self pair,
    h and its derivatives from MuJoCo positions; with zero errors h₋, ḣ₋ are the true h, ḣ."""
    pb = arm["pb"]
    N, P = pb.n_obstacle_pairs, pb.n_self_pairs
    rng = np.random.default_rng(2)
    ds = 1e-4
    checked = 0
    for _ in range(3):
        c = _cert_case(arm, rng)
        rows, aux = c["rows"], c["aux"]
        assert rows.A.shape[0] == 2 * (N + P)
        sl = slice(N, N + P)  # the self pairs' row-time rows; [2N + P, 2N + 2P) their end-of-period rows
        G_lo = rows.A[sl] @ c["u"] + aux["l2f"][sl]
        for _ in range(6):
            q = c["q_r"] + rng.uniform(-1, 1, 7) * c["e_q"]
            v = c["v_r"] + rng.uniform(-1, 1, 7) * c["e_v"]
            acc = c["a_nom"] + rng.uniform(-1, 1, 7) * (c["e_d"] + c["n_M"])
            hs = [_mj_h(arm, q + v * s + 0.5 * acc * s * s) for s in (-ds, 0.0, ds)]
            assert np.all(hs[1] >= rows.h_hat[sl] - 1e-12)
            assert np.all((hs[2] - hs[0]) / (2 * ds) >= rows.h_hat_dot[sl] - 1e-7)
            hdd = (hs[2] - 2 * hs[1] + hs[0]) / ds**2
            G = _self_G(arm, q, v, acc)
            assert np.all(hdd >= G - 1e-4 * np.maximum(1.0, np.abs(G)))  # the dropped 2‖ḋ‖² ≥ 0
            assert np.all(G >= G_lo - 1e-9)
            checked += P
        # the layout `drop_implied` assumes: [row time: N + P pairs; end of period: the same, scaled by
        # 1 + (k1 + k2) dt], each row wᵀM⁻¹u with the returned w
        c2 = 1.0 + c["dt"] * (pb.k1 + pb.k2)
        np.testing.assert_allclose(rows.A[:N + P], c["w"] @ c["Minv"], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(rows.A[N + P:], c2 * (c["w"] @ c["Minv"]), rtol=1e-12, atol=1e-14)
    assert checked == 3 * 6 * P
    # zero errors: the lower bounds are the true values
    q, v = _near_contact(arm, rng), rng.normal(0.0, 0.4, 7)
    Minv = arm["model"].compute(q, v).Minv.copy()
    z = np.zeros(7)
    rows, _, _ = pb.certified_rows(q, v, Minv, 0.0, d_r=z, e_q=z, e_v=z, e_d=z, a_bar=np.ones(7), jerk=np.ones(7),
                                   n_M=z, dt=1e-3)
    hs = [_mj_h(arm, q + v * s) for s in (-ds, 0.0, ds)]
    np.testing.assert_allclose(rows.h_hat[N:], hs[1], atol=1e-12)
    np.testing.assert_allclose(rows.h_hat_dot[N:], (hs[2] - hs[0]) / (2 * ds), atol=1e-7)


def test_certified_self_rows_inter_sample_bound_against_finite_differences(arm):
    """|dG/dt| ≤ H3 of every self pair along true trajectories over the period (|q⃛| ≤ jerk)."""
    pb = arm["pb"]
    N, P = pb.n_obstacle_pairs, pb.n_self_pairs
    rng = np.random.default_rng(3)
    for _ in range(2):
        c = _cert_case(arm, rng)
        H3, dt = c["aux"]["H3"][N:], c["dt"]
        assert H3.shape == (P,)
        for _ in range(3):
            state = true_period_states(c, rng)
            for s in (0.0, 0.5 * dt, dt):
                dG = (_self_G(arm, *state(s + 1e-5)) - _self_G(arm, *state(s - 1e-5))) / 2e-5
                assert np.all(np.abs(dG) <= H3 * (1 + 1e-6) + 1e-6)


def test_the_option_reaches_the_filter_from_the_spec():
    env = gym.make("esocbf_gym/PandaObstacle-v0", **FOLD)
    spec = env.unwrapped.safety_spec
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the Python-path notice
        f = esocbf_gym.ESOCBFSafetyFilter(env)
    pb = f.core.pair_barrier
    assert pb.n_self_pairs == len(spec.self_collision_pairs) == 70
    assert pb.self_rows.links[0] == (spec.collision_spheres.links[spec.self_collision_pairs[0, 0]],
                                     spec.collision_spheres.links[spec.self_collision_pairs[0, 1]])
    # the certified mode covers them on the Python path, and says why
    assert not f.kernels and "self-collision" in f.kernels_unavailable
    with pytest.raises(ValueError, match="self-collision"):
        esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **FOLD), kernels=True)
    # opting out: the obstacle pairs only, compiled
    off = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **FOLD), self_collision=False)
    assert off.core.pair_barrier.n_self_pairs == 0 and off.kernels
    # an env without self pairs, or the end-effector point only: self_collision=True is refused
    with pytest.raises(ValueError, match="self_collision"):
        esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", safety_geometry="arm"),
                                      self_collision=True)
    with pytest.raises(ValueError, match="self_collision"):
        esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **FOLD), safety_geometry="ee",
                                      self_collision=True)
    with pytest.raises(ValueError, match="self_collision"):
        esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **FOLD), self_collision="yes")
    # the paper mode has rows for them too (Python path, as for every pair)
    paper = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **FOLD), margin="paper",
                                          start="pass", k1=20.0, k2=20.0)
    assert paper.core.pair_barrier.n_self_pairs == 70 and paper.core.qp.priority_rows == pb.n_pairs


def test_the_core_refuses_self_pairs_without_spheres():
    from esocbf_gym.filter.core import SafetyFilterCore

    model = PinocchioRobotModel.from_mjcf(MODEL_PATH, "ee")
    with pytest.raises(ValueError, match="self_collision_pairs"):
        SafetyFilterCore(model, [((0.5, 0.0, 0.5), 0.05)], torque_limits=np.full(7, 50.0), dt=1e-3,
                         self_collision_pairs=[[0, 20]])
    with pytest.raises(ValueError, match="self_collision_pairs"):
        SafetyFilterCore(model, [((0.5, 0.0, 0.5), 0.05)], torque_limits=np.full(7, 50.0), dt=1e-3,
                         collision_spheres=panda_collision_spheres(), self_collision_pairs=[[0, 1, 2]])


def _fold_episode(env):
    pid = PIDController.from_env(env)
    obs, info = env.reset(seed=0)
    hs, statuses = [info["h_self"]], []
    while True:
        a, _ = pid.predict(obs)
        obs, _, term, trunc, info = env.step(a)
        hs.append(info["h_self"])
        if "safety_filter" in info:
            statuses.append(info["safety_filter"]["qp_status"])
        if term or trunc:
            break
    assert not term, info["reflex"]  # ran to its end, no reflex stop
    return np.array(hs), statuses


def test_the_certified_filter_keeps_the_hand_off_link1_where_the_pid_folds_it_in():
    """Unfiltered, the PID tracks the folding reference into contact (1084 steps with h_self < 0,
    min −0.0066 m²); the certified filter (defaults) keeps every self pair apart (min h_self 0.00066 m²
    when measured)."""
    hs_raw, _ = _fold_episode(gym.make("esocbf_gym/PandaObstacle-v0", **FOLD_SHORT))
    assert hs_raw.min() < -0.005 and np.sum(hs_raw < 0) > 500
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **FOLD_SHORT))
    hs, statuses = _fold_episode(env)
    assert hs.min() >= 0.0
    assert sum(s in ("fast_path", "optimal") for s in statuses) > 500  # the rows acted
    assert env.core.pair_barrier.n_self_pairs == 70


def test_the_paper_mode_filter_keeps_the_hand_off_link1():
    """The paper mode (k1 = k2 = 20 with the paper's observer bandwidth) on the default timing. With
    the paper's own k1 = 10, k2 = 5 the hand touches link1 (min h_self = −0.00023 m², ≈ 1 mm deep,
    where the estimate lags the arm by 0.05 rad): the paper mode's rows act on the estimate and
    guarantee nothing about the true arm (docs/whole_arm.md)."""
    env = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **FOLD), margin="paper",
                                        start="pass", omega=(20, 10, 20, 10, 5, 5, 5), k1=20.0, k2=20.0)
    hs, statuses = _fold_episode(env)
    assert hs.min() >= 0.0
    assert sum(s in ("fast_path", "optimal") for s in statuses) > 500


def test_a_copy_of_a_self_collision_filter_steps_as_the_original():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0", **FOLD_SHORT))
    twin = assert_a_copy_steps_as_the_original(env, warm=300, compare=50)
    assert twin.pair_barrier.n_self_pairs == 70
