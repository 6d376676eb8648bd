r"""Barrier rows for self-collision pairs: two spheres of the same arm, both moved by q.

A self pair (a, b) of collision spheres (`models.collision.self_collision_pairs`: the hand and
link7 against link0-link3 on the Panda) has the barrier

    h(q) = ‖d(q)‖² − (r_a + r_b)²,   d(q) = p_a(q) − p_b(q)   (m²)

so it is the sphere barrier of `safety.pair_rows` (kind 0, code SPHERE) for the *difference
point* d(q) against a static sphere of radius r_a + r_b centred at the origin. The difference
point has the kinematic terms

    ḋ = (J_a − J_b) q̇,   d̈ = (J_a − J_b) q̈ + (J̇_a q̇ − J̇_b q̇),

i.e. J_d = J_a − J_b and J̇_d v = J̇_a v − J̇_b v (`difference_terms`), and every row of
`pair_rows` applies to it unchanged:

* **paper** (`paper_pair_rows`, eq. 21 on the estimate as eq. 28): ĥ = ‖d(ẑ1)‖² − (r_a + r_b + m)²,
  ĥ̇ = 2dᵀJ_d a − 2(r_a + r_b + m)ṁ, ĥ̈ = 2‖J_d a‖² + 2dᵀ(J̇_d a + J_d drift) − (margin terms) + 2dᵀJ_d M⁻¹u:
  ψ1 = ĥ̇ + k1ĥ, ψ2 = ĥ̈ + k2ψ1 ≥ 0 is the row. The paper's margin m(t) (a joint-space bound,
  eq. 20) enters the summed radius once, as for an obstacle pair.
* **certified** (`certified_pair_rows`): the true continuous-time h over the period. Its
  construction uses, per protected point, only p, J, J M⁻¹, J̇v at the row configuration and
  configuration-independent bounds on the point's first three derivatives in q (ρ, ρ2, ρ3,
  L2 = ‖ρ2‖_F; `robust.ChainGeometry`), plus the convexity of φ in the point (here φ(d) = ‖d‖² −
  R², Hessian 2I, gradient Lipschitz constant 2, no time terms). By the triangle inequality the
  difference point's derivatives are bounded entry by entry by the sums of its two spheres':
  ‖∂d/∂q_i‖ ≤ ρ_a,i + ρ_b,i, ‖∂²d/∂q_i∂q_j‖ ≤ ρ2_a,ij + ρ2_b,ij, the same for ρ3, and
  L2_d = ‖ρ2_a + ρ2_b‖_F (`difference_geometry`). With these bounds every step of
  docs/certified.md's argument holds for d as for a sphere centre, so the two rows per pair
  (row time and end of the period) keep ψ2 ≥ 0 on the whole period. A sphere on a body no
  modelled joint moves (the Panda's link0) has p fixed, J = 0, J̇v = 0 and ρ = 0.

The sums are conservative where both spheres ride on the same part of the chain (a joint below
both links moves d by ω × d only), which costs margin near contact, not soundness.

`SelfCollisionRows` resolves everything once at construction (endpoint indices into the
arrays `PairBarrier` already computes for the moving spheres, the static endpoints' fixed
world positions, the stacked bounds); per step it only indexes and subtracts.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from esocbf_gym.safety.pair_rows import N_PAR, SPHERE, PairGeometry, certified_pair_rows, paper_pair_rows
from esocbf_gym.safety.robust import CertifiedRows, RobustRows

__all__ = ["difference_terms", "difference_geometry", "SelfCollisionRows"]


def difference_terms(p: np.ndarray, J: np.ndarray, Jdot_v: np.ndarray, ia: np.ndarray, ib: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """d = p_a − p_b (P, 3) m, J_d = J_a − J_b (P, 3, n) m/rad and J̇_d v = J̇_a v − J̇_b v (P, 3) m/s²
    of P pairs (ia[k], ib[k]) of the points p (S, 3), J (S, 3, n), Jdot_v (S, 3)."""
    return p[ia] - p[ib], J[ia] - J[ib], Jdot_v[ia] - Jdot_v[ib]


def difference_geometry(geom: PairGeometry, ia: np.ndarray, ib: np.ndarray) -> PairGeometry:
    """Bounds on the derivatives of d = p_a − p_b from the two points' bounds (module docstring):
    ρ, ρ2, ρ3 summed per pair, L2 the Frobenius norm of the summed ρ2."""
    rho2 = geom.rho2[ia] + geom.rho2[ib]
    return PairGeometry(geom.rho[ia] + geom.rho[ib], rho2, geom.rho3[ia] + geom.rho3[ib],
                        np.sqrt(np.einsum("pab,pab->p", rho2, rho2)))


class SelfCollisionRows:
    """The rows of P self-collision pairs of one arm (module docstring).

    spheres: the collision-sphere set (``bodies``, ``centers`` m, ``radii`` m, ``static``, ``links``);
    pairs: (P, 2) indices into it; moving_index: (S,) the indices of the spheres whose terms the
    caller computes (`PairBarrier.sphere_index`: the moving spheres, in that order); geom: their
    chain bounds (`PairBarrier.geom`); model: the Pinocchio robot model (for the static spheres'
    fixed positions)."""

    def __init__(self, model: Any, spheres: Any, pairs: ArrayLike, moving_index: np.ndarray,
                 geom: PairGeometry) -> None:
        from esocbf_gym.models.points import PinocchioPointSet

        pr = np.asarray(pairs, dtype=np.int64)
        if pr.ndim != 2 or pr.shape[1] != 2 or pr.shape[0] == 0:
            raise ValueError(f"self_collision_pairs must be a non-empty (P, 2) array of sphere indices, got shape "
                             f"{np.shape(pairs)}")
        S_all = len(spheres.bodies)
        if pr.min() < 0 or pr.max() >= S_all or np.any(pr[:, 0] == pr[:, 1]):
            raise ValueError(f"self_collision_pairs must pair distinct sphere indices in [0, {S_all})")
        static = np.asarray(spheres.static, bool)
        if np.any(static[pr[:, 0]] & static[pr[:, 1]]):
            raise ValueError("self_collision_pairs: a pair of two static spheres has no torque-dependent row")
        radii = np.asarray(spheres.radii, float)
        moving_index = np.asarray(moving_index, np.int64)
        S = moving_index.size
        # every endpoint as an index into [moving spheres (the caller's arrays); static endpoints]
        slot = np.full(S_all, -1, dtype=np.int64)
        slot[moving_index] = np.arange(S)
        fixed = np.unique(pr[static[pr]])
        slot[fixed] = S + np.arange(fixed.size)
        if np.any(slot[pr] < 0):
            raise ValueError("self_collision_pairs: a moving endpoint is not among the protected spheres")
        self.pairs = pr.copy()
        self.ia, self.ib = slot[pr[:, 0]], slot[pr[:, 1]]
        self.n_fixed = int(fixed.size)
        n = geom.rho.shape[1]
        if fixed.size:
            pts = PinocchioPointSet(model, [spheres.bodies[i] for i in fixed], np.asarray(spheres.centers, float)[fixed])
            if np.any(pts.joints != 0):
                raise ValueError("self_collision_pairs: a sphere flagged static rides on a joint of the model")
            self._p_fixed = pts.positions(np.zeros(pts.n))
        else:
            self._p_fixed = np.zeros((0, 3))
        z = self.n_fixed
        ext = PairGeometry(np.concatenate([geom.rho, np.zeros((z, n))]),
                           np.concatenate([geom.rho2, np.zeros((z, n, n))]),
                           np.concatenate([geom.rho3, np.zeros((z, n, n, n))]), np.concatenate([geom.L2, np.zeros(z)]))
        self.geom = difference_geometry(ext, self.ia, self.ib)
        self.R = radii[pr[:, 0]] + radii[pr[:, 1]]  # (P,) m, the summed radius
        self.links = tuple((str(spheres.links[a]), str(spheres.links[b])) for a, b in pr)
        P = pr.shape[0]
        self.P = P
        # the "obstacle" every difference point is checked against: the origin, radius 0 (R in r_s)
        self.kind = np.full(1, SPHERE, dtype=np.int64)
        self.par = np.zeros((1, N_PAR))
        self.point = np.arange(P, dtype=np.int64)
        self.origin = np.zeros(P, dtype=np.int64)
        self._zJ = np.zeros((z, 3, n))
        self._z3 = np.zeros((z, 3))

    def terms(self, p: np.ndarray, J: np.ndarray, JMinv: np.ndarray, Jdot_v: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """d, J_d, J_d M⁻¹, J̇_d v of every pair from the moving spheres' p (S, 3), J, J M⁻¹ (S, 3, n), J̇v (S, 3)."""
        if self.n_fixed:
            p = np.concatenate([p, self._p_fixed])
            J = np.concatenate([J, self._zJ])
            JMinv = np.concatenate([JMinv, self._zJ])
            Jdot_v = np.concatenate([Jdot_v, self._z3])
        d, Jd, Jdd = difference_terms(p, J, Jdot_v, self.ia, self.ib)
        return d, Jd, JMinv[self.ia] - JMinv[self.ib], Jdd

    def barrier(self, p: np.ndarray) -> np.ndarray:
        """(P,) h = ‖p_a − p_b‖² − (r_a + r_b)² (m²) from the moving spheres' centres p (S, 3)."""
        if self.n_fixed:
            p = np.concatenate([p, self._p_fixed])
        d = p[self.ia] - p[self.ib]
        return np.einsum("ij,ij->i", d, d) - self.R**2

    def paper_rows(self, p: np.ndarray, J: np.ndarray, JMinv: np.ndarray, Jdot_a: np.ndarray, a: np.ndarray,
                   acc_drift: np.ndarray, margin: float, margin_dot: float, margin_ddot: float, k1: float, k2: float
                   ) -> tuple[RobustRows, np.ndarray]:
        """`paper_pair_rows` of the difference points (P rows) and w = ∇hᵀJ_d (P, n)."""
        d, Jd, JdM, Jdd = self.terms(p, J, JMinv, Jdot_a)
        return paper_pair_rows(d, Jd, JdM, Jdd, a, acc_drift, self.point, self.origin, self.R, self.kind, self.par,
                               margin, margin_dot, margin_ddot, k1, k2)

    def certified_rows(self, p: np.ndarray, J: np.ndarray, JMinv: np.ndarray, Jdot_v: np.ndarray, v_r: np.ndarray,
                       *, k1: float, k2: float, **kw: Any) -> tuple[CertifiedRows, np.ndarray, dict]:
        """`certified_pair_rows` of the difference points (2P rows: row time, end of period), w = 2J_dᵀd."""
        d, Jd, JdM, Jdd = self.terms(p, J, JMinv, Jdot_v)
        return certified_pair_rows(d, Jd, JdM, Jdd, v_r, sphere=self.point, obstacle=self.origin, r_s=self.R,
                                   kind=self.kind, par=self.par, k1=k1, k2=k2, geom=self.geom, **kw)
