"""External joint disturbances f_dis(t) of the paper's eq. 7: M q'' + C q' + G + f_dis = u.

The environment evaluates a `Disturbance` exactly once per simulator step, at the step's start
time t_k, in increasing order, and applies it as MuJoCo ``qfrc_applied = -f_dis`` over
[t_k, t_k + dt). Stateful disturbances (the random walk) rely on that calling order and draw
their randomness from the generator handed to `reset`, which the environment takes from its own
seeded ``np_random``: the same ``reset(seed=...)`` gives the same disturbance.

Accepted forms of the ``disturbance`` argument (see `make_disturbance`):

| form | meaning |
|---|---|
| ``None`` | no disturbance |
| scalar ``s`` | the same constant ``s`` N*m on every joint |
| array-like of length n | constant per-joint vector, N*m |
| ``{"type": "constant", "value": v}`` | constant (v scalar or (n,)) |
| ``{"type": "sinusoid", "amplitude": a, "frequency": f, "phase": 0, "offset": 0}`` | ``offset + a sin(2 pi f t + phase)``; a, f (Hz), phase (rad), offset: scalar or (n,) |
| ``{"type": "random_walk", "step_std": s, "bound": b, "offset": 0, "smoothing": 0.02}`` | ``offset + lowpass(w)``, w a random walk with N(0, s^2) increments per step clipped to [-b, b]; first-order low-pass with time constant ``smoothing`` (s) so f_dis is Lipschitz in t (Assumption 1 of the paper) |
| ``{"type": "sum", "terms": [spec, ...]}`` or a list of dict specs | sum of the terms |
| a `Disturbance` instance, or a callable ``f(t) -> (n,)`` | used as is |
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

import numpy as np

__all__ = [
    "Disturbance",
    "ConstantDisturbance",
    "SinusoidDisturbance",
    "RandomWalkDisturbance",
    "SumDisturbance",
    "CallableDisturbance",
    "RampedDisturbance",
    "make_disturbance",
]


def _vector(value: Any, n: int, what: str, *, nonnegative: bool = False) -> np.ndarray:
    """Broadcast a scalar or length-n array to a finite float64 (n,) vector, naming `what` on error."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be a number or a length-{n} vector, got {value!r}") from exc
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{what} must be a scalar or have shape ({n},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite, got {arr}")
    if nonnegative and np.any(arr < 0):
        raise ValueError(f"{what} must be >= 0, got {arr}")
    return arr


class Disturbance:
    """Base class: f_dis(t), an (n,) vector in N*m. Subclasses implement `__call__`.

    The returned array may be reused by the disturbance between calls: callers copy it if they
    keep it.
    """

    n: int

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new episode; stochastic disturbances draw from `rng`."""

    def __call__(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def is_constant(self) -> bool:
        """True if f_dis does not depend on t (lets the environment skip per-step work)."""
        return False


class ConstantDisturbance(Disturbance):
    """f_dis(t) = value."""

    def __init__(self, value: Any, n: int) -> None:
        self.n = n
        self.value = _vector(value, n, "disturbance value")
        self.value.setflags(write=False)

    def __call__(self, t: float) -> np.ndarray:
        return self.value

    @property
    def is_constant(self) -> bool:
        return True

    def __repr__(self) -> str:
        return f"ConstantDisturbance({self.value.tolist()})"


class SinusoidDisturbance(Disturbance):
    """f_dis(t) = offset + amplitude * sin(2 pi frequency t + phase), per joint."""

    def __init__(
        self, amplitude: Any, frequency: Any, n: int, phase: Any = 0.0, offset: Any = 0.0
    ) -> None:
        self.n = n
        self.amplitude = _vector(amplitude, n, "disturbance amplitude")
        self.omega = 2.0 * np.pi * _vector(frequency, n, "disturbance frequency", nonnegative=True)
        self.phase = _vector(phase, n, "disturbance phase")
        self.offset = _vector(offset, n, "disturbance offset")
        self._out = np.empty(n)

    def __call__(self, t: float) -> np.ndarray:
        np.multiply(self.omega, t, out=self._out)
        self._out += self.phase
        np.sin(self._out, out=self._out)
        self._out *= self.amplitude
        self._out += self.offset
        return self._out

    def __repr__(self) -> str:
        return (
            f"SinusoidDisturbance(amplitude={self.amplitude.tolist()}, "
            f"frequency={(self.omega / (2 * np.pi)).tolist()})"
        )


class RandomWalkDisturbance(Disturbance):
    """Bounded, low-pass filtered random walk around `offset`.

    w_{k+1} = clip(w_k + step_std * xi_k, -bound, bound), xi_k ~ N(0, I), w_0 = 0;
    y_{k+1} = y_k + a (w_{k+1} - y_k) with a = dt / (smoothing + dt); f_dis = offset + y.
    |f_dis - offset| <= bound always, and |df/dt| <= 2 bound / smoothing, so the paper's
    bounded-derivative assumption holds with a known constant.
    """

    def __init__(
        self,
        step_std: Any,
        bound: Any,
        n: int,
        dt: float,
        offset: Any = 0.0,
        smoothing: float = 0.02,
    ) -> None:
        self.n = n
        self.step_std = _vector(step_std, n, "disturbance step_std", nonnegative=True)
        self.bound = _vector(bound, n, "disturbance bound", nonnegative=True)
        self.offset = _vector(offset, n, "disturbance offset")
        smoothing = float(smoothing)
        if not math.isfinite(smoothing) or smoothing < 0:
            raise ValueError(f"disturbance smoothing must be a finite time >= 0 s, got {smoothing}")
        self.smoothing = smoothing
        self._a = dt / (smoothing + dt)
        self._rng: np.random.Generator = np.random.default_rng(0)
        self._w = np.zeros(n)
        self._y = np.zeros(n)
        self._out = np.empty(n)

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._w[:] = 0.0
        self._y[:] = 0.0

    def __call__(self, t: float) -> np.ndarray:
        np.add(self.offset, self._y, out=self._out)
        # Advance after reading so that f_dis(t_0) = offset exactly, like the other forms at t=0.
        self._w += self.step_std * self._rng.standard_normal(self.n)
        np.clip(self._w, -self.bound, self.bound, out=self._w)
        self._y += self._a * (self._w - self._y)
        return self._out

    def __repr__(self) -> str:
        return f"RandomWalkDisturbance(step_std={self.step_std.tolist()}, bound={self.bound.tolist()})"


class SumDisturbance(Disturbance):
    """Sum of several disturbances."""

    def __init__(self, terms: Sequence[Disturbance], n: int) -> None:
        self.n = n
        self.terms = tuple(terms)
        self._out = np.zeros(n)

    def reset(self, rng: np.random.Generator) -> None:
        for term in self.terms:
            term.reset(rng)

    def __call__(self, t: float) -> np.ndarray:
        self._out[:] = 0.0
        for term in self.terms:
            self._out += term(t)
        return self._out

    @property
    def is_constant(self) -> bool:
        return all(term.is_constant for term in self.terms)

    def __repr__(self) -> str:
        return f"SumDisturbance({list(self.terms)})"


class CallableDisturbance(Disturbance):
    """Wraps a user function ``f(t) -> (n,)``; its output is checked once at construction."""

    def __init__(self, fn: Callable[[float], Any], n: int) -> None:
        self.n = n
        self.fn = fn
        _vector(fn(0.0), n, "disturbance(t) output")

    def __call__(self, t: float) -> np.ndarray:
        return np.asarray(self.fn(t), dtype=np.float64)

    def __repr__(self) -> str:
        return f"CallableDisturbance({self.fn!r})"


def smoothstep5(x: float) -> float:
    """Quintic 0 -> 1 on [0, 1] with zero first and second derivative at both ends."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


class RampedDisturbance(Disturbance):
    """s(t / ramp) * inner(t) with s the quintic smoothstep: a disturbance that switches on smoothly.

    Why it exists: the robot starts at rest, and a step of 2 N*m on the Panda's joint 7
    (M_77 ~ 0.007 kg m^2) accelerates it at ~300 rad/s^2 before any feedback can react, which
    trips the 20 rad/s^2 reflex at t = 0 whatever the controller. The paper assumes f_dis is
    continuously differentiable (Assumption 1); the ramp makes the onset so.
    """

    def __init__(self, inner: Disturbance, ramp: float) -> None:
        self.n = inner.n
        self.inner = inner
        self.ramp = float(ramp)
        self._out = np.empty(self.n)

    def reset(self, rng: np.random.Generator) -> None:
        self.inner.reset(rng)

    def __call__(self, t: float) -> np.ndarray:
        f = self.inner(t)
        if t >= self.ramp:
            return f
        np.multiply(f, smoothstep5(t / self.ramp), out=self._out)
        return self._out

    def __repr__(self) -> str:
        return f"RampedDisturbance({self.inner!r}, ramp={self.ramp})"


_SPEC_KEYS = {
    "constant": {"value"},
    "sinusoid": {"amplitude", "frequency", "phase", "offset"},
    "random_walk": {"step_std", "bound", "offset", "smoothing"},
    "sum": {"terms"},
}
_REQUIRED = {
    "constant": {"value"},
    "sinusoid": {"amplitude", "frequency"},
    "random_walk": {"step_std", "bound"},
    "sum": {"terms"},
}


def _from_dict(spec: dict, n: int, dt: float) -> Disturbance:
    kind = spec.get("type")
    if kind not in _SPEC_KEYS:
        raise ValueError(
            f"disturbance type must be one of {sorted(_SPEC_KEYS)}, got {kind!r}"
        )
    keys = set(spec) - {"type"}
    unknown = keys - _SPEC_KEYS[kind]
    if unknown:
        raise ValueError(f"disturbance of type {kind!r} has unknown keys {sorted(unknown)}")
    missing = _REQUIRED[kind] - keys
    if missing:
        raise ValueError(f"disturbance of type {kind!r} is missing keys {sorted(missing)}")
    args = {k: spec[k] for k in keys}
    if kind == "constant":
        return ConstantDisturbance(args["value"], n)
    if kind == "sinusoid":
        return SinusoidDisturbance(n=n, **args)
    if kind == "random_walk":
        return RandomWalkDisturbance(n=n, dt=dt, **args)
    terms = args["terms"]
    if not isinstance(terms, (list, tuple)) or not terms:
        raise ValueError("disturbance 'sum' needs a non-empty list of 'terms'")
    return SumDisturbance([make_disturbance(t, n, dt) for t in terms], n)


def make_disturbance(spec: Any, n: int, dt: float, ramp: float = 0.0) -> Disturbance:
    """Build a `Disturbance` from any accepted form (table in the module docstring).

    ``ramp`` > 0 wraps the result in a `RampedDisturbance` (smooth switch-on over ``ramp`` s).
    Raises ValueError naming ``disturbance`` for anything malformed.
    """
    if spec is None:
        dist: Disturbance = ConstantDisturbance(0.0, n)
    elif isinstance(spec, Disturbance):
        if spec.n != n:
            raise ValueError(f"disturbance has n={spec.n}, the robot has {n} joints")
        dist = spec
    elif isinstance(spec, dict):
        dist = _from_dict(spec, n, dt)
    elif isinstance(spec, (list, tuple)) and spec and all(isinstance(s, dict) for s in spec):
        dist = SumDisturbance([_from_dict(s, n, dt) for s in spec], n)
    elif callable(spec):
        dist = CallableDisturbance(spec, n)
    else:
        dist = ConstantDisturbance(_vector(spec, n, "disturbance"), n)
    if ramp > 0.0:
        dist = RampedDisturbance(dist, ramp)
    return dist
