"""The sweep driver: trials as Ray tasks, finished trials kept whatever happens, aggregates at the end.

`run_sweep` expands the spec, skips the trials whose folder is complete (``--resume``), submits the
others as Ray tasks (each reserving its ``num_cpus``; Ray runs as many at once as the CPUs allow),
installs each finished trial's folder as it arrives, retries a failed trial ``retries`` times
(default once) and reports it, then writes the aggregates (`esocbf_gym.experiments.sweep.aggregate`).

Interruption (Ctrl-C, SIGTERM): the trials already finished are in their folders (a trial folder
appears by an atomic rename, only when complete); results that reached the driver are installed
before it exits; the trials in flight are cancelled and rerun by ``--resume``.

Ray: local by default — ``ray.init(address="local", num_cpus=N, include_dashboard=False)`` on this
machine, its node address the loopback one (every Ray server listens on 127.0.0.1 only; see
`init_ray`), usage statistics off (``RAY_USAGE_STATS_ENABLED=0``); nothing is fetched from the network. ``address="auto"`` or ``"HOST:PORT"`` connects to a running cluster (``ray start
--head``) instead. If Ray is already initialised in this process (tests, notebooks), it is used as is.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .spec import SpecError, SweepSpec, Trial
from .trials import TOKEN_FILE, execute_trial, install_packed, read_trial_record, trial_dir

__all__ = ["SweepResult", "run_sweep", "init_ray", "collect_state", "sigterm_as_interrupt", "LOCAL_RAY_ENV"]

#: Environment of a local Ray: no usage statistics, nothing sent anywhere.
LOCAL_RAY_ENV = {"RAY_USAGE_STATS_ENABLED": "0", "RAY_DISABLE_DOCKER_CPU_WARNING": "1"}
_LOCAL_ONLY_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


@dataclass
class SweepResult:
    """What one `run_sweep` call did. ``complete`` lists every complete trial of the spec (run now or
    before), ``ran`` those run by this call, ``skipped`` those found complete, ``failed`` the trials
    that failed every attempt (id → last message)."""

    out: Path
    complete: list[str] = field(default_factory=list)
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    attempts: dict[str, int] = field(default_factory=dict)
    wall_time_s: float = 0.0
    aggregates: dict[str, Any] = field(default_factory=dict)
    interrupted: bool = False


def _task(trial: Mapping[str, Any], attempt: int, out_root: str, token: str, force_pack: bool) -> dict[str, Any]:
    os.environ.setdefault("MUJOCO_GL", "egl")
    return execute_trial(trial, attempt, out_root, token, force_pack)


def init_ray(num_cpus: int | None = None, address: str | None = None) -> bool:
    """Start (or connect to) Ray; returns True if this call started it (and should shut it down)."""
    for k, v in LOCAL_RAY_ENV.items():
        os.environ.setdefault(k, v)
    if not address:
        # A local Ray on Linux takes the machine's network address as its node address and its gRPC
        # servers listen on every interface (ray.init turns a "127.0.0.1" node address into that
        # address). Ray's switch for single-machine use (meant for macOS and Windows, read when Ray
        # is imported) makes the node address the loopback one: every server then listens on
        # 127.0.0.1 only. Set before the import; patched as well when Ray was imported earlier.
        os.environ[_LOCAL_ONLY_ENV] = "0"
    try:
        import ray
    except ImportError:
        raise SpecError("sweep needs Ray: pip install 'esocbf_gym[ray]'") from None
    if ray.is_initialized():
        return False
    if not address:
        from ray._private import ray_constants

        if getattr(ray_constants, "ENABLE_RAY_CLUSTER", False):
            ray_constants.ENABLE_RAY_CLUSTER = False
    if address:
        if num_cpus is not None:
            raise SpecError("--num-cpus: the cluster's CPUs are set by `ray start --num-cpus`, not with --address")
        try:
            ray.init(address=address, log_to_driver=False, logging_level="WARNING")
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise SpecError(f"--address {address}: cannot connect to a Ray cluster ({exc})") from None
        return True
    # address="local": always a new local instance, never a cluster found on this machine
    ray.init(address="local", num_cpus=num_cpus or os.cpu_count() or 1, include_dashboard=False, log_to_driver=False,
             logging_level="WARNING")
    if ray.util.get_node_ip_address() not in ("127.0.0.1", "::1"):
        ray.shutdown()
        raise SpecError(f"the local Ray took the network address {ray.util.get_node_ip_address()} instead of the "
                        "loopback one; it would listen on the network (check RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER)")
    return True


def collect_state(spec: SweepSpec, out: Path) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """Complete trial records of `spec` found in `out` (id → trial.json) and the ids whose complete
    folder was made by a different config (the spec changed under them)."""
    done, changed = {}, []
    for t in spec.trials:
        rec = read_trial_record(trial_dir(out, t.id))
        if rec is None:
            continue
        if rec.get("config_hash") != t.hash:
            changed.append(t.id)
        else:
            done[t.id] = rec
    return done, changed


def _failure_path(out: Path, trial_id: str) -> Path:
    g, n = trial_id.split("/", 1)
    return out / "failed" / g / f"{n}.json"


def _record_failure(out: Path, trial: Trial, result: Mapping[str, Any]) -> None:
    from esocbf_gym.io import atomic_write_json

    path = _failure_path(out, trial.id)
    attempts = []
    if path.exists():
        try:
            attempts = json.loads(path.read_text(encoding="utf-8")).get("attempts", [])
        except ValueError:
            attempts = []
    attempts.append({k: v for k, v in result.items() if k != "packed"})
    atomic_write_json(path, {"id": trial.id, "config_hash": trial.hash, "attempts": attempts})


class _Progress:
    def __init__(self, total: int, skipped: int, enabled: bool) -> None:
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self._last = self.t0

    def line(self, text: str, force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self._last < 30.0):
            return
        self._last = now
        print(f"[sweep] {text}", file=sys.stderr, flush=True)

    def status(self, running: int) -> str:
        el = time.perf_counter() - self.t0
        n = self.done + self.failed
        todo = self.total - self.skipped
        eta = f", ~{el / n * (todo - n) / 60:.1f} min left" if 0 < n < todo else ""
        return (f"{self.skipped + self.done}/{self.total} complete ({self.done} now, {self.skipped} before), "
                f"{running} submitted (running or queued), {self.failed} failed; {el / 60:.1f} min{eta}")


def _write_state(out: Path, spec: SweepSpec, result: SweepResult, pending: list[str], ray_info: Mapping[str, Any],
                 state: str) -> None:
    from esocbf_gym.io import atomic_write_json

    status = {t.id: ("complete" if t.id in result.complete else "failed" if t.id in result.failed
                     else "running" if t.id in pending else "pending") for t in spec.trials}
    atomic_write_json(out / "sweep.json", {
        "state": state,
        "source": spec.source,
        "description": spec.description,
        "updated": time.time(),
        "ray": dict(ray_info),
        "trials": [{k: v for k, v in t.to_dict().items() if k != "config"} for t in spec.trials],
        "status": status,
        "failed": result.failed,
        "attempts": result.attempts,
        "aggregates": {g: {k: v for k, v in a.items() if k != "log_tail"} for g, a in result.aggregates.items()},
        "wall_time_s": result.wall_time_s or None,
    })


def _clean_leftovers(out: Path) -> None:
    """Temporary trial folders of an earlier, interrupted invocation (never a complete trial)."""
    root = out / "trials"
    if root.exists():
        for tmp in root.glob("*/.tmp-*"):
            shutil.rmtree(tmp, ignore_errors=True)


def run_sweep(spec: SweepSpec, out: str | os.PathLike[str], *, num_cpus: int | None = None,
              address: str | None = None, resume: bool = False, progress: bool = True,
              aggregate: bool = True, force_pack: bool = False) -> SweepResult:
    """Run (or continue) the sweep `spec` into `out` (module docstring). ``force_pack`` makes every
    trial travel back to the driver as an archive, as from a node without the output folder."""
    import yaml

    from esocbf_gym.io import atomic_write_text

    if num_cpus is not None and (isinstance(num_cpus, bool) or not isinstance(num_cpus, int) or num_cpus < 1):
        raise SpecError(f"--num-cpus must be a whole number >= 1, got {num_cpus!r}")
    if address and num_cpus is not None:
        raise SpecError("--num-cpus: the cluster's CPUs are set by `ray start --num-cpus`, not with --address")
    t_all = time.perf_counter()
    out = Path(out).resolve()
    if (out / "sweep.json").exists() and not resume:
        raise SpecError(f"--out {out} already holds a sweep; pass --resume to continue it or choose another --out")
    if out.exists() and not (out / "sweep.json").exists() and any(out.iterdir()):
        raise SpecError(f"--out {out} is a non-empty folder that holds no sweep; choose another --out")
    done, changed = collect_state(spec, out) if resume else ({}, [])
    if changed:
        raise SpecError(f"--resume: trial {changed[0]} was run with a different config than the spec gives now "
                        f"({len(changed)} trial(s) changed); use a new --out")
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    _clean_leftovers(out)
    token = secrets.token_hex(16)
    atomic_write_text(out / TOKEN_FILE, token + "\n")
    atomic_write_text(out / "spec.yaml", yaml.safe_dump(dict(spec.raw), sort_keys=False))

    result = SweepResult(out=out, skipped=sorted(done), complete=sorted(done))
    todo = [t for t in spec.trials if t.id not in done]
    prog = _Progress(len(spec.trials), len(done), progress)
    ray_info: dict[str, Any] = {"address": address or "local", "num_cpus": num_cpus}
    prog.line(f"{len(spec.trials)} trials, {len(done)} complete before, {len(todo)} to run; results in {out}",
              force=True)
    _write_state(out, spec, result, [], ray_info, "running" if todo else "complete")

    started_ray = False
    pending: dict[Any, tuple[Trial, int]] = {}
    try:
        if todo:
            started_ray = init_ray(num_cpus, address)
            import ray

            total = ray.cluster_resources().get("CPU", 0.0)
            ray_info["cluster_cpus"] = total
            big = max(todo, key=lambda t: t.num_cpus)
            if big.num_cpus > total:
                raise SpecError(f"trial {big.id} needs num_cpus = {big.num_cpus:g} but the Ray cluster has "
                                f"{total:g} CPUs")
            remote = ray.remote(_task)

            def submit(t: Trial, attempt: int) -> None:
                ref = remote.options(num_cpus=t.num_cpus, max_retries=0, name=t.id).remote(
                    t.to_dict(), attempt, str(out), token, force_pack)
                pending[ref] = (t, attempt)
                result.attempts[t.id] = attempt

            for t in todo:
                submit(t, 1)
            prog.line(f"submitted {len(todo)} trials to Ray ({total:g} CPUs)", force=True)

            def handle(ref: Any) -> None:
                t, attempt = pending.pop(ref)
                try:
                    res = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the worker died (crash, OOM kill) or the task was lost
                    res = {"status": "failed", "message": f"{type(exc).__name__}: {str(exc)[:1500]}",
                           "record": {"id": t.id, "attempt": attempt}}
                if res["status"] == "complete":
                    if "packed" in res:
                        install_packed(res["packed"], out, t.id)
                    result.complete.append(t.id)
                    result.ran.append(t.id)
                    result.failed.pop(t.id, None)
                    prog.done += 1
                    wall = res["record"].get("wall_time_s", float("nan"))
                    prog.line(f"{t.id} complete ({wall:.1f} s, attempt {attempt}); {prog.status(len(pending))}",
                              force=True)
                else:
                    _record_failure(out, t, res)
                    if attempt <= t.retries:
                        prog.line(f"{t.id} failed (attempt {attempt}: {res['message'][:200]}); retrying", force=True)
                        submit(t, attempt + 1)
                    else:
                        result.failed[t.id] = res["message"]
                        prog.failed += 1
                        prog.line(f"{t.id} FAILED after {attempt} attempt(s): {res['message'][:300]}; "
                                  f"{prog.status(len(pending))}", force=True)
                _write_state(out, spec, result, [p[0].id for p in pending.values()], ray_info, "running")

            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=30.0)
                for ref in ready:
                    handle(ref)
                if not ready:
                    prog.line(prog.status(len(pending)))
    except SpecError:  # the cluster cannot run the spec (found once Ray is up): leave no new folder behind
        if created and not result.ran:
            shutil.rmtree(out, ignore_errors=True)
        raise
    except KeyboardInterrupt:
        result.interrupted = True
        if pending:
            import ray

            ready, rest = ray.wait(list(pending), num_returns=len(pending), timeout=0)
            for ref in ready:  # finished while we were stopping: keep them
                t, _ = pending.pop(ref)
                try:
                    res = ray.get(ref, timeout=5)
                except Exception:  # noqa: BLE001
                    continue
                if res.get("status") == "complete":
                    if "packed" in res:
                        install_packed(res["packed"], out, t.id)
                    result.complete.append(t.id)
                    result.ran.append(t.id)
            for ref in rest:
                ray.cancel(ref, force=True)
        _write_state(out, spec, result, [], ray_info, "interrupted")
        result.wall_time_s = time.perf_counter() - t_all
        raise
    finally:
        if started_ray:
            import ray

            ray.shutdown()
    result.complete = sorted(set(result.complete))
    _write_state(out, spec, result, [], ray_info, "complete" if not result.failed else "complete_with_failures")
    if aggregate:
        from .aggregate import write_aggregates

        result.aggregates = write_aggregates(spec, out, result, progress=progress)
    result.wall_time_s = time.perf_counter() - t_all
    _write_state(out, spec, result, [], ray_info, "complete" if not result.failed else "complete_with_failures")
    return result


def sigterm_as_interrupt() -> Any:
    """Handle SIGTERM like Ctrl-C (the driver keeps what finished); returns the previous handler
    (None when not on the main thread, where signals cannot be set)."""
    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        return None
