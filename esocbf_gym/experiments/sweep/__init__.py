"""Sweeps on Ray: a YAML spec of trials (train runs, campaign shards, reproductions, commands), each
a Ray task writing its own folder atomically, resumable, with the aggregates of `compare` and
`campaign` at the end; ``esocbf-gym sweep`` (docs/sweeps.md).

| module | what |
|---|---|
| `spec` | the strict spec (`load_sweep_spec`, `SweepSpec`, `Trial`, `SpecError`) |
| `trials` | one trial on a worker (`execute_trial`): temp folder, ``trial.json``, atomic rename |
| `runner` | the driver (`run_sweep`, `init_ray`): Ray tasks, retries, resume, interruption |
| `aggregate` | compare tables and plots, campaign figures, ``summary.md`` (`write_aggregates`) |
| `command` | the ``esocbf-gym sweep`` sub-command |

Importing this package imports neither Ray nor the simulators.
"""

from __future__ import annotations

from .command import add_arguments, run
from .spec import SpecError, SweepSpec, Trial, load_sweep_spec, sweep_spec_from_dict

__all__ = ["SpecError", "SweepSpec", "Trial", "load_sweep_spec", "sweep_spec_from_dict", "run_sweep",
           "add_arguments", "run"]


def __getattr__(name: str):
    if name == "run_sweep":
        from .runner import run_sweep

        return run_sweep
    raise AttributeError(f"module 'esocbf_gym.experiments.sweep' has no attribute {name!r}")
