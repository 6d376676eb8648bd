"""The sweep's aggregates, written after its trials: the tables and plots the single commands write.

| group type | aggregate (in ``OUT/aggregate/<group>/``) | made by |
|---|---|---|
| train | ``compare.csv``, ``compare.md``, ``eval_episodes.csv``, ``runs.json``, ``learning_return.png``, ``learning_cost.png`` | ``esocbf-gym compare`` over the group's complete runs (child process) |
| campaign | ``figures.json``, ``figures.md`` (the campaign's table), ``episodes.jsonl`` (every run's record) | `campaign.figures` / `campaign.format_table` over the records of every complete shard |
| reproduce | ``index.md`` (each trial's summary) | — |
| command | — | — |

``OUT/summary.md`` lists every trial (status, attempts, wall time, node) and every failure.
An aggregate is rebuilt only when the complete trials it covers (ids and config hashes) or its
settings changed (``inputs.json``), and is replaced atomically (a new folder renamed onto the old).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .spec import CampaignGroup, ReproduceGroup, SweepSpec, TrainGroup
from .trials import _child_env, fsync_dir, read_trial_record, trial_dir

__all__ = ["write_aggregates", "campaign_records", "format_summary"]


def _replace_dir(tmp: Path, final: Path) -> None:
    old = None
    if final.exists():
        old = final.parent / f".old-{final.name}-{uuid.uuid4().hex[:8]}"
        final.rename(old)
    tmp.rename(final)
    fsync_dir(final.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _inputs(group: Any, out: Path, settings: Mapping[str, Any]) -> dict[str, Any]:
    trials = []
    for t in group.trials:
        rec = read_trial_record(trial_dir(out, t.id))
        if rec is not None and rec.get("config_hash") == t.hash:
            trials.append([t.id, t.hash])
    return {"trials": trials, "settings": dict(settings)}


def _up_to_date(folder: Path, inputs: Mapping[str, Any]) -> bool:
    try:
        return json.loads((folder / "inputs.json").read_text(encoding="utf-8")) == inputs
    except (OSError, ValueError):
        return False


def _train_aggregate(group: TrainGroup, out: Path, progress: bool) -> dict[str, Any]:
    from esocbf_gym.io import atomic_write_json

    final = out / "aggregate" / group.name
    if group.compare is None:
        return {"status": "off"}
    inputs = _inputs(group, out, group.compare)
    if not inputs["trials"]:
        return {"status": "no complete trial"}
    if _up_to_date(final, inputs):
        return {"status": "up to date", "folder": str(final)}
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".tmp-{group.name}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    c = group.compare
    runs = [str(trial_dir(out, tid) / "run") for tid, _ in inputs["trials"]]
    argv = [sys.executable, "-m", "esocbf_gym.cli", "compare", *runs, "--episodes", str(c["episodes"]),
            "--eval-seed", str(c["eval_seed"]), "--out", str(tmp)]
    if not c["pid"]:
        argv.append("--no-pid")
    if not c["plots"]:
        argv.append("--no-plots")
    if c.get("max_steps") is not None:
        argv += ["--max-steps", str(c["max_steps"])]
    if progress:
        print(f"[sweep] aggregate {group.name}: esocbf-gym compare over {len(runs)} runs, "
              f"{c['episodes']} episodes each", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    with open(tmp / "compare.log", "w", encoding="utf-8") as log:
        rc = subprocess.call(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=_child_env())
    if rc != 0:
        tail = (tmp / "compare.log").read_text(encoding="utf-8", errors="replace")[-1500:]
        shutil.rmtree(tmp, ignore_errors=True)
        return {"status": "failed", "message": f"esocbf-gym compare exited with status {rc}", "log_tail": tail}
    atomic_write_json(tmp / "inputs.json", inputs)
    _replace_dir(tmp, final)
    return {"status": "written", "folder": str(final), "runs": len(runs), "wall_time_s": time.perf_counter() - t0}


def campaign_records(group: CampaignGroup, out: Path) -> tuple[list[dict[str, Any]], list[str]]:
    """Every run record of the group's complete shards (sorted by key) and the shard ids missing."""
    records: dict[tuple, dict[str, Any]] = {}
    missing = []
    for t in group.trials:
        folder = trial_dir(out, t.id)
        rec = read_trial_record(folder)
        if rec is None or rec.get("config_hash") != t.hash:
            missing.append(t.id)
            continue
        for path in sorted((folder / "campaign" / "episodes").glob("*/*.jsonl")):
            for line in path.read_text(encoding="utf-8").splitlines():
                if not line.strip():
                    continue
                r = json.loads(line)
                if t.config["first_episode"] <= int(r["episode"]) < t.config["stop_episode"]:
                    records[(r["set"], int(r["episode"]), r["filter"], r["nominal"])] = r
    return [records[k] for k in sorted(records)], missing


def _campaign_aggregate(group: CampaignGroup, out: Path) -> dict[str, Any]:
    from esocbf_gym.experiments import campaign as cmp
    from esocbf_gym.io import atomic_write_json, atomic_write_text

    t0 = time.perf_counter()
    final = out / "aggregate" / group.name
    inputs = _inputs(group, out, group.selection)
    if not inputs["trials"]:
        return {"status": "no complete trial"}
    if _up_to_date(final, inputs):
        return {"status": "up to date", "folder": str(final)}
    spec = cmp.spec_from_dict(group.campaign, out)
    records, missing = campaign_records(group, out)
    sel = group.selection
    groups = [(s, f, n) for s in sel["sets"] for f in sel["filters"] for n in sel["nominals"]]
    rows = cmp.figures(records, groups, {s: spec.sets[s].inside for s in spec.sets})
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".tmp-{group.name}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    doc = {"seed": spec.seed, "selection": dict(sel), "shards_complete": [tid for tid, _ in inputs["trials"]],
           "shards_missing": missing, "runs": len(records), "figures": rows}
    atomic_write_json(tmp / "figures.json", doc)
    note = (f"\n{len(missing)} of {len(group.trials)} shards missing (failed or not run): "
            f"{', '.join(missing)}\n" if missing else "")
    atomic_write_text(tmp / "figures.md",
                      f"# Campaign {group.name}: episodes {sel['episodes'][0]}-{sel['episodes'][1] - 1}, "
                      f"seed {spec.seed}, {len(records)} runs from {len(inputs['trials'])} shards\n\n"
                      f"```\n{cmp.format_table(rows)}\n```\n{note}")
    atomic_write_text(tmp / "episodes.jsonl", "".join(json.dumps(r, sort_keys=True) + "\n" for r in records))
    atomic_write_json(tmp / "inputs.json", inputs)
    _replace_dir(tmp, final)
    return {"status": "written", "folder": str(final), "runs": len(records), "shards_missing": len(missing),
            "wall_time_s": time.perf_counter() - t0}


def _reproduce_aggregate(group: ReproduceGroup, out: Path) -> dict[str, Any]:
    from esocbf_gym.io import atomic_write_text

    lines = [f"# Reproduction runs of group {group.name}", ""]
    n = 0
    for t in group.trials:
        folder = trial_dir(out, t.id)
        if read_trial_record(folder) is None:
            lines.append(f"* {t.name}: not complete")
            continue
        n += 1
        lines.append(f"* {t.name}: [summary](../../trials/{t.id}/reproduce/summary.md)")
    if not n:
        return {"status": "no complete trial"}
    final = out / "aggregate" / group.name
    final.mkdir(parents=True, exist_ok=True)
    atomic_write_text(final / "index.md", "\n".join(lines) + "\n")
    return {"status": "written", "folder": str(final), "runs": n}


def format_summary(spec: SweepSpec, out: Path, result: Any, aggregates: Mapping[str, Any]) -> str:
    lines = [f"# Sweep {Path(spec.source).name if spec.source else ''}", "", spec.description.strip(), "",
             "| trial | type | status | attempts (this run) | wall time [s] | node |", "|---|---|---|---|---|---|"]
    for t in spec.trials:
        rec = read_trial_record(trial_dir(out, t.id))
        if rec is not None and rec.get("config_hash") == t.hash:
            status, wall, node = "complete", f"{rec.get('wall_time_s', float('nan')):.1f}", rec.get("node", "")
        else:
            status, wall, node = ("FAILED" if t.id in result.failed else "not run"), "-", ""
        lines.append(f"| {t.id} | {t.type} | {status} | {result.attempts.get(t.id, 0)} | {wall} | {node} |")
    if result.failed:
        lines += ["", "## Failed trials (every attempt: `failed/<group>/<name>.json`)", ""]
        lines += [f"* {tid}: {msg}" for tid, msg in sorted(result.failed.items())]
    lines += ["", "## Aggregates", ""]
    for g, a in aggregates.items():
        lines.append(f"* {g}: {a.get('status')}" + (f" — `aggregate/{g}/`" if a.get("folder") else "")
                     + (f", {a['wall_time_s']:.1f} s" if a.get("wall_time_s") is not None else "")
                     + (f" ({a['message']})" if a.get("message") else ""))
    return "\n".join(lines) + "\n"


def write_aggregates(spec: SweepSpec, out: Path, result: Any, progress: bool = True) -> dict[str, Any]:
    """Write every group's aggregate and ``summary.md``; returns group → what was done."""
    from esocbf_gym.io import atomic_write_text

    out = Path(out)
    aggregates: dict[str, Any] = {}
    for name, group in spec.groups.items():
        try:
            if isinstance(group, TrainGroup):
                aggregates[name] = _train_aggregate(group, out, progress)
            elif isinstance(group, CampaignGroup):
                aggregates[name] = _campaign_aggregate(group, out)
            elif isinstance(group, ReproduceGroup):
                aggregates[name] = _reproduce_aggregate(group, out)
            else:
                aggregates[name] = {"status": "none"}
        except Exception as exc:  # noqa: BLE001 - one aggregate failing leaves the others and the trials
            aggregates[name] = {"status": "failed", "message": f"{type(exc).__name__}: {exc}"}
        if progress:
            a = aggregates[name]
            print(f"[sweep] aggregate {name}: {a['status']}" + (f" ({a['message']})" if a.get("message") else ""),
                  file=sys.stderr, flush=True)
    atomic_write_text(out / "summary.md", format_summary(spec, out, result, aggregates))
    return aggregates
