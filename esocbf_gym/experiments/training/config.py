"""The run configuration of ``esocbf-gym train``: the defaults per algorithm, the command line
resolved into a plain-Python config (and checked against the saved one when resuming), and the
versions recorded with a run."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from esocbf_gym.experiments.cli_args import UsageError, check_env_id, load_filter_config

_PROJECT_ENVS = ("PandaReach-v0", "PandaObstacle-v0")
FILTERS = ("none", "eso-cbf")
ALGOS = ("ppo", "sac", "ppo-lag")

#: Default hyper-parameters per algorithm (overridable with --algo-kwarg KEY=VALUE). Small nets and
#: short rollouts because the machine is a 2-core CPU and the budgets are ~10^5 agent steps.
ALGO_DEFAULTS: dict[str, dict[str, Any]] = {
    "ppo": {
        "n_steps": 1024, "batch_size": 128, "n_epochs": 10, "learning_rate": 3.0e-4, "gamma": 0.98,
        "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0,
        "policy_kwargs": {"net_arch": [64, 64]},
    },
    "ppo-lag": {
        "n_steps": 1024, "batch_size": 128, "n_epochs": 10, "learning_rate": 3.0e-4, "gamma": 0.98,
        "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0,
        "policy_kwargs": {"net_arch": [64, 64]},
    },
    "sac": {
        "learning_rate": 1.0e-3, "buffer_size": 200_000, "learning_starts": 1000, "batch_size": 256,
        "tau": 0.02, "gamma": 0.98, "train_freq": 1, "gradient_steps": 1,
        "policy_kwargs": {"net_arch": [128, 128]},
    },
}

CSV_FIELDS = (
    "episode", "timesteps", "wall_time_s", "env_index", "return", "length", "sim_steps", "cost",
    "cost_steps", "violation", "success", "interventions", "fallback_steps", "start_steps", "max_solve_time_s",
    "min_h_true", "final_distance", "terminated", "intervention_penalty", "lagrange_multiplier",
)


def _env_id(name: str) -> str:
    return f"esocbf_gym/{name}" if name in _PROJECT_ENVS else name


_TRAIN_DEFAULTS: dict[str, Any] = {
    "algo": "ppo", "filter": "eso-cbf", "env": "esocbf_gym/PandaReach-v0", "timesteps": 100_000, "seed": 0,
    "repeat": 20, "joint_pd": "auto", "pd_offset_range": 0.5, "n_envs": 1, "vec_env": "dummy",
    "normalize": None, "checkpoint_every": None, "interface": None, "intervention_penalty": 0.0,
    "cost_limit": 0.0, "lagrange_lr": 0.01, "lagrange_init": 0.0, "store_applied": False,
}

#: The end-effector interface's operational-space settings (`EndEffectorTargetOSC` keyword
#: arguments). The setpoint's speed and acceleration are low on purpose: with the certified filter
#: below, a faster arm (0.25 m/s, 1 m/s²) could not always be stopped once the filter's
#: acceleration rows left it little room (one of 8 scripted episodes ran away, docs/learning.md).
#: Velocity mode (the policy commands the setpoint's velocity, a closed loop) learnt where the
#: offset mode (an absolute target) had not after 125 filtered PPO episodes (docs/learning.md).
OSC_DEFAULTS: dict[str, Any] = {"mode": "velocity", "max_speed": 0.15, "max_accel": 0.5}
INTERFACES = ("joint", "ee", "torque")
_NORMALIZE_DEFAULT = {"ppo": "obs+reward", "ppo-lag": "obs+reward", "sac": "obs"}


def resolve_train_config(args: argparse.Namespace, previous: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """CLI args (+ the saved config when resuming) → the full, plain-Python run config.

    When resuming, every setting comes from the saved config; options given explicitly on the
    command line must agree with it, except --timesteps, which may extend the run.
    """
    from esocbf_gym.filter.config import FilterConfig

    filter_config = getattr(args, "filter_config", None)
    given = {k: getattr(args, k, None) for k in _TRAIN_DEFAULTS}
    given["env_kwargs"] = dict(args.env_kwarg) if getattr(args, "env_kwarg", None) else None
    given["algo_kwargs"] = dict(args.algo_kwarg) if getattr(args, "algo_kwarg", None) else None
    if previous is not None:
        cfg = dict(previous)
        for key, value in given.items():
            if value is None or key == "timesteps":
                continue
            old = cfg.get(key)
            if key == "env":
                value = _env_id(value)
            elif key == "joint_pd":
                value = cfg["env"].endswith("PandaReach-v0") if value == "auto" else value == "on"
            elif key == "pd_offset_range":
                old = (cfg.get("pd") or {}).get("offset_range")
            elif key == "interface":
                old = cfg.get("interface", "joint" if cfg.get("pd") else "torque")
            elif key in ("env_kwargs", "algo_kwargs"):
                old = {k: (old or {}).get(k) for k in value}
            if old != value:
                raise UsageError(f"--{key.replace('_', '-')}", f"{value!r} differs from the run's {old!r} "
                                 "(--resume continues the run as it was configured; drop the option or use a "
                                 "new --out)")
        if given["timesteps"] is not None:
            cfg["timesteps"] = int(given["timesteps"])
        if filter_config:
            new_fc = load_filter_config("--filter-config", filter_config).to_dict()
            if new_fc != cfg["filter_config"]:
                raise UsageError("--filter-config", "differs from the run's filter_config (--resume continues "
                                 "the run as it was configured)")
        cfg["device"] = args.device
        cfg["torch_threads"] = args.torch_threads
        cfg.setdefault("resumed_with", []).append(_cli_args(args))
        return cfg

    cfg: dict[str, Any] = {k: (v if v is not None else _TRAIN_DEFAULTS[k]) for k, v in given.items()
                           if k in _TRAIN_DEFAULTS}
    cfg["env"] = _env_id(cfg["env"])
    check_env_id("--env", cfg["env"], hint=_PROJECT_ENVS)
    if cfg["normalize"] is None:
        cfg["normalize"] = _NORMALIZE_DEFAULT[cfg["algo"]]
    for key in ("timesteps", "repeat", "n_envs"):
        if isinstance(cfg[key], bool) or not isinstance(cfg[key], int) or cfg[key] < 1:
            raise UsageError(f"--{key.replace('_', '-')}", f"must be an integer >= 1, got {cfg[key]!r}")
    jp = cfg["joint_pd"]
    if cfg["interface"] is None:
        on = (cfg["env"].endswith("PandaReach-v0")) if jp == "auto" else (jp == "on")
        cfg["interface"] = "joint" if on else "torque"
    elif cfg["interface"] not in INTERFACES:
        raise UsageError("--interface", f"must be one of {INTERFACES}, got {cfg['interface']!r}")
    elif jp not in ("auto", None) and (jp == "on") != (cfg["interface"] == "joint"):
        raise UsageError("--joint-pd", f"--joint-pd {jp} contradicts --interface {cfg['interface']}")
    cfg["joint_pd"] = cfg["interface"] == "joint"
    cfg["pd"] = {"target": "offset", "offset_range": float(cfg.pop("pd_offset_range")), "velocity": "fd",
                 "velocity_tau": 0.003} if cfg["joint_pd"] else None
    cfg["osc"] = dict(OSC_DEFAULTS) if cfg["interface"] == "ee" else None
    if cfg["pd"] is None:
        cfg.pop("pd_offset_range", None)
    for key in ("intervention_penalty", "cost_limit", "lagrange_lr", "lagrange_init"):
        v = cfg[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v >= 0 and v < float("inf")):
            raise UsageError(f"--{key.replace('_', '-')}", f"must be a finite number >= 0, got {v!r}")
        cfg[key] = float(v)
    cfg["store_applied"] = bool(cfg["store_applied"])
    if cfg["store_applied"] and cfg["algo"] != "sac":
        raise UsageError("--store-applied", "stores the applied action in a replay buffer: only for --algo sac")
    if cfg["algo"] != "ppo-lag":
        for key in ("cost_limit", "lagrange_lr", "lagrange_init"):
            cfg.pop(key)
    if cfg["checkpoint_every"] is None:
        cfg["checkpoint_every"] = max(1000, cfg["timesteps"] // 10)
    cfg["env_kwargs"] = given["env_kwargs"] or {}
    algo_kwargs = json.loads(json.dumps(ALGO_DEFAULTS[cfg["algo"]]))
    algo_kwargs.update(given["algo_kwargs"] or {})
    cfg["algo_kwargs"] = algo_kwargs
    fc = load_filter_config("--filter-config", filter_config) if filter_config else FilterConfig()
    cfg["filter_config_file"] = str(filter_config) if filter_config else None
    cfg["filter_config"] = fc.to_dict()
    cfg["device"] = args.device
    cfg["torch_threads"] = args.torch_threads
    cfg["out"] = str(args.out)
    cfg["cli_args"] = _cli_args(args)
    return cfg


def run_label(cfg: Mapping[str, Any]) -> str:
    """The `controller` column of a run: "<ALGO> trained with|without filter", then the variant
    in brackets when it differs from the plain joint-target run (interface, penalty, buffer)."""
    label = f"{cfg['algo'].upper()} trained {'with' if cfg['filter'] == 'eso-cbf' else 'without'} filter"
    parts = []
    interface = cfg.get("interface", "joint" if cfg.get("pd") else "torque")
    if interface != "joint":
        parts.append({"ee": "EE target", "torque": "torque"}.get(interface, str(interface)))
    if float(cfg.get("intervention_penalty", 0.0) or 0.0) > 0:
        parts.append(f"intervention penalty {float(cfg['intervention_penalty']):g}")
    if cfg.get("store_applied"):
        parts.append("applied actions in buffer")
    if cfg["algo"] == "ppo-lag":
        parts.append(f"cost limit {float(cfg.get('cost_limit', 0.0)):g}")
    return label + (f" [{', '.join(parts)}]" if parts else "")


def _cli_args(args: argparse.Namespace) -> dict[str, Any]:
    """Every command-line option as given (plain types), for the record in config.yaml."""
    out = {}
    for k, v in sorted(vars(args).items()):
        if k in ("func", "module", "name", "import_error", "command"):
            continue
        if isinstance(v, list):
            v = [list(x) if isinstance(x, tuple) else x for x in v]
        if isinstance(v, os.PathLike):
            v = os.fspath(v)
        out[k] = v
    return out


def _versions() -> dict[str, str]:
    import gymnasium

    import esocbf_gym

    out = {"esocbf_gym": esocbf_gym.__version__, "gymnasium": gymnasium.__version__,
           "python": sys.version.split()[0]}
    try:  # the code a run used: commit and whether the checkout had local changes
        import subprocess

        here = Path(__file__).resolve().parent
        rev = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=5)
        # an installed wheel has no .git of its own: git would answer for whatever repo holds site-packages
        if rev.returncode == 0 and (Path(__file__).resolve().parents[3] / ".git").exists():
            dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=5).stdout.strip()
            out["git_commit"] = rev.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        import stable_baselines3
        import torch

        out["stable_baselines3"] = str(stable_baselines3.__version__)
        out["torch"] = str(torch.__version__)  # a TorchVersion (str subclass) YAML cannot dump
    except ImportError:  # pragma: no cover
        pass
    return out


def _algo_class(name: str) -> Any:
    from stable_baselines3 import PPO

    if name == "sac":
        from esocbf_gym.experiments.training.lagrangian import applied_action_sac

        return applied_action_sac()
    return {"ppo": PPO, "ppo-lag": PPO}[name]
