"""``esocbf-gym sweep SPEC.yaml --out DIR [--num-cpus N] [--address A] [--resume]``."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from esocbf_gym.experiments.cli_args import UsageError, existing_file, output_dir, positive_int

__all__ = ["add_arguments", "run"]


def add_arguments(name: str, parser: argparse.ArgumentParser) -> None:
    """Options of ``esocbf-gym sweep`` (called by esocbf_gym.cli; imports nothing heavy)."""
    parser.description = ("Run a sweep spec (train runs, campaign shards, reproductions) as Ray tasks; "
                          "each trial writes its own folder; aggregates at the end. See docs/sweeps.md.")
    parser.add_argument("spec", type=existing_file, metavar="SPEC.yaml",
                        help="sweep spec (e.g. configs/sweeps/smoke.yaml)")
    parser.add_argument("--out", type=output_dir, required=True, metavar="DIR", help="results folder")
    parser.add_argument("--num-cpus", type=positive_int, default=None,
                        help="CPUs of the local Ray (default: all); not with --address")
    parser.add_argument("--address", default=None, metavar="auto|HOST:PORT",
                        help="connect to a running Ray cluster (`ray start --head`) instead of a local Ray")
    parser.add_argument("--resume", action="store_true", help="continue the sweep in --out: complete trials are skipped")
    parser.add_argument("--no-aggregate", action="store_true", help="skip the aggregate tables and plots")
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def run(name: str, args: argparse.Namespace) -> int:
    """Exit status: 0 all trials complete, 1 some failed (reported; the others and the aggregates
    are written), 2 a bad spec or option (a `UsageError`: one line on stderr, by esocbf_gym.cli),
    130 interrupted (finished trials kept)."""
    from .runner import run_sweep
    from .spec import SpecError, load_sweep_spec

    from .runner import sigterm_as_interrupt

    previous = sigterm_as_interrupt()
    try:
        spec = load_sweep_spec(args.spec)
        result = run_sweep(spec, args.out, num_cpus=args.num_cpus, address=args.address, resume=args.resume,
                           progress=not args.quiet, aggregate=not args.no_aggregate)
    except SpecError as exc:  # reported by esocbf_gym.cli in one line, exit status 2
        raise UsageError(exc.argument, exc.message) from None
    except KeyboardInterrupt:
        print(f"esocbf-gym {name}: interrupted; finished trials are kept in {args.out}, continue with --resume",
              file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    print(f"{len(result.complete)} of {len(spec.trials)} trials complete ({len(result.ran)} run now, "
          f"{len(result.skipped)} before), {len(result.failed)} failed; {result.wall_time_s:.1f} s; "
          f"summary in {Path(args.out) / 'summary.md'}")
    for tid, msg in sorted(result.failed.items()):
        print(f"  FAILED {tid}: {msg[:300]}")
    return 1 if result.failed else 0
