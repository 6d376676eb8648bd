"""Histogram of the per-episode minimum clearance of an `esocbf-gym campaign` results folder.

Reads ``DIR/episodes/<set>/<filter>__<nominal>.jsonl`` (one JSON line per episode, field
``min_clearance_m``: the true end-effector point's closest distance to the obstacle's surface over
the episode, negative = inside) and draws one histogram per filter and nominal of the chosen set.

    esocbf-gym campaign --episodes 20 --sets envelope --filters none,default --nominals pid --out DIR
    python scripts/plot_clearance.py DIR --set envelope --out docs/img/campaign_clearance.png
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def load_clearances(folder: Path, set_name: str) -> dict[str, np.ndarray]:
    """{"<filter> / <nominal>": per-episode minimum clearance (m)} of one set, in file order."""
    runs = sorted((folder / "episodes" / set_name).glob("*__*.jsonl"))
    if not runs:
        raise FileNotFoundError(f"no episodes of set {set_name!r} under {folder / 'episodes'}")
    out: dict[str, np.ndarray] = {}
    for path in runs:
        filt, nominal = path.stem.split("__", 1)
        values = [json.loads(line)["min_clearance_m"] for line in path.read_text(encoding="utf-8").splitlines()
                  if line.strip()]
        out[f"{filt} / {nominal}"] = np.asarray([v for v in values if v is not None], float)
    return out


def plot(clearances: dict[str, np.ndarray], out: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    allv = np.concatenate(list(clearances.values())) * 1e3
    bins = np.linspace(np.floor(allv.min() / 5) * 5, np.ceil(allv.max() / 5) * 5, 40)
    fig, ax = plt.subplots(figsize=(7.0, 3.2), dpi=100)
    for label, v in clearances.items():
        inside = int(np.sum(v < 0))
        ax.hist(v * 1e3, bins=bins, alpha=0.6, label=f"{label}: {inside} of {v.size} episodes inside")
    ax.axvline(0.0, color="black", lw=1)
    ax.set_xlabel("minimum clearance over the episode (mm; < 0: inside the obstacle)")
    ax.set_ylabel("episodes")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folder", type=Path, help="an esocbf-gym campaign --out folder")
    p.add_argument("--set", default="envelope", help="the campaign set (default: envelope)")
    p.add_argument("--out", type=Path, default=Path("docs/img/campaign_clearance.png"), help="PNG to write")
    args = p.parse_args(argv)
    try:
        c = load_clearances(args.folder, args.set)
    except (FileNotFoundError, KeyError, ValueError) as exc:
        print(f"plot_clearance: {exc}", file=sys.stderr)
        return 2
    plot(c, args.out, f"campaign set {args.set!r}: minimum clearance per episode")
    for label, v in c.items():
        print(f"{label}: {v.size} episodes, {int(np.sum(v < 0))} inside, min {1e3 * v.min():.1f} mm, "
              f"median {1e3 * np.median(v):.1f} mm")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
