"""Compare two runs of `esocbf-gym campaign` episode by episode (same spec and seed, so episode i
is the same scenario in both): the per-episode RMSE ratio B / A, and B's RMSE over the episodes
where A did or did not stop on a reflex; and B's steps per fallback status.

    python scripts/campaign_compare.py A.jsonl B.jsonl [--label-a NAME] [--label-b NAME]

A and B are episode-record files (``DIR/episodes/<set>/<filter>__<nominal>.jsonl``). Prints one
line per figure; medians in mm. Only completed episodes (outcome "ok") present in both count.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections import Counter
from pathlib import Path

FALLBACKS = ("relaxed_limits", "relaxed_barrier", "relaxed", "fallback_brake", "invalid_input")


def load(path: Path) -> dict[int, dict]:
    """{episode: record} of the completed episodes in one record file."""
    out = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            r = json.loads(line)
            if r.get("outcome") == "ok":
                out[int(r["episode"])] = r
    return out


def _mm(xs: list[float]) -> str:
    return f"{1e3 * statistics.median(xs):.1f} mm" if xs else "-"


def compare(a: dict[int, dict], b: dict[int, dict], la: str, lb: str) -> list[str]:
    common = sorted(set(a) & set(b))
    if not common:
        raise ValueError("the two files have no completed episode in common")
    lines = [f"episodes in both: {len(common)}"]

    def ratio(eps: list[int]) -> str:
        rs = [b[e]["tracking_rmse_m"] / a[e]["tracking_rmse_m"] for e in eps if a[e]["tracking_rmse_m"] > 0]
        return f"{statistics.median(rs):.1f} x over {len(rs)}" if rs else "-"

    lines.append(f"median per-episode RMSE ratio {lb} / {la}: {ratio(common)}")
    for name, lo, hi in (("no delay", 0.0, 0.0), ("12-15 ms", 0.012, 0.015)):
        eps = [e for e in common if lo - 1e-9 <= b[e]["scenario"]["action_delay"] <= hi + 1e-9]
        lines.append(f"  {name}: {ratio(eps)}")
    stopped = [e for e in common if a[e]["reflex_stop"]]
    clean = [e for e in common if not a[e]["reflex_stop"]]
    lines.append(f"episodes {la} ended on a reflex: {len(stopped)}; in {lb}: reflex {sum(b[e]['reflex_stop'] for e in stopped)}, "
                 f"violating {sum(b[e]['violating'] for e in stopped)}, median RMSE {_mm([b[e]['tracking_rmse_m'] for e in stopped])}")
    lines.append(f"episodes {la} completed without a reflex stop: {len(clean)}; median RMSE {la} "
                 f"{_mm([a[e]['tracking_rmse_m'] for e in clean])}, {lb} {_mm([b[e]['tracking_rmse_m'] for e in clean])}")
    counts: Counter[str] = Counter()
    for e in common:
        counts.update(b[e]["qp_status_counts"])
    total = sum(counts.values())
    fb = {k: counts.get(k, 0) for k in FALLBACKS if counts.get(k, 0)}
    lines.append(f"{lb} steps: {total}, fallback steps {sum(fb.values())} ({100 * sum(fb.values()) / total:.2f} %): {fb}")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path, help="episode records of run A (the reference)")
    ap.add_argument("b", type=Path, help="episode records of run B")
    ap.add_argument("--label-a", default="A")
    ap.add_argument("--label-b", default="B")
    args = ap.parse_args(argv)
    for p in (args.a, args.b):
        if not p.is_file():
            print(f"campaign_compare: no file {p}", file=sys.stderr)
            return 2
    try:
        lines = compare(load(args.a), load(args.b), args.label_a, args.label_b)
    except ValueError as exc:
        print(f"campaign_compare: {exc}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
