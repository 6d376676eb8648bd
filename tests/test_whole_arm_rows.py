"""Whole-arm rows (safety.pair_rows): the obstacles' barriers against the env's, the chain bounds
of every sphere centre, the paper-mode rows against finite differences along a trajectory (the
moving sphere's time terms included), the certified rows against sampled true states and the
inter-sample bound against finite differences, and the pruning's soundness."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from esocbf_gym.envs.obstacles import Box, MinJerkPath, MovingSphere, Obstacle, Plane, SinusoidPath
from esocbf_gym.envs.spec import MODEL_PATH, PANDA_Q0, panda_collision_spheres
from esocbf_gym.models.points import PinocchioPointSet
from esocbf_gym.models.robot_model import PinocchioRobotModel
from esocbf_gym.safety.barriers import sphere_hocbf_rows
from esocbf_gym.safety.pair_rows import (
    ObstacleSet,
    PairGeometry,
    certified_pair_rows,
    implied_rows,
    pair_terms,
    paper_pair_rows,
    path_jerk_bound,
)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from helpers import true_period_states  # noqa: E402

ROT = Rotation.from_euler("xyz", [0.3, -0.5, 0.9]).as_matrix()


def _obstacles():
    return [
        Obstacle([0.5, 0.1, 0.45], 0.05),
        MovingSphere(MinJerkPath.crossing([0.35, -0.4, 0.55], [0.35, 0.4, 0.55], 0.0, 0.3), 0.05),
        MovingSphere(SinusoidPath([0.4, 0.0, 0.5], [0.1, 0.05, 0.02], 0.7, 0.2), 0.04),
        Plane([0.1, 0.0, 1.0], 0.05),
        Box([0.55, 0.15, 0.35], [0.1, 0.05, 0.02], ROT, 0.01),
    ]


@pytest.fixture(scope="module")
def arm():
    model = PinocchioRobotModel.from_mjcf(MODEL_PATH, "ee")
    spheres = panda_collision_spheres()
    idx = spheres.moving
    pts = PinocchioPointSet(model, [spheres.bodies[i] for i in idx], spheres.centers[idx])
    return model, pts, spheres.radii[idx]


def test_pair_terms_are_the_env_obstacles_barriers():
    obs = _obstacles()
    S = ObstacleSet(obs)
    rng = np.random.default_rng(0)
    for t in (0.0, 1.3, 2.9):
        par = S.at(t)
        for i, o in enumerate(obs):
            for _ in range(30):
                p = rng.normal([0.5, 0.0, 0.4], 0.2)
                T = pair_terms(S.kind, par, p[None], np.array([0.03]), np.array([i]))
                ref = o.terms(p, 0.03, t)
                for got, want in [(T.h[0], ref.h), (T.grad[0], ref.grad), (T.hess[0], ref.hess), (T.h_t[0], ref.h_t),
                                  (T.grad_t[0], ref.grad_t), (T.h_tt[0], ref.h_tt)]:
                    np.testing.assert_allclose(got, want, atol=1e-12)


def test_pair_terms_against_finite_differences():
    obs = _obstacles()
    S = ObstacleSet(obs)
    rng = np.random.default_rng(1)
    eps = 1e-6
    for i in range(len(obs)):
        for _ in range(10):
            p = rng.normal([0.5, 0.0, 0.4], 0.2)
            t = float(rng.uniform(0.0, 3.0))

            def f(p, t):
                return pair_terms(S.kind, S.at(t), p[None], np.array([0.02]), np.array([i]))

            T = f(p, t)
            g = np.array([(f(p + eps * e, t).h[0] - f(p - eps * e, t).h[0]) / (2 * eps) for e in np.eye(3)])
            H = np.array([(f(p + eps * e, t).grad[0] - f(p - eps * e, t).grad[0]) / (2 * eps) for e in np.eye(3)])
            ht = (f(p, t + eps).h[0] - f(p, t - eps).h[0]) / (2 * eps)
            gt = (f(p, t + eps).grad[0] - f(p, t - eps).grad[0]) / (2 * eps)
            htt = (f(p, t + 1e-4).h[0] - 2 * T.h[0] + f(p, t - 1e-4).h[0]) / 1e-8
            T = f(p, t)
            np.testing.assert_allclose(T.grad[0], g, atol=1e-7)
            np.testing.assert_allclose(T.hess[0], H.T, atol=1e-5)
            np.testing.assert_allclose(T.h_t[0], ht, atol=1e-7)
            np.testing.assert_allclose(T.grad_t[0], gt, atol=1e-6)
            np.testing.assert_allclose(T.h_tt[0], htt, atol=1e-4)


def test_path_jerk_bounds_are_sound():
    for path in (MinJerkPath.crossing([0, 0, 0], [0.8, 0, 0], 0.5, 0.3), SinusoidPath([0, 0, 0], [0.1, 0.05, 0], 0.7)):
        jb = path_jerk_bound(path)
        ts = np.linspace(0.0, 4.0, 4001)
        dt = 1e-4
        j = [np.linalg.norm((path.state(t + dt)[2] - path.state(t - dt)[2]) / (2 * dt)) for t in ts]
        assert max(j) <= jb * (1 + 1e-6)
        assert max(j) >= 0.95 * jb  # and tight


def test_chain_lipschitz_bounds_every_sphere_centres_derivatives(arm):
    model, pts, _ = arm
    rho = pts.chain_lipschitz()
    geom = PairGeometry.from_rho(rho)
    rng = np.random.default_rng(2)
    n = model.n
    eps = 1e-6
    for _ in range(20):
        q = rng.uniform(-2.5, 2.5, n)
        J = pts.jacobians(q)
        assert np.all(np.linalg.norm(J, axis=1) <= rho + 1e-12)
        # ‖∂²p/∂q_a∂q_b‖ ≤ ρ_max(a,b): finite differences of the Jacobian
        for b in range(n):
            e = np.zeros(n)
            e[b] = eps
            d2 = (pts.jacobians(q + e) - pts.jacobians(q - e)) / (2 * eps)  # (S, 3, n): ∂²p/∂q_a∂q_b over a
            assert np.all(np.linalg.norm(d2, axis=1) <= geom.rho2[:, :, b] + 1e-6)
    # a sphere on link k is not moved by the joints after it
    # ρ vanishes exactly on the joints after the sphere's link (which never move it), positive before
    last = np.array([np.flatnonzero(r > 0).max() for r in rho])
    for s, r in enumerate(rho):
        assert np.all(r[: last[s] + 1] > 0) and np.all(r[last[s] + 1:] == 0)
    assert last.min() == 0 and last.max() == n - 1


def _trajectory_h(pts, S, sphere, obstacle, r_s, q, v, acc, t0, s):
    qt = q + v * s + 0.5 * acc * s * s
    p = pts.positions(qt)[sphere]
    return pair_terms(S.kind, S.at(t0 + s), p[None], np.array([r_s]), np.array([obstacle])).h[0]


def test_paper_pair_rows_against_finite_differences_along_a_trajectory(arm):
    model, pts, r_all = arm
    obs = _obstacles()
    S = ObstacleSet(obs)
    rng = np.random.default_rng(3)
    n = model.n
    k1, k2 = 10.0, 5.0
    for trial in range(6):
        q = PANDA_Q0 + rng.normal(0.0, 0.3, n)
        a = rng.normal(0.0, 0.5, n)
        drift = rng.normal(0.0, 1.0, n)
        u = rng.normal(0.0, 5.0, n)
        t0 = float(rng.uniform(0.5, 3.0))
        terms = model.compute(q, a)
        acc = terms.Minv @ u + drift
        P = pts.compute(q, a).copy()
        sph = np.repeat(np.arange(len(r_all)), S.K)
        obi = np.tile(np.arange(S.K), len(r_all))
        rows, w = paper_pair_rows(P.p, P.J, P.J @ terms.Minv, P.Jdot_v, a, drift, sph, obi, r_all, S.kind,
                                  S.at(t0), 0.0, 0.0, 0.0, k1, k2)
        np.testing.assert_allclose(rows.A, w @ terms.Minv, atol=1e-12)
        ds = 1e-4
        for i in rng.choice(sph.size, 20, replace=False):
            hs = [_trajectory_h(pts, S, sph[i], obi[i], r_all[sph[i]], q, a, acc, t0, s) for s in (-ds, 0.0, ds)]
            hd_fd = (hs[2] - hs[0]) / (2 * ds)
            hdd_fd = (hs[2] - 2 * hs[1] + hs[0]) / ds**2
            assert rows.h_hat[i] == pytest.approx(hs[1], abs=1e-12)
            assert rows.h_hat_dot[i] == pytest.approx(hd_fd, abs=1e-6)
            hdd = rows.A[i] @ u - rows.b[i] - (k1 + k2) * rows.h_hat_dot[i] - k1 * k2 * rows.h_hat[i]
            assert hdd == pytest.approx(hdd_fd, abs=2e-4 * max(1.0, abs(hdd_fd)))


def test_paper_pair_rows_reduce_to_the_point_rows(arm):
    model, _, _ = arm
    pts = PinocchioPointSet(model, ["ee"], np.zeros((1, 3)))
    rng = np.random.default_rng(4)
    q = PANDA_Q0 + rng.normal(0, 0.2, 7)
    a, drift = rng.normal(0, 0.4, 7), rng.normal(0, 1, 7)
    terms = model.compute(q, a)
    centers, radii = np.array([[0.4, 0.1, 0.5], [0.5, -0.2, 0.3]]), np.array([0.05, 0.03])
    S = ObstacleSet(list(zip(centers, radii)))
    P = pts.compute(q, a)
    rows, _ = paper_pair_rows(P.p, P.J, P.J @ terms.Minv, P.Jdot_v, a, drift, np.zeros(2, int), np.arange(2),
                              np.zeros(1), S.kind, S.par, 0.01, -0.02, 0.03, 10.0, 5.0)
    ref = sphere_hocbf_rows(terms.p, terms.J, terms.JMinv, terms.Jdot_v, a, drift, centers, radii, 0.01, -0.02, 0.03,
                            10.0, 5.0)
    np.testing.assert_allclose(rows.A, ref.A, atol=1e-10)
    np.testing.assert_allclose(rows.b, ref.b, atol=1e-8)
    np.testing.assert_allclose(rows.h_hat, ref.h_hat, atol=1e-12)


def _cert_case(model, pts, r_all, S, rng, t0):
    n = model.n
    q_r = PANDA_Q0 + rng.normal(0.0, 0.3, n)
    v_r = rng.normal(0.0, 0.4, n)
    d_r = rng.normal(0.0, 0.5, n)
    e_q, e_v, e_d = np.full(n, 2e-3), np.full(n, 0.02), np.full(n, 0.3)
    n_M = np.full(n, 0.05)
    u = rng.normal(0.0, 3.0, n)
    terms = model.compute(q_r, v_r)
    a_nom = terms.Minv @ u + d_r
    a_bar = np.abs(a_nom) + e_d + n_M + 0.5
    jerk = np.full(n, 5.0)
    dt = 1e-3
    P = pts.compute(q_r, v_r).copy()
    geom = PairGeometry.from_rho(pts.chain_lipschitz())
    sph = np.repeat(np.arange(len(r_all)), S.K)
    obi = np.tile(np.arange(S.K), len(r_all))
    rows, w, aux = certified_pair_rows(P.p, P.J, P.J @ terms.Minv, P.Jdot_v, v_r, d_r, e_q, e_v, e_d, sphere=sph,
                                       obstacle=obi, r_s=r_all, kind=S.kind, par=S.at(t0).copy(), k1=60.0, k2=60.0,
                                       geom=geom, a_bar=a_bar, jerk=jerk, n_M=n_M, dt=dt)
    return dict(q_r=q_r, v_r=v_r, d_r=d_r, e_q=e_q, e_v=e_v, e_d=e_d, n_M=n_M, u=u, a_nom=a_nom, a_bar=a_bar,
                jerk=jerk, dt=dt, rows=rows, w=w, aux=aux, sph=sph, obi=obi, Minv=terms.Minv)


def _true_G(pts, S, sph, obi, r_s, q, v, acc, t):
    """G = ∇φᵀp̈ − 2eᵀc̈ (the part of ḧ the rows bound; sphere: e = p − c) of the true state."""
    P = pts.compute(q, v)
    pdd = P.J[sph] @ acc + P.Jdot_v[sph]
    T = pair_terms(S.kind, S.at(t), P.p[sph][None], np.array([r_s]), np.array([obi]))
    return float(T.grad[0] @ pdd - T.grad[0] @ T.cdd[0])


def test_certified_pair_rows_bound_sampled_true_states(arm):
    model, pts, r_all = arm
    S = ObstacleSet(_obstacles())
    rng = np.random.default_rng(5)
    checked = 0
    for trial in range(3):
        t0 = float(rng.uniform(0.5, 3.0))
        c = _cert_case(model, pts, r_all, S, rng, t0)
        rows, aux = c["rows"], c["aux"]
        N = c["sph"].size
        G_lo = rows.A[:N] @ c["u"] + aux["l2f"]
        for _ in range(6):
            q = c["q_r"] + rng.uniform(-1, 1, 7) * c["e_q"]
            v = c["v_r"] + rng.uniform(-1, 1, 7) * c["e_v"]
            acc = c["a_nom"] + rng.uniform(-1, 1, 7) * (c["e_d"] + c["n_M"])
            ds = 1e-4
            for i in rng.choice(N, 25, replace=False):
                s_i, o_i, r = c["sph"][i], c["obi"][i], r_all[c["sph"][i]]
                hs = [_trajectory_h(pts, S, s_i, o_i, r, q, v, acc, t0, s) for s in (-ds, 0.0, ds)]
                assert hs[1] >= rows.h_hat[i] - 1e-12
                assert (hs[2] - hs[0]) / (2 * ds) >= rows.h_hat_dot[i] - 1e-7
                hdd = (hs[2] - 2 * hs[1] + hs[0]) / ds**2
                G = _true_G(pts, S, s_i, o_i, r, q, v, acc, t0)
                assert hdd >= G - 1e-4 * max(1.0, abs(G))  # the dropped curvature is ≥ 0
                assert G >= G_lo[i] - 1e-9
                checked += 1
    assert checked == 3 * 6 * 25


def test_certified_inter_sample_bound_against_finite_differences(arm):
    """|dG/dt| ≤ H3 along true trajectories over the period (held torque: |q⃛| ≤ jerk, |q̈| ≤ ā)."""
    model, pts, r_all = arm
    S = ObstacleSet(_obstacles())
    rng = np.random.default_rng(6)
    for trial in range(3):
        t0 = float(rng.uniform(0.5, 3.0))
        c = _cert_case(model, pts, r_all, S, rng, t0)
        N, dt, H3 = c["sph"].size, c["dt"], c["aux"]["H3"]
        for _ in range(3):
            state = true_period_states(c, rng)
            for i in rng.choice(N, 15, replace=False):
                for s in (0.0, 0.5 * dt, dt):
                    ds = 1e-5
                    Gp = _true_G(pts, S, c["sph"][i], c["obi"][i], r_all[c["sph"][i]], *state(s + ds), t0 + s + ds)
                    Gm = _true_G(pts, S, c["sph"][i], c["obi"][i], r_all[c["sph"][i]], *state(s - ds), t0 + s - ds)
                    assert abs(Gp - Gm) / (2 * ds) <= H3[i] * (1 + 1e-6) + 1e-6


def test_implied_rows_are_exactly_the_rows_the_box_implies():
    rng = np.random.default_rng(7)
    for _ in range(50):
        w = rng.normal(0, 1, (12, 7))
        b = rng.normal(0, 3, 24)
        lo, hi = -rng.uniform(0.5, 2, 7), rng.uniform(0.5, 2, 7)
        mask = implied_rows(w, b, lo, hi, np.array([1.0, 1.1]))
        corners = lo + (hi - lo) * rng.integers(0, 2, (4000, 7))
        ys = np.vstack([corners, lo + (hi - lo) * rng.uniform(0, 1, (2000, 7))])
        W = np.vstack([w, 1.1 * w])
        slack = ys @ W.T - b  # (Y, 24)
        assert np.all(slack[:, mask] >= 0)  # an implied row holds everywhere in the box
        # a row that is not implied fails at the box's worst corner
        worst = np.where(W > 0, lo, hi)
        assert np.all(np.einsum("rj,rj->r", W, worst)[~mask] < b[~mask] + 1e-9 * (1 + np.abs(b[~mask])))
