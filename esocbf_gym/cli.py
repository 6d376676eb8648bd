"""`esocbf-gym`: the command line.

Sub-commands import what they need when they run, so `esocbf-gym --help` stays fast.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence


def _cmd_demo(args: argparse.Namespace) -> int:
    import gymnasium as gym

    import esocbf_gym  # noqa: F401  (registers the envs)
    from esocbf_gym import ESOCBFSafetyFilter, FilterConfig
    from esocbf_gym.agents import PIDController
    from esocbf_gym.evaluation import rollout

    cfg = FilterConfig.from_yaml(args.config) if args.config else FilterConfig()
    if args.margin:
        cfg = cfg.replace(margin=args.margin)
    env_kwargs = {"action_delay": args.delay} if args.delay else {}
    rows = []
    for label in ("unfiltered", "ESO-CBF filtered"):
        env = gym.make("esocbf_gym/PandaObstacle-v0", **env_kwargs)
        if label != "unfiltered":
            env = ESOCBFSafetyFilter(env, cfg)
        pid = PIDController.from_env(env)
        stats, _ = rollout(env, pid, seed=args.seed)
        env.close()
        rows.append((label, stats))
    print(f"PandaObstacle-v0 (paper section VI), PID nominal, seed {args.seed}, "
          f"delay {args.delay} s, margin {cfg.margin!r}")
    print(f"{'controller':<18} {'violations':>10} {'min dist [mm]':>14} {'RMSE [mm]':>10} "
          f"{'interventions':>13} {'fallback':>8} {'reflex':>8}")
    for label, s in rows:
        print(f"{label:<18} {s.violations:>10d} {1e3 * s.min_distance:>14.1f} {1e3 * s.tracking_rmse:>10.1f} "
              f"{s.interventions:>13d} {s.fallback_steps:>8d} {('yes' if s.reflex else 'no'):>8}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="esocbf-gym", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="the paper scenario with and without the filter; prints violations")
    p.add_argument("--config", help="FilterConfig YAML (default: the paper's section VI values)")
    p.add_argument("--margin", choices=["paper", "sound", "none"], help="override the margin mode")
    p.add_argument("--delay", type=float, default=0.0, help="action delay in s (PESO when > 0)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_cmd_demo)

    for name, module, helptext in (
        ("reproduce", "esocbf_gym.reproduce", "reproduce the paper's section VI figures and table"),
        ("train", "esocbf_gym.training", "train an SB3 agent with or without the filter"),
        ("compare", "esocbf_gym.training", "evaluate trained runs filtered and unfiltered"),
        ("bench", "esocbf_gym.bench", "benchmark the filter against mj_step"),
    ):
        p = sub.add_parser(name, help=helptext, add_help=True)
        p.set_defaults(module=module, name=name)
        try:
            import importlib

            importlib.import_module(module).add_arguments(name, p)
        except ImportError as exc:  # the module needs an optional extra
            p.set_defaults(import_error=str(exc))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "import_error", None):
        print(f"esocbf-gym {args.command}: {args.import_error}", file=sys.stderr)
        return 2
    if hasattr(args, "func"):
        return int(args.func(args) or 0)
    import importlib

    return int(importlib.import_module(args.module).run(args.name, args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
