"""The sweep spec: a strictly loaded YAML file of trial groups, expanded into trials.

A spec (``configs/sweeps/*.yaml``) is a mapping::

    description: text
    num_cpus: 1            # CPUs a trial reserves (Ray resource), default for every group
    retries: 1             # re-runs of a failed trial before it is reported as failed
    groups:
      NAME:                # letters, digits, '_' or '-'; the group's trials land in trials/NAME/
        type: train | campaign | reproduce | command
        ...                # the type's keys (tables below)

Every key is checked: an unknown key, a wrong type or a bad value is a `SpecError` naming it
(``groups.ppo.seed[1]: must be a whole number >= 0, got -1``). Files a group refers to (a
FilterConfig YAML, a campaign spec, a reproduction config) are read and validated when the spec
is loaded, and their *content* goes into the trials: a trial is self-contained (a worker on another
machine needs no copy of them) and its identity (``config_hash``) changes when a file it uses does.
Relative paths resolve against the spec's folder, then the repository root.

``type: train`` — one trial per (algo × filter × seed × env_kwargs × timesteps), an
``esocbf-gym train`` run:

| key | value |
|---|---|
| algo | ``ppo``/``sac`` or a list |
| filter | ``none``/``eso-cbf`` or a list |
| seed | a whole number or a list |
| env | env id (default ``esocbf_gym/PandaReach-v0``) |
| env_kwargs | a mapping or a list of mappings (grid axis; default ``[{}]``) |
| timesteps | agent steps (the budget), a number or a list |
| filter_config | FilterConfig YAML path (given to every trial of the group, filtered or not) |
| checkpoint_every | agent steps between checkpoints (None: only the final save) |
| options | further ``esocbf-gym train`` options by name: repeat, joint_pd, pd_offset_range, n_envs, vec_env, normalize, device, torch_threads, algo_kwargs (mapping) |
| compare | the aggregate ``esocbf-gym compare`` over the group's runs: episodes (default 20), eval_seed (10000), pid (true), plots (true), max_steps; ``false`` skips it |

``type: campaign`` — shards of one randomized campaign (`esocbf_gym.experiments.campaign`):

| key | value |
|---|---|
| spec | campaign spec YAML (default ``configs/campaigns/default.yaml``) |
| overrides | a mapping deep-merged into the campaign spec before its strict parse (e.g. ``{episode_duration: 2.0}``) |
| episodes | ``[start, stop)``: the episode range (default ``[0, the spec's episodes]``) |
| shard_size | episodes per trial (default 10) |
| sets, filters, nominals | selections by name (default: the campaign spec's) |

``type: reproduce`` — ``esocbf-gym reproduce`` runs: one trial per entry of ``configs`` (a list of
ReproConfig YAML paths; none: one trial with the default configs), with ``quick`` (bool),
``only`` (regex), ``figures`` (bool, default true).

``type: command`` — one trial per entry of ``commands`` (a mapping name → argv list); ``{out}``
in an argument is the trial's output folder, ``{python}`` the worker's Python, ``{spec_dir}`` the
spec's folder. A non-zero exit status is a failure.

Every group also takes ``num_cpus`` and ``retries`` (overriding the top-level ones).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from esocbf_gym.experiments.strict import SpecError, check_mapping, check_name

__all__ = [
    "SpecError",
    "Trial",
    "TrainGroup",
    "CampaignGroup",
    "ReproduceGroup",
    "CommandGroup",
    "SweepSpec",
    "GROUP_TYPES",
    "load_sweep_spec",
    "sweep_spec_from_dict",
    "REPO_ROOT",
]

REPO_ROOT = Path(__file__).resolve().parents[3]
GROUP_TYPES = ("train", "campaign", "reproduce", "command")
_ALGOS = ("ppo", "sac")
_FILTERS = ("none", "eso-cbf")
#: ``esocbf-gym train`` options a train group may set under ``options`` (name → flag).
_TRAIN_OPTIONS = {
    "repeat": "--repeat", "joint_pd": "--joint-pd", "pd_offset_range": "--pd-offset-range",
    "n_envs": "--n-envs", "vec_env": "--vec-env", "normalize": "--normalize", "device": "--device",
    "torch_threads": "--torch-threads", "algo_kwargs": "--algo-kwarg",
}
_COMPARE_KEYS = ("episodes", "eval_seed", "pid", "plots", "max_steps")


# ------------------------------------------------------------------------------------ checks
_mapping = check_mapping


def _name(value: Any, where: str) -> str:
    return check_name(value, where, dots=True)


def _whole(value: Any, where: str, minimum: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise SpecError(f"{where} must be a whole number >= {minimum}, got {value!r}")
    return int(value)


def _flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise SpecError(f"{where} must be true or false, got {value!r}")
    return value


def _text(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise SpecError(f"{where} must be text, got {value!r}")
    return value


def _axis(value: Any, where: str, check: Any) -> tuple[Any, ...]:
    """A grid axis: one value or a non-empty list of distinct values, each checked by `check`."""
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    if not items:
        raise SpecError(f"{where} must not be an empty list")
    out = tuple(check(v, f"{where}[{i}]" if isinstance(value, (list, tuple)) else where) for i, v in enumerate(items))
    keys = [json.dumps(v, sort_keys=True, default=str) for v in out]
    if len(set(keys)) != len(keys):
        raise SpecError(f"{where} lists a value twice: {list(items)!r}")
    return out


def _choice(options: Sequence[str]) -> Any:
    def check(v: Any, where: str) -> str:
        if v not in options:
            raise SpecError(f"{where} must be one of {list(options)}, got {v!r}")
        return str(v)

    return check


def _plain(value: Any, where: str) -> Any:
    """YAML data made of mappings, lists, text, numbers, booleans and null (finite numbers)."""
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise SpecError(f"{where}: keys must be text, got {k!r}")
            out[k] = _plain(v, f"{where}.{k}")
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, float) and not math.isfinite(value):
        raise SpecError(f"{where} must be finite, got {value!r}")
    if value is None or isinstance(value, (str, bool, int, float)):
        return value
    raise SpecError(f"{where} must be plain YAML data, got {type(value).__name__}")


def _resolve_path(value: Any, where: str, base_dir: Path) -> Path:
    text = _text(value, where)
    path = Path(text).expanduser()
    if not path.is_absolute():
        for root in (base_dir, REPO_ROOT):
            if (root / path).exists():
                return (root / path).resolve()
        raise SpecError(f"{where}: no file {text!r} (looked in {base_dir} and {REPO_ROOT})")
    if not path.exists():
        raise SpecError(f"{where}: no file {text!r}")
    return path


def _read_yaml(path: Path, where: str) -> Any:
    import yaml

    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SpecError(f"{where}: cannot read {path} ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise SpecError(f"{where}: {path} is not valid YAML ({exc})") from None


def config_hash(config: Mapping[str, Any]) -> str:
    """Short content hash of a trial's config (what makes a finished trial the same trial)."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


# ------------------------------------------------------------------------------------ trials
@dataclass(frozen=True)
class Trial:
    """One unit of work: ``group/name``, its type, the CPUs it reserves and its self-contained
    ``config`` (plain data; everything the worker needs)."""

    group: str
    name: str
    type: str
    config: Mapping[str, Any]
    num_cpus: float = 1.0
    retries: int = 1

    @property
    def id(self) -> str:
        return f"{self.group}/{self.name}"

    @property
    def hash(self) -> str:
        return config_hash({"type": self.type, **self.config})

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "group": self.group, "name": self.name, "type": self.type,
                "num_cpus": self.num_cpus, "retries": self.retries, "config_hash": self.hash,
                "config": copy.deepcopy(dict(self.config))}


def _resources(d: Mapping[str, Any], where: str, num_cpus: float, retries: int) -> tuple[float, int]:
    if "num_cpus" in d:
        v = d["num_cpus"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise SpecError(f"{where}.num_cpus must be a number > 0, got {v!r}")
        num_cpus = float(v)
    if "retries" in d:
        retries = _whole(d["retries"], f"{where}.retries")
    return num_cpus, retries


@dataclass(frozen=True)
class TrainGroup:
    name: str
    trials: tuple[Trial, ...]
    compare: Mapping[str, Any] | None

    _KEYS = ("type", "algo", "filter", "seed", "env", "env_kwargs", "timesteps", "filter_config",
             "checkpoint_every", "options", "compare", "num_cpus", "retries")

    @classmethod
    def parse(cls, name: str, d: Mapping[str, Any], where: str, base_dir: Path, num_cpus: float,
              retries: int) -> TrainGroup:
        _mapping(d, where, cls._KEYS)
        for key in ("timesteps",):
            if key not in d:
                raise SpecError(f"{where}: missing key {key!r}")
        num_cpus, retries = _resources(d, where, num_cpus, retries)
        algos = _axis(d.get("algo", "ppo"), f"{where}.algo", _choice(_ALGOS))
        filters = _axis(d.get("filter", list(_FILTERS)), f"{where}.filter", _choice(_FILTERS))
        seeds = _axis(d.get("seed", 0), f"{where}.seed", lambda v, w: _whole(v, w))
        budgets = _axis(d["timesteps"], f"{where}.timesteps", lambda v, w: _whole(v, w, 1))
        env = _text(d.get("env", "esocbf_gym/PandaReach-v0"), f"{where}.env")
        raw_kw = d.get("env_kwargs", [{}])
        if isinstance(raw_kw, Mapping):
            raw_kw = [raw_kw]

        def kw_check(v: Any, w: str) -> dict[str, Any]:
            if not isinstance(v, Mapping):
                raise SpecError(f"{w} must be a mapping of env keyword arguments, got {v!r}")
            return _plain(v, w)

        env_kwargs = _axis(raw_kw, f"{where}.env_kwargs", kw_check)
        filter_config = path = None
        if d.get("filter_config") is not None:
            from esocbf_gym.filter.config import FilterConfig

            path = _resolve_path(d["filter_config"], f"{where}.filter_config", base_dir)
            try:
                filter_config = _plain(FilterConfig.from_yaml(path).to_dict(), f"{where}.filter_config")
            except ValueError as exc:
                raise SpecError(f"{where}.filter_config: {exc}") from None
        ckpt = d.get("checkpoint_every")
        if ckpt is not None:
            ckpt = _whole(ckpt, f"{where}.checkpoint_every", 1)
        options = dict(_mapping(d.get("options", {}) or {}, f"{where}.options", tuple(_TRAIN_OPTIONS)))
        options = _plain(options, f"{where}.options")
        if "algo_kwargs" in options and not isinstance(options["algo_kwargs"], Mapping):
            raise SpecError(f"{where}.options.algo_kwargs must be a mapping, got {options['algo_kwargs']!r}")

        compare: dict[str, Any] | None = {"episodes": 20, "eval_seed": 10_000, "pid": True, "plots": True,
                                          "max_steps": None}
        raw_cmp = d.get("compare", {})
        if raw_cmp is False:
            compare = None
        else:
            c = _mapping(raw_cmp or {}, f"{where}.compare", _COMPARE_KEYS)
            if "episodes" in c:
                compare["episodes"] = _whole(c["episodes"], f"{where}.compare.episodes", 1)
            if "eval_seed" in c:
                compare["eval_seed"] = _whole(c["eval_seed"], f"{where}.compare.eval_seed")
            for k in ("pid", "plots"):
                if k in c:
                    compare[k] = _flag(c[k], f"{where}.compare.{k}")
            if c.get("max_steps") is not None:
                compare["max_steps"] = _whole(c["max_steps"], f"{where}.compare.max_steps", 1)

        trials = []
        for algo, flt, seed, (i_kw, kw), steps in itertools.product(
                algos, filters, seeds, enumerate(env_kwargs), budgets):
            tname = f"{algo}_{flt}_s{seed}"
            if len(env_kwargs) > 1:
                tname += f"_e{i_kw}"
            if len(budgets) > 1:
                tname += f"_t{steps}"
            cfg = {"algo": algo, "filter": flt, "seed": seed, "env": env, "env_kwargs": kw, "timesteps": steps,
                   "filter_config": filter_config, "checkpoint_every": ckpt, "options": options}
            trials.append(Trial(name, tname, "train", cfg, num_cpus, retries))
        group = cls(name, tuple(trials), compare)
        for t in group.trials:  # the train command's own parser checks every option now
            _check_train_argv(t, where, path)
        return group


def train_argv(config: Mapping[str, Any], out: str, filter_config_path: str | None) -> list[str]:
    """The ``esocbf-gym train`` arguments of a train trial's config."""
    argv = ["train", "--algo", config["algo"], "--filter", config["filter"], "--env", config["env"],
            "--timesteps", str(config["timesteps"]), "--seed", str(config["seed"]), "--out", out, "--no-progress"]
    for k, v in config["env_kwargs"].items():
        argv += ["--env-kwarg", f"{k}={json.dumps(v)}"]
    if filter_config_path is not None:
        argv += ["--filter-config", filter_config_path]
    if config.get("checkpoint_every") is not None:
        argv += ["--checkpoint-every", str(config["checkpoint_every"])]
    for k, v in config.get("options", {}).items():
        flag = _TRAIN_OPTIONS[k]
        if k == "algo_kwargs":
            for ak, av in v.items():
                argv += [flag, f"{ak}={json.dumps(av)}"]
        elif v is not None:
            argv += [flag, str(v)]
    return argv


def _check_train_argv(trial: Trial, where: str, filter_config_path: Path | None) -> None:
    import argparse
    import contextlib
    import io

    from esocbf_gym.experiments import training

    parser = argparse.ArgumentParser(prog="esocbf-gym train")
    training.add_arguments("train", parser)
    import tempfile

    out = os.path.join(tempfile.gettempdir(), "esocbf-sweep-check")  # parsed, never created
    argv = train_argv(trial.config, out, None if filter_config_path is None else str(filter_config_path))
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            parser.parse_args(argv[1:])
    except SystemExit:
        msg = err.getvalue().strip().splitlines()
        raise SpecError(f"{where} (trial {trial.name}): esocbf-gym train refuses its options: "
                        f"{msg[-1] if msg else 'bad options'}") from None
    except Exception as exc:  # noqa: BLE001 - a parser raising its own error type (one line)
        raise SpecError(f"{where} (trial {trial.name}): esocbf-gym train refuses its options: {exc}") from None


@dataclass(frozen=True)
class CampaignGroup:
    name: str
    trials: tuple[Trial, ...]
    campaign: Mapping[str, Any]  # the campaign spec's data (filter config files inlined)
    selection: Mapping[str, Any]

    _KEYS = ("type", "spec", "overrides", "episodes", "shard_size", "sets", "filters", "nominals", "num_cpus",
             "retries")

    @classmethod
    def parse(cls, name: str, d: Mapping[str, Any], where: str, base_dir: Path, num_cpus: float,
              retries: int) -> CampaignGroup:
        from esocbf_gym.experiments import campaign as cmp

        _mapping(d, where, cls._KEYS)
        num_cpus, retries = _resources(d, where, num_cpus, retries)
        path = _resolve_path(d["spec"], f"{where}.spec", base_dir) if "spec" in d else cmp.DEFAULT_SPEC
        data = _read_yaml(path, f"{where}.spec")
        if not isinstance(data, Mapping):
            raise SpecError(f"{where}.spec: {path} must hold a mapping")
        overrides = d.get("overrides", {}) or {}
        if not isinstance(overrides, Mapping):
            raise SpecError(f"{where}.overrides must be a mapping, got {overrides!r}")
        data = _deep_merge(data, _plain(overrides, f"{where}.overrides"))
        data = _inline_filter_configs(data, path.parent, f"{where}.spec")
        try:
            spec = cmp.spec_from_dict(data, path.parent)
        except ValueError as exc:
            raise SpecError(f"{where}.spec ({path.name} with overrides): {exc}") from None
        sel: dict[str, Any] = {}
        for key, known in (("sets", spec.sets), ("filters", spec.filters), ("nominals", cmp.NOMINALS)):
            default = {"sets": spec.run_sets, "filters": spec.run_filters, "nominals": spec.nominals}[key]
            names = _axis(d.get(key, list(default)), f"{where}.{key}", lambda v, w: _name(v, w))
            for i, nm in enumerate(names):
                if nm not in known:
                    raise SpecError(f"{where}.{key}[{i}]: no {key[:-1]} named {nm!r} (known: {', '.join(known)})")
            sel[key] = list(names)
        n_max = max(spec.set_episodes(s) for s in sel["sets"])
        rng = d.get("episodes", [0, n_max])
        if not isinstance(rng, (list, tuple)) or len(rng) != 2:
            raise SpecError(f"{where}.episodes must be [start, stop), got {rng!r}")
        start, stop = _whole(rng[0], f"{where}.episodes[0]"), _whole(rng[1], f"{where}.episodes[1]")
        if stop <= start:
            raise SpecError(f"{where}.episodes must be [start, stop) with start < stop, got {list(rng)!r}")
        size = _whole(d.get("shard_size", 10), f"{where}.shard_size", 1)
        trials = []
        for a in range(start, stop, size):
            b = min(a + size, stop)
            cfg = {"campaign": data, "first_episode": a, "stop_episode": b, **sel}
            trials.append(Trial(name, f"ep{a:05d}-{b:05d}", "campaign", cfg, num_cpus, retries))
        return cls(name, tuple(trials), data, {**sel, "episodes": [start, stop]})


def _deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _inline_filter_configs(data: Mapping[str, Any], base_dir: Path, where: str) -> dict[str, Any]:
    """A campaign spec whose filter ``config: PATH`` entries are replaced by the files' mappings."""
    out = copy.deepcopy(dict(data))
    filters = out.get("filters")
    if isinstance(filters, Mapping):
        for fname, f in filters.items():
            if isinstance(f, Mapping) and isinstance(f.get("config"), str):
                p = _resolve_path(f["config"], f"{where}: filters.{fname}.config", base_dir)
                content = _read_yaml(p, f"{where}: filters.{fname}.config")
                if not isinstance(content, Mapping):
                    raise SpecError(f"{where}: filters.{fname}.config: {p} must hold a mapping")
                f["config"] = _plain(content, f"{where}: filters.{fname}.config")
    return out


@dataclass(frozen=True)
class ReproduceGroup:
    name: str
    trials: tuple[Trial, ...]

    _KEYS = ("type", "configs", "quick", "only", "figures", "num_cpus", "retries")

    @classmethod
    def parse(cls, name: str, d: Mapping[str, Any], where: str, base_dir: Path, num_cpus: float,
              retries: int) -> ReproduceGroup:
        _mapping(d, where, cls._KEYS)
        num_cpus, retries = _resources(d, where, num_cpus, retries)
        quick = _flag(d.get("quick", False), f"{where}.quick")
        figures = _flag(d.get("figures", True), f"{where}.figures")
        only = d.get("only")
        if only is not None:
            import re

            only = _text(only, f"{where}.only")
            try:
                re.compile(only)
            except re.error as exc:
                raise SpecError(f"{where}.only: not a regular expression ({exc})") from None
        raw = d.get("configs")
        entries: list[tuple[str, dict[str, str] | None]] = []
        if raw is None:
            entries.append(("default", None))
        else:
            paths = _axis(raw, f"{where}.configs", lambda v, w: _resolve_path(v, w, base_dir))
            stems = [p.stem for p in paths]
            if len(set(stems)) != len(stems):
                raise SpecError(f"{where}.configs: two files with the same name {stems!r}")
            for p in paths:
                from esocbf_gym.experiments import reproduce

                try:
                    reproduce.load_configs([str(p)])
                except ValueError as exc:
                    raise SpecError(f"{where}.configs: {p}: {exc}") from None
                entries.append((p.stem, {"name": p.name, "text": p.read_text(encoding="utf-8")}))
        trials = [Trial(name, tname, "reproduce", {"config": cfg, "quick": quick, "only": only, "figures": figures},
                        num_cpus, retries) for tname, cfg in entries]
        return cls(name, tuple(trials))


@dataclass(frozen=True)
class CommandGroup:
    name: str
    trials: tuple[Trial, ...]

    _KEYS = ("type", "commands", "num_cpus", "retries")

    @classmethod
    def parse(cls, name: str, d: Mapping[str, Any], where: str, base_dir: Path, num_cpus: float,
              retries: int) -> CommandGroup:
        _mapping(d, where, cls._KEYS)
        num_cpus, retries = _resources(d, where, num_cpus, retries)
        cmds = d.get("commands")
        if not isinstance(cmds, Mapping) or not cmds:
            raise SpecError(f"{where}.commands must be a non-empty mapping name -> argv list")
        trials = []
        for tname, argv in cmds.items():
            w = f"{where}.commands.{tname}"
            _name(tname, f"{where}.commands key {tname!r}")
            if not isinstance(argv, (list, tuple)) or not argv:
                raise SpecError(f"{w} must be a non-empty list of arguments, got {argv!r}")
            args = [_text(a, f"{w}[{i}]") if isinstance(a, str) else str(_plain(a, f"{w}[{i}]"))
                    for i, a in enumerate(argv)]
            args = [a.replace("{spec_dir}", str(base_dir)) for a in args]
            trials.append(Trial(name, tname, "command", {"argv": args}, num_cpus, retries))
        return cls(name, tuple(trials))


_GROUP_CLASSES = {"train": TrainGroup, "campaign": CampaignGroup, "reproduce": ReproduceGroup,
                  "command": CommandGroup}


@dataclass(frozen=True)
class SweepSpec:
    """A loaded spec: its groups (in file order) and their trials."""

    groups: Mapping[str, Any]
    description: str = ""
    source: str = ""
    raw: Mapping[str, Any] = field(default_factory=dict)

    @property
    def trials(self) -> list[Trial]:
        return [t for g in self.groups.values() for t in g.trials]

    def trial(self, trial_id: str) -> Trial:
        for t in self.trials:
            if t.id == trial_id:
                return t
        raise KeyError(trial_id)


_TOP_KEYS = ("description", "num_cpus", "retries", "groups")


def sweep_spec_from_dict(data: Any, base_dir: str | os.PathLike[str] = ".", source: str = "") -> SweepSpec:
    """Validate a spec mapping (the YAML's content); relative paths resolve against `base_dir`."""
    d = _mapping(data, "sweep", _TOP_KEYS)
    if "groups" not in d:
        raise SpecError("sweep: missing key 'groups'")
    description = _text(d.get("description", ""), "description")
    num_cpus, retries = _resources(d, "sweep", 1.0, 1)
    gdata = d["groups"]
    if not isinstance(gdata, Mapping) or not gdata:
        raise SpecError("groups must be a non-empty mapping name -> group")
    base = Path(base_dir).resolve()
    groups: dict[str, Any] = {}
    for gname, g in gdata.items():
        where = f"groups.{_name(gname, f'groups key {gname!r}')}"
        if not isinstance(g, Mapping):
            raise SpecError(f"{where} must be a mapping, got {type(g).__name__}")
        kind = g.get("type")
        if kind not in GROUP_TYPES:
            raise SpecError(f"{where}.type must be one of {list(GROUP_TYPES)}, got {kind!r}")
        groups[gname] = _GROUP_CLASSES[kind].parse(gname, g, where, base, num_cpus, retries)
    return SweepSpec(groups, description, source, _plain(dict(d), "sweep"))


def load_sweep_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep spec YAML (`yaml.safe_load`)."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"SPEC {path}: no such file")
    data = _read_yaml(path, "SPEC")
    return sweep_spec_from_dict(data if data is not None else {}, path.parent, str(path.resolve()))
