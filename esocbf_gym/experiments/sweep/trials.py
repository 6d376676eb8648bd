"""Running one trial, wherever a Ray worker runs it, into a folder that appears only when complete.

`execute_trial` is the body of every Ray task of a sweep. It builds the trial in a temporary
folder and writes ``trial.json`` (status, config, timings, node) last. Where the sweep's output
folder is visible (same machine, or a shared filesystem: the worker finds the sweep's token file
there) the temporary folder sits beside the final one and is renamed onto it (atomic on POSIX;
a finished trial can never be half there). Elsewhere the folder is packed (tar) and returned to
the driver, which unpacks it next to the final place and renames it the same way.

What a trial runs:

| type | work | output folder holds |
|---|---|---|
| train | ``esocbf-gym train`` in a child process | ``run/`` (the run directory: model.zip, config.yaml, episodes.csv, ...) |
| campaign | `run_campaign` of the shard's episode range, in the worker | ``campaign/`` (campaign.json, episodes/*.jsonl, figures.json) |
| reproduce | ``esocbf-gym reproduce`` in a child process | ``reproduce/`` (summary, results.json, figures) |
| command | the argv in a child process | whatever it writes into ``{out}`` |

Every trial folder also has ``log.txt`` (the work's stdout and stderr).
"""

from __future__ import annotations

import io
import json
import os
import shutil
import socket
import subprocess
import sys
import tarfile
import tempfile
import time
import traceback
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["TOKEN_FILE", "TrialFailed", "execute_trial", "install_packed", "trial_dir", "read_trial_record",
           "fsync_dir"]

TOKEN_FILE = ".sweep-token"
#: Set in a trial's child processes: where the trial writes (``{out}`` of a command trial).
OUT_ENV = "ESOCBF_SWEEP_TRIAL_OUT"


class TrialFailed(RuntimeError):
    """A trial's work ended without its result (non-zero exit status, an exception)."""


def trial_dir(out_root: str | os.PathLike[str], trial_id: str) -> Path:
    group, name = trial_id.split("/", 1)
    return Path(out_root) / "trials" / group / name


def read_trial_record(folder: Path) -> dict[str, Any] | None:
    """The ``trial.json`` of a complete trial folder, or None."""
    try:
        rec = json.loads((folder / "trial.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) and rec.get("status") == "complete" else None


def fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("MUJOCO_GL", "egl")
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env.setdefault(var, "1")  # one trial, the CPUs Ray gave it; no oversubscription
    env.pop("RAY_ADDRESS", None)
    return env


def _run_child(argv: list[str], work: Path, log: Any, env_extra: Mapping[str, str] | None = None) -> None:
    env = _child_env()
    if env_extra:
        env.update(env_extra)
    log.write(f"$ {' '.join(argv)}\n")
    log.flush()
    proc = subprocess.Popen(argv, cwd=work, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
    try:
        rc = proc.wait()
    except BaseException:  # interrupted or cancelled: the child goes with us
        proc.kill()
        proc.wait()
        raise
    if rc != 0:
        raise TrialFailed(f"{Path(argv[0]).name} {' '.join(argv[1:3])} ... exited with status {rc}")


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "esocbf_gym.cli", *args]


def _run_train(config: Mapping[str, Any], work: Path, log: Any) -> dict[str, Any]:
    from .spec import train_argv

    fc_path = None
    if config.get("filter_config") is not None:
        import yaml

        fc_path = work / "filter_config.yaml"
        fc_path.write_text(yaml.safe_dump(dict(config["filter_config"]), sort_keys=False), encoding="utf-8")
    _run_child(_cli(*train_argv(config, str(work / "run"), None if fc_path is None else str(fc_path))), work, log)
    return {"run_dir": "run"}


def _run_campaign(config: Mapping[str, Any], work: Path, log: Any) -> dict[str, Any]:
    import contextlib

    from esocbf_gym.experiments import campaign as cmp

    spec = cmp.spec_from_dict(config["campaign"], work)
    with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        result = cmp.run_campaign(spec, work / "campaign", workers=1, sets=config["sets"], filters=config["filters"],
                                  nominals=config["nominals"], episodes=int(config["stop_episode"]),
                                  first_episode=int(config["first_episode"]), progress=True)
    n = sum(r["episodes"] for r in result["figures"])
    return {"campaign_dir": "campaign", "runs": n,
            "crashes": sum(r["crashes"] for r in result["figures"])}


def _run_reproduce(config: Mapping[str, Any], work: Path, log: Any) -> dict[str, Any]:
    argv = ["reproduce", "--out", str(work / "reproduce"), "--no-progress"]
    cfg = config.get("config")
    if cfg is not None:
        path = work / cfg["name"]
        path.write_text(cfg["text"], encoding="utf-8")
        argv += ["--config", str(path)]
    if config.get("quick"):
        argv.append("--quick")
    if config.get("only"):
        argv += ["--only", config["only"]]
    if not config.get("figures", True):
        argv.append("--no-figures")
    _run_child(_cli(*argv), work, log)
    return {"reproduce_dir": "reproduce"}


def _run_command(config: Mapping[str, Any], work: Path, log: Any) -> dict[str, Any]:
    out = work / "out"
    out.mkdir()
    argv = [a.replace("{out}", str(out)).replace("{python}", sys.executable) for a in config["argv"]]
    _run_child(argv, work, log, {OUT_ENV: str(out)})
    return {"out_dir": "out"}


_RUNNERS = {"train": _run_train, "campaign": _run_campaign, "reproduce": _run_reproduce, "command": _run_command}


def _versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {"python": sys.version.split()[0]}
    for pkg in ("esocbf_gym", "ray", "numpy", "mujoco"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            pass
    return out


def _pack(folder: Path) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        tar.add(folder, arcname=".")
    return buf.getvalue()


def _install(tmp: Path, final: Path) -> bool:
    """Rename the complete `tmp` onto `final`; False (and `tmp` removed) when `final` already
    holds a complete trial: a finished trial is never overwritten."""
    if read_trial_record(final) is not None:
        shutil.rmtree(tmp, ignore_errors=True)
        return False
    if final.exists():  # an incomplete leftover (no trial.json): not a result
        shutil.rmtree(final)
    os.rename(tmp, final)
    fsync_dir(final.parent)
    return True


def install_packed(data: bytes, out_root: str | os.PathLike[str], trial_id: str) -> bool:
    """Driver side of a trial that ran where the output folder is not visible."""
    final = trial_dir(out_root, trial_id)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".tmp-{final.name}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    with tarfile.open(fileobj=io.BytesIO(data), mode="r") as tar:
        try:
            tar.extractall(tmp, filter="data")  # no absolute paths, links out or device files
        except TypeError:  # Python without extraction filters (< 3.11.4): the members are ours
            tar.extractall(tmp)
    return _install(tmp, final)


def _shared_out(out_root: str, token: str) -> bool:
    try:
        return (Path(out_root) / TOKEN_FILE).read_text(encoding="utf-8").strip() == token
    except OSError:
        return False


def execute_trial(trial: Mapping[str, Any], attempt: int, out_root: str, token: str,
                  force_pack: bool = False) -> dict[str, Any]:
    """Run one trial (a `Trial.to_dict`); never raises except on interruption.

    Returns ``{"status": "complete", "installed": bool, "record": trial.json}`` (plus ``"packed"``,
    the folder as tar bytes, when the worker could not install it) or ``{"status": "failed",
    "message", "traceback", "log_tail", "record"}``."""
    from esocbf_gym.io import atomic_write_json

    t_start = time.time()
    t0 = time.perf_counter()
    shared = not force_pack and _shared_out(out_root, token)
    final = trial_dir(out_root, trial["id"])
    if shared:
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = final.parent / f".tmp-{final.name}-{uuid.uuid4().hex[:8]}"
        tmp.mkdir()
    else:
        tmp = Path(tempfile.mkdtemp(prefix="esocbf-sweep-"))
    record: dict[str, Any] = {
        "id": trial["id"], "group": trial["group"], "name": trial["name"], "type": trial["type"],
        "config_hash": trial["config_hash"], "attempt": attempt, "node": socket.gethostname(),
        "pid": os.getpid(), "started": t_start, "num_cpus": trial["num_cpus"],
    }
    log_path = tmp / "log.txt"
    try:
        with open(log_path, "w", buffering=1, encoding="utf-8") as log:
            outputs = _RUNNERS[trial["type"]](trial["config"], tmp, log)
        wall = time.perf_counter() - t0
        record.update({"status": "complete", "finished": time.time(), "wall_time_s": wall, "outputs": outputs,
                       "versions": _versions(), "config": trial["config"]})
        atomic_write_json(tmp / "trial.json", record)
        if shared:
            installed = _install(tmp, final)
            return {"status": "complete", "installed": installed, "record": record}
        data = _pack(tmp)
        shutil.rmtree(tmp, ignore_errors=True)
        return {"status": "complete", "installed": False, "packed": data, "record": record}
    except Exception as exc:  # noqa: BLE001 - a failed trial is a result for the driver
        try:
            tail = log_path.read_text(encoding="utf-8", errors="replace")[-4000:]
        except OSError:
            tail = ""
        shutil.rmtree(tmp, ignore_errors=True)
        record.update({"status": "failed", "finished": time.time(), "wall_time_s": time.perf_counter() - t0})
        return {"status": "failed", "message": f"{type(exc).__name__}: {exc}"[:2000],
                "traceback": traceback.format_exc(limit=-8)[-4000:], "log_tail": tail, "record": record}
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
