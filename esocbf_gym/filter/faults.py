r"""Sensor faults of the joint-position readings: what a reading of a real arm cannot be.

The filter sees joint positions only (the paper's setting: the ESO of eq. 11 estimates q̇ and Δd
from q), so a bad reading is the one input it cannot cross-check against anything but physics.
A reading q_k (rad, one per control period dt) is refused, with a fault kind, when

| kind | test |
|---|---|
| ``"shape"`` | it is not n numbers (any array shape with n entries is read as the n joints) |
| ``"non_finite"`` | an entry is NaN or ±inf |
| ``"jump"`` | a joint moved more than physically possible since the last accepted reading q_a, taken m periods earlier: \|q_k,j − q_a,j\| > m (1 + JUMP_SLACK) v̄_j dt + 2 ε_j |
| ``"stuck"`` | (certified mode) a joint reads exactly its last accepted value while it certainly moves by more than the noise can hide in a period: q_k,j = q_a,j and \|ẑ2_j\| − γ_v,j − ā_j dt > 2 ε_j / dt |

The jump limit is the largest change two readings can show: the true q moves at most
∫|q̇| ≤ m·v̄·dt between them while every joint's speed stays within its bound v̄ (rad/s), and each
reading is within the noise bound ε (rad, assumption A4 of docs/certified.md) of the true q. The
slack JUMP_SLACK = 0.25 covers a reading taken up to a quarter of a period late (sampling jitter)
and nothing else; with the Panda's limits (v̄ ≈ 2.2–2.6 rad/s, dt = 1 ms, ε = 5e-5 rad) a reading
that moves 2.8–3.4 mrad from one period to the next is refused, while noise alone moves it by at
most 0.1 mrad. m grows by one for every refused reading, so the test recovers on its own after a
fault: a reading that is again within the reach of the last accepted one is accepted. The jump
test also yields after REANCHOR_PERIODS = 10 refused readings in a row: the next finite,
well-shaped reading is accepted however far it jumped (counted in ``FaultMonitor.reanchored``). By
then the observer has run open loop for 10 periods and its prediction is no better evidence than
the reading: a joint that really moves faster than v̄ (a velocity limit the filter could not hold)
would otherwise lock the test out for the rest of the episode, with the observer open loop
(measured in the soak before this rule: readings refused for 0.5 s, the observer diverged to 1e16).
A stuck reading never re-anchors (it repeats the old value and carries nothing new): it is
refused until the estimate no longer says the joint surely moves (the brake slows it) or the
reading moves again.

The stuck test: two readings of a joint differ by the motion over the period plus the difference
of two noise samples, at most 2ε; a joint whose true speed stays above 2ε/dt over the whole period
cannot read the same value twice. The certified mode knows a lower bound on that speed, |ẑ2| − γ_v
(γ_v its certified bound on |q̇ − ẑ2| at the last step) − ā dt (the speed change over the period,
ā its acceleration bound). With the defaults 2ε/dt = 0.1 rad/s: a joint stuck while it moves at a
few tenths of a rad/s is refused from its first repeated reading; one stuck at rest or moving
slowly is not (it reads what a slow joint may read), nor is any joint in the other margin modes
(no velocity bound), and an encoder quantum must be within ε for the test to hold. A stuck reading
that is accepted is refused when it comes unstuck after the joint has moved further than one
period allows (a "jump"), and while stuck it shows as an innovation the certified mode's assumption
monitor counts (``assumption_violations``). A spike smaller than the jump limit is accepted as well
(the monitor sees it the same way).

`SafetyFilterCore.step` applies the test to every reading before any other work, on every compute
path (Python, compiled, certified, and through them `CertifiedBatch` and `ESOCBFVectorFilter`;
`BatchedSafetyFilter` applies `reading_faults` to its N readings). For a refused reading the
filter brakes: its nominal is replaced by the braking torque u_b = G − M·brake_gain·ẑ2 (at ẑ1,
clipped to the torque box: the torque of its other fallbacks), which its QP then filters like any
nominal, so the stop keeps the barrier and joint-limit rows (an unfiltered switch to u_b changes
the torque by the nominal's whole disturbance compensation in one period: measured, it tripped
the Panda's acceleration reflex). It reports ``qp_status = "sensor_fault"`` and the kind in
``info["safety_filter"]["fault"]`` (``""`` when the reading was accepted), counts it in
``info["safety_filter"]["faults"]`` (per episode, cleared at reset), marks the step not
``certified``, and does not feed the reading to the observer: the observer advances over the
period on its own prediction of the measurement (ẑ1 for the ESO; for the predictive ESO the
reading that makes z_p = ẑ1), i.e. with zero innovation, open loop, driven by the torque applied,
and the rows of that step are built at that prediction. `FilterConfig.fault_detection = False`
switches the test off (a non-finite or mis-shaped reading then raises ValueError, as before).

A nominal controller that reads the observation itself receives the faulty reading too, and one
with memory (a PID's velocity filter and integrator) may output NaN from then on. After a
non-finite reading in an episode, a non-finite action is therefore not raised as a caller's error
(``on_invalid_action="raise"``) but replaced by the same filtered brake (status
"invalid_input") for the rest of that episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["FAULT_KINDS", "JUMP_SLACK", "REANCHOR_PERIODS", "FaultMonitor", "jump_limit", "reading_fault", "reading_faults", "surely_moving"]

#: the kinds of refused readings, in the order they are tested ("" is an accepted reading)
FAULT_KINDS = ("shape", "non_finite", "jump", "stuck")
#: fraction of a period by which a reading may be late (sampling jitter) within the jump limit
JUMP_SLACK = 0.25
#: refused readings in a row after which a finite, well-shaped reading is accepted (module docstring)
REANCHOR_PERIODS = 10
# the limit used for a joint without a velocity bound: finite, so that inf − q still exceeds it
_NO_LIMIT = 1.0e300


def jump_limit(velocity_bound: np.ndarray | None, dt: float, noise_bound: np.ndarray, periods: int | np.ndarray = 1
               ) -> np.ndarray:
    """The largest |q_k − q_a| (rad, per joint) two readings m = ``periods`` periods apart can show:
    m (1 + JUMP_SLACK) v̄ dt + 2ε, with v̄ = ``velocity_bound`` (rad/s; None: no jump test) and
    ε = ``noise_bound`` (rad). ``periods`` may be an (N,) array (then the result is (N, n))."""
    eps2 = 2.0 * np.asarray(noise_bound, dtype=float)
    if velocity_bound is None:
        return np.broadcast_to(np.full_like(eps2, _NO_LIMIT), np.shape(periods) + eps2.shape).copy()
    per = (1.0 + JUMP_SLACK) * float(dt) * np.asarray(velocity_bound, dtype=float)
    m = np.asarray(periods, dtype=float)[..., None] if np.ndim(periods) else float(periods)
    return m * per + eps2


def reading_fault(q: Any, q_ref: np.ndarray, limit: np.ndarray) -> str:
    """The fault kind of the reading ``q`` (rad) against the last accepted reading ``q_ref`` (n,) and
    the jump limit ``limit`` (n,) rad (`jump_limit`): "shape", "non_finite", "jump", or "" if the
    reading is physically possible (module table). Never raises."""
    n = q_ref.shape[0]
    try:
        arr = np.asarray(q, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return "shape"
    if arr.shape != (n,):
        return "shape"
    if not np.isfinite(arr).all():
        return "non_finite"
    if not (np.abs(arr - q_ref) <= limit).all():
        return "jump"
    return ""


def surely_moving(z2: np.ndarray, velocity_error: np.ndarray, accel_bound: np.ndarray, dt: float,
                  noise_bound: np.ndarray) -> np.ndarray:
    """(n,) bool: joints whose true speed stays above 2ε/dt over the coming period, so that two of
    their readings cannot be equal: |ẑ2| − e_v − ā dt > 2ε/dt (ẑ2 rad/s the estimate, e_v rad/s a
    bound on its error, ā rad/s² on |q̈|, ε rad on the noise)."""
    return np.abs(z2) - velocity_error - accel_bound * dt > 2.0 * noise_bound / dt


def reading_faults(q: np.ndarray, q_ref: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """`reading_fault` for N readings at once: q, q_ref, limit (N, n) → (N,) object array of kinds
    ("" where accepted). q must already be (N, n) (a vector env's readings)."""
    out = np.full(q.shape[0], "", dtype=object)
    finite = np.isfinite(q).all(axis=1)
    out[~finite] = "non_finite"
    with np.errstate(invalid="ignore"):
        jump = finite & ~(np.abs(q - q_ref) <= limit).all(axis=1)
    out[jump] = "jump"
    return out


class FaultMonitor:
    """The test of one filter's readings over an episode: the last accepted reading, the periods
    since, and the episode's count of refused readings (module docstring).

    Parameters
    ----------
    n : number of joints.
    dt : control period (s).
    velocity_bound : (n,) rad/s, v̄ of the jump test; None: only the shape and finiteness tests.
    noise_bound : (n,) rad, ε.
    moving : callable () → (n,) bool, the joints `surely_moving` now (the stuck test); None: no stuck test.
    """

    __slots__ = ("n", "dt", "velocity_bound", "noise_bound", "ref", "periods", "episode", "total", "nonfinite",
                 "reanchored", "moving", "_lim", "_d")

    def __init__(self, n: int, dt: float, velocity_bound: np.ndarray | None, noise_bound: np.ndarray,
                 moving: Any = None) -> None:
        self.moving = moving
        self.n, self.dt = int(n), float(dt)
        self.velocity_bound = None if velocity_bound is None else np.asarray(velocity_bound, float).reshape(-1).copy()
        self.noise_bound = np.broadcast_to(np.asarray(noise_bound, float), (self.n,)).copy()
        self.ref = np.zeros(self.n)
        self._d = np.zeros(self.n)
        self.periods = 1
        self.episode = 0
        self.total = 0
        self.nonfinite = 0  # non-finite readings this episode (a nominal fed one may carry the NaN on)
        self.reanchored = 0  # readings accepted by REANCHOR_PERIODS this episode
        self._lim = jump_limit(self.velocity_bound, self.dt, self.noise_bound)

    def reset(self, q0: np.ndarray) -> None:
        """A new episode from the accepted first reading q0 (rad)."""
        np.copyto(self.ref, q0)
        self.episode = self.nonfinite = self.reanchored = 0
        self._set_periods(1)

    def check(self, q: Any) -> str:
        """The fault kind of reading q ("" if accepted); a refused reading is counted."""
        if type(q) is np.ndarray and q.shape == self.ref.shape:
            d = self._d
            np.subtract(q, self.ref, out=d)
            np.abs(d, out=d)
            if (d <= self._lim).all():  # NaN compares False: a non-finite reading fails here too
                if d.all() or self.moving is None or not np.any((d == 0.0) & self.moving()):
                    return ""
                kind = "stuck"
            else:
                kind = reading_fault(q, self.ref, self._lim)
        else:
            kind = reading_fault(q, self.ref, self._lim)
        if kind == "jump" and self.periods > REANCHOR_PERIODS:
            self.reanchored += 1
            return ""
        if kind:
            self.episode += 1
            self.total += 1
            self.nonfinite += kind == "non_finite"
            self._set_periods(self.periods + 1)
        return kind

    def accept(self, q: Any) -> None:
        """q (checked by `check`) is the last accepted reading."""
        if type(q) is np.ndarray and q.shape == self.ref.shape:
            np.copyto(self.ref, q)
        else:
            self.ref[:] = np.asarray(q, dtype=float).reshape(-1)
        if self.periods != 1:
            self._set_periods(1)

    def _set_periods(self, m: int) -> None:
        self.periods = m
        self._lim = jump_limit(self.velocity_bound, self.dt, self.noise_bound, m)

    def state(self) -> dict[str, Any]:
        return {"ref": self.ref.copy(), "periods": self.periods, "episode": self.episode, "total": self.total,
                "nonfinite": self.nonfinite, "reanchored": self.reanchored}

    def load(self, state: dict[str, Any]) -> None:
        np.copyto(self.ref, state["ref"])
        self.episode, self.total, self.nonfinite = int(state["episode"]), int(state["total"]), int(state["nonfinite"])
        self.reanchored = int(state["reanchored"])
        self._set_periods(int(state["periods"]))
