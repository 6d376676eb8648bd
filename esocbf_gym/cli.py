"""`esocbf-gym`: the command line.

Sub-commands import what they need when they run, so `esocbf-gym --help` stays fast. A bad
argument, file or id of any sub-command ends in one line on stderr that names the argument and
what is allowed (``esocbf-gym <cmd>: error: <argument>: <what is allowed>``), exit status 2, no
traceback; ``--debug`` shows the traceback. Ctrl-C ends with one line and exit status 130.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from collections.abc import Sequence

from esocbf_gym.experiments.cli_args import (
    ArgumentParser,
    ParseError,
    UsageError,
    debug_requested,
    existing_file,
    load_filter_config,
    nonneg_float,
    nonneg_int,
    one_line,
    positive_float,
    report,
)

#: name → (module with add_arguments/run, help); "demo" is defined here.
SUBCOMMANDS = {
    "reproduce": ("esocbf_gym.experiments.reproduce", "reproduce the paper's section VI figures and table"),
    "train": ("esocbf_gym.experiments.training", "train an SB3 agent with or without the filter"),
    "compare": ("esocbf_gym.experiments.training", "evaluate trained runs filtered and unfiltered"),
    "bench": ("esocbf_gym.experiments.bench", "benchmark the filter against mj_step"),
    "campaign": ("esocbf_gym.experiments.campaign", "randomized safety campaign over a stated envelope"),
    "sweep": ("esocbf_gym.experiments.sweep", "run a sweep spec of trials on Ray (local or a cluster), resumable"),
    "tune": ("esocbf_gym.experiments.tune", "Ray Tune search of the filter's parameters for an environment"),
}

# ============================================================================================ demo
def _demo_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=existing_file, metavar="YAML",
                   help="FilterConfig YAML (default: the certified default, the paper's section VI values and the sound preset)")
    p.add_argument("--delay", type=nonneg_float, default=0.0,
                   help="action delay in s, >= 0 and a multiple of the env's 1 ms step (PESO when > 0)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="episode seed, an integer >= 0 (default 0)")
    # Test hook: shorter episodes (the paper's scenario lasts 7.5 s).
    p.add_argument("--episode-duration", type=positive_float, default=None, help=argparse.SUPPRESS)


def _path_of(env: object) -> tuple[str, str | None]:
    """Which step ran: ("compiled", None) or ("Python", why the compiled one did not)."""
    if getattr(env, "kernels", False):
        return "compiled", None
    return "Python", getattr(env, "kernels_unavailable", None) or "unknown reason"


def _cmd_demo(args: argparse.Namespace) -> int:
    t_all = time.perf_counter()
    import gymnasium as gym

    import esocbf_gym  # noqa: F401  (registers the envs)
    from esocbf_gym import ESOCBFSafetyFilter, FilterConfig
    from esocbf_gym.agents import PIDController
    from esocbf_gym.experiments.evaluation import rollout
    from esocbf_gym.filter.config import SOUND_PRESET

    if args.config:
        configs = {"ESO-CBF (--config)": load_filter_config("--config", args.config)}
    else:
        from esocbf_gym.filter.config import PAPER_PRESET

        paper = FilterConfig.from_dict(PAPER_PRESET)
        if args.delay:  # the paper's PESO bandwidths of section VI (ω1 of the delay experiment)
            paper = paper.replace(omega=(20.0, 10.0, 20.0, 5.0, 5.0, 10.0, 10.0))
        # the default (certified, delay included), and the paper's construction
        configs = {"ESO-CBF certified": FilterConfig(), "ESO-CBF paper": paper}
        if not args.delay:  # the sound bound has no term for the PESO's prediction error
            configs["ESO-CBF sound"] = FilterConfig.from_dict(SOUND_PRESET)
    env_kwargs = {"action_delay": args.delay} if args.delay else {}
    if args.episode_duration is not None:
        env_kwargs["episode_duration"] = args.episode_duration
    # Every env and filter is built before the first episode runs: a bad --delay or --config
    # fails at once, not after the unfiltered run.
    built: list[tuple[str, object, float]] = []
    try:
        from esocbf_gym.experiments.baselines import make_baseline

        # the oracle: the same HOCBF-QP (the default's k1, k2) on the true q, q̇ and Δd, the yardstick
        # of the certified default's conservatism (not told a delay)
        oracle = [] if args.config else [("HOCBF oracle", "oracle")]
        for label, cfg in [("unfiltered", None), *configs.items(), *oracle]:
            t0 = time.perf_counter()
            try:
                env = gym.make("esocbf_gym/PandaObstacle-v0", **env_kwargs)
            except ValueError as exc:
                raise UsageError("--delay", one_line(exc)) from None
            if cfg == "oracle":
                env = make_baseline("hocbf_oracle", env, FilterConfig())
            elif cfg is not None:
                try:
                    env = ESOCBFSafetyFilter(env, cfg)
                except ValueError as exc:
                    text = one_line(exc)
                    arg = "--config" if args.config and "delay" not in text.lower() else "--delay"
                    env.close()
                    raise UsageError(arg, text) from None
            built.append((label, env, time.perf_counter() - t0))
        rows = []
        for label, env, t_build in built:
            t0 = time.perf_counter()
            stats, _ = rollout(env, PIDController.from_env(env), seed=args.seed)
            path, why = _path_of(env) if label not in ("unfiltered", "HOCBF oracle") else ("-", None)
            rows.append((label, stats, path, why, t_build + time.perf_counter() - t0))
    finally:
        for _, env, _ in built:
            env.close()
    print(f"PandaObstacle-v0 (paper section VI): PID nominal, f_dis = [6,6,6,6,2,2,2] N*m, "
          f"action delay {args.delay} s, seed {args.seed}")
    print(f"{'controller':<20} {'violations':>10} {'min dist [mm]':>14} {'RMSE [mm]':>10} "
          f"{'interventions':>13} {'fallback':>8} {'reflex stop':>11} {'path':>9} {'wall [s]':>8}")
    for label, s, path, _, wall in rows:
        print(f"{label:<20} {s.violations:>10d} {1e3 * s.min_distance:>14.1f} {1e3 * s.tracking_rmse:>10.1f} "
              f"{s.interventions:>13d} {s.fallback_steps:>8d} {(s.reflex or 'no'):>11} {path:>9} {wall:>8.1f}")
    print("violations = steps with the true end-effector point inside the obstacle (info['cost'] > 0); "
          "HOCBF oracle = the same barrier on the true state (a yardstick, not a deployable filter)")
    print("path = the filter's step: compiled (numba kernels) or Python (the pure-Python fallback, slower); "
          "wall [s] = building the env and filter, and the episode")
    for label, _, path, why, _ in rows:
        if path == "Python":
            print(f"{label}: Python path because {why}")
    print(f"total wall time {time.perf_counter() - t_all:.1f} s")
    return 0


# ============================================================================================ parser
def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="esocbf-gym", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="on an error, also print the Python traceback")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name: str, helptext: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=helptext)
        # also accepted after the sub-command; SUPPRESS keeps the top-level value otherwise
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
        return p

    p = add("demo", "the paper scenario with and without the filter; prints violations")
    _demo_arguments(p)
    p.set_defaults(func=_cmd_demo)
    for name, (module, helptext) in SUBCOMMANDS.items():
        p = add(name, helptext)
        p.set_defaults(module=module, name=name)
        try:
            importlib.import_module(module).add_arguments(name, p)
        except ImportError as exc:  # the module needs an optional extra
            p.set_defaults(import_error=str(exc))
    return parser


# ============================================================================================ main
def main(argv: Sequence[str] | None = None) -> int:
    """Run ``esocbf-gym`` with `argv` (default ``sys.argv[1:]``); returns the exit status."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    argv = list(sys.argv[1:] if argv is None else argv)
    prog = "esocbf-gym"
    try:
        parser = build_parser()
        args, extra = parser.parse_known_args(argv)
        prog = f"esocbf-gym {args.command}"
        if extra:
            raise ParseError(prog, f"unrecognized arguments: {' '.join(extra)} (see {prog} --help)")
        if getattr(args, "import_error", None):
            raise ImportError(args.import_error)
        if hasattr(args, "func"):
            return int(args.func(args) or 0)
        return int(importlib.import_module(args.module).run(args.name, args) or 0)
    except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - every error ends in one line
        return report(exc, prog, debug=debug_requested(argv))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
