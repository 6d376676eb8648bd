"""Margins: from an observer error bound to the metres added to an obstacle radius.

The barrier of eq. 28 inflates each sphere by a margin m(t) ≥ 0 (metres). This module turns the
observer's error bound into m(t), ṁ(t), m̈(t) on the control grid, once per episode, so that the
per-step filter only indexes arrays.

Modes
-----
``"paper"``
    m(t) = γ(δ, t) of eq. 20 (eq. 26 with the predictive ESO), exactly as the paper's eq. 28 does.
    γ bounds the joint-space state error ‖x − x̂‖ (rad and rad/s mixed), not a Cartesian
    distance, so this mode reproduces the paper but guarantees nothing in metres.
``"sound"``
    m(t) = Σ_k ρ_k γ_q,k(t), with γ_q,k the sound per-joint position-error bound
    (bounds.SoundBound, which keeps the forcing term with δ_d) and ρ_k a global Lipschitz
    constant of the end-effector point with respect to joint k (`joint_lipschitz`). Then
    ‖p(q) − p(ẑ1)‖ ≤ m(t) whenever the bound holds, so ĥ(ẑ1) ≥ 0 implies h(q) ≥ 0: safety of
    the estimate's barrier transfers to the true arm. The barrier's second derivative also gets
    the velocity-error term the frozen-z̃1 Lie derivative of the paper omits (see
    `barriers.velocity_error_robustness`).
``"none"``
    m = 0: the plain HOCBF on the estimates (no robustness).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class MarginTable:
    """m, ṁ, m̈ (metres, m/s, m/s²) on the control grid t_k = k·dt, plus the per-joint velocity
    error bound (rad/s) the sound mode's robustness term needs (zeros otherwise).

    Indexing past the end returns the last entry with zero derivatives: every bound here is
    non-increasing towards a constant after its transient, and the tables are made long enough
    for the transient to have died out (see `ESOCBFSafetyFilter`)."""

    m: np.ndarray
    m_dot: np.ndarray
    m_ddot: np.ndarray
    vel_bound: np.ndarray  # (T, n)

    def at(self, k: int) -> tuple[float, float, float, np.ndarray]:
        last = self.m.shape[0] - 1
        if k >= last:
            return float(self.m[last]), 0.0, 0.0, self.vel_bound[last]
        return float(self.m[k]), float(self.m_dot[k]), float(self.m_ddot[k]), self.vel_bound[k]


def joint_lipschitz(joint_origins: np.ndarray, ee_point: np.ndarray) -> np.ndarray:
    """ρ_k: bound on ‖∂p/∂q_k‖ valid in every configuration of a serial revolute chain.

    Rotating joint k by Δ moves the end-effector point along an arc of radius equal to its
    distance to axis k, which is at most its distance to joint k's origin, which in turn is at
    most the summed link offsets from joint k to the point (triangle inequality along the chain,
    configuration independent). Hence ‖p(q) − p(q')‖ ≤ Σ_k ρ_k |q_k − q'_k|.

    Parameters
    ----------
    joint_origins : (n, 3) positions of the joint origins in any one configuration (m).
    ee_point : (3,) position of the end-effector point in the same configuration (m).
    """
    pts = np.vstack([np.asarray(joint_origins, float), np.asarray(ee_point, float)[None, :]])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    return np.cumsum(seg[::-1])[::-1]


def _derivatives(y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    d1 = np.gradient(y, dt, edge_order=2)
    d2 = np.gradient(d1, dt, edge_order=2)
    return d1, d2


def paper_margin_table(gamma: np.ndarray, gamma_dot: np.ndarray | None, gamma_ddot: np.ndarray | None,
                       dt: float, n: int) -> MarginTable:
    """m = γ(δ, t) (eq. 20 / eq. 26); derivatives analytic when given, else by differences."""
    gamma = np.asarray(gamma, float)
    if gamma_dot is None or gamma_ddot is None:
        gamma_dot, gamma_ddot = _derivatives(gamma, dt)
    return MarginTable(gamma, np.asarray(gamma_dot, float), np.asarray(gamma_ddot, float),
                       np.zeros((gamma.shape[0], n)))


def sound_margin_table(position_bound: np.ndarray, velocity_bound: np.ndarray, rho: np.ndarray,
                       dt: float) -> MarginTable:
    """m = Σ_k ρ_k γ_q,k(t) from per-joint bounds (T, n) tabulated on the control grid.

    The derivatives are taken by second-order differences of the tabulated (smooth, analytic)
    bound, once per table, which is exact to O(dt²) and never runs in the control loop."""
    position_bound = np.asarray(position_bound, float)
    m = position_bound @ np.asarray(rho, float)
    m_dot, m_ddot = _derivatives(m, dt)
    return MarginTable(m, m_dot, m_ddot, np.asarray(velocity_bound, float))


def zero_margin_table(n: int) -> MarginTable:
    z = np.zeros(1)
    return MarginTable(z, z.copy(), z.copy(), np.zeros((1, n)))
