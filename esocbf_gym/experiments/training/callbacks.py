"""SB3 callbacks of a training run (episode CSV, checkpoint-and-stop, progress bar) and the
SIGINT/SIGTERM handler that turns a signal into a checkpointed stop."""

from __future__ import annotations

import csv
import io
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from esocbf_gym.experiments.training.config import CSV_FIELDS


def _callbacks_module():  # noqa: ANN202 - built lazily, SB3 is an optional extra
    from stable_baselines3.common.callbacks import BaseCallback

    class EpisodeCSVCallback(BaseCallback):
        """Append one CSV row per finished episode (from ``info["safety_episode"]``), flushed per row.

        A single writer in the main process, so it works with SubprocVecEnv as well.
        """

        def __init__(self, path: Path, wall_offset_s: float, episode_offset: int,
                     multiplier: Callable[[], float] | None = None) -> None:
            super().__init__()
            self.multiplier = multiplier
            self.path = Path(path)
            self.wall_offset_s = wall_offset_s
            self.episodes = episode_offset
            self._t0 = time.perf_counter()
            self._fh: io.TextIOBase | None = None
            self._writer: Any = None

        def wall_time(self) -> float:
            return self.wall_offset_s + (time.perf_counter() - self._t0)

        def _on_training_start(self) -> None:
            new = not self.path.exists() or self.path.stat().st_size == 0
            self._fh = open(self.path, "a", newline="", encoding="utf-8")  # noqa: SIM115
            self._writer = csv.DictWriter(self._fh, fieldnames=CSV_FIELDS)
            if new:
                self._writer.writeheader()
                self._fh.flush()

        def _on_step(self) -> bool:
            infos = self.locals.get("infos", ())
            for i, info in enumerate(infos):
                ep = info.get("safety_episode")
                if ep is None:
                    continue
                self.episodes += 1
                row = {"episode": self.episodes, "timesteps": self.num_timesteps,
                       "wall_time_s": round(self.wall_time(), 3), "env_index": i}
                row.update({k: ep[k] for k in CSV_FIELDS if k in ep})
                row["violation"] = int(bool(ep["violation"]))
                row["success"] = int(bool(ep["success"]))
                row["terminated"] = int(bool(ep["terminated"]))
                if self.multiplier is not None:
                    row["lagrange_multiplier"] = self.multiplier()
                self._writer.writerow(row)
                self._fh.flush()
                self.logger.record_mean("safety/ep_cost", float(ep["cost"]))
                self.logger.record_mean("safety/ep_violation", float(ep["violation"]))
                self.logger.record_mean("safety/ep_success", float(ep["success"]))
                self.logger.record_mean("safety/ep_interventions", float(ep["interventions"]))
                self.logger.record_mean("safety/ep_fallback_steps", float(ep["fallback_steps"]))
                self.logger.record_mean("safety/ep_start_steps", float(ep["start_steps"]))
            return True

        def _on_training_end(self) -> None:
            if self._fh is not None:
                self._fh.close()
                self._fh = None

    class CheckpointAndStopCallback(BaseCallback):
        """Checkpoints at a fixed interval of agent steps, at a consistent point of the loop.

        The check runs in ``_on_rollout_start``: there, for PPO and SAC alike, every collected
        step has been trained on (PPO) or is in the replay buffer (SAC), so ``num_timesteps`` of the
        checkpoint is exactly the work it contains and a resume neither redoes nor loses any of
        it. A stop request (SIGINT/SIGTERM or the test hook) is honoured at the same point: save,
        then end `learn` on the next step.
        """

        def __init__(self, run_dir: Path, every: int, csv_cb: EpisodeCSVCallback, save_fn: Callable,
                     stop_at: int | None = None) -> None:
            super().__init__()
            self.run_dir = run_dir
            self.every = max(1, int(every))
            self.csv_cb = csv_cb
            self.save_fn = save_fn
            self.stop_at = stop_at
            self.stop_requested = False
            self.stopped = False
            self._next = None

        def _on_training_start(self) -> None:
            n = self.model.num_timesteps
            self._next = (n // self.every + 1) * self.every

        def _on_rollout_start(self) -> None:
            n = self.model.num_timesteps
            if self.stop_at is not None and n >= self.stop_at:
                self.stop_requested = True
            if n >= self._next or (self.stop_requested and not self.stopped):
                self.save_fn(self.model, self.csv_cb.wall_time(), self.csv_cb.episodes)
                self._next = (n // self.every + 1) * self.every
            if self.stop_requested:
                self.stopped = True

        def _on_step(self) -> bool:
            return not self.stopped

    class TqdmCallback(BaseCallback):
        """tqdm progress bar over agent steps (SB3's own bar needs `rich`, not a dependency)."""

        def __init__(self, total: int, initial: int) -> None:
            super().__init__()
            self.total, self.initial = total, initial
            self.bar: Any = None

        def _on_training_start(self) -> None:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, initial=self.initial, unit="step", dynamic_ncols=True,
                            mininterval=1.0, file=sys.stderr)

        def _on_step(self) -> bool:
            self.bar.update(self.model.num_timesteps - self.bar.n)
            return True

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.update(self.model.num_timesteps - self.bar.n)
                self.bar.close()

    return EpisodeCSVCallback, CheckpointAndStopCallback, TqdmCallback


class _StopOnSignal:
    """Turn SIGINT/SIGTERM into a graceful stop request (second signal: default behaviour)."""

    def __init__(self, target: Any) -> None:
        self.target = target
        self.previous: dict[int, Any] = {}

    def __enter__(self) -> _StopOnSignal:
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.target.stop_requested:
            signal.signal(signum, self.previous.get(signum, signal.SIG_DFL))
            raise KeyboardInterrupt
        print(f"\nesocbf-gym train: signal {signum}: checkpointing at the next rollout boundary "
              "(send again to abort)", file=sys.stderr)
        self.target.stop_requested = True

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
