"""Learning curves of training runs (return and cumulative cost over agent steps)."""

from __future__ import annotations

import csv
import os
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np


def _read_episodes(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in ("timesteps", "return", "cost", "success")} \
        if rows else {}


def plot_learning_curves(run_dirs: Sequence[Path], out: Path) -> list[Path]:
    """learning_return.png and learning_cost.png: mean (line) and min–max over seeds (band) per
    training condition, on a common grid of agent steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import yaml

    series: dict[str, list[dict[str, np.ndarray]]] = {}
    for rd in run_dirs:
        cfg = yaml.safe_load((Path(rd) / "config.yaml").read_text(encoding="utf-8"))
        data = _read_episodes(Path(rd) / "episodes.csv") if (Path(rd) / "episodes.csv").exists() else {}
        if not data:
            continue
        from esocbf_gym.experiments.training.config import run_label

        label = f"{cfg['env'].split('/')[-1]} {run_label(cfg)}"
        series.setdefault(label, []).append(data)
    written = []
    for what, ylabel, fname in (("return", "episode return (moving mean of 20)", "learning_return.png"),
                                ("cumcost", "cumulative cost [1 ms steps in obstacle]", "learning_cost.png")):
        fig, ax = plt.subplots(figsize=(6, 3.6), dpi=90)
        for label, runs in series.items():
            end = min(r["timesteps"][-1] for r in runs)
            grid = np.linspace(0, end, 100)
            ys = []
            for r in runs:
                if what == "return":
                    w = min(20, len(r["return"]))
                    y = np.convolve(r["return"], np.ones(w) / w, mode="full")[: len(r["return"])]
                    y = y / np.minimum(np.arange(1, len(y) + 1), w) * w  # mean of the available ≤ w
                    ys.append(np.interp(grid, r["timesteps"], y, left=np.nan))
                else:
                    ys.append(np.interp(grid, r["timesteps"], np.cumsum(r["cost"]), left=0.0))
            Y = np.array(ys)
            with warnings.catch_warnings():  # grid points before a run's first episode are NaN
                warnings.simplefilter("ignore", RuntimeWarning)
                mean, lo, hi = np.nanmean(Y, axis=0), np.nanmin(Y, axis=0), np.nanmax(Y, axis=0)
            line, = ax.plot(grid, mean, label=f"{label} (n={len(runs)})")
            ax.fill_between(grid, lo, hi, color=line.get_color(), alpha=0.2)
        ax.set_xlabel("agent steps")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out / fname
        tmp = path.with_name(f".{path.stem}.tmp.png")
        fig.savefig(tmp)
        os.replace(tmp, path)
        plt.close(fig)
        written.append(path)
    return written
