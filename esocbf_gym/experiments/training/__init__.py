"""`esocbf-gym train` and `esocbf-gym compare`: Stable-Baselines3 agents with and without the filter.

Environment stack (agent → simulator; see `esocbf_gym.experiments.rl_wrappers`)::

    Monitor → SafetyEpisodeStats → AppliedAction → RescaleAction(−1, 1) → ActionRepeat(repeat)
            → [JointTargetPD | EndEffectorTargetOSC] → [InterventionPenalty] → [ESOCBFSafetyFilter]
            → env (1 kHz, torques in N·m)

(`--interface joint|ee|torque` picks the action layer; docs/learning.md.)

The policy acts at 1/(repeat·dt) (50 Hz for repeat 20 at dt = 1 ms); the PD (when used) and the
filter run on every 1 ms substep, so the filter always sees torques. For PandaReach the PD layer is
on by default (`--joint-pd auto`): learning raw 1 kHz torques for a 7-joint arm against gravity does
not fit in a small budget, joint-target offsets from the start posture do.

Run directory written by `train` (everything is resumable with ``--resume``)::

    OUT/config.yaml          resolved config: CLI args, env kwargs, FilterConfig.to_dict(), algo kwargs
    OUT/episodes.csv         one row per training episode (return, cost, success, interventions, …)
    OUT/tb/                  TensorBoard logs (SB3 `tensorboard_log`)
    OUT/checkpoints/         ckpt_<steps>.zip (+ replay buffer for SAC, VecNormalize stats) and
                             ckpt_<steps>.json, written last, marking the checkpoint complete
    OUT/model.zip            final model (+ OUT/vecnormalize.pkl when normalising)
    OUT/summary.json         timesteps, wall time, episodes, steps/s

Torch and SB3 are imported inside functions: `add_arguments` must stay importable without the
[rl] extra so that `esocbf-gym --help` is fast.

Modules
-------
| module | contents |
|---|---|
| `config` | defaults per algorithm, `resolve_train_config` (command line → run config), versions |
| `envs` | `make_env` (the stack above), the vectorised and normalised envs |
| `callbacks` | SB3 callbacks (episode CSV, checkpoint-and-stop, progress) and the signal handler |
| `checkpoints` | atomic checkpoints with a completion marker, the episode log cut back on resume |
| `trainer` | `train`: one run, new or resumed |
| `evaluate` | `compare`: every run deployed unfiltered and filtered, the table with intervals |
| `plots` | learning curves |
| `throughput` | `measure_throughput`: steps/s with and without the filter, at n_envs 1 and N |
| `lagrangian` | PPO-Lagrangian (`VecCostPenalty`, `lagrange_update`, its callback) and SAC storing the applied action |
| `command` | `add_arguments` and `run` of ``esocbf-gym train`` and ``esocbf-gym compare`` |
"""


from __future__ import annotations

from esocbf_gym.agents.protocol import PolicyPredictor
from esocbf_gym.experiments.training.command import add_arguments, run
from esocbf_gym.experiments.training.config import (
    ALGO_DEFAULTS,
    ALGOS,
    CSV_FIELDS,
    FILTERS,
    resolve_train_config,
)
from esocbf_gym.experiments.training.envs import make_env
from esocbf_gym.experiments.training.evaluate import (
    METRICS,
    NormalizedPolicy,
    compare,
    evaluate_policy_episodes,
    load_run_policy,
)
from esocbf_gym.experiments.training.plots import plot_learning_curves
from esocbf_gym.experiments.training.throughput import measure_throughput
from esocbf_gym.experiments.training.trainer import train

__all__ = [
    "PolicyPredictor",
    "add_arguments",
    "run",
    "make_env",
    "resolve_train_config",
    "train",
    "compare",
    "evaluate_policy_episodes",
    "load_run_policy",
    "NormalizedPolicy",
    "plot_learning_curves",
    "measure_throughput",
    "ALGO_DEFAULTS",
    "ALGOS",
    "CSV_FIELDS",
    "FILTERS",
    "METRICS",
]
