"""The predetermined reference trajectory of PandaObstacle-v0 (Cartesian and joint space).

The end-effector path is a straight line from p(q0) through a via point (by default the paper's
obstacle centre) to a goal beyond it, traversed with a minimum-jerk (quintic) time law after an
initial hold, then held. The joint-space counterpart is

    q_ref(t) = argmin_q ||q - q0||^2  subject to  p(q) = p_ref(t),

solved once by Newton / least-squares IK with a null-space pull to q0 along the path parameter s;
since p_ref(t) = p0 + s(t) (p_goal - p0), q_ref(t) = Q(s(t)) and its derivatives follow exactly
from the chain rule, q' = Q'(s) s', q'' = Q''(s) s'^2 + Q'(s) s'', with Q interpolated by a
quintic spline in s. Velocities and accelerations are therefore zero at both ends of the motion.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np
from scipy.interpolate import make_interp_spline

__all__ = ["Reference", "ReferenceSample", "make_line_reference", "min_jerk"]


class ReferenceSample(NamedTuple):
    """The reference at one instant: p (3,) m, q (n,) rad, qd (n,) rad/s, qdd (n,) rad/s^2."""

    p: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference tabulated on the environment's time grid ``times[k] = k dt``.

    | attribute | shape | unit |
    |---|---|---|
    | `times` | (T,) | s |
    | `p`, `pd` | (T, 3) | m, m/s (end-effector point) |
    | `q`, `qd`, `qdd` | (T, n) | rad, rad/s, rad/s^2 |
    | `dt` | float | s |
    | `t_start`, `t_end` | float | s: the motion happens in [t_start, t_end], holds elsewhere |
    | `via`, `goal` | (3,) | m |

    Arrays are read-only and may be shared between environments. Index ``k`` corresponds to the
    state after ``k`` environment steps.
    """

    times: np.ndarray
    p: np.ndarray
    pd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    dt: float
    t_start: float
    t_end: float
    via: np.ndarray
    goal: np.ndarray

    def index(self, t: float) -> int:
        """Nearest grid index for time t, clamped to the table (holds before 0 and after the end)."""
        k = int(round(t / self.dt))
        return min(max(k, 0), len(self.times) - 1)

    def at(self, t: float) -> ReferenceSample:
        """The reference at time t (linear interpolation between grid points; held outside)."""
        last = len(self.times) - 1
        x = t / self.dt
        if x <= 0.0:
            k, w = 0, 0.0
        elif x >= last:
            k, w = last, 0.0
        else:
            k = int(np.floor(x))
            w = x - k
        if w == 0.0 or k >= last:
            return ReferenceSample(self.p[k].copy(), self.q[k].copy(), self.qd[k].copy(), self.qdd[k].copy())

        def lerp(a: np.ndarray) -> np.ndarray:
            return (1.0 - w) * a[k] + w * a[k + 1]

        return ReferenceSample(lerp(self.p), lerp(self.q), lerp(self.qd), lerp(self.qdd))


def min_jerk(t: np.ndarray, t0: float, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic time law s(t) in [0, 1] and its first two time derivatives."""
    tau = np.clip((np.asarray(t, dtype=np.float64) - t0) / duration, 0.0, 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    sd = 30 * tau**2 * (1 - tau) ** 2 / duration
    sdd = 60 * tau * (1 - tau) * (1 - 2 * tau) / duration**2
    return s, sd, sdd


def _ik_path(
    model: mujoco.MjModel,
    site_id: int,
    q0: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    n_nodes: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Q(s) at n_nodes values of s in [0, 1]: min ||q - q0|| with p(q) = p0 + s (p1 - p0)."""
    data = mujoco.MjData(model)
    nv = model.nv
    jac = np.zeros((3, nv))
    s_nodes = np.linspace(0.0, 1.0, n_nodes)
    Q = np.empty((n_nodes, nv))
    q = q0.copy()
    eye = np.eye(nv)
    for i, s in enumerate(s_nodes):
        target = p0 + s * (p1 - p0)
        for _ in range(100):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_jacSite(model, data, jac, None, site_id)
            err = target - data.site_xpos[site_id]
            # Exact pseudo-inverse step plus null-space pull: its fixed point is the KKT point of
            # min ||q - q0||^2 s.t. p(q) = target, so Q(s) is a smooth function of s.
            jp = np.linalg.pinv(jac)
            dq = jp @ err + (eye - jp @ jac) @ (q0 - q)
            q = q + dq
            if np.linalg.norm(dq) < 1e-13 and np.linalg.norm(err) < 1e-13:
                break
        else:
            raise RuntimeError(f"reference IK did not converge at s={s:.4f} (target {target})")
        Q[i] = q
    return s_nodes, Q


@functools.lru_cache(maxsize=16)
def _cached_path(model_path: str, site_name: str, q0: tuple[float, ...], goal: tuple[float, ...]):
    """p0, the IK nodes Q(s) and their quintic spline: the geometry of the path, independent of
    its timing, so references that differ only in t_start / duration share one IK solve."""
    model = mujoco.MjModel.from_xml_path(model_path)
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site_name)
    q0a = np.array(q0)
    data = mujoco.MjData(model)
    data.qpos[:] = q0a
    mujoco.mj_kinematics(model, data)
    p0 = data.site_xpos[site_id].copy()
    s_nodes, Q = _ik_path(model, site_id, q0a, p0, np.array(goal), n_nodes=401)
    spline = make_interp_spline(s_nodes, Q, k=5)
    Q.setflags(write=False)  # shared by every cached reference
    return p0, Q, spline, spline.derivative(1), spline.derivative(2)


@functools.lru_cache(maxsize=16)
def _cached_reference(
    model_path: str,
    site_name: str,
    q0: tuple[float, ...],
    via: tuple[float, ...],
    goal: tuple[float, ...],
    t_start: float,
    duration: float,
    t_total: float,
    dt: float,
) -> Reference:
    p0, Q, spline, d1, d2 = _cached_path(model_path, site_name, q0, goal)
    p0 = p0.copy()
    p1 = np.array(goal)

    n_steps = int(round(t_total / dt))
    times = np.arange(n_steps + 1) * dt
    s, sd, sdd = min_jerk(times, t_start, duration)
    q = spline(s)
    qs, qss = d1(s), d2(s)
    qd = qs * sd[:, None]
    qdd = qss * (sd**2)[:, None] + qs * sdd[:, None]
    # Outside the motion the spline's value at the end nodes is the IK solution itself.
    q[s <= 0.0] = Q[0]
    q[s >= 1.0] = Q[-1]
    p = p0 + s[:, None] * (p1 - p0)
    pd = sd[:, None] * (p1 - p0)

    arrays = {}
    for name, arr in (("times", times), ("p", p), ("pd", pd), ("q", q), ("qd", qd), ("qdd", qdd)):
        arr = np.ascontiguousarray(arr, dtype=np.float64)
        arr.setflags(write=False)
        arrays[name] = arr
    via_a, goal_a = np.array(via), p1.copy()
    via_a.setflags(write=False)
    goal_a.setflags(write=False)
    return Reference(
        dt=dt, t_start=t_start, t_end=t_start + duration, via=via_a, goal=goal_a, **arrays
    )


def make_line_reference(
    model_path: str,
    site_name: str,
    q0: np.ndarray,
    via: np.ndarray,
    overshoot: float,
    t_start: float,
    duration: float,
    t_total: float,
    dt: float,
    goal: np.ndarray | None = None,
) -> Reference:
    """Straight-line reference p(q0) -> via -> goal, goal = via + overshoot * unit(via - p(q0)).

    If `goal` is given it is used as is (the path then passes through `via` only if the three
    points are collinear). Results are cached: environments with the same parameters share one
    (read-only) `Reference`.
    """
    via = np.asarray(via, dtype=np.float64)
    if goal is None:
        model = mujoco.MjModel.from_xml_path(model_path)
        data = mujoco.MjData(model)
        data.qpos[:] = q0
        mujoco.mj_kinematics(model, data)
        p0 = data.site(site_name).xpos.copy()
        direction = via - p0
        norm = np.linalg.norm(direction)
        if norm < 1e-9:
            raise ValueError("reference_via must differ from the initial end-effector position")
        goal = via + overshoot * direction / norm
    return _cached_reference(
        model_path,
        site_name,
        tuple(float(x) for x in q0),
        tuple(float(x) for x in via),
        tuple(float(x) for x in goal),
        float(t_start),
        float(duration),
        float(t_total),
        float(dt),
    )
