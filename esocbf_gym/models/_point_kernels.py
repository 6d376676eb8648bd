r"""Kinematics of body-fixed points on the compiled serial chain (numba): `models.points` for the
kernels. For S points, each fixed in the frame of a revolute joint j_s at the offset r_s (the
`PinocchioPointSet.joints` / `joint_offsets`), at (q, v):

    p_s = o_j + R_j r_s,   J_s[:, a] = z_a × (p_s − o_a) (a ≤ j_s, else 0),
    J̇_s v = Σ_{a ≤ j_s} v_a [(ω_{a−1} × z_a) × (p_s − o_a) + z_a × (ṗ_s − ȯ_a)],

with the world joint frames (R, o, axis z) of the chain's forward kinematics
(`_chain_kernels._fk`), ω_{a−1} = Σ_{b<a} v_b z_b and ȯ_a = Σ_{b<a} v_b z_b × (o_a − o_b).
tests/test_whole_arm_compiled.py checks it against `PinocchioPointSet`. Importing needs numba.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from esocbf_gym._numba import _JIT
from esocbf_gym.models._chain_kernels import _fk, _unpack


def point_work_size(n: int) -> int:
    """Floats of scratch `point_terms_kernel` needs for an n-joint chain."""
    return 18 * n + 6 * n + 64


@nb.njit(**_JIT)
def point_terms_kernel(P, q, v, joints, offs, p, J, Jdv, W):
    """p (S, 3), J (S, 3, n), J̇v (S, 3) of the points (module docstring) into the given arrays.
    joints (S,): 1-based joint index (0: fixed in the base); offs (S, 3) m; W: point_work_size(n)."""
    n, fj, rot, trans, axes, mass, lever, inertia, arm, g, ftr = _unpack(P)
    R = W[0:9 * n].reshape((n, 3, 3))
    org = W[9 * n:12 * n].reshape((n, 3))
    zax = W[12 * n:15 * n].reshape((n, 3))
    com = W[15 * n:18 * n].reshape((n, 3))
    om = W[18 * n:21 * n].reshape((n, 3))  # ω_{a−1}: angular velocity before joint a
    od = W[21 * n:24 * n].reshape((n, 3))  # ȯ_a
    S = W[24 * n:]
    _fk(n, rot, trans, axes, lever, q, R, org, zax, com, S)
    w0 = 0.0
    w1 = 0.0
    w2 = 0.0
    for a in range(n):
        om[a, 0] = w0
        om[a, 1] = w1
        om[a, 2] = w2
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for b in range(a):
            d0 = org[a, 0] - org[b, 0]
            d1 = org[a, 1] - org[b, 1]
            d2 = org[a, 2] - org[b, 2]
            s0 += v[b] * (zax[b, 1] * d2 - zax[b, 2] * d1)
            s1 += v[b] * (zax[b, 2] * d0 - zax[b, 0] * d2)
            s2 += v[b] * (zax[b, 0] * d1 - zax[b, 1] * d0)
        od[a, 0] = s0
        od[a, 1] = s1
        od[a, 2] = s2
        w0 += v[a] * zax[a, 0]
        w1 += v[a] * zax[a, 1]
        w2 += v[a] * zax[a, 2]
    Sn = joints.shape[0]
    for s in range(Sn):
        j = joints[s] - 1
        for c in range(n):
            J[s, 0, c] = 0.0
            J[s, 1, c] = 0.0
            J[s, 2, c] = 0.0
        if j < 0:
            p[s, 0] = offs[s, 0]
            p[s, 1] = offs[s, 1]
            p[s, 2] = offs[s, 2]
            Jdv[s, 0] = 0.0
            Jdv[s, 1] = 0.0
            Jdv[s, 2] = 0.0
            continue
        for r in range(3):
            p[s, r] = org[j, r] + R[j, r, 0] * offs[s, 0] + R[j, r, 1] * offs[s, 1] + R[j, r, 2] * offs[s, 2]
        pd0 = 0.0
        pd1 = 0.0
        pd2 = 0.0
        for a in range(j + 1):
            d0 = p[s, 0] - org[a, 0]
            d1 = p[s, 1] - org[a, 1]
            d2 = p[s, 2] - org[a, 2]
            J[s, 0, a] = zax[a, 1] * d2 - zax[a, 2] * d1
            J[s, 1, a] = zax[a, 2] * d0 - zax[a, 0] * d2
            J[s, 2, a] = zax[a, 0] * d1 - zax[a, 1] * d0
            pd0 += v[a] * J[s, 0, a]
            pd1 += v[a] * J[s, 1, a]
            pd2 += v[a] * J[s, 2, a]
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for a in range(j + 1):
            z0, z1, z2 = zax[a, 0], zax[a, 1], zax[a, 2]
            # ż = ω_{a−1} × z
            c0 = om[a, 1] * z2 - om[a, 2] * z1
            c1 = om[a, 2] * z0 - om[a, 0] * z2
            c2 = om[a, 0] * z1 - om[a, 1] * z0
            d0 = p[s, 0] - org[a, 0]
            d1 = p[s, 1] - org[a, 1]
            d2 = p[s, 2] - org[a, 2]
            e0 = pd0 - od[a, 0]
            e1 = pd1 - od[a, 1]
            e2 = pd2 - od[a, 2]
            a0 += v[a] * ((c1 * d2 - c2 * d1) + (z1 * e2 - z2 * e1))
            a1 += v[a] * ((c2 * d0 - c0 * d2) + (z2 * e0 - z0 * e2))
            a2 += v[a] * ((c0 * d1 - c1 * d0) + (z0 * e1 - z1 * e0))
        Jdv[s, 0] = a0
        Jdv[s, 1] = a1
        Jdv[s, 2] = a2


def point_buffers(S: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Output buffers p (S, 3), J (S, 3, n), J̇v (S, 3) and the scratch of `point_terms_kernel`."""
    return np.zeros((S, 3)), np.zeros((S, 3, n)), np.zeros((S, 3)), np.zeros(point_work_size(n))
