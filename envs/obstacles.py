"""Obstacles of the Panda scenes and their barrier functions h (base frame, SI units).

Every obstacle gives the barrier of a *sphere* of radius ``radius`` >= 0 centred at p (a radius of
0 is the paper's end-effector point), its derivatives in p and t, and its parameters as plain
arrays, so that a filter's rows can be built from them and tested against them:

| class | parameters | h(p, t) for a sphere of radius r_s | unit | ∇h | ∇²h |
|---|---|---|---|---|---|
| `Obstacle` (static sphere) | centre c, radius r | ``|p - c|^2 - (r + r_s)^2`` (the paper's eq. 27 for r_s = 0) | m² | 2 e | 2 I |
| `MovingSphere` | c(t), ċ(t), c̈(t) of a known `path`, radius r | ``|p - c(t)|^2 - (r + r_s)^2`` | m² | 2 e | 2 I |
| `Plane` | unit normal n (towards the free side), offset d | ``n·p - d - r_s`` (free side: n·p > d) | m | n | 0 |
| `Box` | centre, rotation R, half-extents b, rounding ρ > 0 | ``dist(p, core box) - ρ - r_s`` | m | R û | R (D - û ûᵀ) Rᵀ / dist |

with e = p - c, û the unit vector from the core box's closest point to p and D the diagonal of
the axes on which p lies beyond the core box (box-frame). The moving sphere's time terms:
``∂h/∂t = -2 eᵀċ``, ``∂∇h/∂t = -2 ċ``, ``∂²h/∂t² = 2 |ċ|^2 - 2 eᵀc̈``; along a trajectory
p(t) of the sphere's centre

    ḣ = ∇hᵀ ṗ + ∂h/∂t,      ḧ = ṗᵀ ∇²h ṗ + ∇hᵀ p̈ + 2 ṗᵀ ∂∇h/∂t + ∂²h/∂t²,

with ṗ = J q̇ and p̈ = J q̈ + J̇ q̇ (`esocbf_gym.models.points`). `BarrierTerms` holds all of it.

Why these barriers
------------------
* Sphere: the paper's squared form (smooth everywhere, constant Hessian).
* Plane: the signed distance itself: linear in p, so ḧ has no curvature term; a squared form
  would have a zero gradient on the plane for the end-effector point (r_s = 0).
* Box: the distance to the *core* box minus the rounding ρ, i.e. the exact signed distance to
  the box rounded by ρ (the Minkowski sum of the core and a ball of radius ρ). On the safe set
  (dist >= ρ + r_s > 0) it is C¹ with a unit gradient and a Lipschitz gradient: its Hessian
  is piecewise continuous (0 on a face region, cylinder-like on an edge, sphere-like on a
  corner) with norm <= 1 / (ρ + r_s) (`hessian_bound`). A sharp box (ρ = 0) would make that
  bound infinite at its edges for the end-effector point, so ρ > 0 is required. The Hessian
  jumps where p crosses from a face region to an edge region: rows that need ḧ continuous in
  time get a bounded, piecewise-continuous term there, which is why the bound is given.
* Moving sphere: the static sphere with a known centre trajectory; ``speed_bound`` and
  ``accel_bound`` bound |ċ| and |c̈| (for pruning far pairs and for certified margins).

The filter (`esocbf_gym.filter`) reads every kind: a static sphere and the end-effector point
take the paper's rows (`Obstacle` keeps the ``center``/``radius`` attributes they read); a plane,
a box or a moving sphere — or any obstacle with the arm's collision spheres — takes the pair rows
of `esocbf_gym.safety.pair_rows` (docs/whole_arm.md). The other classes deliberately have no
``center``/``radius``, so that nothing reads them as a static sphere by mistake.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BarrierTerms",
    "ObstacleBase",
    "Obstacle",
    "MovingSphere",
    "Plane",
    "Box",
    "Path",
    "MinJerkPath",
    "SinusoidPath",
    "barrier_along",
    "parse_obstacle_list",
]

FloatArray = NDArray[np.float64]
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


def _frozen(a: object) -> FloatArray:
    arr = np.array(a, dtype=np.float64, copy=True)
    arr.setflags(write=False)
    return arr


def _point(x: Any, name: str) -> FloatArray:
    try:
        a = np.asarray(x, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be 3 numbers (m), got {x!r}") from exc
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be 3 finite numbers (m), got {x!r}")
    return a


def _positive(x: Any, name: str, *, zero_ok: bool = False) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {x!r}") from exc
    if not math.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
        raise ValueError(f"{name} must be finite and {'>=' if zero_ok else '>'} 0, got {x!r}")
    return v


class BarrierTerms(NamedTuple):
    """h and its derivatives at (p, t) for a sphere of a given radius (see module docs).

    | field | shape | unit (sphere / plane, box) |
    |---|---|---|
    | h | float | m² / m |
    | grad | (3,) | m / - : ∂h/∂p |
    | hess | (3, 3) | - / 1/m : ∂²h/∂p² |
    | h_t | float | m²/s / m/s : ∂h/∂t |
    | grad_t | (3,) | m/s / 1/s : ∂²h/∂p∂t |
    | h_tt | float | m²/s² / m/s² : ∂²h/∂t² |
    """

    h: float
    grad: FloatArray
    hess: FloatArray
    h_t: float
    grad_t: FloatArray
    h_tt: float


def barrier_along(terms: BarrierTerms, pd: ArrayLike, pdd: ArrayLike) -> tuple[float, float, float]:
    """(h, ḣ, ḧ) along a trajectory of the sphere's centre with velocity ṗ (m/s) and
    acceleration p̈ (m/s²) at this instant (module docs)."""
    pd = np.asarray(pd, dtype=np.float64)
    pdd = np.asarray(pdd, dtype=np.float64)
    hd = float(terms.grad @ pd) + terms.h_t
    hdd = float(pd @ terms.hess @ pd + terms.grad @ pdd + 2.0 * terms.grad_t @ pd) + terms.h_tt
    return terms.h, hd, hdd


class ObstacleBase(ABC):
    """What every obstacle provides (module docs)."""

    #: "sphere", "moving_sphere", "plane" or "box"
    kind: str = ""
    #: whether h depends on t
    time_varying: bool = False

    @abstractmethod
    def terms(self, p: ArrayLike, radius: float = 0.0, t: float = 0.0) -> BarrierTerms:
        """`BarrierTerms` of a sphere of `radius` (m) centred at p (3,) at time t (s)."""

    @abstractmethod
    def barrier_batch(self, points: FloatArray, radii: FloatArray, t: float = 0.0) -> FloatArray:
        """h of S spheres (centres (S, 3), radii (S,)) at time t; (S,)."""

    @abstractmethod
    def signed_distance(self, points: FloatArray, t: float = 0.0) -> FloatArray:
        """Signed distance (m, < 0 inside) of points (S, 3) to the obstacle at time t."""

    @abstractmethod
    def hessian_bound(self, radius: float = 0.0) -> float:
        """Upper bound of ||∂²h/∂p²|| (spectral norm) over the safe set of a sphere of `radius`."""

    @abstractmethod
    def params(self, t: float = 0.0) -> dict[str, Any]:
        """The obstacle at time t as plain numbers/arrays (what a compiled row reads)."""

    def h(self, p: ArrayLike, radius: float = 0.0, t: float = 0.0) -> float:
        """Barrier value of a sphere of `radius` (m) centred at p (3,) at time t (s)."""
        return float(self.barrier_batch(np.asarray(p, dtype=np.float64).reshape(1, 3), np.array([float(radius)]), t)[0])

    @property
    def speed_bound(self) -> float:
        """Upper bound of the obstacle's speed, m/s (0 for a static obstacle)."""
        return 0.0

    @property
    def accel_bound(self) -> float:
        """Upper bound of the obstacle's acceleration, m/s² (0 for a static obstacle)."""
        return 0.0


# ----------------------------------------------------------------------------------- spheres
def _sphere_terms(p: ArrayLike, c: FloatArray, cd: FloatArray, cdd: FloatArray, R: float) -> BarrierTerms:
    e = np.asarray(p, dtype=np.float64) - c
    return BarrierTerms(
        h=float(e @ e - R * R),
        grad=2.0 * e,
        hess=2.0 * np.eye(3),
        h_t=float(-2.0 * e @ cd),
        grad_t=-2.0 * cd,
        h_tt=float(2.0 * cd @ cd - 2.0 * e @ cdd),
    )


@dataclass(frozen=True, eq=False)
class Obstacle(ObstacleBase):
    """A static sphere: h = ||p - center||^2 - (radius + r_s)^2 >= 0 (paper eq. 27 for r_s = 0)."""

    center: np.ndarray  # (3,), m, base frame
    radius: float  # m

    kind = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _frozen(self.center))
        object.__setattr__(self, "radius", float(self.radius))

    def h(self, p: ArrayLike, radius: float = 0.0, t: float = 0.0) -> float:
        """Barrier value ||p - c||^2 - (r + radius)^2 of a sphere of `radius` at p (3,)."""
        e = np.asarray(p, dtype=np.float64) - self.center
        R = self.radius + float(radius)
        return float(e @ e - R**2)

    def terms(self, p: ArrayLike, radius: float = 0.0, t: float = 0.0) -> BarrierTerms:
        return _sphere_terms(p, self.center, _ZERO3, _ZERO3, self.radius + float(radius))

    def barrier_batch(self, points: FloatArray, radii: FloatArray, t: float = 0.0) -> FloatArray:
        e = points - self.center
        R = self.radius + radii
        return np.einsum("ij,ij->i", e, e) - R * R

    def signed_distance(self, points: FloatArray, t: float = 0.0) -> FloatArray:
        return np.linalg.norm(np.atleast_2d(points) - self.center, axis=1) - self.radius

    def hessian_bound(self, radius: float = 0.0) -> float:
        return 2.0

    def params(self, t: float = 0.0) -> dict[str, Any]:
        return {"kind": self.kind, "center": self.center, "velocity": _ZERO3, "acceleration": _ZERO3,
                "radius": self.radius}


# ----------------------------------------------------------------------------------- paths
class Path(ABC):
    """A known trajectory c(t) of a moving obstacle's centre (m, base frame)."""

    @abstractmethod
    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """c(t) (m), ċ(t) (m/s), c̈(t) (m/s²), each (3,)."""

    @property
    @abstractmethod
    def speed_bound(self) -> float:
        """sup_t |ċ(t)|, m/s."""

    @property
    @abstractmethod
    def accel_bound(self) -> float:
        """sup_t |c̈(t)|, m/s²."""

    def sample(self, times: ArrayLike) -> FloatArray:
        """c at each of `times`, (T, 3)."""
        return np.array([self.state(float(t))[0] for t in np.asarray(times, dtype=np.float64).reshape(-1)])


#: max over [0, 1] of the min-jerk law's ds/dtau (at tau = 1/2) and |d2s/dtau2| (at tau = 1/2 -+ sqrt(3)/6)
_MJ_SPEED = 1.875
_MJ_ACCEL = 10.0 / math.sqrt(3.0)


@dataclass(frozen=True, eq=False)
class MinJerkPath(Path):
    """Rest at ``waypoints[0]`` until ``times[0]``, then a minimum-jerk (quintic) move to each next
    waypoint, arriving at ``times[k]``; rest at the last one after. c, ċ and c̈ are continuous
    (the velocity and acceleration vanish at every waypoint).

    waypoints : (W, 3) m, W >= 2; times : (W,) s, strictly increasing."""

    waypoints: FloatArray
    times: FloatArray

    def __post_init__(self) -> None:
        try:
            w = np.asarray(self.waypoints, dtype=np.float64)
            t = np.asarray(self.times, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"MinJerkPath needs (W, 3) waypoints and (W,) times, got {self.waypoints!r}, {self.times!r}") from exc
        if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2 or not np.all(np.isfinite(w)):
            raise ValueError(f"waypoints must be finite with shape (W, 3), W >= 2, got {w.shape}")
        if t.shape != (w.shape[0],) or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError(f"times must be {w.shape[0]} strictly increasing finite numbers (s), got {t.tolist()}")
        object.__setattr__(self, "waypoints", _frozen(w))
        object.__setattr__(self, "times", _frozen(t))

    @classmethod
    def crossing(cls, start: ArrayLike, end: ArrayLike, t_start: float, peak_speed: float) -> MinJerkPath:
        """From `start` to `end` (m) starting at `t_start` (s) with the given peak speed (m/s):
        duration = 1.875 |end - start| / peak_speed."""
        a, b = _point(start, "start"), _point(end, "end")
        v = _positive(peak_speed, "peak_speed")
        T = _MJ_SPEED * float(np.linalg.norm(b - a)) / v
        if T <= 0:
            raise ValueError("start and end must differ")
        return cls(np.stack([a, b]), np.array([float(t_start), float(t_start) + T]))

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        w, ts = self.waypoints, self.times
        if t <= ts[0]:
            return w[0].copy(), np.zeros(3), np.zeros(3)
        if t >= ts[-1]:
            return w[-1].copy(), np.zeros(3), np.zeros(3)
        k = int(np.searchsorted(ts, t, side="right")) - 1
        T = float(ts[k + 1] - ts[k])
        tau = (t - float(ts[k])) / T
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        sd = 30 * tau**2 * (1 - tau) ** 2 / T
        sdd = 60 * tau * (1 - tau) * (1 - 2 * tau) / T**2
        d = w[k + 1] - w[k]
        return w[k] + s * d, sd * d, sdd * d

    @property
    def speed_bound(self) -> float:
        d = np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)
        return float(np.max(_MJ_SPEED * d / np.diff(self.times)))

    @property
    def accel_bound(self) -> float:
        d = np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)
        return float(np.max(_MJ_ACCEL * d / np.diff(self.times) ** 2))


@dataclass(frozen=True, eq=False)
class SinusoidPath(Path):
    """c(t) = center + amplitude * sin(2 pi frequency t + phase) (per axis; m, Hz, rad)."""

    center: FloatArray
    amplitude: FloatArray
    frequency: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _frozen(_point(self.center, "center")))
        object.__setattr__(self, "amplitude", _frozen(_point(self.amplitude, "amplitude")))
        object.__setattr__(self, "frequency", _positive(self.frequency, "frequency"))
        ph = float(self.phase)
        if not math.isfinite(ph):
            raise ValueError(f"phase must be finite, got {self.phase!r}")
        object.__setattr__(self, "phase", ph)

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        w = 2 * math.pi * self.frequency
        s, c = math.sin(w * t + self.phase), math.cos(w * t + self.phase)
        a = self.amplitude
        return self.center + a * s, a * (w * c), a * (-w * w * s)

    @property
    def speed_bound(self) -> float:
        return float(2 * math.pi * self.frequency * np.linalg.norm(self.amplitude))

    @property
    def accel_bound(self) -> float:
        return float((2 * math.pi * self.frequency) ** 2 * np.linalg.norm(self.amplitude))


@dataclass(frozen=True, eq=False)
class MovingSphere(ObstacleBase):
    """A sphere of `radius` (m) whose centre follows a known `path` (`MinJerkPath`, `SinusoidPath`
    or any `Path`): h = ||p - c(t)||^2 - (radius + r_s)^2. Its centre at t: ``state(t)``."""

    path: Path
    radius: float

    kind = "moving_sphere"
    time_varying = True

    def __post_init__(self) -> None:
        if not isinstance(self.path, Path):
            raise ValueError(f"path must be a Path (MinJerkPath, SinusoidPath, ...), got {type(self.path).__name__}")
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """c(t) (m), ċ(t) (m/s), c̈(t) (m/s²)."""
        return self.path.state(float(t))

    def terms(self, p: ArrayLike, radius: float = 0.0, t: float = 0.0) -> BarrierTerms:
        c, cd, cdd = self.state(t)
        return _sphere_terms(p, c, cd, cdd, self.radius + float(radius))

    def barrier_batch(self, points: FloatArray, radii: FloatArray, t: float = 0.0) -> FloatArray:
        e = points - self.state(t)[0]
        R = self.radius + radii
        return np.einsum("ij,ij->i", e, e) - R * R

    def signed_distance(self, points: FloatArray, t: float = 0.0) -> FloatArray:
        return np.linalg.norm(np.atleast_2d(points) - self.state(t)[0], axis=1) - self.radius

    def hessian_bound(self, radius: float = 0.0) -> float:
        return 2.0

    @property
    def speed_bound(self) -> float:
        return self.path.speed_bound

    @property
    def accel_bound(self) -> float:
        return self.path.accel_bound

    def params(self, t: float = 0.0) -> dict[str, Any]:
        c, cd, cdd = self.state(t)
        return {"kind": self.kind, "center": c, "velocity": cd, "acceleration": cdd, "radius": self.radius}


# ----------------------------------------------------------------------------------- planes, boxes
@dataclass(frozen=True, eq=False)
class Plane(ObstacleBase):
    """The half-space n·p < offset is the obstacle (a table top: n = (0, 0, 1), offset = its
    height; a wall); h = n·p - offset - r_s. `normal` is normalised on construction."""

    normal: FloatArray
    offset: float

    kind = "plane"

    def __post_init__(self) -> None:
        n = _point(self.normal, "normal")
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise ValueError("normal must be a non-zero vector")
        object.__setattr__(self, "normal", _frozen(n / norm))
        d = float(self.offset)
        if not math.isfinite(d):
            raise ValueError(f"offset must be finite (m), got {self.offset!r}")
        object.__setattr__(self, "offset", d)

    @classmethod
    def through(cls, point: ArrayLike, normal: ArrayLike) -> Plane:
        """The plane through `point` (m) with `normal` pointing to the free side."""
        n = _point(normal, "normal")
        n = n / np.linalg.norm(n)
        return cls(n, float(n @ _point(point, "point")))

    def terms(self, p: ArrayLike, radius: float = 0.0, t: float = 0.0) -> BarrierTerms:
        p = np.asarray(p, dtype=np.float64)
        return BarrierTerms(float(self.normal @ p - self.offset - float(radius)), self.normal.copy(),
                            np.zeros((3, 3)), 0.0, np.zeros(3), 0.0)

    def barrier_batch(self, points: FloatArray, radii: FloatArray, t: float = 0.0) -> FloatArray:
        return points @ self.normal - self.offset - radii

    def signed_distance(self, points: FloatArray, t: float = 0.0) -> FloatArray:
        return np.atleast_2d(points) @ self.normal - self.offset

    def hessian_bound(self, radius: float = 0.0) -> float:
        return 0.0

    def params(self, t: float = 0.0) -> dict[str, Any]:
        return {"kind": self.kind, "normal": self.normal, "offset": self.offset}


def _rotation(R: Any) -> FloatArray:
    M = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
    if M.shape != (3, 3) or not np.all(np.isfinite(M)) or not np.allclose(M.T @ M, np.eye(3), atol=1e-9) \
            or np.linalg.det(M) < 0:
        raise ValueError(f"rotation must be a proper 3x3 rotation matrix, got {R!r}")
    return M


@dataclass(frozen=True, eq=False)
class Box(ObstacleBase):
    """A box with rounded edges: the core box (centre `position`, axes the columns of `rotation`,
    `half_extents`) grown by `rounding` ρ > 0 (m) in every direction, so its outer faces are at
    half_extents + ρ. h = dist(p, core) - ρ - r_s (module docs)."""

    position: FloatArray
    half_extents: FloatArray
    rotation: FloatArray | None = None
    rounding: float = 0.01

    kind = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _frozen(_point(self.position, "position")))
        b = _point(self.half_extents, "half_extents")
        if np.any(b < 0):
            raise ValueError(f"half_extents must be >= 0 (m), got {b.tolist()}")
        object.__setattr__(self, "half_extents", _frozen(b))
        object.__setattr__(self, "rotation", _frozen(_rotation(self.rotation)))
        object.__setattr__(self, "rounding", _positive(self.rounding, "rounding"))

    @classmethod
    def from_bounds(cls, lower: ArrayLike, upper: ArrayLike, rounding: float = 0.01) -> Box:
        """Axis-aligned box whose *outer* (rounded) faces are at `lower` and `upper` (m)."""
        lo, hi = _point(lower, "lower"), _point(upper, "upper")
        rho = _positive(rounding, "rounding")
        half = 0.5 * (hi - lo) - rho
        if np.any(half < 0):
            raise ValueError(f"the box {lo.tolist()}..{hi.tolist()} is thinner than twice the rounding {rho}")
        return cls(0.5 * (lo + hi), half, None, rho)

    def _local(self, points: FloatArray) -> FloatArray:
        return (np.atleast_2d(points) - self.position) @ self.rotation

    def signed_distance(self, points: FloatArray, t: float = 0.0) -> FloatArray:
        x = self._local(points)
        d = np.abs(x) - self.half_extents
        core = np.minimum(d.max(axis=1), 0.0) + np.linalg.norm(np.maximum(d, 0.0), axis=1)
        return core - self.rounding

    def barrier_batch(self, points: FloatArray, radii: FloatArray, t: float = 0.0) -> FloatArray:
        return self.signed_distance(points) - radii

    def terms(self, p: ArrayLike, radius: float = 0.0, t: float = 0.0) -> BarrierTerms:
        x = self._local(np.asarray(p, dtype=np.float64))[0]
        b = self.half_extents
        q = np.clip(x, -b, b)
        diff = x - q
        dist = float(np.linalg.norm(diff))
        R = self.rotation
        if dist > 0.0:
            u = diff / dist
            D = np.diag((np.abs(x) > b).astype(np.float64))
            hess_local = (D - np.outer(u, u)) / dist
            grad = R @ u
            h = dist - self.rounding - float(radius)
        else:  # inside the core (deep in the obstacle): the nearest face's normal, no curvature
            d = np.abs(x) - b
            i = int(np.argmax(d))
            u = np.zeros(3)
            u[i] = 1.0 if x[i] >= 0 else -1.0
            hess_local = np.zeros((3, 3))
            grad = R @ u
            h = float(d[i]) - self.rounding - float(radius)
        return BarrierTerms(h, grad, R @ hess_local @ R.T, 0.0, np.zeros(3), 0.0)

    def hessian_bound(self, radius: float = 0.0) -> float:
        return 1.0 / (self.rounding + float(radius))

    def params(self, t: float = 0.0) -> dict[str, Any]:
        return {"kind": self.kind, "position": self.position, "rotation": self.rotation,
                "half_extents": self.half_extents, "rounding": self.rounding}


def parse_obstacle_list(obstacles: Any, name: str = "obstacles") -> tuple[ObstacleBase, ...]:
    """A non-empty tuple of obstacles from a sequence of `ObstacleBase` objects or
    ``(centre, radius)`` pairs (static spheres); ValueError naming the bad entry otherwise."""
    if isinstance(obstacles, ObstacleBase):
        obstacles = [obstacles]
    if not isinstance(obstacles, Sequence) or isinstance(obstacles, (str, bytes)):
        raise ValueError(f"{name} must be a sequence of obstacles (Obstacle, MovingSphere, Plane, Box), got {obstacles!r}")
    out: list[ObstacleBase] = []
    for i, ob in enumerate(obstacles):
        if isinstance(ob, ObstacleBase):
            out.append(ob)
            continue
        try:
            c, r = ob
            out.append(Obstacle(_point(c, f"{name}[{i}] centre"), _positive(r, f"{name}[{i}] radius")))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}[{i}] must be an Obstacle, MovingSphere, Plane, Box or (centre, radius), got {ob!r}"
                             f" ({exc})") from None
    if not out:
        raise ValueError(f"{name} must contain at least one obstacle")
    return tuple(out)
