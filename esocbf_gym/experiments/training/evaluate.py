"""``esocbf-gym compare``: every trained run evaluated unfiltered and filtered on fixed episode
seeds (plus the PID baseline), the table with 95 % intervals over seeds, CSVs and plots."""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from esocbf_gym.agents.protocol import PolicyPredictor  # SB3 `predict`: PID and SB3 policies alike
from esocbf_gym.experiments.cli_args import OutputGuard, UsageError, check_env_id, load_filter_config, one_line
from esocbf_gym.experiments.training.checkpoints import _checkpoint_markers
from esocbf_gym.experiments.training.config import FILTERS, _algo_class, _env_id, run_label
from esocbf_gym.experiments.training.envs import _env_factory, make_env
from esocbf_gym.experiments.training.plots import plot_learning_curves
from esocbf_gym.io import atomic_write_json, atomic_write_text


class NormalizedPolicy:
    """An SB3 model with the VecNormalize observation statistics of its training run applied."""

    def __init__(self, model: Any, obs_rms: Any | None, clip_obs: float = 10.0, epsilon: float = 1e-8) -> None:
        self.model, self.obs_rms, self.clip_obs, self.epsilon = model, obs_rms, clip_obs, epsilon

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        if self.obs_rms is not None:
            obs = np.clip((obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon),
                          -self.clip_obs, self.clip_obs).astype(np.float32)
        return self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def load_run_policy(run_dir: Path, which: str = "final") -> tuple[dict[str, Any], NormalizedPolicy, int]:
    """(config, policy, num_timesteps) of a run directory."""
    import pickle

    import yaml

    cfg = yaml.safe_load((run_dir / "config.yaml").read_text(encoding="utf-8"))
    algo_cls = _algo_class(cfg["algo"])
    markers = _checkpoint_markers(run_dir)
    vn_path: Path | None = None
    if which == "final" and (run_dir / "model.zip").exists():
        model_path = run_dir / "model.zip"
        if (run_dir / "vecnormalize.pkl").exists():
            vn_path = run_dir / "vecnormalize.pkl"
    elif markers:
        m = markers[-1]
        model_path = run_dir / "checkpoints" / m["model"]
        if m.get("vecnormalize"):
            vn_path = run_dir / "checkpoints" / m["vecnormalize"]
    else:
        raise ValueError(f"{run_dir}: no model.zip and no complete checkpoint")
    model = algo_cls.load(str(model_path), device="cpu")
    obs_rms, clip = None, 10.0
    if vn_path is not None:
        with open(vn_path, "rb") as fh:
            vn = pickle.load(fh)
        if vn.norm_obs:
            obs_rms, clip = vn.obs_rms, vn.clip_obs
    return cfg, NormalizedPolicy(model, obs_rms, clip), int(model.num_timesteps)


def _metric_values(eps: Sequence[Mapping[str, Any]]) -> list[dict[str, float]]:
    """Per-episode metric values in table units (success NaN where the env has no notion of it)."""
    out = []
    for e in eps:
        row = {m: sc * float(e[m]) for m, _, sc in METRICS}
        if not e.get("has_success", True):
            row["success"] = math.nan
        out.append(row)
    return out


def evaluate_policy_episodes(env: Any, policy: PolicyPredictor, seeds: Sequence[int],
                             max_steps: int | None = None) -> list[dict[str, Any]]:
    """Run one deterministic episode per seed; return the `SafetyEpisodeStats` records.

    Same loop and policy protocol as `esocbf_gym.experiments.evaluation.rollout` (SB3 ``predict``), but the
    statistics come from `SafetyEpisodeStats`, which understands `ActionRepeat`'s aggregation (the
    plain rollout counts agent steps, not 1 ms substeps).
    """
    out = []
    for seed in seeds:
        if hasattr(policy, "reset"):
            policy.reset()
        obs, info = env.reset(seed=int(seed))
        state, start = None, np.array([True])
        steps = 0
        ep = None
        while ep is None:
            action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
            start = np.array([False])
            obs, _, terminated, truncated, info = env.step(action)
            steps += 1
            ep = info.get("safety_episode")
            if ep is None and max_steps is not None and steps >= max_steps:
                ep = env.current_episode()  # the stack's outermost wrapper is SafetyEpisodeStats
                ep["success"] = bool(info.get("is_success", False))
        ep = dict(ep)
        ep["seed"] = int(seed)
        out.append(ep)
    return out


METRICS = (
    ("violation", "episodes with a violation", 1.0),
    ("cost", "J_c: cost / episode [1 ms steps in obstacle]", 1.0),
    ("success", "success rate", 1.0),
    ("return", "J_r: return / episode", 1.0),
    ("interventions", "interventions / episode [1 ms steps]", 1.0),
    ("final_distance", "final distance to goal [cm]", 100.0),
)


#: Per-run statistics of the training log (episodes.csv), one value per run.
TRAIN_METRICS = (
    ("train_cost_rate", "training cost rate [cost / 1 ms step]", 1.0),
    ("train_violation_share", "training episodes with a violation", 1.0),
    ("train_violating_episodes", "training episodes with a violation [count]", 1.0),
)


def training_statistics(csv_path: Path) -> dict[str, float]:
    """Safe-RL training statistics of one run's episodes.csv: the cost rate (cumulative cost over
    cumulative simulator steps, i.e. the share of 1 ms steps spent inside an obstacle while
    learning), the share and number of training episodes with a violation. NaN without a log."""
    nan = {m: math.nan for m, _, _ in TRAIN_METRICS}
    if not Path(csv_path).is_file():
        return nan
    with open(csv_path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return nan
    cost = sum(float(r["cost"]) for r in rows)
    sim = sum(float(r["sim_steps"]) for r in rows)
    viol = sum(int(float(r["violation"])) for r in rows)
    return {"train_cost_rate": cost / sim if sim > 0 else math.nan, "train_violation_share": viol / len(rows),
            "train_violating_episodes": float(viol)}


def _mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % Student-t interval (NaN for fewer than 2 values)."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    if v.size < 2:
        return float(v.mean()), math.nan
    from scipy import stats

    half = float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return float(v.mean()), half


def _fmt(mean: float, half: float, digits: int = 2) -> str:
    if math.isnan(mean):
        return "–"
    if math.isnan(half):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {half:.{digits}f}"


def compare(args: argparse.Namespace) -> dict[str, Any]:
    """Evaluate every run unfiltered and filtered (+ PID baseline); write table and plots."""
    run_dirs = [Path(p) for p in args.run_dirs]
    if int(args.episodes) < 1:
        raise UsageError("--episodes", f"must be an integer >= 1, got {args.episodes!r}")
    for rd in run_dirs:
        _check_run_dir(rd, args.checkpoint)
    out = Path(args.out) if args.out else run_dirs[0].resolve().parent / "compare"
    if out.exists() and not out.is_dir():
        raise UsageError("--out", f"{str(out)!r} exists and is not a directory")
    if getattr(args, "filter_config", None):
        _check_filter_override(args.filter_config, run_dirs)
    if not args.no_pid:
        check_env_id("--pid-env", _env_id(args.pid_env), hint=("PandaObstacle-v0", "PandaReach-v0"))
    import torch  # after the checks: a bad option is reported without loading torch

    torch.set_num_threads(1)
    with OutputGuard(out):
        out.mkdir(parents=True, exist_ok=True)
        return _compare(args, run_dirs, out)


def _check_run_dir(rd: Path, which: str) -> None:
    """A UsageError naming RUN_DIR unless `rd` holds a readable train config and a model."""
    import yaml

    cfg_path = rd / "config.yaml"
    if not cfg_path.is_file():
        raise UsageError("RUN_DIR", f"{str(rd)!r} is not a run directory of esocbf-gym train (no config.yaml)")
    try:
        cfg = yaml.safe_load(cfg_path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise UsageError("RUN_DIR", f"{cfg_path} cannot be read: {one_line(exc)}") from None
    missing = [k for k in ("algo", "env", "filter", "filter_config", "seed") if not isinstance(cfg, dict) or k not in cfg]
    if missing:
        raise UsageError("RUN_DIR", f"{cfg_path} is not the config of an esocbf-gym train run (missing {missing})")
    if not (which == "final" and (rd / "model.zip").exists()) and not _checkpoint_markers(rd):
        raise UsageError("RUN_DIR", f"{str(rd)!r} has no model.zip and no complete checkpoint yet")


def _check_filter_override(path: Path, run_dirs: list[Path]) -> None:
    """--filter-config must load and fit the env of every run (one filtered env built per env)."""
    import yaml

    fc = load_filter_config("--filter-config", path).to_dict()
    seen = set()
    for rd in run_dirs:
        cfg = yaml.safe_load((rd / "config.yaml").read_text(encoding="utf-8"))
        key = (cfg["env"], repr(cfg.get("env_kwargs")))
        if key in seen:
            continue
        seen.add(key)
        try:
            make_env(cfg["env"], filter="eso-cbf", filter_config=fc, env_kwargs=cfg.get("env_kwargs"),
                     repeat=cfg.get("repeat", 1), pd=cfg.get("pd"), osc=cfg.get("osc")).close()
        except (TypeError, ValueError) as exc:
            raise UsageError("--filter-config", f"{path} does not fit {cfg['env']}: {one_line(exc)}") from None


def _compare(args: argparse.Namespace, run_dirs: list[Path], out: Path) -> dict[str, Any]:
    seeds = [args.eval_seed + i for i in range(int(args.episodes))]
    episodes: list[dict[str, Any]] = []   # every evaluation episode, all rows
    groups: dict[tuple[str, str, str], list[dict[str, float]]] = {}  # (env, trained, deployed) → per-unit means
    runs_meta = []
    envs_seen = []
    override_fc = None
    if getattr(args, "filter_config", None):
        override_fc = load_filter_config("--filter-config", args.filter_config).to_dict()
    fc_seen: list[dict[str, Any]] = []
    for rd in run_dirs:
        cfg, policy, steps = load_run_policy(rd, args.checkpoint)
        if override_fc is not None:
            cfg["filter_config"] = override_fc
        if cfg["filter_config"] not in fc_seen:
            fc_seen.append(cfg["filter_config"])
        envs_seen.append(cfg["env"])
        runs_meta.append({"run": str(rd), "env": cfg["env"], "algo": cfg["algo"], "filter": cfg["filter"],
                          "seed": cfg["seed"], "timesteps": steps})
        train_stats = training_statistics(rd / "episodes.csv")
        runs_meta[-1].update(train_stats)
        for deploy in FILTERS:
            env = _env_factory(cfg, deploy, monitor=False, training=False)()
            eps = evaluate_policy_episodes(env, policy, seeds, args.max_steps)
            env.close()
            label = run_label(cfg)
            for e in eps:
                e.update(run=str(rd), controller=label, env=cfg["env"], trained_filter=cfg["filter"],
                         deployed_filter=deploy, train_seed=cfg["seed"])
            episodes += eps
            key = (cfg["env"], label, deploy)
            vals = _metric_values(eps)
            unit = {m: float(np.mean([v[m] for v in vals])) for m, _, _ in METRICS}
            unit.update(train_stats)
            groups.setdefault(key, []).append(unit)
            print(f"  {rd}: deployed {'filtered' if deploy == 'eso-cbf' else 'unfiltered'}: "
                  f"violations {np.mean([e['violation'] for e in eps]):.2f}, "
                  f"success {np.mean([e['success'] for e in eps]):.2f}", file=sys.stderr)

    pid_note = ""
    if not args.no_pid:
        k_pid = int(args.pid_episodes) if args.pid_episodes is not None else len(seeds)
        pid_seeds = [args.eval_seed + i for i in range(k_pid)]
        pid_note = _pid_baseline(args, sorted(set(envs_seen)), pid_seeds, groups, episodes)

    rows = []
    for (env_id, label, deploy), units in groups.items():
        row = {"env": env_id.split("/")[-1], "controller": label,
               "deployed": "ESO-CBF filter" if deploy == "eso-cbf" else "unfiltered", "n": len(units)}
        for m, _, _ in METRICS + TRAIN_METRICS:
            mean, half = _mean_ci([u.get(m, math.nan) for u in units])
            row[m] = mean
            row[f"{m}_ci95"] = half
        # The safe-RL names of the same numbers (columns added after the original ones).
        row["J_r"], row["J_r_ci95"] = row["return"], row["return_ci95"]
        row["J_c"], row["J_c_ci95"] = row["cost"], row["cost_ci95"]
        row["success_rate"], row["success_rate_ci95"] = row["success"], row["success_ci95"]
        rows.append(row)

    if len(fc_seen) > 1:
        pid_note = ("WARNING: the runs were deployed with different filter configs (use --filter-config "
                    "to deploy all with one). " + pid_note)
    md = _markdown_table(rows, args.episodes, seeds, pid_note,
                         None if args.no_pid else (args.pid_episodes or args.episodes))
    print(md)
    atomic_write_text(out / "compare.md", md)
    _write_csv(out / "compare.csv", rows)
    _write_csv(out / "eval_episodes.csv", episodes)
    atomic_write_json(out / "runs.json", runs_meta)
    if not args.no_plots:
        plot_learning_curves(run_dirs, out)
    return {"rows": rows, "episodes": episodes, "out": str(out)}


def _pid_baseline(args: argparse.Namespace, envs: list[str], seeds: list[int],
                  groups: dict, episodes: list) -> str:
    """PID rows through the same loop, at its native 1 kHz torque interface (no rescale, no repeat).

    The PID tracks the paper's reference trajectory; it is evaluated on `--pid-env` and on the
    runs' envs only if `PIDController.from_env` accepts them.
    """
    try:
        from esocbf_gym.agents import PIDController
    except ImportError as exc:
        return f"PID baseline skipped: {exc}"
    notes = []
    for env_id in dict.fromkeys([_env_id(args.pid_env), *envs]):
        for deploy in FILTERS:
            try:
                env = make_env(env_id, filter=deploy, repeat=1, pd=None, rescale=False)
                pid = PIDController.from_env(env)
            except Exception as exc:  # noqa: BLE001 - a PID not built for this env is reported, not fatal
                notes.append(f"PID not applicable to {env_id.split('/')[-1]} ({type(exc).__name__}: {exc})")
                break
            eps = evaluate_policy_episodes(env, pid, seeds, None)
            env.close()
            for e in eps:
                e.update(run="", controller="PID (paper)", env=env_id, trained_filter="", deployed_filter=deploy,
                         train_seed="")
            episodes += eps
            # The PID is deterministic given the episode seed: the interval is over episode seeds.
            groups.setdefault((env_id, "PID (paper)", deploy), []).extend(_metric_values(eps))
    return "; ".join(notes)


def _markdown_table(rows: list[dict[str, Any]], k: int, seeds: list[int], note: str,
                    k_pid: int | None = None) -> str:
    cols = METRICS + TRAIN_METRICS[:2]
    head = "| env | controller | deployed | n | " + " | ".join(t for _, t, _ in cols) + " |"
    sep = "|" + "---|" * (4 + len(cols))
    lines = [head, sep]
    for r in rows:
        cells = [r["env"], r["controller"], r["deployed"], str(r["n"])]
        for m, _, _ in cols:
            digits = 0 if m in ("cost", "interventions") and abs(r[m]) >= 100 else (4 if m == "train_cost_rate" else 2)
            cells.append(_fmt(r[m], r[f"{m}_ci95"], digits))
        lines.append("| " + " | ".join(cells) + " |")
    text = "\n".join(lines)
    text += (f"\n\n{k} deterministic evaluation episodes per run and deployment (episode seeds "
             f"{seeds[0]}…{seeds[-1]}). RL rows: mean ± 95 % Student-t half-width over training seeds "
             f"(n runs, each the mean of its {k} episodes)"
             + (f"; PID rows: over {k_pid} episode seeds (n = episodes). " if k_pid else ". ") +
             "Cost = 1 ms simulator steps with the true end-effector point inside an obstacle.\n")
    if note:
        text += f"\n{note}\n"
    return text


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    fields: list[str] = []
    for r in rows:
        for k in r:
            if k not in fields:
                fields.append(k)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields)
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())
