"""``esocbf-gym train --throughput``: steps per second with and without the filter, side by side."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from esocbf_gym.experiments.cli_args import OutputGuard
from esocbf_gym.experiments.training.config import FILTERS, _algo_class, resolve_train_config
from esocbf_gym.experiments.training.envs import _make_vec_env, _wrap_normalize, check_env_stack
from esocbf_gym.io import atomic_write_json, atomic_write_text


def _env_rate(cfg: dict[str, Any], filt: str, n_agent_steps: int, rng: np.random.Generator) -> tuple[float, float]:
    """(agent steps/s, simulator steps/s) of the run's vectorised env under uniform random actions."""
    venv = _make_vec_env(cfg, filt)
    try:
        venv.seed(int(cfg["seed"]))
        venv.reset()
        n_envs = venv.num_envs
        shape = (n_envs, *venv.action_space.shape)
        sim = 0
        steps = max(1, n_agent_steps // n_envs)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, _, infos = venv.step(rng.uniform(-1, 1, shape))
            sim += sum(int(i.get("substeps", 1)) for i in infos)
        dt = time.perf_counter() - t0
    finally:
        venv.close()
    return steps * n_envs / dt, sim / dt


def measure_throughput(args: argparse.Namespace) -> dict[str, Any]:
    """Agent and simulator steps per second with and without the filter, side by side.

    For n_envs = 1 and, if --n-envs N > 1, for N (with the run's --vec-env), two measurements per
    condition on the stack of `train`: (1) the vectorised env only, uniform random actions in
    [−1, 1]; (2) `learn` of the configured algorithm for the same number of agent steps (env +
    SB3 overhead). The filtered and unfiltered conditions alternate within one invocation, so
    the ratio is measured side by side. Written to OUT/throughput.json and OUT/throughput.md.
    """
    import torch

    from esocbf_gym.experiments.training.trainer import _check_device

    cfg = resolve_train_config(args)
    _check_device(cfg["device"])
    check_env_stack(cfg, "eso-cbf").close()  # both conditions run: the filtered stack must build
    torch.set_num_threads(max(1, int(cfg["torch_threads"])))
    n = int(args.timesteps or 2000)
    out_dir = Path(args.out)  # written at the end only
    results: dict[str, Any] = {"env": cfg["env"], "algo": cfg["algo"], "repeat": cfg["repeat"],
                               "interface": cfg["interface"], "joint_pd": cfg["joint_pd"], "agent_steps": n,
                               "vec_env": cfg["vec_env"], "by_n_envs": {}}
    rng = np.random.default_rng(cfg["seed"])
    for n_envs in sorted({1, int(cfg["n_envs"])}):
        c = dict(cfg, n_envs=n_envs)
        cond: dict[str, Any] = {}
        for filt in FILTERS:
            env_agent, env_sim = _env_rate(c, filt, n, rng)
            venv = _wrap_normalize(_make_vec_env(c, filt), c["normalize"], 0.99)
            kwargs = dict(c["algo_kwargs"])
            model = _algo_class(c["algo"])("MlpPolicy", venv, seed=c["seed"], device=c["device"], verbose=0,
                                           **kwargs)
            t0 = time.perf_counter()
            model.learn(total_timesteps=n)
            dt_learn = time.perf_counter() - t0
            venv.close()
            cond[filt] = {
                "env_agent_steps_per_s": env_agent, "env_sim_steps_per_s": env_sim,
                "learn_agent_steps_per_s": model.num_timesteps / dt_learn,
                "learn_sim_steps_per_s": model.num_timesteps * c["repeat"] / dt_learn,
            }
        cond["ratio_learn"] = cond["eso-cbf"]["learn_agent_steps_per_s"] / cond["none"]["learn_agent_steps_per_s"]
        cond["ratio_env"] = cond["eso-cbf"]["env_agent_steps_per_s"] / cond["none"]["env_agent_steps_per_s"]
        results["by_n_envs"][str(n_envs)] = cond
    if "1" in results["by_n_envs"]:  # the single-env record under its old key
        results["conditions"] = {f: results["by_n_envs"]["1"][f] for f in FILTERS}
    lines = [
        f"Throughput on {cfg['env']} (repeat {cfg['repeat']}, interface {cfg['interface']}, {cfg['algo'].upper()}, "
        f"{n} agent steps per measurement, {cfg['torch_threads']} torch thread(s), vec env {cfg['vec_env']})",
        "",
        "| n_envs | filter | env only: agent steps/s | env only: 1 ms sim steps/s | learn: agent steps/s | "
        "learn: sim steps/s |",
        "|---|---|---|---|---|---|",
    ]
    for key, cond in results["by_n_envs"].items():
        for filt in FILTERS:
            r = cond[filt]
            lines.append(f"| {key} | {filt} | {r['env_agent_steps_per_s']:.0f} | {r['env_sim_steps_per_s']:.0f} | "
                         f"{r['learn_agent_steps_per_s']:.0f} | {r['learn_sim_steps_per_s']:.0f} |")
    lines.append("")
    for key, cond in results["by_n_envs"].items():
        lines.append(f"n_envs = {key}: filtered / unfiltered training throughput {cond['ratio_learn']:.2f} "
                     f"(env only {cond['ratio_env']:.2f})")
    text = "\n".join(lines) + "\n"
    print(text)
    with OutputGuard(out_dir):
        atomic_write_json(out_dir / "throughput.json", results)
        atomic_write_text(out_dir / "throughput.md", text)
    return results
