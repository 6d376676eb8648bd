"""Experiments (layer 4): what runs the filter and measures it.

| module | contents |
|---|---|
| `reproduce/` | the paper's section VI reproduction (`esocbf-gym reproduce`): `config` (strict YAML), `cases`, `runs`, `analysis`, `results`, `summary`, `figures`, `command` |
| `training/` | SB3 training and evaluation under the filter (`esocbf-gym train`, `compare`): `config`, `envs`, `callbacks`, `checkpoints`, `trainer`, `evaluate`, `plots`, `throughput`, `command` |
| `bench` | the per-step cost against `mj_step` (`esocbf-gym bench`) |
| `baselines` | the comparison filters (oracle CBF, finite-difference HOCBF, ...) |
| `evaluation` | `rollout` and its episode statistics |
| `cli_args` | what the sub-commands share on the command line: range-checked argument types, `UsageError`, one-line error reports, `OutputGuard` |
| `strict` | what the strict YAML spec loaders share (campaign, sweep): `SpecError` and the key, name and number checks |
| `campaign` | randomized episodes from a stated envelope, every filter against every nominal (`esocbf-gym campaign`) |
| `sweep/` | sweeps on Ray (`esocbf-gym sweep`): `spec` (strict YAML of trial groups), `trials` (one trial, atomically in its folder), `runner` (Ray tasks, retries, resume), `aggregate` (compare tables, campaign figures), `command` |
| `tune` | Ray Tune search of the filter's parameters for an environment (`esocbf-gym tune`) |
| `rl_wrappers` | wrappers for learning: action repeat, joint-target PD, safety episode statistics |

May import every layer below; nothing below imports it.
"""
