r"""The certified pair rows, compiled (numba): `esocbf_gym.safety.pair_rows.pair_terms`,
`certified_pair_rows` and `implied_rows` in one pass over the pairs (same formulas and order,
see there; tests/test_whole_arm_compiled.py checks them against the Python functions).
Importing this module needs numba.
"""

from __future__ import annotations

import math

import numba as nb

from esocbf_gym._numba import _JIT
from esocbf_gym.models._point_kernels import point_terms_kernel


@nb.njit(**_JIT)
def _pair_phi(kind, par, o, p0, p1, p2, r_s, reach, out):
    """φ, ∇φ/2 (= e), the Lipschitz constant λ of e and whether ‖∇φ‖ = 1, for the sphere centre p
    against obstacle o (pair_rows.pair_terms); out[0] = h, out[1:4] = e, out[4] = λ, out[5] = unit."""
    k = kind[o]
    if k == 0:
        e0 = p0 - par[o, 0]
        e1 = p1 - par[o, 1]
        e2 = p2 - par[o, 2]
        R = par[o, 9] + r_s
        out[0] = e0 * e0 + e1 * e1 + e2 * e2 - R * R
        out[1] = e0
        out[2] = e1
        out[3] = e2
        out[4] = 1.0
        out[5] = 0.0
    elif k == 1:
        out[0] = p0 * par[o, 0] + p1 * par[o, 1] + p2 * par[o, 2] - par[o, 3] - r_s
        out[1] = 0.5 * par[o, 0]
        out[2] = 0.5 * par[o, 1]
        out[3] = 0.5 * par[o, 2]
        out[4] = 0.0
        out[5] = 1.0
    else:
        d0 = p0 - par[o, 0]
        d1 = p1 - par[o, 1]
        d2 = p2 - par[o, 2]
        # box frame x = Rᵀ(p − c), rotation row-major in par[3:12]
        x0 = par[o, 3] * d0 + par[o, 6] * d1 + par[o, 9] * d2
        x1 = par[o, 4] * d0 + par[o, 7] * d1 + par[o, 10] * d2
        x2 = par[o, 5] * d0 + par[o, 8] * d1 + par[o, 11] * d2
        b0, b1, b2 = par[o, 12], par[o, 13], par[o, 14]
        f0 = x0 - (b0 if x0 > b0 else (-b0 if x0 < -b0 else x0))
        f1 = x1 - (b1 if x1 > b1 else (-b1 if x1 < -b1 else x1))
        f2 = x2 - (b2 if x2 > b2 else (-b2 if x2 < -b2 else x2))
        dist = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        if dist > 0.0:
            u0, u1, u2 = f0 / dist, f1 / dist, f2 / dist
            hc = dist
        else:  # inside the core: the nearest face
            g0, g1, g2 = abs(x0) - b0, abs(x1) - b1, abs(x2) - b2
            u0 = 0.0
            u1 = 0.0
            u2 = 0.0
            if g0 >= g1 and g0 >= g2:
                u0 = 1.0 if x0 >= 0 else -1.0
                hc = g0
            elif g1 >= g2:
                u1 = 1.0 if x1 >= 0 else -1.0
                hc = g1
            else:
                u2 = 1.0 if x2 >= 0 else -1.0
                hc = g2
        out[0] = hc - par[o, 15] - r_s
        out[1] = 0.5 * (par[o, 3] * u0 + par[o, 4] * u1 + par[o, 5] * u2)
        out[2] = 0.5 * (par[o, 6] * u0 + par[o, 7] * u1 + par[o, 8] * u2)
        out[3] = 0.5 * (par[o, 9] * u0 + par[o, 10] * u1 + par[o, 11] * u2)
        dm = hc - reach
        if dm < 0.5 * par[o, 15]:
            dm = 0.5 * par[o, 15]
        out[4] = 0.5 / dm
        out[5] = 1.0


@nb.njit(inline="always", **_JIT)
def _chain_mul(rho, s, x, out):
    """out = ρ2 x for the chain bounds ρ2_ab = ρ_max(a,b) of sphere s (`robust.ChainGeometry.from_rho`):
    (ρ2 x)_a = ρ_a Σ_{c≤a} x_c + Σ_{c>a} ρ_c x_c, in O(n)."""
    n = x.shape[0]
    tail = 0.0
    for a in range(n - 1, -1, -1):
        out[a] = tail
        tail += rho[s, a] * x[a]
    head = 0.0
    for a in range(n):
        head += x[a]
        out[a] += rho[s, a] * head


@nb.njit(**_JIT)
def certified_pair_rows_kernel(P, joints, offs, pt_p, pt_J, pt_Jdv, pt_W, RM, ev, iv, a_bar, cs, sph, obi, r_s,
                               kind, par, rho, L2, A, b, diag, sc, JM, res):
    """The protected spheres' kinematics at the row configuration (`models._point_kernels`, into
    pt_p, pt_J, pt_Jdv) and the rows of `pair_rows.certified_pair_rows` into A[:2N], b[:2N]
    (N = sph.size pairs), with the rows the box lo ≤ M⁻¹u ≤ hi implies neutralised (A = 0, b = −1)
    when cs[3] > 0; h₋, ḣ₋, ψ1₋ and the inter-sample margin per pair into diag (4, N).

    RM = M(q_r)⁻¹; ev, iv: the rows q_r, v_r, d_r, e_q, e_v, e_d, jerk, n_M, lo, hi of ev are
    ev[iv[0]], …, ev[iv[9]]; a_bar: the accelerations the rows assume; cs = (dt, k1, k2, prune);
    the chain bounds are those of `robust.ChainGeometry.from_rho` (ρ2_ab = ρ_max(a,b),
    ρ3_abc = ρ_max(a,b,c)), evaluated from rho (S, n) in O(n) per sphere; sc: (S, 8 + 3n) and
    JM: (S, 3, n) scratch; res: 6 floats. Returns the number of rows dropped."""
    q_r = ev[iv[0]]
    v_r = ev[iv[1]]
    d_r = ev[iv[2]]
    e_q = ev[iv[3]]
    e_v = ev[iv[4]]
    e_d = ev[iv[5]]
    jerk = ev[iv[6]]
    n_M = ev[iv[7]]
    lo = ev[iv[8]]
    hi = ev[iv[9]]
    dt, k1, k2 = cs[0], cs[1], cs[2]
    prune = cs[3] > 0.0
    point_terms_kernel(P, q_r, v_r, joints, offs, pt_p, pt_J, pt_Jdv, pt_W)
    p, J, Jdv = pt_p, pt_J, pt_Jdv
    h, hd, psi1, smargin = diag[0], diag[1], diag[2], diag[3]
    S = p.shape[0]
    n = v_r.shape[0]
    N = sph.shape[0]
    vv = 0.0
    ee = 0.0
    for i in range(n):
        vv += v_r[i] * v_r[i]
        ee += e_v[i] * e_v[i]
    vn = math.sqrt(vv)
    evn = math.sqrt(ee)
    # per sphere: r_p, L3, r_pT, P1, P2, P3 (sc[:, 0:6]), ρ2 e_q (sc[:, 8:8+n]), ρ2 eqT (sc[:, 8+n:8+2n]);
    # V = |v_r| + e_v + ā dt, eqT = e_q + V dt and scratch in the last rows' spare columns
    V = sc[0, 8 + 2 * n:8 + 3 * n]
    for a in range(n):
        V[a] = abs(v_r[a]) + e_v[a] + a_bar[a] * dt
    for s in range(S):
        r_p = 0.0
        r_pT = 0.0
        for a in range(n):
            r_p += rho[s, a] * e_q[a]
            r_pT += rho[s, a] * (e_q[a] + V[a] * dt)
        t_eq = sc[s, 8:8 + n]
        t_eqT = sc[s, 8 + n:8 + 2 * n]
        _chain_mul(rho, s, e_q, t_eq)
        # ρ2 eqT = ρ2 e_q + dt ρ2 V (linear)
        _chain_mul(rho, s, V, t_eqT)
        VrV = 0.0
        w_v = 0.0
        w_a = 0.0
        L3s = 0.0
        for a in range(n):
            VrV += V[a] * t_eqT[a]  # Vᵀρ2V (t_eqT holds ρ2 V here)
        for a in range(n):
            t_eqT[a] = t_eq[a] + dt * t_eqT[a]
            w_v += t_eqT[a] * V[a]
            w_a += t_eqT[a] * a_bar[a]
            # L3² = Σ_ab (Σ_c ρ_max(a,b,c) e_q,c)² = Σ_m (2m + 1)(ρ2 e_q)_m²
            L3s += (2.0 * a + 1.0) * t_eq[a] * t_eq[a]
        # Vᵀρ2ā and ρ3[V, V, V] = Σ_m ρ_m (S_m³ − S_{m−1}³), S_m = Σ_{a≤m} V_a
        Vra = 0.0
        tail = 0.0
        head = 0.0
        cub = 0.0
        Sm = 0.0
        for a in range(n - 1, -1, -1):
            Vra += V[a] * tail
            tail += rho[s, a] * a_bar[a]
        for a in range(n):
            head += a_bar[a]
            Vra += V[a] * rho[s, a] * head
            S0 = Sm
            Sm += V[a]
            cub += rho[s, a] * (Sm * Sm * Sm - S0 * S0 * S0)
        Jv0 = 0.0
        Jv1 = 0.0
        Jv2 = 0.0
        p1 = 0.0
        ra = 0.0
        for a in range(n):
            Jv0 += J[s, 0, a] * v_r[a]
            Jv1 += J[s, 1, a] * v_r[a]
            Jv2 += J[s, 2, a] * v_r[a]
            col = math.sqrt(J[s, 0, a] ** 2 + J[s, 1, a] ** 2 + J[s, 2, a] ** 2)
            p1 += col * (e_v[a] + a_bar[a] * dt)
            ra += rho[s, a] * a_bar[a]
        sc[s, 0] = r_p
        sc[s, 1] = math.sqrt(L3s)
        sc[s, 2] = r_pT
        sc[s, 3] = math.sqrt(Jv0 * Jv0 + Jv1 * Jv1 + Jv2 * Jv2) + p1 + w_v
        sc[s, 4] = ra + w_a + VrV
        sc[s, 5] = 3.0 * Vra + cub
        for r in range(3):
            for c in range(n):
                t = 0.0
                for d in range(n):
                    t += J[s, r, d] * RM[d, c]
                JM[s, r, c] = t
    k12 = k1 * k2
    ks = k1 + k2
    c2 = 1.0 + dt * ks
    dropped = 0
    for i in range(N):
        s = sph[i]
        o = obi[i]
        _pair_phi(kind, par, o, p[s, 0], p[s, 1], p[s, 2], r_s[s], sc[s, 2], res)
        e0, e1, e2 = res[1], res[2], res[3]
        lam = res[4]
        unit = res[5] > 0.0
        en = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        r_p = sc[s, 0]
        L3 = sc[s, 1]
        moving = kind[o] == 0
        cd0 = par[o, 3] if moving else 0.0
        cd1 = par[o, 4] if moving else 0.0
        cd2 = par[o, 5] if moving else 0.0
        ca0 = par[o, 6] if moving else 0.0
        ca1 = par[o, 7] if moving else 0.0
        ca2 = par[o, 8] if moving else 0.0
        vmax = par[o, 10] if moving else 0.0
        amax = par[o, 11] if moving else 0.0
        jmax = par[o, 12] if moving else 0.0
        cdn = math.sqrt(cd0 * cd0 + cd1 * cd1 + cd2 * cd2)
        cddn = math.sqrt(ca0 * ca0 + ca1 * ca1 + ca2 * ca2)
        de_T = lam * sc[s, 2] + vmax * dt
        E = en if unit else en + de_T
        gv = 0.0
        ag_ev = 0.0
        dg_v = 0.0
        ag_ed = 0.0
        dg_a = 0.0
        gd = 0.0
        gTj = 0.0
        wmin = 0.0
        for a in range(n):
            ga = e0 * J[s, 0, a] + e1 * J[s, 1, a] + e2 * J[s, 2, a]
            ag = abs(ga)
            dga = sc[s, 8 + a] * en + rho[s, a] * lam * r_p
            gv += ga * v_r[a]
            ag_ev += ag * e_v[a]
            dg_v += dga * (abs(v_r[a]) + e_v[a])
            ag_ed += ag * (e_d[a] + n_M[a])
            dg_a += dga * a_bar[a]
            gd += ga * d_r[a]
            gTj += (ag + sc[s, 8 + n + a] * E + rho[s, a] * de_T) * jerk[a]
            w = 2.0 * ga
            wmin += w * lo[a] if w * lo[a] < w * hi[a] else w * hi[a]
            A[i, a] = 2.0 * (e0 * JM[s, 0, a] + e1 * JM[s, 1, a] + e2 * JM[s, 2, a])
            A[N + i, a] = c2 * A[i, a]
        hi_ = res[0] - 2.0 * en * r_p
        hdi = (2.0 * gv - 2.0 * ag_ev - 2.0 * dg_v - 2.0 * (e0 * cd0 + e1 * cd1 + e2 * cd2) - 2.0 * r_p * cdn)
        robust = (2.0 * ag_ed + 2.0 * dg_a + 2.0 * en * L2[s] * (2.0 * vn * evn + evn * evn)
                  + 2.0 * (lam * r_p * L2[s] + (en + lam * r_p) * L3) * (vn + evn) * (vn + evn) + 2.0 * r_p * cddn)
        l2f = (2.0 * (e0 * Jdv[s, 0] + e1 * Jdv[s, 1] + e2 * Jdv[s, 2]) + 2.0 * gd
               - 2.0 * (e0 * ca0 + e1 * ca1 + e2 * ca2) - robust)
        P1 = sc[s, 3]
        P2 = sc[s, 4]
        H3 = 2.0 * lam * (P1 + vmax) * (P2 + amax) + 2.0 * gTj + 2.0 * E * (sc[s, 5] + jmax)
        G_abs = 2.0 * E * (P2 + (amax if vmax > 0.0 else 0.0))
        m2 = 0.5 * dt * dt * (k12 * (G_abs + 2.0 * robust) + H3 * (ks + k12 * dt))
        b1 = m2 - l2f - ks * hdi - k12 * hi_
        b2 = m2 + dt * H3 - c2 * l2f - (ks + dt * k12) * hdi - k12 * hi_
        b[i] = b1
        b[N + i] = b2
        h[i] = hi_
        hd[i] = hdi
        psi1[i] = hdi + k1 * hi_
        smargin[i] = dt * H3 + m2
        if prune:
            if wmin >= b1 + 1e-9 * (1.0 + abs(b1)):
                for a in range(n):
                    A[i, a] = 0.0
                b[i] = -1.0
                dropped += 1
            if c2 * wmin >= b2 + 1e-9 * (1.0 + abs(b2)):
                for a in range(n):
                    A[N + i, a] = 0.0
                b[N + i] = -1.0
                dropped += 1
    return dropped
