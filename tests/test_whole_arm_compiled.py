"""The compiled whole-arm kernels against the Python reference: the points' kinematics on the serial
chain against `PinocchioPointSet`, and the certified pair rows (with their pruning) against
`pair_rows.certified_pair_rows` and `implied_rows`, on every obstacle kind."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("numba")

from esocbf_gym.filter import _certified_kernels as ck  # noqa: E402
from esocbf_gym.filter.compiled import chain_source  # noqa: E402
from esocbf_gym.models._chain_kernels import SerialChain  # noqa: E402
from esocbf_gym.models._point_kernels import point_buffers, point_terms_kernel  # noqa: E402
from esocbf_gym.safety._pair_row_kernels import certified_pair_rows_kernel  # noqa: E402
from esocbf_gym.safety.pair_rows import ObstacleSet, PairGeometry, certified_pair_rows, implied_rows  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_whole_arm_rows import _obstacles, arm  # noqa: E402, F401


def test_point_kernel_matches_pinocchio(arm):  # noqa: F811
    model, pts, _ = arm
    P = SerialChain(*chain_source(model)).params
    p, J, Jd, W = point_buffers(len(pts), model.n)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, v = rng.uniform(-2.5, 2.5, model.n), rng.normal(0, 1.5, model.n)
        point_terms_kernel(P, q, v, pts.joints, pts.joint_offsets, p, J, Jd, W)
        ref = pts.compute(q, v)
        np.testing.assert_allclose(p, ref.p, atol=1e-12)
        np.testing.assert_allclose(J, ref.J, atol=1e-12)
        np.testing.assert_allclose(Jd, ref.Jdot_v, atol=1e-11)


@pytest.mark.parametrize("prune", [False, True])
def test_certified_pair_kernel_matches_the_python_rows(arm, prune):  # noqa: F811
    model, pts, r = arm
    n = model.n
    P = SerialChain(*chain_source(model)).params
    from esocbf_gym.envs.obstacles import Obstacle

    geom = PairGeometry.from_rho(pts.chain_lipschitz())
    rng = np.random.default_rng(1)
    Sn = len(r)
    counts = []
    for trial in range(4):
        q_r = rng.uniform(-2.0, 2.0, n)
        v_r = rng.normal(0, 0.5, n)
        # and a sphere 5 mm from one of the arm's, so that some rows stay
        s0 = int(rng.integers(Sn))
        d = rng.normal(size=3)
        near = Obstacle(pts.positions(q_r)[s0] + (r[s0] + 0.045) * d / np.linalg.norm(d), 0.04)
        S = ObstacleSet(_obstacles() + [near])
        sph = np.repeat(np.arange(Sn), S.K)
        obi = np.tile(np.arange(S.K), Sn)
        N = sph.size
        t = float(rng.uniform(0.0, 3.0))
        par = S.at(t).copy()
        vecs = {"q_r": q_r, "v_r": v_r, "d_r": rng.normal(0, 1, n), "e_q": np.full(n, 1e-3), "e_v": rng.uniform(0, 0.1, n),
                "e_d": rng.uniform(0, 3, n), "jerk": rng.uniform(0, 50, n), "n_M": rng.uniform(0, 0.1, n),
                "lo": -rng.uniform(1, 10, n), "hi": rng.uniform(1, 10, n)}
        ev = np.zeros((len(ck.EV_FIELDS), n))
        for f, x in vecs.items():
            ev[ck.EV_FIELDS.index(f)] = x
        iv = np.array([ck.EV_FIELDS.index(f) for f in vecs], dtype=np.int64)
        a_bar = rng.uniform(5, 15, n)
        Minv = np.linalg.inv(model.compute(q_r, v_r).M)
        dt, k1, k2 = 1e-3, 20.0, 30.0
        p, J, Jd, W = point_buffers(Sn, n)
        A = np.zeros((2 * N, n))
        b = np.zeros(2 * N)
        diag = np.zeros((4, N))
        dropped = certified_pair_rows_kernel(P, pts.joints, pts.joint_offsets, p, J, Jd, W, Minv, ev, iv, a_bar,
                                             np.array([dt, k1, k2, 1.0 if prune else 0.0]), sph, obi, r, S.kind, par,
                                             np.ascontiguousarray(geom.rho), geom.L2, A, b, diag,
                                             np.zeros((Sn, 8 + 3 * n)), np.zeros((Sn, 3, n)), np.zeros(6))
        T = pts.compute(q_r, v_r)
        rows, w, _ = certified_pair_rows(T.p, T.J, T.J @ Minv, T.Jdot_v, v_r, vecs["d_r"], vecs["e_q"], vecs["e_v"],
                                         vecs["e_d"], sphere=sph, obstacle=obi, r_s=r, kind=S.kind, par=par, k1=k1,
                                         k2=k2, geom=geom, a_bar=a_bar, jerk=vecs["jerk"], n_M=vecs["n_M"], dt=dt)
        mask = implied_rows(w, rows.b, vecs["lo"], vecs["hi"], np.array([1.0, 1.0 + dt * (k1 + k2)])) if prune else \
            np.zeros(2 * N, dtype=bool)
        assert dropped == mask.sum()
        counts.append(dropped)
        A_ref, b_ref = rows.A.copy(), rows.b.copy()
        A_ref[mask], b_ref[mask] = 0.0, -1.0
        np.testing.assert_allclose(A, A_ref, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(b, b_ref, rtol=1e-10, atol=1e-10)
        for got, want in zip(diag, (rows.h_hat, rows.h_hat_dot, rows.psi1, rows.sample_margin)):
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    if prune:  # most rows dropped, the near sphere's kept
        assert all(N < c < 2 * N for c in counts)
