r"""Barrier rows for every (arm sphere, obstacle) pair: spheres, moving spheres, planes, boxes.

The paper protects one point against static spheres (eqs. 21, 27, 28). Whole-arm safety protects
S spheres s (centre p_s(q), radius r_s, riding on a link; `models.points`) against K obstacles
o, each with its barrier φ_o(p, t) of a sphere centred at p (the same forms as
`esocbf_gym.envs.obstacles`, SI units; e = p − c):

| kind | code | φ(p, t) | ∇φ | ∇²φ | convex in p |
|---|---|---|---|---|---|
| sphere (static or moving, c(t) known) | 0 | ‖p − c(t)‖² − (r + r_s)² (m²) | 2e | 2I | yes |
| plane (unit normal n to the free side, offset d) | 1 | nᵀp − d − r_s (m) | n | 0 | yes |
| box (core R, half-extents b, rounding ρ) | 2 | dist(p, core) − ρ − r_s (m) | R û (unit) | R(D − ûûᵀ)Rᵀ/dist ⪰ 0 | yes (distance to a convex set) |

Obstacles are read once into plain arrays (`ObstacleSet`, from any object with the env's
``kind``/``params(t)``, or a ``(centre, radius)`` pair); a moving sphere's (c, ċ, c̈) are
refreshed at every row time, its path's sup bounds on |ċ|, |c̈|, |c⃛| fixed at construction.

Rows per pair (n joints), both modes with the HOCBF ψ2 = ḧ + (k1+k2)ḣ + k1k2 h ≥ 0 (eq. 21):

* **paper** (`paper_pair_rows`, on the estimate ẑ1 as eq. 28): ĥ = φ(p_s(ẑ1), t) with the margin m
  in the radius (sphere: (r + r_s + m)², plane/box: − m), ĥ̇ = ∇φᵀJa + φ_t − (margin terms),
  ĥ̈ = (Ja)ᵀ∇²φ(Ja) + ∇φᵀ(J̇a + J drift) + 2(Ja)ᵀ∂_t∇φ + φ_tt − (margin terms) + ∇φᵀJM⁻¹u:
  the eq. 21 row of every pair, exactly the point row of `barriers.sphere_hocbf_rows` for a
  static sphere and r_s = 0.
* **certified** (`certified_pair_rows`, the true continuous-time h of every pair; the theorem of
  docs/certified.md with the end-effector point replaced by p_s): `robust.certified_rows`'s
  construction generalised. With e = ∇φ(p_r)/2 and λ the Lipschitz constant of e in p
  (sphere 1, plane 0, box 1/(2 d_min), d_min the least core distance the period can reach):

      h ≥ h₋ = φ(p_r) − 2‖e‖r_p                                   (φ convex: φ(p) ≥ φ(p_r) + ∇φᵀ(p − p_r))
      ḣ ≥ ḣ₋ = 2gᵀv_r − 2|g|ᵀe_v − 2δgᵀ(|v_r| + e_v) − 2eᵀċ − 2r_p‖ċ‖,   δg_a = (Σ_b ρ_ab e_q,b)‖e‖ + ρ_a λ r_p
      ḧ ≥ G,  G = ∇φᵀp̈ − 2eᵀc̈ (the curvature 2‖ṗ − ċ‖², ṗᵀ∇²φṗ ≥ 0 dropped: ∇²φ ⪰ 0)
      G ≥ G₋(u) = 2gᵀM⁻¹u + 2eᵀJ̇v_r + 2gᵀd_r − 2eᵀc̈ − robust − 2r_p‖c̈‖

  (robust as in `robust.certified_rows`, with λ r_p where the change of e enters). Between the
  samples G is Lipschitz in time with |Ġ| ≤ H3 = 2λ(P1 + v̄_o)(P2 + ā_o) + 2|g_T|ᵀq⃛̄ +
  2E(3Vᵀρ2ā + ρ3[V,V,V] + j̄_o) (the box's ∇φ is Lipschitz although its Hessian jumps, so G is
  absolutely continuous), and ḧ(t+u) ≥ G(t+u) ≥ G₋ − H3·u is all the Taylor argument of
  `robust.certified_rows` uses: the same two rows per pair (row time and end of the period)
  give ψ2 ≥ 0 on the whole period, with m2 = ½dt²(k1k2(2E(P2 + ā_o) + 2 robust) + H3(k1 + k2 + k1k2 dt)).
  Per sphere the chain's bounds ρ, ρ_ab, ρ_abc are the sphere centre's (`models.points.point_lipschitz`:
  the chain up to its link; zero for the joints after it). The box's λ needs the core distance
  over the period to stay ≥ d_min = max(d_core(p_r) − r_p,T, ρ/2): it does while the sphere is
  less than ρ/2 deep in the rounded box, i.e. on and near the safe set.

**Pruning** (`implied_rows`): the rows of a pair are dropped from the QP at a step when the
joint-acceleration rows of the same QP already imply them for every torque, i.e. over the set
of accelerations the arm can reach in the coming period. With y = M⁻¹u (both modes' acceleration
rows are a box lo ≤ y ≤ hi) a pair row w ᵀy ≥ b (w = A M) is implied iff Σ_j min(w_j lo_j,
w_j hi_j) ≥ b — an exact test, so a dropped row can never be active, and the QP's solution is
the one with every row (tested). Rows are rebuilt at every step from the new state, so a pair
dropped now is tested again when the next step's rows are built: over the period between, its
row is the one that was implied. With the certified default gains (k1 = k2 = 60) the test
drops a static sphere pair once k1k2 h₋ exceeds the reachable |ḧ| and ḣ terms, i.e. beyond a
clearance of about ((k1+k2)‖ṗ‖ + ‖p̈‖)/(k1k2) with ‖ṗ‖ ≤ Σρ_a(|q̇_a| + e_v,a + ā_a dt) and
‖p̈‖ ≤ Σρ_a ā_a + ρ2[V, V]: the velocity bound over the period × the gains (docs/whole_arm.md).

**Self-collision pairs** (`safety.self_rows`): both modes' rows applied to the difference point
p_a − p_b of two spheres of the arm, against a sphere of radius r_a + r_b at the origin;
`PairBarrier(self_pairs=)` appends them after the obstacle pairs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from esocbf_gym.safety.robust import ChainGeometry, CertifiedRows, RobustRows

__all__ = [
    "SPHERE", "PLANE", "BOX", "N_PAR", "ObstacleSet", "PairTerms", "pair_terms", "paper_pair_rows",
    "certified_pair_rows", "implied_rows", "PairGeometry", "path_jerk_bound",
]

SPHERE, PLANE, BOX = 0, 1, 2
#: parameters per obstacle (see ObstacleSet)
N_PAR = 20


def path_jerk_bound(path: Any) -> float:
    """sup |c⃛| (m/s³) of a known obstacle path: its ``jerk_bound`` when it states one, else for the
    env's `MinJerkPath` (60 |Δ|/T³ per segment, the quintic's jerk at τ = 0) and `SinusoidPath`
    ((2πf)³ ‖a‖); ValueError for a path of unknown form (the inter-sample term needs it)."""
    jb = getattr(path, "jerk_bound", None)
    if jb is not None:
        return float(jb)
    if hasattr(path, "waypoints") and hasattr(path, "times"):
        w = np.asarray(path.waypoints, float)
        t = np.asarray(path.times, float)
        return float(np.max(60.0 * np.linalg.norm(np.diff(w, axis=0), axis=1) / np.diff(t) ** 3))
    if hasattr(path, "amplitude") and hasattr(path, "frequency"):
        return float((2 * math.pi * float(path.frequency)) ** 3 * np.linalg.norm(np.asarray(path.amplitude, float)))
    raise ValueError(f"the path {type(path).__name__} states no jerk_bound (m/s³), which the certified rows need")


class ObstacleSet:
    """K obstacles as plain arrays (module table): ``kind`` (K,) and ``par`` (K, N_PAR), laid out

    * sphere: c (0:3) m, ċ (3:6) m/s, c̈ (6:9) m/s², r (9) m, sup‖ċ‖ (10), sup‖c̈‖ (11), sup‖c⃛‖ (12);
    * plane: n (0:3), d (3) m;
    * box: position (0:3) m, rotation row-major (3:12), half-extents (12:15) m, rounding (15) m.

    obstacles: objects with the env's ``kind`` ("sphere", "moving_sphere", "plane", "box") and
    ``params(t)``, or (centre (3,), radius) pairs. ``at(t)`` refreshes the moving spheres."""

    def __init__(self, obstacles: Sequence[Any]) -> None:
        obs = list(obstacles)
        if not obs:
            raise ValueError("obstacles must contain at least one obstacle")
        K = len(obs)
        self.kind = np.zeros(K, dtype=np.int64)
        self.par = np.zeros((K, N_PAR))
        self._moving: list[tuple[int, Any]] = []
        for i, ob in enumerate(obs):
            kind = getattr(ob, "kind", None)
            if kind is None and hasattr(ob, "center"):
                kind = "sphere"
            if kind is None:
                try:
                    c, r = ob
                    c = np.asarray(c, float).reshape(3)
                    r = float(r)
                except (TypeError, ValueError):
                    raise ValueError(f"obstacles[{i}] must be an obstacle (sphere, moving sphere, plane, box) or "
                                     f"(centre, radius), got {ob!r}") from None
                self._sphere(i, c, np.zeros(3), np.zeros(3), r)
                continue
            if kind == "sphere":
                self._sphere(i, np.asarray(ob.center, float), np.zeros(3), np.zeros(3), float(ob.radius))
            elif kind == "moving_sphere":
                path = getattr(ob, "path", None)
                self._sphere(i, *ob.state(0.0), float(ob.radius))
                self.par[i, 10] = float(ob.speed_bound)
                self.par[i, 11] = float(ob.accel_bound)
                self.par[i, 12] = path_jerk_bound(path)
                self._moving.append((i, ob))
            elif kind == "plane":
                p = ob.params(0.0)
                n = np.asarray(p["normal"], float)
                self.kind[i] = PLANE
                self.par[i, 0:3] = n / np.linalg.norm(n)
                self.par[i, 3] = float(p["offset"])
            elif kind == "box":
                p = ob.params(0.0)
                self.kind[i] = BOX
                self.par[i, 0:3] = np.asarray(p["position"], float)
                self.par[i, 3:12] = np.asarray(p["rotation"], float).reshape(9)
                self.par[i, 12:15] = np.asarray(p["half_extents"], float)
                self.par[i, 15] = float(p["rounding"])
                if not self.par[i, 15] > 0:
                    raise ValueError(f"obstacles[{i}]: a box needs a rounding > 0 (its barrier's gradient is "
                                     "then Lipschitz)")
            else:
                raise ValueError(f"obstacles[{i}]: unknown obstacle kind {kind!r}")
            if not np.all(np.isfinite(self.par[i])):
                raise ValueError(f"obstacles[{i}]: its parameters must be finite")
        self.K = K
        self.t = 0.0

    def _sphere(self, i: int, c: np.ndarray, cd: np.ndarray, cdd: np.ndarray, r: float) -> None:
        if not (np.all(np.isfinite(c)) and r > 0 and math.isfinite(r)):
            raise ValueError(f"obstacles[{i}]: a sphere needs a finite centre and a radius > 0, got {c!r}, {r!r}")
        self.kind[i] = SPHERE
        self.par[i, 0:3] = c
        self.par[i, 3:6] = cd
        self.par[i, 6:9] = cdd
        self.par[i, 9] = r

    @property
    def time_varying(self) -> bool:
        """True if an obstacle moves."""
        return bool(self._moving)

    def at(self, t: float) -> np.ndarray:
        """par with every moving sphere's (c, ċ, c̈) at time t (s); in place, returned."""
        self.t = float(t)
        for i, ob in self._moving:
            c, cd, cdd = ob.state(self.t)
            self.par[i, 0:3] = c
            self.par[i, 3:6] = cd
            self.par[i, 6:9] = cdd
        return self.par


@dataclass(slots=True)
class PairTerms:
    """φ and its derivatives for N (sphere, obstacle) pairs at (p, t) (module table; units of φ: m²
    for spheres, m for planes and boxes). ``lip`` (N,): a Lipschitz constant of ∇φ in p over the
    points within ``reach`` (m) of p (2 sphere, 0 plane, 1/d_min box); ``cd``, ``cdd`` (N, 3):
    the obstacle's velocity and acceleration (zero unless a moving sphere), ``vmax``, ``amax``,
    ``jmax`` (N,) their sup bounds; ``unit`` (N,) bool: ‖∇φ‖ = 1 everywhere (plane, box)."""

    h: np.ndarray
    grad: np.ndarray
    hess: np.ndarray
    h_t: np.ndarray
    grad_t: np.ndarray
    h_tt: np.ndarray
    lip: np.ndarray
    cd: np.ndarray
    cdd: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray
    jmax: np.ndarray
    unit: np.ndarray


def pair_terms(kind: np.ndarray, par: np.ndarray, p: np.ndarray, r_s: np.ndarray, obstacle: np.ndarray,
               margin: float = 0.0, reach: np.ndarray | float = 0.0) -> PairTerms:
    """`PairTerms` of N pairs: sphere centres p (N, 3) m with radii r_s (N,) m against the obstacles
    ``obstacle`` (N,) (indices into kind/par of an `ObstacleSet`), each radius grown by ``margin``
    (m; the paper's m(t), added to the sphere's radius, 0 for the true barrier). ``reach`` (m,
    scalar or (N,)): how far from p the box's gradient Lipschitz bound must hold."""
    p = np.asarray(p, float).reshape(-1, 3)
    N = p.shape[0]
    r_s = np.broadcast_to(np.asarray(r_s, float), (N,))
    reach = np.broadcast_to(np.asarray(reach, float), (N,))
    obstacle = np.asarray(obstacle, np.int64).reshape(N)
    k = kind[obstacle]
    P = par[obstacle]
    h = np.zeros(N)
    grad = np.zeros((N, 3))
    hess = np.zeros((N, 3, 3))
    h_t = np.zeros(N)
    grad_t = np.zeros((N, 3))
    h_tt = np.zeros(N)
    lip = np.zeros(N)
    cd = np.zeros((N, 3))
    cdd = np.zeros((N, 3))
    vmax, amax, jmax = np.zeros(N), np.zeros(N), np.zeros(N)
    s = np.flatnonzero(k == SPHERE)
    if s.size:
        e = p[s] - P[s, 0:3]
        R = P[s, 9] + r_s[s] + margin
        h[s] = np.einsum("ij,ij->i", e, e) - R * R
        grad[s] = 2.0 * e
        hess[s] = 2.0 * np.eye(3)
        cd[s], cdd[s] = P[s, 3:6], P[s, 6:9]
        h_t[s] = -2.0 * np.einsum("ij,ij->i", e, cd[s])
        grad_t[s] = -2.0 * cd[s]
        h_tt[s] = 2.0 * np.einsum("ij,ij->i", cd[s], cd[s]) - 2.0 * np.einsum("ij,ij->i", e, cdd[s])
        lip[s] = 2.0
        vmax[s], amax[s], jmax[s] = P[s, 10], P[s, 11], P[s, 12]
    s = np.flatnonzero(k == PLANE)
    if s.size:
        nrm = P[s, 0:3]
        h[s] = np.einsum("ij,ij->i", p[s], nrm) - P[s, 3] - r_s[s] - margin
        grad[s] = nrm
    s = np.flatnonzero(k == BOX)
    if s.size:
        Rot = P[s, 3:12].reshape(-1, 3, 3)
        b = P[s, 12:15]
        rho = P[s, 15]
        x = np.einsum("ij,ijk->ik", p[s] - P[s, 0:3], Rot)  # box frame: xᵀ = (p − c)ᵀR
        qc = np.clip(x, -b, b)
        diff = x - qc
        dist = np.linalg.norm(diff, axis=1)
        out = dist > 0.0
        u = np.zeros_like(x)
        u[out] = diff[out] / dist[out, None]
        D = (np.abs(x) > b).astype(float)
        hl = np.zeros((s.size, 3, 3))
        if np.any(out):
            o = np.flatnonzero(out)
            hl[o] = (D[o][:, :, None] * np.eye(3)[None] - u[o][:, :, None] * u[o][:, None, :]) / dist[o, None, None]
        inside = np.flatnonzero(~out)
        hcore = dist.copy()
        if inside.size:  # deep inside the core: the nearest face, no curvature (as the env's Box)
            d = np.abs(x[inside]) - b[inside]
            i = np.argmax(d, axis=1)
            u[inside, i] = np.where(x[inside, i] >= 0, 1.0, -1.0)
            hcore[inside] = d[np.arange(inside.size), i]
        h[s] = hcore - rho - r_s[s] - margin
        grad[s] = np.einsum("ijk,ik->ij", Rot, u)
        hess[s] = np.einsum("iab,ibc,idc->iad", Rot, hl, Rot)
        lip[s] = 1.0 / np.maximum(hcore - reach[s], 0.5 * rho)
    unit = k != SPHERE
    return PairTerms(h, grad, hess, h_t, grad_t, h_tt, lip, cd, cdd, vmax, amax, jmax, unit)


def paper_pair_rows(p: np.ndarray, J: np.ndarray, JMinv: np.ndarray, Jdot_a: np.ndarray, a: np.ndarray,
                    acc_drift: np.ndarray, sphere: np.ndarray, obstacle: np.ndarray, r_s: np.ndarray,
                    kind: np.ndarray, par: np.ndarray, margin: float, margin_dot: float, margin_ddot: float,
                    k1: float, k2: float) -> tuple[RobustRows, np.ndarray]:
    r"""The eq. 21 rows A u ≥ b (N, n) of N pairs on the estimate (module docstring), and w = ∇φᵀJ
    (N, n) (A = w M⁻¹, for `implied_rows`).

    p (S, 3), J (S, 3, n), JMinv (S, 3, n), Jdot_a (S, 3): the spheres' terms at ẑ1 with velocity
    a = ẑ2 + β1ω∘z̃1 (rad/s); acc_drift = ẑ3 + β2ω²∘z̃1 (rad/s²); sphere, obstacle (N,): the
    pairs; r_s (S,) m; margin m, ṁ, m̈ (m, m/s, m/s²) of eq. 28 in every radius."""
    T = pair_terms(kind, par, p[sphere], r_s[sphere], obstacle, margin)
    Js = J[sphere]
    pd = np.einsum("nij,j->ni", Js, a)  # ṗ at the estimate
    acc = Jdot_a[sphere] + np.einsum("nij,j->ni", Js, acc_drift)
    w = np.einsum("ni,nij->nj", T.grad, Js)
    A = np.einsum("ni,nij->nj", T.grad, JMinv[sphere])
    sph = kind[obstacle] == SPHERE
    R = np.where(sph, par[obstacle, 9] + r_s[sphere] + margin, 0.0)
    hd = np.einsum("ni,ni->n", T.grad, pd) + T.h_t - np.where(sph, 2.0 * R * margin_dot, margin_dot)
    l2 = (np.einsum("ni,nij,nj->n", pd, T.hess, pd) + np.einsum("ni,ni->n", T.grad, acc)
          + 2.0 * np.einsum("ni,ni->n", pd, T.grad_t) + T.h_tt
          - np.where(sph, 2.0 * margin_dot**2 + 2.0 * R * margin_ddot, margin_ddot))
    b = -(l2 + (k1 + k2) * hd + k1 * k2 * T.h)
    return RobustRows(A, b, T.h, hd, hd + k1 * T.h), w


@dataclass(frozen=True, slots=True)
class PairGeometry:
    """Per-sphere chain bounds (`robust.ChainGeometry` of each sphere centre, stacked): rho (S, n),
    rho2 (S, n, n), rho3 (S, n, n, n), L2 (S,), m."""

    rho: np.ndarray
    rho2: np.ndarray
    rho3: np.ndarray
    L2: np.ndarray

    @classmethod
    def from_rho(cls, rho: np.ndarray) -> PairGeometry:
        gs = [ChainGeometry.from_rho(r) for r in np.atleast_2d(np.asarray(rho, float))]
        return cls(np.stack([g.rho for g in gs]), np.stack([g.rho2 for g in gs]), np.stack([g.rho3 for g in gs]),
                   np.array([g.L2 for g in gs]))


def certified_pair_rows(p: np.ndarray, J: np.ndarray, JMinv: np.ndarray, Jdot_v: np.ndarray, v_r: np.ndarray,
                        d_r: np.ndarray, e_q: np.ndarray, e_v: np.ndarray, e_d: np.ndarray, *,
                        sphere: np.ndarray, obstacle: np.ndarray, r_s: np.ndarray, kind: np.ndarray,
                        par: np.ndarray, k1: float, k2: float, geom: PairGeometry, a_bar: np.ndarray,
                        jerk: np.ndarray, n_M: np.ndarray, dt: float) -> tuple[CertifiedRows, np.ndarray, dict]:
    r"""Certified rows (2N, n) of N pairs, valid for the true continuous-time state over the period
    (module docstring; inputs as `robust.certified_rows`, per sphere: p (S, 3), J, JMinv (S, 3, n),
    Jdot_v (S, 3) at the row configuration, with the obstacles' par at the row time), w = 2Jᵀe
    (N, n) (row i is wᵀM⁻¹u ≥ b_i, row N + i its multiple by 1 + (k1+k2)dt), and the parts
    {"l2f": G₋(u) − 2gᵀM⁻¹u (m²/s² or m/s²), "m2", "H3": the bound on |Ġ|} per pair."""
    rho_s, rho2_s, rho3_s, L2_s = geom.rho, geom.rho2, geom.rho3, geom.L2
    n = v_r.size
    av = np.abs(v_r)
    V = av + e_v + a_bar * dt  # |q̇| on the period
    eqT = e_q + V * dt
    # per sphere
    r_p_S = rho_s @ e_q
    dq_rho_S = rho2_s @ e_q  # (S, n)
    L3_S = np.sqrt(np.einsum("sab->s", np.einsum("sabc,c->sab", rho3_s, e_q) ** 2))
    r_pT_S = rho_s @ eqT
    w3_S = rho2_s @ eqT  # (S, n)
    Jv = np.einsum("sij,j->si", J, v_r)
    Jcol = np.linalg.norm(J, axis=1)  # (S, n)
    P1_S = np.linalg.norm(Jv, axis=1) + Jcol @ (e_v + a_bar * dt) + w3_S @ V
    P2_S = rho_s @ a_bar + w3_S @ a_bar + np.einsum("a,sab,b->s", V, rho2_s, V)
    P3_S = 3.0 * np.einsum("a,sab,b->s", V, rho2_s, a_bar) + np.einsum("sabc,a,b,c->s", rho3_s, V, V, V)
    vn, evn = float(np.linalg.norm(v_r)), float(np.linalg.norm(e_v))

    T = pair_terms(kind, par, p[sphere], r_s[sphere], obstacle, 0.0, r_pT_S[sphere])
    e = 0.5 * T.grad  # (N, 3)
    en = np.linalg.norm(e, axis=1)
    lam = 0.5 * T.lip
    r_p, L2, L3 = r_p_S[sphere], L2_s[sphere], L3_S[sphere]
    rho, dq_rho = rho_s[sphere], dq_rho_S[sphere]
    g = np.einsum("ni,nij->nj", e, J[sphere])
    ag = np.abs(g)
    dg = dq_rho * en[:, None] + rho * (lam * r_p)[:, None]
    cdn = np.linalg.norm(T.cd, axis=1)
    cddn = np.linalg.norm(T.cdd, axis=1)

    h = T.h - 2.0 * en * r_p
    hd = (2.0 * (g @ v_r) - 2.0 * (ag @ e_v) - 2.0 * (dg @ (av + e_v))
          - 2.0 * np.einsum("ni,ni->n", e, T.cd) - 2.0 * r_p * cdn)
    robust = (2.0 * (ag @ (e_d + n_M)) + 2.0 * (dg @ a_bar) + 2.0 * en * L2 * (2.0 * vn * evn + evn**2)
              + 2.0 * (lam * r_p * L2 + (en + lam * r_p) * L3) * (vn + evn) ** 2 + 2.0 * r_p * cddn)
    l2f = (2.0 * np.einsum("ni,ni->n", e, Jdot_v[sphere]) + 2.0 * (g @ d_r)
           - 2.0 * np.einsum("ni,ni->n", e, T.cdd) - robust)

    # inter-sample
    mov = T.vmax > 0.0
    de_T = lam * r_pT_S[sphere] + T.vmax * dt
    E = np.where(T.unit, en, en + de_T)
    gT = ag + w3_S[sphere] * E[:, None] + rho * de_T[:, None]
    P1, P2 = P1_S[sphere], P2_S[sphere]
    H3 = (2.0 * lam * (P1 + T.vmax) * (P2 + T.amax) + 2.0 * (gT @ jerk) + 2.0 * E * (P3_S[sphere] + T.jmax))
    G_abs = 2.0 * E * (P2 + np.where(mov, T.amax, 0.0))
    k12, ks = k1 * k2, k1 + k2
    m2 = 0.5 * dt**2 * (k12 * (G_abs + 2.0 * robust) + H3 * (ks + k12 * dt))

    N = sphere.size
    A = np.empty((2 * N, n))
    b = np.empty(2 * N)
    a0 = 2.0 * np.einsum("ni,nij->nj", e, JMinv[sphere])
    A[:N] = a0
    b[:N] = m2 - l2f - ks * hd - k12 * h
    c2 = 1.0 + dt * ks
    A[N:] = c2 * a0
    b[N:] = m2 + dt * H3 - c2 * l2f - (ks + dt * k12) * hd - k12 * h
    return CertifiedRows(A, b, h, hd, hd + k1 * h, dt * H3 + m2), 2.0 * g, {"l2f": l2f, "m2": m2, "H3": H3}


def implied_rows(w: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray, scale: np.ndarray | None = None,
                 tol: float = 1e-9) -> np.ndarray:
    """(R,) bool: the rows (scale_i · w_i)ᵀ y ≥ b_i that hold for every y in the box lo ≤ y ≤ hi
    (y = M⁻¹u, the joint-acceleration rows of the same QP), with a relative tolerance: exactly the
    rows that can never be active (module docstring). w (N, n), b (R,) with R = N·len(scale)
    (scale: one factor per block of N rows, default (1,))."""
    scale = np.ones(1) if scale is None else np.asarray(scale, float)
    wmin = np.sum(np.minimum(w * lo, w * hi), axis=1)  # min over the box, (N,)
    lhs = np.concatenate([s * wmin for s in scale])
    return lhs >= b + tol * (1.0 + np.abs(b))


class PairBarrier:
    """The rows of every (protected sphere, obstacle) pair for one arm (module docstring): the
    protected spheres (the moving ones of a collision-sphere set, or the end-effector point), their
    kinematics (`models.points.PinocchioPointSet`) and chain bounds, the obstacles and the pairs.

    model: a robot model with a Pinocchio model (``pinocchio_model``); spheres: an object with
    ``bodies``, ``centers`` (m, body frames), ``radii`` (m) and ``static`` (the env's
    `CollisionSpheres` or `models.collision.SphereSet`), or None for the end-effector point
    ``ee_frame``; obstacles: as `ObstacleSet`; prune: drop the rows the acceleration rows imply;
    self_pairs: (P, 2) indices into ``spheres`` of self-collision pairs that get rows too
    (`safety.self_rows`), after the obstacle pairs; None or empty: none.

    Row layout (both modes): the N obstacle pairs sphere-major (``sphere``, ``obstacle``), then the
    P self pairs (``self_rows.pairs``); the certified mode's second block (end of the period)
    repeats that order. ``n_pairs`` = N + P."""

    def __init__(self, model: Any, spheres: Any, obstacles: Sequence[Any], k1: float, k2: float, *,
                 ee_frame: str | None = None, prune: bool = True, self_pairs: Any = None) -> None:
        from esocbf_gym.models.points import PinocchioPointSet

        pm = getattr(model, "pinocchio_model", None)
        if pm is None:
            raise ValueError("whole-arm rows need a robot model with a Pinocchio model (PinocchioRobotModel); "
                             f"got {type(model).__name__}")
        if spheres is None:
            frame = ee_frame or getattr(model, "ee_frame", None) or getattr(model, "frame_name", None)
            if frame is None:
                raise ValueError("whole-arm rows without collision spheres need the end-effector frame's name")
            bodies, centers, radii, links = [str(frame)], np.zeros((1, 3)), np.zeros(1), ("ee",)
        else:
            moving = ~np.asarray(spheres.static, bool)
            idx = np.flatnonzero(moving)
            if idx.size == 0:
                raise ValueError("collision_spheres: no sphere rides on a moving link")
            bodies = [spheres.bodies[i] for i in idx]
            centers = np.asarray(spheres.centers, float)[idx]
            radii = np.asarray(spheres.radii, float)[idx]
            links = tuple(spheres.links[i] for i in idx)
            self.sphere_index = idx  # into the full set
        if spheres is None:
            self.sphere_index = np.zeros(1, dtype=np.int64)
        self.points = PinocchioPointSet(model, bodies, centers)
        self.links = links
        self.r_s = np.asarray(radii, float)
        self.geom = PairGeometry.from_rho(self.points.chain_lipschitz())
        self.k1, self.k2 = float(k1), float(k2)
        self.prune = bool(prune)
        self.set_obstacles(obstacles)
        self.n_pruned = 0
        self.self_rows = None
        if self_pairs is not None and np.asarray(self_pairs).size:
            if spheres is None:
                raise ValueError("self_collision_pairs need collision_spheres (the pairs index into them)")
            from esocbf_gym.safety.self_rows import SelfCollisionRows  # deferred: self_rows builds on this module

            self.self_rows = SelfCollisionRows(model, spheres, self_pairs, self.sphere_index, self.geom)

    def set_obstacles(self, obstacles: Sequence[Any]) -> None:
        """Replace the obstacles (their number must stay the same once set)."""
        obs = ObstacleSet(obstacles)
        if hasattr(self, "obstacles") and obs.K != self.obstacles.K:
            raise ValueError(f"the number of obstacles changed from {self.obstacles.K} to {obs.K}")
        self.obstacles = obs
        S = self.r_s.size
        self.sphere = np.repeat(np.arange(S), obs.K)
        self.obstacle = np.tile(np.arange(obs.K), S)

    @property
    def n_obstacle_pairs(self) -> int:
        """N, the (sphere, obstacle) pairs."""
        return int(self.sphere.size)

    @property
    def n_self_pairs(self) -> int:
        """P, the self-collision pairs with rows (0 without)."""
        return 0 if self.self_rows is None else self.self_rows.P

    @property
    def n_pairs(self) -> int:
        """N + P: every pair with rows (obstacle pairs first)."""
        return self.n_obstacle_pairs + self.n_self_pairs

    def point_terms(self, q: np.ndarray, v: np.ndarray, Minv: np.ndarray) -> tuple[np.ndarray, ...]:
        """p (S, 3), J (S, 3, n), J M⁻¹ (S, 3, n), J̇v (S, 3) of the protected spheres at (q, v)."""
        t = self.points.compute(q, v)
        return t.p, t.J, t.J @ Minv, t.Jdot_v

    def paper_rows(self, z1: np.ndarray, a: np.ndarray, acc_drift: np.ndarray, Minv: np.ndarray, margin: float,
                   margin_dot: float, margin_ddot: float, t: float) -> tuple[RobustRows, np.ndarray]:
        """`paper_pair_rows` at the estimate ẑ1 (velocity a, drift acc_drift) at time t (s)."""
        p, J, JM, Jd = self.point_terms(z1, a, Minv)
        par = self.obstacles.at(t)
        rows, w = paper_pair_rows(p, J, JM, Jd, a, acc_drift, self.sphere, self.obstacle, self.r_s,
                                  self.obstacles.kind, par, margin, margin_dot, margin_ddot, self.k1, self.k2)
        if self.self_rows is None:
            return rows, w
        sr, ws = self.self_rows.paper_rows(p, J, JM, Jd, a, acc_drift, margin, margin_dot, margin_ddot,
                                           self.k1, self.k2)
        return RobustRows(np.concatenate((rows.A, sr.A)), np.concatenate((rows.b, sr.b)),
                          np.concatenate((rows.h_hat, sr.h_hat)), np.concatenate((rows.h_hat_dot, sr.h_hat_dot)),
                          np.concatenate((rows.psi1, sr.psi1))), np.concatenate((w, ws))

    def certified_rows(self, q_r: np.ndarray, v_r: np.ndarray, Minv_r: np.ndarray, t: float, **kw: Any
                       ) -> tuple[CertifiedRows, np.ndarray, dict]:
        """`certified_pair_rows` at the row configuration q_r, velocity v_r and row time t (s)."""
        p, J, JM, Jd = self.point_terms(q_r, v_r, Minv_r)
        par = self.obstacles.at(t)
        out = certified_pair_rows(p, J, JM, Jd, v_r, sphere=self.sphere, obstacle=self.obstacle, r_s=self.r_s,
                                  kind=self.obstacles.kind, par=par, k1=self.k1, k2=self.k2, geom=self.geom, **kw)
        if self.self_rows is None:
            return out
        (r1, w1, x1), (r2, w2, x2) = out, self.self_rows.certified_rows(p, J, JM, Jd, v_r, k1=self.k1, k2=self.k2, **kw)
        N, P = w1.shape[0], w2.shape[0]
        # [row time: obstacle pairs, self pairs; end of the period: the same order] (drop_implied's blocks)
        rows = CertifiedRows(np.concatenate((r1.A[:N], r2.A[:P], r1.A[N:], r2.A[P:])),
                             np.concatenate((r1.b[:N], r2.b[:P], r1.b[N:], r2.b[P:])),
                             np.concatenate((r1.h_hat, r2.h_hat)), np.concatenate((r1.h_hat_dot, r2.h_hat_dot)),
                             np.concatenate((r1.psi1, r2.psi1)), np.concatenate((r1.sample_margin, r2.sample_margin)))
        return rows, np.concatenate((w1, w2)), {k: np.concatenate((x1[k], x2[k])) for k in x1}

    def drop_implied(self, A: np.ndarray, b: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     scale: np.ndarray | None = None) -> np.ndarray:
        """Neutralise (A = 0, b = −1) the first R pair rows of A, b that the box lo ≤ M⁻¹u ≤ hi
        implies (`implied_rows`); returns the mask. Nothing is dropped with prune=False."""
        R = w.shape[0] * (1 if scale is None else len(scale))
        if not self.prune:
            self.n_pruned = 0
            return np.zeros(R, dtype=bool)
        mask = implied_rows(w, b[:R], lo, hi, scale)
        A[:R][mask] = 0.0
        b[:R][mask] = -1.0
        self.n_pruned = int(mask.sum())
        return mask

    def solve(self, qp: Any, u_nom: np.ndarray, A: np.ndarray, b: np.ndarray, brake: np.ndarray,
              limits_first: bool = False) -> Any:
        """``qp.solve`` (a `safety.qp.SafetyQP`) on the rows that were not dropped: a dropped row
        (A = 0, b = −1) holds for every torque, so the solution is the same, and a solver that
        works on every row (the relaxed QP, PIQP) then sees only those that can be active. One
        SafetyQP per row count, built on first use with the filter's settings. The pair rows go
        first (``qp.priority_rows`` of them, relaxed last): ``limits_first`` says that A, b hold
        the joint-limit rows first (the compiled step's layout), which are then moved behind."""
        if limits_first and qp.priority_rows is not None:
            L = A.shape[0] - qp.priority_rows
            A = np.concatenate((A[L:], A[:L]))
            b = np.concatenate((b[L:], b[:L]))
        keep = ~((b == -1.0) & ~np.any(A, axis=1))
        m = int(keep.sum())
        if m == A.shape[0]:
            return qp.solve(u_nom, A, b, brake=brake)
        # only barrier rows are dropped: the kept ones still come first, and are relaxed last
        pr = None if qp.priority_rows is None else m - (A.shape[0] - qp.priority_rows)
        cache = self.__dict__.setdefault("_qps", {})
        q = cache.get((m, pr))
        if q is None:
            from esocbf_gym.safety.qp import SafetyQP

            q = cache[(m, pr)] = SafetyQP(qp.n, m, qp.lb, qp.ub, solver=qp.solver, fast_path=qp.fast_path,
                                          slack_weight=qp.slack_weight, priority_rows=pr)
        return q.solve(u_nom, A[keep], b[keep], brake=brake)
