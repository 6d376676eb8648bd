"""``esocbf-gym train`` and ``esocbf-gym compare``: their arguments and entry point. Imports
nothing heavy, so that ``esocbf-gym --help`` stays fast."""

from __future__ import annotations

import argparse

from esocbf_gym.experiments.cli_args import (existing_dir, existing_file, key_value, nonneg_float, nonneg_int,
                                             output_dir, positive_float, positive_int)
from esocbf_gym.experiments.training.config import ALGOS, FILTERS


def add_arguments(name: str, parser: argparse.ArgumentParser) -> None:
    """Add the options of sub-command `name` ("train" or "compare"); numbers and paths are checked
    at parse time. Imports nothing heavy."""
    if name == "train":
        parser.description = ("Train a Stable-Baselines3 agent on an esocbf_gym env, with or without the "
                              "ESO-CBF filter. Stack: RescaleAction -> ActionRepeat -> JointTargetPD -> "
                              "ESOCBFSafetyFilter -> env (the PD and the filter run at the env's 1 kHz).")
        parser.add_argument("--algo", choices=ALGOS, default=None, help="RL algorithm (default ppo)")
        parser.add_argument("--filter", choices=FILTERS, default=None,
                            help="train inside the ESO-CBF filter or not (default eso-cbf)")
        parser.add_argument("--env", default=None,
                            help="Gymnasium id (default esocbf_gym/PandaReach-v0; 'PandaReach-v0' also works)")
        parser.add_argument("--env-kwarg", action="append", type=key_value, default=None, metavar="KEY=VALUE",
                            help="keyword argument of gym.make (VALUE parsed as YAML); repeatable")
        parser.add_argument("--timesteps", type=positive_int, default=None,
                            help="total agent steps, an integer >= 1 (one agent step = --repeat env steps); "
                                 "default 100000")
        parser.add_argument("--seed", type=nonneg_int, default=None,
                            help="seed of the agent and the envs, an integer >= 0 (default 0)")
        parser.add_argument("--out", type=output_dir, required=True, metavar="DIR", help="run directory")
        parser.add_argument("--filter-config", type=existing_file, default=None, metavar="YAML",
                            help="FilterConfig YAML (default: FilterConfig())")
        parser.add_argument("--repeat", type=positive_int, default=None,
                            help="env steps per agent step, an integer >= 1 (default 20: 50 Hz policy at dt = 1 ms)")
        parser.add_argument("--joint-pd", choices=("auto", "on", "off"), default=None,
                            help="policy outputs joint-target offsets tracked by a 1 kHz PD (auto: on for PandaReach)")
        parser.add_argument("--pd-offset-range", type=positive_float, default=None,
                            help="half-width of the joint-target offset box, rad, > 0 (default 0.5)")
        parser.add_argument("--interface", choices=("joint", "ee", "torque"), default=None,
                            help="action interface: joint-target offsets tracked by a 1 kHz PD (joint), "
                                 "end-effector target offsets tracked by an operational-space controller (ee), "
                                 "or torques (default: from --joint-pd)")
        parser.add_argument("--intervention-penalty", type=nonneg_float, default=None, metavar="W",
                            help="subtract W*||(u_safe-u_nom)/tau_max|| per 1 ms step from the reward while "
                                 "training with the filter, a number >= 0 (default 0)")
        parser.add_argument("--cost-limit", type=nonneg_float, default=None, metavar="D",
                            help="ppo-lag: episode cost limit d (1 ms steps in an obstacle), >= 0 (default 0)")
        parser.add_argument("--lagrange-lr", type=nonneg_float, default=None,
                            help="ppo-lag: step size of the multiplier per rollout, >= 0 (default 0.01)")
        parser.add_argument("--lagrange-init", type=nonneg_float, default=None,
                            help="ppo-lag: initial multiplier, >= 0 (default 0)")
        parser.add_argument("--store-applied", action="store_const", const=True, default=None,
                            help="sac: store the applied action (the safe torque mapped back into the action "
                                 "space) in the replay buffer instead of the proposed one")
        parser.add_argument("--n-envs", type=positive_int, default=None,
                            help="parallel sub-envs, an integer >= 1 (default 1)")
        parser.add_argument("--vec-env", choices=("dummy", "subproc"), default=None,
                            help="DummyVecEnv (default) or SubprocVecEnv")
        parser.add_argument("--normalize", choices=("none", "obs", "obs+reward"), default=None,
                            help="VecNormalize (default: obs+reward for PPO, obs for SAC)")
        parser.add_argument("--algo-kwarg", action="append", type=key_value, default=None, metavar="KEY=VALUE",
                            help="override an SB3 constructor argument (VALUE parsed as YAML); repeatable")
        parser.add_argument("--checkpoint-every", type=positive_int, default=None,
                            help="agent steps between checkpoints, an integer >= 1 (default timesteps/10, "
                                 "at least 1000)")
        parser.add_argument("--resume", action="store_true",
                            help="continue the run in --out from its latest complete checkpoint")
        parser.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")
        parser.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda:0 (default cpu)")
        parser.add_argument("--torch-threads", type=positive_int, default=1,
                            help="torch intra-op threads, an integer >= 1 (default 1: the filter and env "
                                 "need the other core)")
        parser.add_argument("--throughput", action="store_true",
                            help="measure env steps/s with and without the filter side by side (random "
                                 "actions, then a short learn) instead of training; writes OUT/throughput.*")
        # Test hook: behave as if SIGTERM arrived at this many agent steps.
        parser.add_argument("--stop-at-timesteps", type=positive_int, default=None, help=argparse.SUPPRESS)
    elif name == "compare":
        parser.description = ("Evaluate trained runs for K fixed-seed episodes both unfiltered and filtered, "
                              "plus the PID baseline; print a table (95 % intervals over seeds), write it as "
                              "markdown + CSV and plot learning curves.")
        parser.add_argument("run_dirs", nargs="+", type=existing_dir, metavar="RUN_DIR",
                            help="run directories written by `esocbf-gym train`")
        parser.add_argument("--episodes", type=positive_int, default=10,
                            help="evaluation episodes per run and deployment, an integer >= 1 (default 10)")
        parser.add_argument("--eval-seed", type=nonneg_int, default=10_000,
                            help="seed of the first evaluation episode, an integer >= 0 (default 10000)")
        parser.add_argument("--out", type=output_dir, default=None, metavar="DIR",
                            help="output folder (default: <parent of first run>/compare)")
        parser.add_argument("--no-pid", action="store_true", help="skip the PID baseline rows")
        parser.add_argument("--pid-episodes", type=positive_int, default=None,
                            help="episodes of the PID baseline per deployment, an integer >= 1 (default --episodes)")
        parser.add_argument("--pid-env", default="esocbf_gym/PandaObstacle-v0",
                            help="env of the PID baseline (default PandaObstacle-v0, the env it is built for)")
        parser.add_argument("--checkpoint", choices=("final", "latest"), default="final",
                            help="evaluate model.zip (final; falls back to latest) or the latest checkpoint")
        parser.add_argument("--filter-config", type=existing_file, default=None, metavar="YAML",
                            help="deploy every run with this FilterConfig (default: each run's own filter_config)")
        parser.add_argument("--no-plots", action="store_true", help="skip the learning-curve plots")
        parser.add_argument("--max-steps", type=positive_int, default=None,
                            help="cap on agent steps per evaluation episode, an integer >= 1")
    else:  # pragma: no cover - the CLI only asks for the two names
        raise ValueError(f"unknown sub-command {name!r}")


def run(name: str, args: argparse.Namespace) -> int:
    """Entry point called by `esocbf_gym.cli` after parsing; errors reach `esocbf_gym.cli.main`,
    which reports them in one line."""
    if name == "train":
        if args.throughput:
            from esocbf_gym.experiments.training.throughput import measure_throughput

            measure_throughput(args)
            return 0
        from esocbf_gym.experiments.training.trainer import train

        return train(args)
    if name == "compare":
        from esocbf_gym.experiments.training.evaluate import compare

        compare(args)
        return 0
    raise ValueError(f"unknown sub-command {name!r}")
