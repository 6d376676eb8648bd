"""Typed, strictly validated configuration of the ESO-CBF safety filter.

`FilterConfig` is a frozen dataclass: every field is checked at construction, so a bad value
fails before an episode starts, with the field named in the message. `FilterConfig.from_yaml`
reads a YAML mapping with `yaml.safe_load`; unknown keys are errors.

Example
-------
>>> cfg = FilterConfig()                      # the certified mode: safe from the first step
>>> cfg.margin, cfg.start, cfg.omega
('certified', 'enforce', None)
>>> paper = FilterConfig(margin="paper", start="pass", omega=(20, 10, 20, 10, 5, 5, 5), k1=10.0, k2=5.0)
>>> paper.replace(margin="sound", delta_d=2000.0).margin
'sound'

The certified mode's assumptions are stated once, in physical units, by the fields
``disturbance_bound`` (N·m), ``disturbance_rate`` (N·m/s), ``initial_velocity`` (rad/s),
``initial_acceleration`` (rad/s²),
``noise_bound`` (rad) and ``delay`` (s); see ``docs/certified.md`` for the theorem they enter.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

MARGIN_MODES = ("certified", "paper", "sound", "none")
"""Margin modes of the barrier (see `esocbf_gym.filter.wrapper` docs for what each guarantees)."""

START_MODES = ("enforce", "hold", "pass", "relaxed")
"""What the filter does at the start of an episode: "enforce" (rows from the first step; the
certified mode's bound starts from the known initial error), or, for the paper's margin whose γ
rises from 0 (Theorem 1 needs ĥ(x̂₀) > 0), "hold", "pass" or "relaxed" until it has settled."""

ASSUMPTION_REACTIONS = ("inflate", "brake", "warn")
"""What the certified mode's assumption monitor does when the observer's innovation leaves what
the bound allows: scale the error bounds up, brake for the rest of the episode, or only report."""

INVALID_ACTION_MODES = ("raise", "safe")
DISCRETIZATIONS = ("foh", "zoh", "euler")
Z3_INITS = ("zero", "gravity")
MASS_MATRIX_AT = ("measured", "estimate")

# Section VI of the paper: ω1 of the no-delay experiment and δ1 (torque limits u¹max).
PAPER_OMEGA1 = (20.0, 10.0, 20.0, 10.0, 5.0, 5.0, 5.0)

#: The certified mode's stated disturbance, when FilterConfig leaves it None: a quarter of each
#: joint's torque limit, at most this (N·m) — for the Panda 1.5 × the paper's f_dis = (9, 9, 9, 9,
#: 3, 3, 3) N·m — switching on within 1/DEFAULT_DISTURBANCE_RATE s (for the Panda 12 × f_dis per
#: s: the env's 0.25 s quintic switch-on of 1.5 f_dis peaks at 11.25 f_dis/s).
DEFAULT_DISTURBANCE_FRACTION = 0.25
DEFAULT_DISTURBANCE_CAP = 9.0
DEFAULT_DISTURBANCE_RATE = 8.0  # 1/s: disturbance_rate = 8 × disturbance_bound
#: noise_bound when FilterConfig leaves it None (rad): what the certified bound covers — 5 × the
#: 1e-5 rad standard deviation of the Gaussian position noise the Panda scenarios go up to (a
#: Gaussian is unbounded: a 5σ sample occurs once in ~1.7 million).
DEFAULT_NOISE_BOUND = 5.0e-5

#: The paper's section VI settings as the filter ran them before the certified mode became the
#: default: eq. 28's margin, the nominal passed until γ has settled, ω1, the paper's barrier gains
#: and µ1 = 1 (the reproduction's configs state the same).
PAPER_PRESET = {"margin": "paper", "start": "pass", "omega": PAPER_OMEGA1, "k1": 10.0, "k2": 5.0,
                "mu1": 1.0, "mu2": 10.0}


def __getattr__(name: str) -> Any:
    # SOUND_PRESET: the sound mode's settings for the Panda scenarios, read from the packaged
    # sound.yaml (esocbf_gym.presets; configs/sound.yaml is its copy) so the numbers have one
    # source: δ_d = 200 rad/s³ covers the max |dΔd/dt| = 141 rad/s³ measured on PandaObstacle-v0
    # with the PID; the bound on |Δd − ẑ3| scales like δ_d/ω, hence the high bandwidth and
    # barrier gains. A fresh dict on every access, so no caller can change another's preset.
    if name == "SOUND_PRESET":
        from esocbf_gym import presets

        return presets.load("sound")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def check_number(where: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    """``value`` as a finite float, else ValueError naming ``where`` (a bool is not a number);
    shared by FilterConfig and the reproduction's config (esocbf_gym.experiments.reproduce)."""
    if isinstance(value, bool):
        raise ValueError(f"{where} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{where} must be finite, got {value!r}")
    if positive and out <= 0.0:
        raise ValueError(f"{where} must be > 0, got {out}")
    if nonneg and out < 0.0:
        raise ValueError(f"{where} must be >= 0, got {out}")
    return out


def _float(name: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    return check_number(f"FilterConfig.{name}", value, positive=positive, nonneg=nonneg)


def _vector(name: str, value: Any, *, positive: bool = False) -> tuple[float, ...]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value,)
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"FilterConfig.{name} must be a number or a list of numbers, got {value!r}") from None
    if arr.size == 0:
        raise ValueError(f"FilterConfig.{name} must not be empty")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"FilterConfig.{name} must be finite, got {value!r}")
    if positive and np.any(arr <= 0.0):
        raise ValueError(f"FilterConfig.{name} must be > 0 elementwise, got {value!r}")
    return tuple(float(x) for x in arr)


def _nonneg_vector(name: str, value: Any) -> tuple[float, ...]:
    out = _vector(name, value)
    if any(x < 0 for x in out):
        raise ValueError(f"FilterConfig.{name} must be >= 0 elementwise, got {value!r}")
    return out


def _choice(name: str, value: Any, options: Sequence[str]) -> str:
    if value not in options:
        raise ValueError(f"FilterConfig.{name} must be one of {list(options)}, got {value!r}")
    return str(value)


@dataclass(frozen=True)
class FilterConfig:
    r"""Parameters of `ESOCBFSafetyFilter`.

    | field | unit | meaning (paper reference) |
    |---|---|---|
    | omega | rad/s | ESO bandwidth per joint (ω, eq. 11); a scalar broadcasts; None: derived from dt, the model and the stated assumptions (`estimation.certified.derive_omega`) in the certified mode, the paper's ω1 otherwise |
    | beta | – | ESO gain shape (β1, β2, β3), Hurwitz: β1 > 0, β3 > 0, β1β2 > β3 (eq. 12) |
    | delta | rad/s² | bound δ on the lumped uncertainty Δd (Assumption 1, section VI) |
    | delta_d | rad/s³ | bound δ_d on d/dt Δd; required by `margin="sound"` |
    | k1, k2 | 1/s | class-K gains of the HOCBF (eq. 21); the default 60 keeps the certified mode's stand-off (≈ its robustness terms / k1k2) small; the paper's section VI uses 10 and 5 |
    | delay | s | input delay l_p; > 0 selects the predictive ESO (eq. 22); None: the env's |
    | margin | – | "certified" (default: rows on the true state within the certified bound, docs/certified.md), "paper" (γ of eq. 20/26 added to the radius, eq. 28), "sound" (the certified rows' predecessor: a stated δ_d, no noise, delay or inter-sample terms), "none" |
    | discretization | – | "foh" (default: predictive first-order hold of q, 2nd order in dt), "zoh", or "euler" (the paper's) |
    | z3_init | – | ẑ3(0): "zero" (paper) or "gravity" (−M⁻¹G, Remark 2) |
    | solver | – | a qpsolvers backend name (default "piqp"), or "fast" for the exact path only |
    | fast_path | – | use the exact one-row solver when it applies (verified against piqp) |
    | slack_weight | – | weight of the slack in the relaxed QP used when the QP is infeasible |
    | brake_gain | 1/s | damping of the braking fallback torque (acts on the ESO velocity) |
    | hold_gain | 1/s² | stiffness of the start-of-episode hold towards q(0) |
    | start | – | "enforce" (rows from the first step), or for the paper margin "hold", "pass" or "relaxed": behaviour while ĥ(x̂) ≤ 0 at the start |
    | max_hold_time | s | the hold ends by then even if ĥ(x̂) ≤ 0 (reported) |
    | on_invalid_action | – | "raise" (ValueError) or "safe" (replace by the braking torque) |
    | observe_estimates | – | append ẑ2 and ẑ3 to the observation |
    | mass_matrix_at | – | where M(q), M⁻¹ and G are evaluated, for the barrier rows' input matrix (ḡ of eq. 15) and the observer's M⁻¹u (eq. 11) alike: "measured" = at the observer's measurement q_k (z_p for the predictive ESO, eq. 22), as the paper's M(z1) (one factorisation per step); "estimate" = at ẑ1, like the kinematics (p, J, J̇v are always at ẑ1) |
    | mu1, mu2 | kg·m² | bounds of M(q) eigenvalues (Property 1), used by the PESO bound eq. 26; None: computed from the model over the joint box (`model_bounds.mass_eigen_bounds`) |
    | disturbance_bound | N·m | certified mode, assumption A2: \|f_j(t)\| ≤ disturbance_bound_j (eq. 7's f_dis plus any model error); scalar or per joint; None: min(0.25 τ_j, 9 N·m) |
    | disturbance_rate | N·m/s | A2: \|ḟ_j(t)\| ≤ disturbance_rate_j; None: 8 × disturbance_bound |
    | initial_velocity | rad/s | A3: \|q̇(0)\| ≤ initial_velocity at reset (0: at rest) |
    | initial_acceleration | rad/s² | A3: \|q̈(0)\| ≤ initial_acceleration under the torque the arm receives at reset (the delay prefill, G(q0) by default): 0 = in equilibrium, so Δd(0) = −M⁻¹u_pre is known |
    | noise_bound | rad | A4: \|measured q − q\| ≤ noise_bound per joint; None: 5e-5 rad (5σ of 1e-5 rad Gaussian noise) |
    | on_assumption_violation | – | certified mode's monitor: "inflate" (scale the error bounds by the excess, default), "brake" (braking torque for the rest of the episode) or "warn" |
    | envelope_samples | – | configurations sampled to bound the model over the joint box (`model_bounds.model_envelope`) |
    | envelope_safety_factor | – | each sampled sup is multiplied by 1 + this |
    | report_timing | – | put the measured QP time in info (False: 0.0, so that info is deterministic, e.g. for check_env) |
    | allow_unstable_predictor | – | with an input delay, accept ω·l_p beyond the predictive ESO's stability limit (`observer.peso_delay_margin`, ≈ 0.41/ω for β = (3, 3, 1)): the observer then diverges; only for reproducing the paper's delay grid (default: ValueError at construction) |
    | margin_rate | 1/s | the margin's envelope decays no faster than e^{−rate·t} (None: min(k1, k2); 0: off) |
    | accel_limit_scale | – | joint-limit rows (beyond the paper): |q̈̂| ≤ scale·q̈max with q̈̂ = M⁻¹u + ẑ3 + β2ω²z̃1; 0 disables all joint-limit rows |
    | velocity_limit_scale | – | and the velocity CBF d/dt ẑ2 ≤ gain·(scale·q̇max − ẑ2) (and its mirror); 0 disables it |
    | velocity_limit_gain | 1/s | class-K gain of that velocity CBF |
    | derivation | – | set by the filter in its resolved config (``ESOCBFSafetyFilter.config``): one line per default it derived ("name: value: from what" — ω, the stated disturbance and noise, the joint limits of an arm that states none) (`esocbf_gym.filter.defaults`, docs/any_arm.md); a record, not an input |
    | fault_detection | – | refuse a joint-position reading that is not n finite values or moves more than physically possible in one period (`esocbf_gym.filter.faults`): braking torque, qp_status "sensor_fault", the observer not fed the reading; False: such a reading raises ValueError |
    """

    omega: tuple[float, ...] | None = None
    beta: tuple[float, float, float] = (3.0, 3.0, 1.0)
    delta: float = 203.0
    delta_d: float | None = None
    k1: float = 60.0
    k2: float = 60.0
    delay: float | None = None
    margin: str = "certified"
    discretization: str = "foh"
    z3_init: str = "zero"
    solver: str = "piqp"
    fast_path: bool = True
    slack_weight: float = 1.0e6
    brake_gain: float = 20.0
    hold_gain: float = 100.0
    start: str = "enforce"
    max_hold_time: float = 5.0
    on_invalid_action: str = "raise"
    observe_estimates: bool = False
    mass_matrix_at: str = "measured"
    mu1: float | None = None
    mu2: float | None = None
    accel_limit_scale: float = 0.8
    velocity_limit_scale: float = 0.9
    velocity_limit_gain: float = 10.0
    margin_rate: float | None = None
    report_timing: bool = True
    allow_unstable_predictor: bool = False
    disturbance_bound: float | tuple[float, ...] | None = None
    disturbance_rate: float | tuple[float, ...] | None = None
    initial_velocity: float | tuple[float, ...] = 0.0
    initial_acceleration: float | tuple[float, ...] = 0.0
    noise_bound: float | tuple[float, ...] | None = None
    on_assumption_violation: str = "inflate"
    envelope_samples: int = 192
    envelope_safety_factor: float = 0.25
    fault_detection: bool = True
    # --- derived defaults (esocbf_gym.filter.defaults): set by the filter in its resolved config ---
    derivation: tuple[str, ...] | None = None
    # --- end of derived defaults ---

    def __post_init__(self) -> None:
        s = object.__setattr__
        if self.omega is not None:
            s(self, "omega", _vector("omega", self.omega, positive=True))
        beta = _vector("beta", self.beta, positive=True)
        if len(beta) != 3:
            raise ValueError(f"FilterConfig.beta must have 3 entries (β1, β2, β3), got {len(beta)}")
        if not beta[0] * beta[1] > beta[2]:
            raise ValueError(
                f"FilterConfig.beta={beta} is not Hurwitz: need β1 > 0, β3 > 0 and β1·β2 > β3 (eq. 12)"
            )
        s(self, "beta", beta)
        s(self, "delta", _float("delta", self.delta, nonneg=True))
        if self.delta_d is not None:
            s(self, "delta_d", _float("delta_d", self.delta_d, nonneg=True))
        s(self, "k1", _float("k1", self.k1, positive=True))
        s(self, "k2", _float("k2", self.k2, positive=True))
        if self.delay is not None:
            s(self, "delay", _float("delay", self.delay, nonneg=True))
        s(self, "margin", _choice("margin", self.margin, MARGIN_MODES))
        s(self, "discretization", _choice("discretization", self.discretization, DISCRETIZATIONS))
        s(self, "z3_init", _choice("z3_init", self.z3_init, Z3_INITS))
        if not isinstance(self.solver, str) or not self.solver:
            raise ValueError(f"FilterConfig.solver must be a qpsolvers backend name, got {self.solver!r}")
        if not isinstance(self.fast_path, bool):
            raise ValueError(f"FilterConfig.fast_path must be true or false, got {self.fast_path!r}")
        s(self, "slack_weight", _float("slack_weight", self.slack_weight, positive=True))
        s(self, "brake_gain", _float("brake_gain", self.brake_gain, nonneg=True))
        s(self, "hold_gain", _float("hold_gain", self.hold_gain, nonneg=True))
        s(self, "start", _choice("start", self.start, START_MODES))
        s(self, "max_hold_time", _float("max_hold_time", self.max_hold_time, nonneg=True))
        s(self, "on_invalid_action", _choice("on_invalid_action", self.on_invalid_action, INVALID_ACTION_MODES))
        if not isinstance(self.report_timing, bool):
            raise ValueError(f"FilterConfig.report_timing must be true or false, got {self.report_timing!r}")
        if not isinstance(self.observe_estimates, bool):
            raise ValueError(f"FilterConfig.observe_estimates must be true or false, got {self.observe_estimates!r}")
        if not isinstance(self.allow_unstable_predictor, bool):
            raise ValueError("FilterConfig.allow_unstable_predictor must be true or false, "
                             f"got {self.allow_unstable_predictor!r}")
        s(self, "mass_matrix_at", _choice("mass_matrix_at", self.mass_matrix_at, MASS_MATRIX_AT))
        if self.mu1 is not None:
            s(self, "mu1", _float("mu1", self.mu1, positive=True))
        if self.mu2 is not None:
            s(self, "mu2", _float("mu2", self.mu2, positive=True))
        for name in ("disturbance_bound", "disturbance_rate", "noise_bound"):
            if getattr(self, name) is not None:
                s(self, name, _nonneg_vector(name, getattr(self, name)))
        s(self, "initial_velocity", _nonneg_vector("initial_velocity", self.initial_velocity))
        s(self, "initial_acceleration", _nonneg_vector("initial_acceleration", self.initial_acceleration))
        s(self, "on_assumption_violation",
          _choice("on_assumption_violation", self.on_assumption_violation, ASSUMPTION_REACTIONS))
        if isinstance(self.envelope_samples, bool) or not isinstance(self.envelope_samples, int) \
                or self.envelope_samples < 1:
            raise ValueError(f"FilterConfig.envelope_samples must be a positive integer, got {self.envelope_samples!r}")
        s(self, "envelope_safety_factor", _float("envelope_safety_factor", self.envelope_safety_factor, nonneg=True))
        if not isinstance(self.fault_detection, bool):
            raise ValueError(f"FilterConfig.fault_detection must be true or false, got {self.fault_detection!r}")
        if self.margin_rate is not None:
            s(self, "margin_rate", _float("margin_rate", self.margin_rate, nonneg=True))
        s(self, "accel_limit_scale", _float("accel_limit_scale", self.accel_limit_scale, nonneg=True))
        s(self, "velocity_limit_scale", _float("velocity_limit_scale", self.velocity_limit_scale, nonneg=True))
        s(self, "velocity_limit_gain", _float("velocity_limit_gain", self.velocity_limit_gain, positive=True))
        if self.mu1 is not None and self.mu2 is not None and self.mu2 < self.mu1:
            raise ValueError(f"FilterConfig.mu2 ({self.mu2}) must be >= mu1 ({self.mu1})")
        if self.margin == "sound" and self.delta_d is None:
            raise ValueError("FilterConfig.delta_d is required by margin='sound' (bound on |d/dt Δd|, rad/s³)")
        # --- derived defaults: a record only (what the filter derived, from what); never read back ---
        if self.derivation is not None:
            if isinstance(self.derivation, str) or not all(isinstance(x, str) for x in self.derivation):
                raise ValueError(f"FilterConfig.derivation must be a list of text lines, got {self.derivation!r}")
            s(self, "derivation", tuple(self.derivation))
        # --- end of derived defaults ---

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FilterConfig:
        """Build from a mapping; unknown keys raise ValueError naming them."""
        if not isinstance(data, Mapping):
            raise ValueError(f"FilterConfig expects a mapping, got {type(data).__name__}")
        known = set(cls.field_names())
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"FilterConfig got unknown keys: {unknown}; known keys: {sorted(known)}")
        return cls(**dict(data))

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> FilterConfig:
        """Load from a YAML file (`yaml.safe_load`). A top-level `filter:` section is accepted."""
        import yaml

        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
        if data is None:
            data = {}
        if isinstance(data, Mapping) and set(data) == {"filter"}:
            data = data["filter"]
        return cls.from_dict(data)

    def replace(self, **overrides: Any) -> FilterConfig:
        """A copy with `overrides` applied (unknown names raise ValueError)."""
        unknown = sorted(set(overrides) - set(self.field_names()))
        if unknown:
            raise ValueError(f"unknown FilterConfig override(s): {unknown}")
        return dataclasses.replace(self, **overrides)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python mapping (lists, floats, strings): what is written next to every result."""
        out: dict[str, Any] = {}
        for name in self.field_names():
            v = getattr(self, name)
            out[name] = list(v) if isinstance(v, tuple) else v
        return out

    def to_yaml(self, path: str | os.PathLike[str]) -> None:
        """Write the resolved config atomically (temp file + rename)."""
        import yaml

        from esocbf_gym.io import atomic_write_text

        atomic_write_text(path, yaml.safe_dump(self.to_dict(), sort_keys=False))

    def omega_for(self, n: int) -> np.ndarray:
        """ω as an (n,) array; a single value broadcasts, any other length is an error; None (derive
        it, certified mode) gives the paper's ω1 for a 7-joint arm here (the filter derives its own)."""
        if self.omega is None:
            if n != len(PAPER_OMEGA1):
                raise ValueError(f"FilterConfig.omega is None and the robot has {n} joints: margin={self.margin!r} takes "
                                 f"the paper's 7-joint ω1 by default; state omega (rad/s, e.g. omega=50.0), or use "
                                 f"the certified mode (the default), which derives ω from dt and the robot")
            return np.asarray(PAPER_OMEGA1, dtype=float)
        if len(self.omega) == 1:
            return np.full(n, self.omega[0])
        if len(self.omega) != n:
            raise ValueError(f"FilterConfig.omega has {len(self.omega)} entries but the robot has {n} joints")
        return np.asarray(self.omega, dtype=float)

    def per_joint(self, name: str, n: int) -> np.ndarray | None:
        """A per-joint field (disturbance_bound, …) as an (n,) array (a scalar broadcasts), None if unset;
        ValueError naming the field for another length."""
        v = getattr(self, name)
        if v is None:
            return None
        if len(v) == 1:
            return np.full(n, v[0])
        if len(v) != n:
            raise ValueError(f"FilterConfig.{name} has {len(v)} entries but the robot has {n} joints")
        return np.asarray(v, dtype=float)
