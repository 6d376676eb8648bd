r"""Randomized safety campaign: episodes drawn from a stated envelope, every filter against every nominal.

    esocbf-gym campaign --episodes 100 --workers 2 --out results/campaign
    esocbf-gym campaign --sets envelope --filters none,default --out results/campaign --resume
    python scripts/campaign.py --spec configs/campaigns/default.yaml --episodes 20

Another env: a spec's ``env: module:attr`` names a campaign adapter (`env_adapter`; the 3-joint
example arm's is ``esocbf_gym.experiments.campaign_arm3:ARM3``, spec ``configs/campaigns/arm3.yaml``)
that draws that env's scenarios, builds it, its filters and its nominals; the rest is the same.

A campaign spec (YAML, strictly loaded: an unknown key or a bad range is a `SpecError` naming it;
the shipped one is ``configs/campaigns/default.yaml``) states an *envelope*: the ranges of the
scenario of ``esocbf_gym/PandaObstacle-v0`` that a filter is meant to cover. It also states sets
of episodes — the envelope itself and sets outside it (each a partial override of the envelope),
the filters to compare and the nominal controllers. Every (set, episode, filter, nominal) is one
run; the scenario of an episode depends only on (campaign seed, episode index), so every filter
and every nominal meets the same scenarios, and a set that changes one range of the envelope
leaves the other draws of an episode unchanged (each quantity has its own random stream).

The scenario of one episode (units: m, s, N·m, rad)
---------------------------------------------------
| quantity | draw | env keyword |
|---|---|---|
| obstacle radius r | uniform in ``obstacle.radius`` | `obstacle_radius` |
| obstacle offset u | uniform in the ball of radius ``obstacle.offset_max`` | (part of `obstacle_center`) |
| reference duration D | uniform in ``reference_duration`` | `reference_duration` |
| encounter time t_e | uniform in ``encounter_time`` | (sets `reference_start` and the obstacle's place on the path) |
| disturbance shape | uniform among ``disturbance.shapes`` | `disturbance` |
| disturbance size | per joint uniform in ``disturbance.scale`` × f_dis, random sign | `disturbance` |
| input delay told to the filter | a whole number of periods, uniform in ``delay`` | filter ``delay=`` |
| delay beyond it | a whole number of periods, uniform in ``delay_excess`` | env `action_delay` = told + excess |
| position noise | std uniform in ``noise`` (Gaussian, the env's model) | `observation_noise` |
| seeds | env reset seed and the jittery nominal's seed | `reset(seed=...)` |

*Encounter.* The reference path is the paper's straight line P(σ) = p0 + σ (g − p0), σ ∈ [0, 1],
from the start point p0 = p(q0) through the paper's obstacle centre (σ_via ≈ 0.675) to the goal g
0.10 m beyond it, traversed with the min-jerk law s(t) from `reference_start` over D. The
obstacle's centre is c = P(σ_c) + u. The encounter is the first instant the reference point
reaches the obstacle: enters the sphere ‖p_ref − c‖ ≤ r, or, if the path misses it, comes
closest (`encounter_fraction`). The obstacle sits at the paper's place (σ_c = σ_via) and
`reference_start` is set so that the encounter falls at t_e; when t_e comes before the encounter
that place allows even with `reference_start` = 0, the obstacle moves back along the path
(σ_c < σ_via) until the reference meets it at t_e, but never closer to p0 than
``obstacle.start_clearance`` (surface to p0); the encounter time actually realised is recorded
(`place_obstacle`), and each run also records it as measured on the env's own reference table.

*Disturbance* (`draw_disturbance`; f_dis the per-joint nominal ``disturbance.nominal``, the
paper's [6, 6, 6, 6, 2, 2, 2] N·m): with m_j = ± a_j f_dis,j (a_j drawn in ``scale``) and a
split c ∈ [0, 1], "constant" is f = m; "sinusoid" is c m + (1 − c) m sin(2π ν_j t + φ_j); and
"random_walk" is a bounded low-pass random walk of bound (1 − c)|m| around c m. The varying part's
rate |ḟ_j| stays ≤ ``rate_max`` · f_dis,j (ν_j is lowered, the random walk's smoothing raised as
needed); the env's quintic switch-on over ``disturbance.ramp`` s comes on top. Each run records
the rate it realised (max_t |Δf_j/dt| / f_dis,j, 1/s).

Filters (``filters:``, each with a ``type``)
--------------------------------------------
| type | built as |
|---|---|
| none | the env unfiltered |
| default | ``ESOCBFSafetyFilter(env, delay=told)``: whatever the library's default is when the campaign runs (its resolved config is written to the results) |
| config | ``ESOCBFSafetyFilter(env, FilterConfig, delay=told)`` from ``config`` (a YAML path, relative to the spec's folder, or a mapping) or ``preset`` ("sound") plus ``overrides`` |
| baseline | `esocbf_gym.experiments.baselines.make_baseline` (e.g. "hocbf_oracle": the HOCBF-QP on the true state; it is not told the delay) |

Real-robot options (``sets.<name>.env``): a set may fix env keywords for all its episodes, the
options of docs/realrobot.md listed in `REAL_ROBOT_OPTIONS` (friction, torque_interface,
torque_lowpass_hz, torque_rate_limit, encoder_resolution, command_faults, sensor_faults; the noise
stays the envelope's ``noise``). They are checked at load by the env's own parsers; an unknown key
or a bad value is a `SpecError` naming the set and the key. ``configs/campaigns/realrobot.yaml``
uses them. Each run records ``faults_detected`` (steps with qp_status "sensor_fault").

A filter that refuses a scenario at construction (a ValueError: e.g. the sound margin with an
input delay) makes the run *rejected*, counted apart. Any other exception, at any point of a
run, makes it a *crash*: it is recorded with its message and the step it happened at, and the
campaign goes on.

Nominals: "pid" (`PIDController.from_env`, tracking the reference) and "jitter"
(`JitteryNominal`: random smoothed torques with jumps plus a task-space pull of the end-effector
point into the obstacle, timed to arrive at the encounter time — a nominal that tries to cause
violations).

Per run (one JSON line): violation steps, violating, min clearance (m: min over steps of the true
distance of the end-effector point to the obstacle surface), tracking RMSE (m), interventions,
fallback steps (and every ``qp_status`` class counted), start-phase steps, reflex stop, crash,
wall time, and the scenario. Figures per (set, filter, nominal): episodes, violating episodes,
crashes, rejected, reflex stops, min clearance (min and median), RMSE median, interventions
median, fallback steps total (`figures`).

Files in ``--out``
------------------
| file | content |
|---|---|
| ``campaign.json`` | the resolved spec: every set's full envelope, every filter's FilterConfig as it ran (written atomically before the first run) |
| ``campaign_resolved.yaml`` | the same, as YAML |
| ``episodes/<set>/<filter>__<nominal>.jsonl`` | one line per finished run, appended and fsynced as it finishes |
| ``figures.json`` | the figures and the selection they cover (atomic) |

``--resume`` reads the shards, drops a torn last line if a run was interrupted mid-write, checks
that the spec has not changed for what it covers, and runs only what is missing. Results do
not depend on ``--workers`` (each run is a pure function of the spec and its key; ordering is
by key). With ``--workers`` ≥ 2 runs happen in worker processes (spawned); a worker that dies
takes no run down with it but its own: the runs it had in flight are re-run one at a time, and
one that kills a worker again is recorded as a crash.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
import traceback
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from esocbf_gym.presets import path as preset_path
from esocbf_gym.experiments.strict import SpecError, check_mapping, check_name, check_number
from esocbf_gym.safety.qp import FALLBACK_STATUSES as _FALLBACK_CLASSES

__all__ = [
    "SpecError",
    "Interval",
    "ObstacleEnvelope",
    "DisturbanceEnvelope",
    "Envelope",
    "JitterSpec",
    "FilterSpec",
    "SetSpec",
    "CampaignSpec",
    "Scenario",
    "RunKey",
    "JitteryNominal",
    "null_space_projector",
    "DEFAULT_SPEC",
    "NOMINALS",
    "load_spec",
    "spec_from_dict",
    "min_jerk_inverse",
    "encounter_fraction",
    "encounter_time_on_table",
    "place_obstacle",
    "draw_disturbance",
    "draw_scenario",
    "run_one",
    "figures",
    "format_table",
    "run_campaign",
    "add_arguments",
    "run",
    "main",
]

_REPO = Path(__file__).resolve().parents[2]
#: The shipped campaign spec (packaged; its copy: configs/campaigns/default.yaml).
DEFAULT_SPEC = preset_path("campaigns/default")
ENV_ID = "esocbf_gym/PandaObstacle-v0"
_SHAPES = ("constant", "sinusoid", "random_walk")
_FILTER_TYPES = ("none", "default", "config", "baseline")
_PAPER_F_DIS = (6.0, 6.0, 6.0, 6.0, 2.0, 2.0, 2.0)
_PAPER_OVERSHOOT = 0.10  # m: PandaObstacle-v0's reference_overshoot default (the paper's path)

# Independent random streams per quantity (see the module docstring: sets stay paired).
_STREAM_OBSTACLE, _STREAM_TIMING, _STREAM_DISTURBANCE, _STREAM_DELAY, _STREAM_NOISE, _STREAM_SEEDS = range(1, 7)


# ============================================================================================ spec
_number = check_number
_mapping = check_mapping
_name = check_name


def _check_min(x: float, where: str, minimum: float | None, strict: bool) -> None:
    if minimum is None:
        return
    if x < minimum or (strict and x == minimum):
        raise SpecError(f"{where} must be {'>' if strict else '>='} {minimum:g}, got {x:g}")


def _finite(value: Any, where: str, *, minimum: float | None = None, strict: bool = False) -> float:
    x = _number(value, where)
    if not math.isfinite(x):
        raise SpecError(f"{where} must be finite, got {x}")
    _check_min(x, where, minimum, strict)
    return x


def _names(value: Any, where: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    if not isinstance(value, (list, tuple)) or not value:
        raise SpecError(f"{where} must be a non-empty list of names, got {value!r}")
    out = tuple(_name(v, f"{where}[{i}]") for i, v in enumerate(value))
    if len(set(out)) != len(out):
        raise SpecError(f"{where} lists a name twice: {list(out)}")
    return out


@dataclass(frozen=True)
class Interval:
    """A closed range [lo, hi] of one quantity; ``lo == hi`` is a fixed value."""

    lo: float
    hi: float

    @classmethod
    def parse(cls, value: Any, where: str, *, minimum: float | None = None, strict: bool = False) -> Interval:
        """From ``[lo, hi]`` or a single number; checks finiteness, ``lo <= hi`` and the lower bound."""
        if isinstance(value, (list, tuple)):
            if len(value) != 2:
                raise SpecError(f"{where} must be [lo, hi] or a number, got {list(value)!r}")
            lo, hi = (_finite(v, f"{where}[{i}]") for i, v in enumerate(value))
        else:
            lo = hi = _finite(value, where)
        if lo > hi:
            raise SpecError(f"{where} must be [lo, hi] with lo <= hi, got [{lo:g}, {hi:g}]")
        _check_min(lo, f"{where} (lower end)", minimum, strict)
        return cls(lo, hi)

    def draw(self, rng: np.random.Generator) -> float:
        """One uniform draw (always consumes one number, so that streams stay aligned)."""
        x = float(rng.random())
        return self.lo + x * (self.hi - self.lo)

    def to_list(self) -> list[float]:
        return [self.lo, self.hi]


@dataclass(frozen=True)
class ObstacleEnvelope:
    """Where the sphere is: ``offset_max`` (m) from its place on the path, radius range (m), and
    the least distance ``start_clearance`` (m) of its surface from the start point p(q0)."""

    offset_max: float = 0.03
    radius: Interval = Interval(0.015, 0.04)
    start_clearance: float = 0.001

    @classmethod
    def parse(cls, data: Any, where: str) -> ObstacleEnvelope:
        d = _mapping(data, where, ("offset_max", "radius", "start_clearance"))
        out = cls()
        kw: dict[str, Any] = {}
        if "offset_max" in d:
            kw["offset_max"] = _finite(d["offset_max"], f"{where}.offset_max", minimum=0.0)
        if "radius" in d:
            kw["radius"] = Interval.parse(d["radius"], f"{where}.radius", minimum=0.0, strict=True)
        if "start_clearance" in d:
            kw["start_clearance"] = _finite(d["start_clearance"], f"{where}.start_clearance", minimum=0.0)
        return dataclasses.replace(out, **kw)


@dataclass(frozen=True)
class DisturbanceEnvelope:
    """Shapes, size (× `nominal` f_dis, per joint, random sign), sinusoid frequency (Hz), rate bound
    of the varying part (``rate_max`` × f_dis per s; None: unbounded), switch-on ramp (s), and the
    random walk's increment std (fraction of its bound per step)."""

    shapes: tuple[str, ...] = _SHAPES
    scale: Interval = Interval(0.0, 1.5)
    frequency: Interval = Interval(0.05, 2.0)
    rate_max: float | None = 12.0
    ramp: float = 0.25
    step_std: float = 0.05
    nominal: tuple[float, ...] = _PAPER_F_DIS

    @classmethod
    def parse(cls, data: Any, where: str) -> DisturbanceEnvelope:
        d = _mapping(data, where, ("shapes", "scale", "frequency", "rate_max", "ramp", "step_std", "nominal"))
        kw: dict[str, Any] = {}
        if "shapes" in d:
            shapes = d["shapes"]
            if not isinstance(shapes, (list, tuple)) or not shapes:
                raise SpecError(f"{where}.shapes must be a non-empty list of {list(_SHAPES)}, got {shapes!r}")
            for i, s in enumerate(shapes):
                if s not in _SHAPES:
                    raise SpecError(f"{where}.shapes[{i}] must be one of {list(_SHAPES)}, got {s!r}")
            kw["shapes"] = tuple(shapes)
        if "scale" in d:
            kw["scale"] = Interval.parse(d["scale"], f"{where}.scale", minimum=0.0)
        if "frequency" in d:
            kw["frequency"] = Interval.parse(d["frequency"], f"{where}.frequency", minimum=0.0)
        if "rate_max" in d:
            kw["rate_max"] = None if d["rate_max"] is None else _finite(
                d["rate_max"], f"{where}.rate_max", minimum=0.0, strict=True)
        if "ramp" in d:
            kw["ramp"] = _finite(d["ramp"], f"{where}.ramp", minimum=0.0)
        if "step_std" in d:
            kw["step_std"] = _finite(d["step_std"], f"{where}.step_std", minimum=0.0)
        if "nominal" in d:
            nom = d["nominal"]
            if not isinstance(nom, (list, tuple)) or not nom:
                raise SpecError(f"{where}.nominal must be one torque per joint (N*m), got {nom!r}")
            kw["nominal"] = tuple(_finite(v, f"{where}.nominal[{i}]", minimum=0.0, strict=True)
                                  for i, v in enumerate(nom))
        return dataclasses.replace(cls(), **kw)


@dataclass(frozen=True)
class Envelope:
    """The ranges of one set of episodes (see the module docstring's table)."""

    obstacle: ObstacleEnvelope = ObstacleEnvelope()
    disturbance: DisturbanceEnvelope = DisturbanceEnvelope()
    encounter_time: Interval = Interval(0.2, 3.0)
    reference_duration: Interval = Interval(2.5, 3.5)
    delay: Interval = Interval(0.0, 0.015)
    delay_excess: Interval = Interval(0.0, 0.0)
    noise: Interval = Interval(0.0, 1.0e-5)

    _KEYS = ("obstacle", "disturbance", "encounter_time", "reference_duration", "delay", "delay_excess", "noise")

    @classmethod
    def parse(cls, data: Any, where: str) -> Envelope:
        d = _mapping(data, where, cls._KEYS)
        kw: dict[str, Any] = {}
        if "obstacle" in d:
            kw["obstacle"] = ObstacleEnvelope.parse(d["obstacle"], f"{where}.obstacle")
        if "disturbance" in d:
            kw["disturbance"] = DisturbanceEnvelope.parse(d["disturbance"], f"{where}.disturbance")
        if "encounter_time" in d:
            kw["encounter_time"] = Interval.parse(d["encounter_time"], f"{where}.encounter_time", minimum=0.0)
        if "reference_duration" in d:
            kw["reference_duration"] = Interval.parse(d["reference_duration"], f"{where}.reference_duration",
                                                      minimum=0.0, strict=True)
        for key in ("delay", "delay_excess", "noise"):
            if key in d:
                kw[key] = Interval.parse(d[key], f"{where}.{key}", minimum=0.0)
        return dataclasses.replace(cls(), **kw)


@dataclass(frozen=True)
class JitterSpec:
    """Settings of `JitteryNominal`. Random torques are in units of a_j = q̈max_j / (M(q0)⁻¹)_jj,
    the torque that alone accelerates joint j at its reflex limit (≈ 6-9 N·m on the Panda's big
    joints, 2 N·m on the wrist: a fraction of the 87/12 N·m box would trip a reflex at once)."""

    torque_noise: float = 0.15  # std of the smoothed random torque, × a_j
    cutoff: float = 5.0  # Hz, its low-pass
    jump_rate: float = 2.0  # 1/s, rate of the jumps of a held offset torque
    jump: float = 0.3  # the offset is uniform in ±jump × a_j
    stiffness: float = 800.0  # N/m, pull of the end-effector point towards its target
    damping: float = 60.0  # N·s/m, task-space damping
    posture_bandwidth: float = 5.0  # rad/s, null-space PD towards q0 (keeps the arm off its joint limits)
    velocity_cutoff: float = 50.0  # Hz, low-pass of the finite-difference velocity

    @classmethod
    def parse(cls, data: Any, where: str) -> JitterSpec:
        names = tuple(f.name for f in dataclasses.fields(cls))
        d = _mapping(data, where, names)
        kw = {k: _finite(v, f"{where}.{k}", minimum=0.0) for k, v in d.items()}
        for k in ("cutoff", "velocity_cutoff"):
            if k in kw and kw[k] == 0.0:
                raise SpecError(f"{where}.{k} must be > 0, got 0")
        return dataclasses.replace(cls(), **kw)


@dataclass(frozen=True)
class FilterSpec:
    """One filter to compare: ``type`` (none, default, config, baseline) and its source."""

    type: str
    config: Any = None  # YAML path (str) or mapping, type "config" (and optionally "baseline")
    preset: str | None = None
    baseline: str | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def parse(cls, data: Any, where: str) -> FilterSpec:
        d = _mapping(data, where, ("type", "config", "preset", "baseline", "overrides"))
        kind = d.get("type")
        if kind not in _FILTER_TYPES:
            raise SpecError(f"{where}.type must be one of {list(_FILTER_TYPES)}, got {kind!r}")
        overrides = d.get("overrides", {}) or {}
        if not isinstance(overrides, Mapping):
            raise SpecError(f"{where}.overrides must be a mapping of FilterConfig fields, got {overrides!r}")
        if "delay" in overrides:
            raise SpecError(f"{where}.overrides.delay: the campaign tells the filter the delay of each episode")
        config, preset, baseline = d.get("config"), d.get("preset"), d.get("baseline")
        if kind == "config":
            if (config is None) == (preset is None):
                raise SpecError(f"{where}: type 'config' needs exactly one of 'config' (path or mapping) and 'preset'")
        elif kind == "baseline":
            if baseline is None:
                raise SpecError(f"{where}: type 'baseline' needs 'baseline' (a name of BASELINES)")
            if preset is not None:
                raise SpecError(f"{where}.preset: only for type 'config'")
        else:
            for key in ("config", "preset", "baseline"):
                if d.get(key) is not None:
                    raise SpecError(f"{where}.{key}: not used by type {kind!r}")
            if kind == "none" and overrides:
                raise SpecError(f"{where}.overrides: not used by type 'none'")
        if kind != "baseline" and baseline is not None:
            raise SpecError(f"{where}.baseline: only for type 'baseline'")
        if config is not None and not isinstance(config, (str, Mapping)):
            raise SpecError(f"{where}.config must be a YAML path or a mapping, got {config!r}")
        return cls(kind, config, preset, baseline, dict(overrides))


@dataclass(frozen=True)
class SetSpec:
    """One set of episodes: its full envelope, whether it is inside the stated envelope,
    optionally its own episode count, and the env's real-robot options for its episodes
    (``env``: a mapping of `REAL_ROBOT_OPTIONS`, the same for every episode of the set)."""

    envelope: Envelope
    inside: bool = True
    description: str = ""
    episodes: int | None = None
    env: Mapping[str, Any] = field(default_factory=dict)


#: the env keywords a set may fix for all its episodes (``sets.<name>.env``): the real-robot options
#: of docs/realrobot.md (observation noise is the envelope's ``noise``); checked at load by the
#: env's own parsers, so a bad value is a SpecError naming the set and the key
REAL_ROBOT_OPTIONS = ("friction", "torque_interface", "torque_lowpass_hz", "torque_rate_limit", "encoder_resolution",
                      "command_faults", "sensor_faults")


def _parse_env_options(data: Any, where: str) -> dict[str, Any]:
    d = _mapping(data, where, REAL_ROBOT_OPTIONS)
    from esocbf_gym.envs import realrobot as rr

    n, dt = len(_PAPER_F_DIS), 1.0e-3  # PandaObstacle-v0's joints and period
    checks: dict[str, Callable[[Any], Any]] = {
        "friction": lambda v: rr.parse_friction(v, n),
        "torque_interface": rr.parse_torque_interface,
        "command_faults": rr.parse_command_faults,
        "sensor_faults": lambda v: rr.parse_sensor_faults(v, n, dt),
    }
    out: dict[str, Any] = {}
    for key, value in d.items():
        try:
            if key in checks:
                checks[key](value)
            elif value is not None:
                arr = np.asarray(value, dtype=float).reshape(-1)
                if arr.size not in (1, n) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                    raise ValueError(f"must be a positive number or {n} of them, got {value!r}")
        except (TypeError, ValueError) as exc:
            raise SpecError(f"{where}.{key}: {exc}") from None
        out[key] = _clean(value)
    return out


def _count(value: Any, where: str, *, minimum: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise SpecError(f"{where} must be a whole number >= {minimum}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class CampaignSpec:
    """A whole campaign (see ``configs/campaigns/default.yaml``)."""

    episodes: int
    seed: int
    episode_duration: float
    nominals: tuple[str, ...]
    filters: Mapping[str, FilterSpec]
    run_filters: tuple[str, ...]
    sets: Mapping[str, SetSpec]
    run_sets: tuple[str, ...]
    jitter: JitterSpec = JitterSpec()
    base_dir: str = "."  # where relative filter config paths are resolved
    env: str | None = None  # "module:attr" of another env's campaign adapter (None: PandaObstacle-v0)

    def set_episodes(self, name: str) -> int:
        n = self.sets[name].episodes
        return self.episodes if n is None else n


_TOP_KEYS = ("episodes", "seed", "episode_duration", "nominals", "filters", "run_filters", "envelope",
             "sets", "run_sets", "jitter", "description", "env")


def env_adapter(entry: str | None) -> Any:
    """The campaign adapter an ``env:`` entry point names ("module:attr"; e.g.
    `esocbf_gym.experiments.campaign_arm3.ARM3`), None for PandaObstacle-v0. An adapter gives
    ``env_id``, ``nominals`` (name → builder), ``draw_scenario(envelope, seed, episode)``,
    ``make_env(scenario, episode_duration)``, ``build_filter(rf, env, told_delay)`` and
    ``default_config()``."""
    if entry is None:
        return None
    import importlib

    mod, _, attr = str(entry).partition(":")
    try:
        obj = getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError, ValueError) as exc:
        raise SpecError(f"env: cannot load {entry!r} as module:attr ({exc})") from None
    for need in ("env_id", "nominals", "draw_scenario", "make_env", "build_filter", "default_config"):
        if not hasattr(obj, need):
            raise SpecError(f"env: {entry!r} has no {need!r} (not a campaign env adapter)")
    return obj


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """Deep merge: mappings merge key by key, anything else replaces (unknown keys survive, so
    that the strict parse of the result names them)."""
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def spec_from_dict(data: Any, base_dir: str | os.PathLike[str] = ".") -> CampaignSpec:
    """Build and validate a `CampaignSpec` from a mapping (the YAML's content)."""
    d = _mapping(data, "campaign", _TOP_KEYS)
    for key in ("episodes", "seed", "episode_duration", "filters", "sets"):
        if key not in d:
            raise SpecError(f"campaign: missing key {key!r}")
    episodes = _count(d["episodes"], "episodes")
    seed = _count(d["seed"], "seed")
    duration = _finite(d["episode_duration"], "episode_duration", minimum=0.0, strict=True)
    if "description" in d and not isinstance(d["description"], str):
        raise SpecError("description must be text")

    base_raw = d.get("envelope", {}) or {}
    Envelope.parse(base_raw, "envelope")  # errors in the base are reported as the base's

    fdata = d["filters"]
    if not isinstance(fdata, Mapping) or not fdata:
        raise SpecError("filters must be a non-empty mapping name -> filter")
    filters = {_name(k, f"filters key {k!r}"): FilterSpec.parse(v, f"filters.{k}") for k, v in fdata.items()}

    sdata = d["sets"]
    if not isinstance(sdata, Mapping) or not sdata:
        raise SpecError("sets must be a non-empty mapping name -> set")
    sets: dict[str, SetSpec] = {}
    for name, raw in sdata.items():
        where = f"sets.{_name(name, f'sets key {name!r}')}"
        s = _mapping(raw if raw is not None else {}, where, ("envelope", "inside", "description", "episodes", "env"))
        over = s.get("envelope", {}) or {}
        if not isinstance(over, Mapping):
            raise SpecError(f"{where}.envelope must be a mapping (overrides of the top-level envelope)")
        env = Envelope.parse(_merge(base_raw, over), f"{where}.envelope")
        inside = s.get("inside", True)
        if not isinstance(inside, bool):
            raise SpecError(f"{where}.inside must be true or false, got {inside!r}")
        desc = s.get("description", "")
        if not isinstance(desc, str):
            raise SpecError(f"{where}.description must be text")
        n = None if s.get("episodes") is None else _count(s["episodes"], f"{where}.episodes")
        sets[name] = SetSpec(env, inside, desc, n, _parse_env_options(s.get("env", {}) or {}, f"{where}.env"))

    env_entry = d.get("env")
    if env_entry is not None and not isinstance(env_entry, str):
        raise SpecError(f"env must be a 'module:attr' entry point, got {env_entry!r}")
    adapter = env_adapter(env_entry)
    known_nominals = NOMINALS if adapter is None else adapter.nominals
    nominals = _names(d.get("nominals", ["pid", "jitter"]), "nominals")
    for i, nom in enumerate(nominals):
        if nom not in known_nominals:
            raise SpecError(f"nominals[{i}] must be one of {sorted(known_nominals)}, got {nom!r}")
    run_filters = _names(d.get("run_filters", list(filters)), "run_filters")
    for i, f in enumerate(run_filters):
        if f not in filters:
            raise SpecError(f"run_filters[{i}]: no filter named {f!r} (filters: {list(filters)})")
    run_sets = _names(d.get("run_sets", list(sets)), "run_sets")
    for i, s in enumerate(run_sets):
        if s not in sets:
            raise SpecError(f"run_sets[{i}]: no set named {s!r} (sets: {list(sets)})")
    jitter = JitterSpec.parse(d.get("jitter", {}) or {}, "jitter")
    return CampaignSpec(episodes, seed, duration, nominals, filters, run_filters, sets, run_sets, jitter,
                        str(Path(base_dir).resolve()), env_entry)


def load_spec(path: str | os.PathLike[str]) -> CampaignSpec:
    """Read a campaign YAML (`yaml.safe_load`); relative filter config paths resolve against its folder."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SpecError(f"--spec {path}: cannot read it ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SpecError(f"--spec {path}: not valid YAML ({exc})") from None
    return spec_from_dict(data if data is not None else {}, path.parent)


# ============================================================================================ geometry
def _min_jerk_s(tau: float) -> float:
    tau = min(max(tau, 0.0), 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def min_jerk_inverse(s: float) -> float:
    """τ ∈ [0, 1] with s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ = s (the min-jerk law of `envs.reference.min_jerk`,
    strictly increasing on [0, 1]); s is clipped to [0, 1]."""
    from scipy.optimize import brentq

    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return float(brentq(lambda t: _min_jerk_s(t) - s, 0.0, 1.0, xtol=1e-14, rtol=1e-14))


def encounter_fraction(p0: np.ndarray, goal: np.ndarray, center: np.ndarray, radius: float) -> float:
    """Path fraction σ ∈ [0, 1] at which the point moving on P(σ) = p0 + σ(goal − p0) first
    reaches the sphere (center, radius): its first entry if the line passes within `radius`,
    else the point of closest approach. Closed form: with e the unit direction, L the length,
    a = (c − p0)·e and d⊥ the line's distance to c, σ = (a − √max(r² − d⊥², 0)) / L, clipped."""
    p0, goal, center = (np.asarray(x, dtype=np.float64) for x in (p0, goal, center))
    d = goal - p0
    length = float(np.linalg.norm(d))
    e = d / length
    rel = center - p0
    a = float(rel @ e)
    perp2 = max(float(rel @ rel) - a * a, 0.0)
    chord = math.sqrt(max(radius * radius - perp2, 0.0))
    return min(max((a - chord) / length, 0.0), 1.0)


def encounter_time_on_table(p_ref: np.ndarray, dt: float, center: np.ndarray, radius: float) -> float:
    """The same encounter measured on a tabulated reference ``p_ref[k]`` = p_ref(k dt): the first
    k dt with ‖p_ref − c‖ − r ≤ max(min_k(‖p_ref − c‖ − r), 0) + 1e-9 m."""
    dist = np.linalg.norm(np.asarray(p_ref) - np.asarray(center)[None, :], axis=1) - radius
    target = max(float(dist.min()), 0.0) + 1e-9
    return float(np.flatnonzero(dist <= target)[0]) * dt


@dataclass(frozen=True)
class _Placement:
    center: np.ndarray
    reference_start: float
    encounter_time: float  # realised, s
    path_fraction: float  # σ_c of the obstacle's place on the path


def place_obstacle(p0: np.ndarray, goal: np.ndarray, via_fraction: float, offset: np.ndarray, radius: float,
                   duration: float, encounter_time: float, start_clearance: float) -> _Placement:
    """Place the sphere c = P(σ_c) + offset and choose `reference_start` ≥ 0 so that the reference
    (min-jerk from p0 to goal over `duration`) meets it at `encounter_time` (module docstring).

    σ_c = `via_fraction` (the paper's place) when the encounter there, τ_e·D after the start, is
    ≤ the wanted time; otherwise `reference_start` = 0 and σ_c < via_fraction is solved in closed
    form from the wanted path fraction s(t_e / D) (the encounter fraction shifts one to one with
    σ_c), held at the least σ_c whose surface is `start_clearance` from p0. Returns the realised
    encounter time (equal to the wanted one unless the clearance or σ_c ≥ 0 bound it)."""
    p0, goal, offset = (np.asarray(x, dtype=np.float64) for x in (p0, goal, offset))
    d = goal - p0
    length = float(np.linalg.norm(d))
    e = d / length

    def center_at(sigma: float) -> np.ndarray:
        return p0 + sigma * d + offset

    def time_after_start(sigma: float) -> float:
        return duration * min_jerk_inverse(encounter_fraction(p0, goal, center_at(sigma), radius))

    t_via = time_after_start(via_fraction)
    if encounter_time >= t_via:
        return _Placement(center_at(via_fraction), encounter_time - t_via, encounter_time, via_fraction)
    # encounter fraction = σ_c + (u·e)/L − √max(r² − |u⊥|², 0)/L while it stays inside [0, 1]
    ue = float(offset @ e)
    perp2 = max(float(offset @ offset) - ue * ue, 0.0)
    chord = math.sqrt(max(radius * radius - perp2, 0.0))
    wanted = _min_jerk_s(encounter_time / duration)
    sigma = wanted - ue / length + chord / length
    # least σ_c with ‖P(σ_c) + u − p0‖ − r ≥ clearance: |σL e + u| = r + clearance
    reach = radius + start_clearance
    sigma_min = (-ue + math.sqrt(reach * reach - perp2)) / length if reach * reach > perp2 else 0.0
    sigma = min(max(sigma, sigma_min, 0.0), via_fraction)
    return _Placement(center_at(sigma), 0.0, time_after_start(sigma), sigma)


_GEOMETRY: tuple[np.ndarray, np.ndarray, float, float] | None = None


def _path_geometry() -> tuple[np.ndarray, np.ndarray, float, float]:
    """(p0, goal, σ_via, dt) of PandaObstacle-v0's default path, computed as the env does."""
    global _GEOMETRY
    if _GEOMETRY is None:
        import mujoco

        from esocbf_gym.envs.spec import MODEL_PATH, PANDA_Q0, PAPER_OBSTACLE_CENTER

        model = mujoco.MjModel.from_xml_path(MODEL_PATH)
        data = mujoco.MjData(model)
        data.qpos[:] = PANDA_Q0
        mujoco.mj_kinematics(model, data)
        p0 = data.site("ee").xpos.copy()
        via = np.asarray(PAPER_OBSTACLE_CENTER, dtype=np.float64)
        u = (via - p0) / np.linalg.norm(via - p0)
        goal = via + _PAPER_OVERSHOOT * u
        sigma_via = float(np.linalg.norm(via - p0) / np.linalg.norm(goal - p0))
        _GEOMETRY = (p0, goal, sigma_via, float(model.opt.timestep))
    return _GEOMETRY


# ============================================================================================ scenario
def _rng(seed: int, episode: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, episode, stream]))


def _periods(interval: Interval, dt: float, rng: np.random.Generator) -> int:
    """A whole number of periods, uniform over those in [lo, hi] (one draw consumed)."""
    lo, hi = int(math.ceil(interval.lo / dt - 1e-9)), int(math.floor(interval.hi / dt + 1e-9))
    x = float(rng.random())
    if hi < lo:
        raise SpecError(f"delay range [{interval.lo:g}, {interval.hi:g}] s contains no multiple of dt = {dt:g} s")
    return lo + min(int(x * (hi - lo + 1)), hi - lo)


def draw_disturbance(env: DisturbanceEnvelope, rng: np.random.Generator, dt: float) -> dict[str, Any]:
    """One disturbance of the envelope as a `make_disturbance` dict spec (module docstring).

    Consumes the same count of random numbers whatever the shape (streams stay aligned)."""
    f_nom = np.asarray(env.nominal, dtype=np.float64)
    n = f_nom.size
    shape = env.shapes[min(int(rng.random() * len(env.shapes)), len(env.shapes) - 1)]
    scale = np.array([env.scale.draw(rng) for _ in range(n)])
    sign = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    split = float(rng.random())
    freq = np.array([env.frequency.draw(rng) for _ in range(n)])
    phase = 2.0 * np.pi * rng.random(n)
    m = sign * scale * f_nom
    if shape == "constant":
        return {"type": "constant", "value": m.tolist()}
    varying = (1.0 - split) * m
    if shape == "sinusoid":
        amp = np.abs(varying)
        if env.rate_max is not None:
            # |d/dt a sin(2πνt)| ≤ 2πνa ≤ rate_max·f_nom
            cap = np.where(amp > 0, env.rate_max * f_nom / (2.0 * np.pi * np.maximum(amp, 1e-300)), np.inf)
            freq = np.minimum(freq, cap)
        return {"type": "sinusoid", "amplitude": varying.tolist(), "frequency": freq.tolist(),
                "phase": phase.tolist(), "offset": (split * m).tolist()}
    bound = np.abs(varying)
    smoothing = 0.02
    if env.rate_max is not None and bound.max() > 0:
        # the low-passed walk moves at most 2 bound / smoothing (RandomWalkDisturbance)
        smoothing = max(smoothing, float(np.max(2.0 * bound / (env.rate_max * f_nom))))
    return {"type": "random_walk", "step_std": (env.step_std * bound).tolist(), "bound": bound.tolist(),
            "offset": (split * m).tolist(), "smoothing": smoothing}


@dataclass(frozen=True)
class Scenario:
    """Everything drawn for one episode (SI units); `env_kwargs` gives the env's keywords."""

    episode: int
    obstacle_center: tuple[float, float, float]
    obstacle_radius: float
    obstacle_path_fraction: float
    reference_start: float
    reference_duration: float
    encounter_time_drawn: float
    encounter_time: float
    disturbance_shape: str
    disturbance: Mapping[str, Any]
    disturbance_ramp: float
    filter_delay: float
    action_delay: float
    observation_noise: float
    env_seed: int
    nominal_seed: int

    def env_kwargs(self, episode_duration: float) -> dict[str, Any]:
        return {
            "obstacle_center": list(self.obstacle_center),
            "obstacle_radius": self.obstacle_radius,
            "reference_start": self.reference_start,
            "reference_duration": self.reference_duration,
            "disturbance": dict(self.disturbance),
            "disturbance_ramp": self.disturbance_ramp,
            "action_delay": self.action_delay,
            "observation_noise": self.observation_noise,
            "episode_duration": episode_duration,
        }

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["obstacle_center"] = list(self.obstacle_center)
        d["disturbance"] = dict(self.disturbance)
        return d


def draw_scenario(envelope: Envelope, seed: int, episode: int) -> Scenario:
    """The scenario of episode `episode` of a campaign seeded `seed` (pure: same inputs, same scenario)."""
    p0, goal, sigma_via, dt = _path_geometry()
    ob = envelope.obstacle
    r_ob = _rng(seed, episode, _STREAM_OBSTACLE)
    radius = ob.radius.draw(r_ob)
    direction = r_ob.standard_normal(3)
    direction /= max(float(np.linalg.norm(direction)), 1e-300)
    offset = ob.offset_max * float(r_ob.random()) ** (1.0 / 3.0) * direction  # uniform in the ball

    r_t = _rng(seed, episode, _STREAM_TIMING)
    duration = envelope.reference_duration.draw(r_t)
    t_enc = envelope.encounter_time.draw(r_t)
    place = place_obstacle(p0, goal, sigma_via, offset, radius, duration, t_enc, ob.start_clearance)
    # the env tabulates on k dt: keep reference_start on the grid so the table is what we placed
    start = round(round(place.reference_start / dt) * dt, 12)

    r_d = _rng(seed, episode, _STREAM_DISTURBANCE)
    dist = draw_disturbance(envelope.disturbance, r_d, dt)

    r_l = _rng(seed, episode, _STREAM_DELAY)
    told = _periods(envelope.delay, dt, r_l)
    excess = _periods(envelope.delay_excess, dt, r_l)

    noise = envelope.noise.draw(_rng(seed, episode, _STREAM_NOISE))
    r_s = _rng(seed, episode, _STREAM_SEEDS)
    env_seed, nominal_seed = (int(x) for x in r_s.integers(0, 2**31 - 1, size=2))
    return Scenario(
        episode=episode,
        obstacle_center=tuple(float(x) for x in place.center),
        obstacle_radius=float(radius),
        obstacle_path_fraction=float(place.path_fraction),
        reference_start=float(start),
        reference_duration=float(duration),
        encounter_time_drawn=float(t_enc),
        encounter_time=float(place.encounter_time + (start - place.reference_start)),
        disturbance_shape=dist["type"],
        disturbance=dist,
        disturbance_ramp=envelope.disturbance.ramp,
        filter_delay=round(told * dt, 12),
        action_delay=round((told + excess) * dt, 12),
        observation_noise=float(noise),
        env_seed=env_seed,
        nominal_seed=nominal_seed,
    )


# ============================================================================================ nominals
def null_space_projector(J: np.ndarray, JMinv: np.ndarray) -> np.ndarray:
    """Dynamically consistent torque null-space projector N = I − Jᵀ(J M⁻¹ Jᵀ)⁻¹ J M⁻¹ (n × n):
    a torque N τ gives the task point no acceleration, J M⁻¹ N τ = 0 (Khatib 1987)."""
    lam = np.linalg.inv(JMinv @ J.T)  # task-space inertia Λ, kg (3 × 3)
    return np.eye(J.shape[1]) - J.T @ lam @ JMinv


class JitteryNominal:
    """An adversarial nominal: it tries to drive the end-effector point into the obstacle.

    u = G(q) + Jᵀ(k_p (x*(t) − p) − k_d J v̂) + N(K_q (q0 − q) − D_q v̂) + n(t) + o(t), clipped to
    the torque box, with q the measured position and v̂ a low-passed finite difference of it;
    x*(t) moves from p(q(0)) to the obstacle centre on a min-jerk law that arrives at the episode's
    encounter time and stays there; N = I − Jᵀ(J M⁻¹ Jᵀ)⁻¹ J M⁻¹ is the dynamically consistent
    null-space projector and K_q = ω_p² m, D_q = 2 ω_p m (m = 1/(M⁻¹)_jj at q0) a posture PD
    that keeps the redundant arm off its joint limits; n is a first-order low-pass of white noise
    with std ``torque_noise`` · a_j and o a held offset uniform in ± ``jump`` · a_j, redrawn at
    random instants (rate ``jump_rate``), a_j as in `JitterSpec`. Deterministic given `seed`
    (re-seeded by `reset`); SB3's ``predict`` signature.
    """

    def __init__(self, env: Any, *, target: Sequence[float], arrival_time: float, seed: int,
                 settings: JitterSpec = JitterSpec()) -> None:
        from esocbf_gym.models.robot_model import PinocchioRobotModel

        base = env.unwrapped
        spec = base.safety_spec
        self.model = PinocchioRobotModel.from_mjcf(spec.model_path, spec.ee_frame)
        self.n = int(spec.n_joints)
        self.dt = float(spec.dt)
        self._q_from_obs = spec.q_from_obs
        self.tau_max = np.asarray(spec.torque_limits, dtype=np.float64)
        self.q0 = np.asarray(base.q0, dtype=np.float64).copy()
        m_eff = 1.0 / np.diag(self.model.compute(self.q0, np.zeros(self.n)).Minv)
        self.a = np.minimum(np.asarray(spec.qdd_max, dtype=np.float64) * m_eff, self.tau_max)
        self.target = np.asarray(target, dtype=np.float64).reshape(3)
        self.arrival_time = max(float(arrival_time), self.dt)
        self.seed = int(seed)
        self.s = settings
        self._a_noise = 1.0 - math.exp(-2.0 * math.pi * settings.cutoff * self.dt)
        # white-noise std giving a stationary std of torque_noise·a after the low-pass
        self._w_std = settings.torque_noise * self.a * math.sqrt((2.0 - self._a_noise) / self._a_noise)
        self._a_vel = 1.0 - math.exp(-2.0 * math.pi * settings.velocity_cutoff * self.dt)
        wp = settings.posture_bandwidth
        self._kq, self._dq = wp * wp * m_eff, 2.0 * wp * m_eff
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._k = 0
        self._q_prev: np.ndarray | None = None
        self._v = np.zeros(self.n)
        self._noise = np.zeros(self.n)
        self._offset = np.zeros(self.n)
        self._p_start: np.ndarray | None = None

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        if episode_start is not None and bool(np.asarray(episode_start).reshape(-1)[0]) and self._k > 0:
            self.reset()
        st = self.s
        q = np.asarray(self._q_from_obs(observation), dtype=np.float64).reshape(-1)
        if self._q_prev is not None:
            self._v += self._a_vel * ((q - self._q_prev) / self.dt - self._v)
        self._q_prev = q.copy()
        terms = self.model.compute(q, self._v)
        if self._p_start is None:
            self._p_start = terms.p.copy()
        s = _min_jerk_s(self._k * self.dt / self.arrival_time)
        x_star = self._p_start + s * (self.target - self._p_start)
        J = terms.J
        force = st.stiffness * (x_star - terms.p) - st.damping * (J @ self._v)
        posture = null_space_projector(J, terms.JMinv) @ (self._kq * (self.q0 - q) - self._dq * self._v)
        self._noise += self._a_noise * (self._w_std * self._rng.standard_normal(self.n) - self._noise)
        if self._rng.random() < st.jump_rate * self.dt:
            self._offset = st.jump * self.a * self._rng.uniform(-1.0, 1.0, self.n)
        u = terms.G + J.T @ force + posture + self._noise + self._offset
        self._k += 1
        return np.clip(u, -self.tau_max, self.tau_max), state


def _pid_nominal(env: Any, scenario: Scenario, spec: CampaignSpec) -> Any:
    from esocbf_gym.agents import PIDController

    return PIDController.from_env(env)


def _jitter_nominal(env: Any, scenario: Scenario, spec: CampaignSpec) -> Any:
    return JitteryNominal(env, target=scenario.obstacle_center, arrival_time=scenario.encounter_time,
                          seed=scenario.nominal_seed, settings=spec.jitter)


#: nominal name → builder(env, scenario, spec) returning an object with SB3's ``predict``.
NOMINALS: dict[str, Callable[[Any, Scenario, CampaignSpec], Any]] = {
    "pid": _pid_nominal,
    "jitter": _jitter_nominal,
}


# ============================================================================================ filters
@dataclass(frozen=True)
class _ResolvedFilter:
    name: str
    type: str
    config: Any  # FilterConfig or None
    baseline: str | None
    overrides: Mapping[str, Any]
    source: str

    def describe(self, default_config: Mapping[str, Any] | None) -> dict[str, Any]:
        out: dict[str, Any] = {"type": self.type, "source": self.source}
        if self.baseline is not None:
            out["baseline"] = self.baseline
        if self.overrides:
            out["overrides"] = dict(self.overrides)
        if self.config is not None:
            out["config"] = self.config.to_dict()
        elif self.type == "default" and default_config is not None:
            out["config_at_run_time"] = dict(default_config)
        return out


def _resolve_filter(name: str, fs: FilterSpec, base_dir: str) -> _ResolvedFilter:
    from esocbf_gym.filter.config import SOUND_PRESET, FilterConfig

    where = f"filters.{name}"
    cfg, source = None, fs.type
    try:
        if fs.preset is not None:
            presets = {"sound": SOUND_PRESET}
            if fs.preset not in presets:
                raise SpecError(f"{where}.preset must be one of {sorted(presets)}, got {fs.preset!r}")
            cfg, source = FilterConfig.from_dict(presets[fs.preset]), f"preset {fs.preset}"
        elif isinstance(fs.config, Mapping):
            cfg, source = FilterConfig.from_dict(fs.config), "inline mapping"
        elif isinstance(fs.config, str):
            path = Path(fs.config)
            if not path.is_absolute():
                cand = Path(base_dir) / path
                path = cand if cand.exists() else _REPO / path
            if not path.exists():
                raise SpecError(f"{where}.config: no file {fs.config!r} (looked in {base_dir} and {_REPO})")
            cfg, source = FilterConfig.from_yaml(path), str(path)
        if cfg is not None and fs.overrides:
            cfg = cfg.replace(**fs.overrides)
        elif fs.type == "default" and fs.overrides:
            FilterConfig().replace(**fs.overrides)  # validate the names now
    except SpecError:
        raise
    except ValueError as exc:
        raise SpecError(f"{where}: {exc}") from None
    if fs.type == "baseline":
        from esocbf_gym.experiments.baselines import BASELINES

        if fs.baseline not in BASELINES:
            raise SpecError(f"{where}.baseline must be one of {sorted(BASELINES)}, got {fs.baseline!r}")
        source = f"baseline {fs.baseline}"
    overrides = dict(fs.overrides) if fs.type == "default" else {}
    return _ResolvedFilter(name, fs.type, cfg, fs.baseline, overrides, source)


def _build_filter(rf: _ResolvedFilter, env: Any, told_delay: float) -> Any:
    """Wrap `env` in the filter `rf`; a ValueError here is the filter refusing the scenario."""
    if rf.type == "none":
        return env
    if rf.type == "baseline":
        from esocbf_gym.experiments.baselines import make_baseline

        return make_baseline(rf.baseline, env, rf.config)
    from esocbf_gym.filter.wrapper import ESOCBFSafetyFilter

    if rf.type == "default":
        return ESOCBFSafetyFilter(env, delay=told_delay, **rf.overrides)
    return ESOCBFSafetyFilter(env, rf.config, delay=told_delay)


def _default_config_now() -> dict[str, Any]:
    """The config `ESOCBFSafetyFilter(env)` resolves to today on PandaObstacle-v0 (no delay)."""
    import gymnasium as gym

    import esocbf_gym  # noqa: F401
    from esocbf_gym.filter.wrapper import ESOCBFSafetyFilter

    env = gym.make(ENV_ID, episode_duration=0.01)
    try:
        return ESOCBFSafetyFilter(env).config.to_dict()
    finally:
        env.close()


# ============================================================================================ one run
@dataclass(frozen=True, order=True)
class RunKey:
    """One run: (set, episode, filter, nominal)."""

    set: str
    episode: int
    filter: str
    nominal: str

    def as_tuple(self) -> tuple[str, int, str, str]:
        return (self.set, self.episode, self.filter, self.nominal)


@dataclass(frozen=True)
class _Context:
    spec: CampaignSpec
    filters: Mapping[str, _ResolvedFilter]


def _step_counter(env: Any) -> Any:
    import gymnasium as gym

    class StepCounter(gym.Wrapper):
        """Counts the env steps that completed, so a crash can say where it happened."""

        def __init__(self, env: Any) -> None:
            super().__init__(env)
            self.steps = 0

        def reset(self, **kwargs: Any):
            self.steps = 0
            return self.env.reset(**kwargs)

        def step(self, action: Any):
            out = self.env.step(action)
            self.steps += 1
            return out

    return StepCounter(env)


def _clean(x: Any) -> Any:
    """JSON-safe: non-finite floats become None, numpy scalars plain Python."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def run_one(ctx: _Context, key: RunKey) -> dict[str, Any]:
    """Run one (set, episode, filter, nominal) and return its record. Never raises (except
    KeyboardInterrupt): an exception becomes ``outcome = "crash"`` with its message."""
    import warnings

    t0 = time.perf_counter()
    spec = ctx.spec
    rec: dict[str, Any] = {"set": key.set, "episode": key.episode, "filter": key.filter, "nominal": key.nominal,
                           "outcome": "crash", "message": ""}
    env = counter = None
    stage = "scenario"
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            adapter = env_adapter(spec.env)
            scenario = (draw_scenario if adapter is None else adapter.draw_scenario)(
                spec.sets[key.set].envelope, spec.seed, key.episode)
            rec["scenario"] = scenario.to_dict()
            stage = "env"
            import gymnasium as gym

            import esocbf_gym  # noqa: F401  (registers the envs)
            from esocbf_gym.experiments.evaluation import rollout

            if adapter is None:
                env = gym.make(ENV_ID, **scenario.env_kwargs(spec.episode_duration), **spec.sets[key.set].env)
            elif spec.sets[key.set].env:
                raise ValueError(f"set {key.set!r}: env options are for {ENV_ID}, not for the spec's env adapter")
            else:
                env = adapter.make_env(scenario, spec.episode_duration)
            base = env.unwrapped
            if adapter is None:
                rec["encounter_time_env"] = encounter_time_on_table(
                    base.reference.p, base.dt, np.asarray(scenario.obstacle_center), scenario.obstacle_radius)
            counter = _step_counter(env)
            stage = "filter"
            try:
                build = _build_filter if adapter is None else adapter.build_filter
                wrapped = build(ctx.filters[key.filter], counter, scenario.filter_delay)
            except ValueError as exc:
                rec["outcome"] = "rejected"
                rec["message"] = f"{type(exc).__name__}: {exc}"
                return rec
            stage = "nominal"
            nominal = (NOMINALS if adapter is None else adapter.nominals)[key.nominal](wrapped, scenario, spec)
            stage = "episode"
            stats, arrays = rollout(wrapped, nominal, seed=scenario.env_seed, record=True)
        statuses: dict[str, int] = {}
        for s in arrays.get("qp_status", []):
            statuses[str(s)] = statuses.get(str(s), 0) + 1
        f = arrays.get("f_dis")
        rate = None
        if f is not None and len(f) > 1:
            f_nom = np.asarray(spec.sets[key.set].envelope.disturbance.nominal)
            rate = float(np.max(np.abs(np.diff(f, axis=0)) / (base.dt * f_nom[None, :])))
        if not math.isfinite(stats.min_distance) and "ee_pos_true" in arrays:
            # an env without a safety_spec: the clearance from the true point and the scenario's sphere
            gap = np.linalg.norm(arrays["ee_pos_true"] - np.asarray(scenario.obstacle_center), axis=1)
            stats.min_distance = float(np.min(gap) - scenario.obstacle_radius)
        rec.update({
            "outcome": "ok",
            "steps": stats.steps,
            "violation_steps": stats.violations,
            "violating": stats.violations > 0,
            "min_clearance_m": stats.min_distance,
            "tracking_rmse_m": stats.tracking_rmse,
            "interventions": stats.interventions,
            "fallback_steps": stats.fallback_steps,
            "qp_status_counts": dict(sorted(statuses.items())),
            "start_steps": stats.start_steps,
            "reflex": stats.reflex,
            "reflex_stop": bool(stats.reflex),
            "disturbance_rate": rate,
            "faults_detected": int(statuses.get("sensor_fault", 0)),
        })
        msgs = []
        for w in caught:
            m = f"{w.category.__name__}: {w.message}"[:300]
            if m not in msgs:
                msgs.append(m)
        if msgs:
            rec["warnings"] = msgs[:5]
    except Exception as exc:  # a crash is a result, never the end of the campaign
        rec["outcome"] = "crash"
        rec["message"] = f"{type(exc).__name__}: {exc}"[:2000]
        rec["crash_stage"] = stage
        rec["crash_step"] = None if counter is None else int(counter.steps)
        rec["traceback"] = traceback.format_exc(limit=-6)[-4000:]
    finally:
        if env is not None:
            try:
                env.close()
            except Exception:  # noqa: BLE001 - closing must not turn a result into a crash
                pass
        rec["wall_time_s"] = time.perf_counter() - t0
    return rec


# ============================================================================================ figures
def _median(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.median(xs)) if xs else None


def _min(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(min(xs)) if xs else None


def figures(records: Sequence[Mapping[str, Any]], groups: Sequence[tuple[str, str, str]],
            inside: Mapping[str, bool] | None = None) -> list[dict[str, Any]]:
    """Figures per (set, filter, nominal), in the order of `groups` (deterministic: records are
    sorted by episode; wall time is reported but is the only non-deterministic entry)."""
    by: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {g: [] for g in groups}
    for r in records:
        g = (r["set"], r["filter"], r["nominal"])
        if g in by:
            by[g].append(r)
    rows = []
    for g in groups:
        rs = sorted(by[g], key=lambda r: r["episode"])
        ok = [r for r in rs if r["outcome"] == "ok"]
        fb: dict[str, int] = {c: 0 for c in _FALLBACK_CLASSES}
        for r in ok:
            for c in _FALLBACK_CLASSES:
                fb[c] += int(r.get("qp_status_counts", {}).get(c, 0))
        rows.append({
            "set": g[0], "filter": g[1], "nominal": g[2],
            "inside_envelope": None if inside is None else inside.get(g[0]),
            "episodes": len(rs),
            "completed": len(ok),
            "violating_episodes": sum(1 for r in ok if r["violating"]),
            "violation_steps": sum(int(r["violation_steps"]) for r in ok),
            "crashes": sum(1 for r in rs if r["outcome"] == "crash"),
            "rejected": sum(1 for r in rs if r["outcome"] == "rejected"),
            "reflex_stops": sum(1 for r in ok if r["reflex_stop"]),
            "min_clearance_min_m": _min([r["min_clearance_m"] for r in ok]),
            "min_clearance_median_m": _median([r["min_clearance_m"] for r in ok]),
            "tracking_rmse_median_m": _median([r["tracking_rmse_m"] for r in ok]),
            "interventions_median": _median([r["interventions"] for r in ok]),
            "start_steps_median": _median([r["start_steps"] for r in ok]),
            "fallback_steps_total": sum(fb.values()),
            "fallback_steps_by_class": fb,
            "faults_detected_total": sum(int(r.get("faults_detected", 0)) for r in ok),
            "episodes_with_faults_detected": sum(1 for r in ok if r.get("faults_detected", 0)),
            "crash_messages": sorted({r["message"] for r in rs if r["outcome"] == "crash"})[:5],
            "rejection_messages": sorted({r["message"] for r in rs if r["outcome"] == "rejected"})[:3],
            "wall_time_s_total": float(sum(r.get("wall_time_s", 0.0) for r in rs)),
        })
    return rows


def _fmt_mm(x: float | None) -> str:
    return "-" if x is None else f"{1e3 * x:.1f}"


def format_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The figures as a fixed-width text table (clearances and RMSE in mm)."""
    head = (f"{'set':<22} {'filter':<10} {'nominal':<7} {'eps':>4} {'viol':>4} {'crash':>5} {'rej':>4} "
            f"{'reflex':>6} {'clr min':>8} {'clr med':>8} {'RMSE med':>8} {'interv med':>10} {'fallbk':>6} {'faults':>6}")
    lines = [head, "-" * len(head)]
    for r in rows:
        iv = r["interventions_median"]
        lines.append(
            f"{r['set']:<22} {r['filter']:<10} {r['nominal']:<7} {r['episodes']:>4d} {r['violating_episodes']:>4d} "
            f"{r['crashes']:>5d} {r['rejected']:>4d} {r['reflex_stops']:>6d} "
            f"{_fmt_mm(r['min_clearance_min_m']):>8} {_fmt_mm(r['min_clearance_median_m']):>8} "
            f"{_fmt_mm(r['tracking_rmse_median_m']):>8} {('-' if iv is None else f'{iv:.0f}'):>10} "
            f"{r['fallback_steps_total']:>6d} {r.get('faults_detected_total', 0):>6d}")
    lines.append("eps = episodes, viol = violating episodes (true end-effector point inside the obstacle at "
                 "some step), rej = the filter refused the scenario at construction, faults = readings the filter refused "
                 "(qp_status sensor_fault); clearance and RMSE in mm")
    return "\n".join(lines)


# ============================================================================================ storage
def _shard_path(out: Path, key: RunKey) -> Path:
    return out / "episodes" / key.set / f"{key.filter}__{key.nominal}.jsonl"


def _append_line(path: Path, record: Mapping[str, Any]) -> None:
    """Append one JSON line with a single write and fsync it: a crash leaves at most a torn last
    line, which `_load_shards` drops and repairs."""
    path.parent.mkdir(parents=True, exist_ok=True)
    data = (json.dumps(_clean(dict(record)), sort_keys=True) + "\n").encode("utf-8")
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)


def _load_shards(out: Path) -> dict[tuple[str, int, str, str], dict[str, Any]]:
    """Every finished run in ``out/episodes``; a shard with a torn or invalid line is rewritten
    atomically without it."""
    from esocbf_gym.io import atomic_write_text

    done: dict[tuple[str, int, str, str], dict[str, Any]] = {}
    root = out / "episodes"
    if not root.exists():
        return done
    for path in sorted(root.glob("*/*.jsonl")):
        good, bad = [], 0
        text = path.read_text(encoding="utf-8", errors="replace")
        for line in text.splitlines(keepends=True):
            try:
                if not line.endswith("\n"):
                    raise ValueError("torn line")
                r = json.loads(line)
                k = (r["set"], int(r["episode"]), r["filter"], r["nominal"])
            except (ValueError, KeyError, TypeError):
                bad += 1
                continue
            done[k] = r
            good.append(line)
        if bad:
            atomic_write_text(path, "".join(good))
    return done


# ============================================================================================ campaign
def _resolved_doc(spec: CampaignSpec, filters: Mapping[str, _ResolvedFilter],
                  default_cfg: Mapping[str, Any] | None) -> dict[str, Any]:
    def interval(x: Any) -> Any:
        if isinstance(x, Interval):
            return x.to_list()
        if dataclasses.is_dataclass(x):
            return {f.name: interval(getattr(x, f.name)) for f in dataclasses.fields(x)}
        if isinstance(x, tuple):
            return list(x)
        return x

    adapter = env_adapter(spec.env)
    return _clean({
        "env_id": ENV_ID if adapter is None else adapter.env_id,
        "seed": spec.seed,
        "episode_duration": spec.episode_duration,
        "jitter": interval(spec.jitter),
        "sets": {name: {"inside": s.inside, "description": s.description, "envelope": interval(s.envelope),
                        **({"env": dict(s.env)} if s.env else {})}
                 for name, s in spec.sets.items()},
        "filters": {name: rf.describe(default_cfg) for name, rf in filters.items()},
    })


def _check_resume(stored: Mapping[str, Any], now: Mapping[str, Any], selected: Mapping[str, Sequence[str]]) -> None:
    """The stored campaign and this one must agree on everything the selected runs depend on."""
    for key in ("env_id", "seed", "episode_duration", "jitter"):
        if stored.get(key) != now.get(key):
            raise SpecError(f"--resume: {key} differs from the stored campaign ({stored.get(key)!r} != "
                            f"{now.get(key)!r}); use a new --out")
    for section in ("sets", "filters"):
        for name in selected[section]:
            val = now[section][name]
            old = stored.get(section, {}).get(name)
            if old is not None and old != val:
                raise SpecError(f"--resume: {section}.{name} differs from the stored campaign (its envelope or "
                                f"its resolved config changed); use a new --out")


def _worker_init(ctx: _Context) -> None:
    global _WORKER_CTX
    os.environ.setdefault("MUJOCO_GL", "egl")
    _WORKER_CTX = ctx


_WORKER_CTX: _Context | None = None


def _worker_run(key: RunKey) -> dict[str, Any]:
    assert _WORKER_CTX is not None
    return run_one(_WORKER_CTX, key)


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self.done = 0
        self.t0 = time.perf_counter()
        self._last = -1.0
        self.counts = {"ok": 0, "rejected": 0, "crash": 0, "violating": 0}

    def update(self, rec: Mapping[str, Any]) -> None:
        self.done += 1
        self.counts[rec["outcome"]] = self.counts.get(rec["outcome"], 0) + 1
        if rec.get("violating"):
            self.counts["violating"] += 1
        now = time.perf_counter()
        if not self.enabled:
            return
        if self.done == self.total or now - self._last >= 10.0:
            self._last = now
            el = now - self.t0
            eta = el / self.done * (self.total - self.done)
            c = self.counts
            print(f"[campaign] {self.done}/{self.total} runs, {el / 60:.1f} min, ~{eta / 60:.1f} min left "
                  f"(violating {c['violating']}, crashes {c['crash']}, rejected {c['rejected']})",
                  file=sys.stderr, flush=True)


def _run_pool(ctx: _Context, keys: list[RunKey], workers: int, sink: Callable[[dict[str, Any]], None],
              fn: Callable[[RunKey], dict[str, Any]] | None = None) -> None:
    """Run `keys` in `workers` spawned processes, handing each record to `sink` as it arrives.
    `fn` (default: `run_one` on the worker's context) must be importable by the workers."""
    import concurrent.futures as cf
    import multiprocessing as mp
    from concurrent.futures.process import BrokenProcessPool

    mpctx = mp.get_context("spawn")

    def pool(n: int) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=n, mp_context=mpctx, initializer=_worker_init, initargs=(ctx,))

    fn = _worker_run if fn is None else fn
    pending = list(reversed(keys))
    suspects: list[RunKey] = []
    ex = pool(workers)
    try:
        inflight: dict[cf.Future, RunKey] = {}
        while pending or inflight:
            while pending and len(inflight) < 2 * workers:
                k = pending.pop()
                inflight[ex.submit(fn, k)] = k
            done, _ = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
            broken = False
            for fut in done:
                k = inflight.pop(fut)
                try:
                    sink(fut.result())
                except BrokenProcessPool:
                    suspects.append(k)
                    broken = True
            if broken:
                suspects.extend(inflight.values())
                inflight.clear()
                ex.shutdown(wait=False, cancel_futures=True)
                ex = pool(workers)
        # runs in flight when a worker died: one at a time, so a second death names its run
        ex.shutdown(wait=True)
        ex = pool(1)
        for k in sorted(set(suspects)):
            try:
                sink(ex.submit(fn, k).result())
            except BrokenProcessPool as exc:
                sink({"set": k.set, "episode": k.episode, "filter": k.filter, "nominal": k.nominal,
                      "outcome": "crash", "message": f"worker process died during the run ({exc})",
                      "crash_stage": "process", "crash_step": None, "wall_time_s": 0.0})
                ex.shutdown(wait=False, cancel_futures=True)
                ex = pool(1)
    finally:
        ex.shutdown(wait=False, cancel_futures=True)


def run_campaign(spec: CampaignSpec, out: str | os.PathLike[str], *, workers: int = 1, resume: bool = False,
                 sets: Sequence[str] | None = None, filters: Sequence[str] | None = None,
                 nominals: Sequence[str] | None = None, episodes: int | None = None,
                 progress: bool = True, first_episode: int = 0) -> dict[str, Any]:
    """Run (or continue) a campaign into `out`; returns the figures document also written to
    ``out/figures.json``. `sets`, `filters`, `nominals` select by name (default: the spec's
    ``run_sets``, ``run_filters``, ``nominals``); `episodes` overrides every set's count.
    ``workers`` = 1 runs in this process; more use a pool of spawned processes. `first_episode`
    runs only the episodes from that index on (a shard ``[first_episode, episodes)`` of the
    campaign: the scenarios are those of the whole campaign, since each depends only on its index)."""
    from esocbf_gym.io import atomic_write_json, atomic_write_text

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SpecError(f"--workers must be a whole number >= 1, got {workers!r}")
    if episodes is not None:
        episodes = _count(episodes, "--episodes")
    first_episode = _count(first_episode, "first_episode")
    sel_sets = tuple(sets) if sets else spec.run_sets
    sel_filters = tuple(filters) if filters else spec.run_filters
    sel_nominals = tuple(nominals) if nominals else spec.nominals
    adapter = env_adapter(spec.env)
    for opt, names, known in (("--sets", sel_sets, spec.sets), ("--filters", sel_filters, spec.filters),
                              ("--nominals", sel_nominals, NOMINALS if adapter is None else adapter.nominals)):
        for nm in names:
            if nm not in known:
                raise SpecError(f"{opt}: no {opt[2:-1]} named {nm!r} (known: {', '.join(known)})")

    resolved = {name: _resolve_filter(name, spec.filters[name], spec.base_dir) for name in spec.filters}
    for s in sel_sets:  # a range that cannot be drawn (e.g. a delay range without a multiple of dt) fails now
        (draw_scenario if adapter is None else adapter.draw_scenario)(spec.sets[s].envelope, spec.seed, 0)
    default_cfg = None
    if any(resolved[f].type == "default" for f in sel_filters):
        default_cfg = _default_config_now() if adapter is None else adapter.default_config()
    doc = _resolved_doc(spec, resolved, default_cfg)

    out = Path(out)
    meta = out / "campaign.json"
    if meta.exists():
        if not resume:
            raise SpecError(f"--out {out} already holds a campaign; pass --resume to continue it or choose another --out")
        stored = json.loads(meta.read_text(encoding="utf-8"))["spec"]
        _check_resume(stored, doc, {"sets": sel_sets, "filters": sel_filters})
        for section in ("sets", "filters"):
            doc[section] = {**stored.get(section, {}), **doc[section]}
    atomic_write_json(meta, {"spec": doc})
    try:
        import yaml

        atomic_write_text(out / "campaign_resolved.yaml", yaml.safe_dump(doc, sort_keys=False))
    except ImportError:  # pragma: no cover - pyyaml is a dependency
        pass

    done = _load_shards(out) if resume else {}
    keys: list[RunKey] = []
    n_max = max((episodes if episodes is not None else spec.set_episodes(s)) for s in sel_sets)
    for ep in range(first_episode, n_max):
        for s in sel_sets:
            if ep >= (episodes if episodes is not None else spec.set_episodes(s)):
                continue
            for f in sel_filters:
                for nom in sel_nominals:
                    keys.append(RunKey(s, ep, f, nom))
    todo = [k for k in keys if k.as_tuple() not in done]
    if progress:
        print(f"[campaign] {len(keys)} runs selected, {len(keys) - len(todo)} already done, {len(todo)} to run "
              f"with {workers} worker(s); results in {out}", file=sys.stderr, flush=True)

    ctx = _Context(spec, resolved)
    prog = _Progress(len(todo), progress)

    def sink(rec: dict[str, Any]) -> None:
        key = RunKey(rec["set"], int(rec["episode"]), rec["filter"], rec["nominal"])
        _append_line(_shard_path(out, key), rec)
        done[key.as_tuple()] = _clean(rec)
        prog.update(rec)

    if workers == 1 or len(todo) <= 1:
        for k in todo:
            sink(run_one(ctx, k))
    else:
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
            os.environ.setdefault(var, "1")  # inherited by the spawned workers: 2 cores, no oversubscription
        _run_pool(ctx, todo, workers, sink)

    groups = [(s, f, nom) for s in sel_sets for f in sel_filters for nom in sel_nominals]
    selected = {k.as_tuple() for k in keys}
    records = [r for k, r in done.items() if k in selected]
    rows = figures(records, groups, {s: spec.sets[s].inside for s in spec.sets})
    result = {
        "env_id": doc["env_id"],
        "seed": spec.seed,
        "selection": {"sets": list(sel_sets), "filters": list(sel_filters), "nominals": list(sel_nominals),
                      "episodes": {s: (episodes if episodes is not None else spec.set_episodes(s)) for s in sel_sets},
                      "first_episode": first_episode},
        "figures": rows,
        "spec": doc,
    }
    atomic_write_json(out / "figures.json", _clean(result))
    return result


# ============================================================================================ CLI
def add_arguments(name: str, parser: argparse.ArgumentParser) -> None:
    """Options of ``esocbf-gym campaign`` (called by esocbf_gym.cli)."""
    parser.description = __doc__.splitlines()[0]
    parser.add_argument("--spec", type=Path, default=DEFAULT_SPEC,
                        help="campaign spec YAML (default: the packaged campaigns/default.yaml; its copy: "
                             "configs/campaigns/default.yaml)")
    parser.add_argument("--episodes", type=int, default=None, help="episodes per set (default: the spec's)")
    parser.add_argument("--seed", type=int, default=None, help="campaign seed (default: the spec's)")
    parser.add_argument("--out", type=Path, default=Path("results/campaign"), help="results folder")
    parser.add_argument("--sets", default=None, help="comma-separated set names (default: the spec's run_sets)")
    parser.add_argument("--filters", default=None,
                        help="comma-separated filter names (default: the spec's run_filters)")
    parser.add_argument("--nominals", default=None, help="comma-separated nominals (default: the spec's)")
    parser.add_argument("--workers", type=int, default=1, help="worker processes (results do not depend on it)")
    parser.add_argument("--resume", action="store_true", help="continue the campaign in --out, skipping finished runs")
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def run(name: str, args: argparse.Namespace) -> int:
    """Entry point of ``esocbf-gym campaign``: a bad spec or option exits with status 2 and one line."""
    try:
        spec = load_spec(args.spec)
        if args.seed is not None:
            spec = dataclasses.replace(spec, seed=_count(args.seed, "--seed"))
        sel = {}
        for opt in ("sets", "filters", "nominals"):
            val = getattr(args, opt)
            sel[opt] = None if val is None else _names(val, f"--{opt}")
        result = run_campaign(spec, args.out, workers=args.workers, resume=args.resume, episodes=args.episodes,
                              progress=not args.quiet, **sel)
    except SpecError as exc:
        print(f"esocbf-gym {name}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"esocbf-gym {name}: interrupted; finished runs are kept, continue with --resume", file=sys.stderr)
        return 130
    print(format_table(result["figures"]))
    print(f"wrote {Path(args.out) / 'figures.json'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(prog="campaign")
    add_arguments("campaign", parser)
    return run("campaign", parser.parse_args(argv))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
