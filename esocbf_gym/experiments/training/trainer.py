"""`train`: one run of ``esocbf-gym train`` (new or resumed), written to its run directory."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from esocbf_gym.experiments.cli_args import OutputGuard, UsageError, one_line

from esocbf_gym.experiments.training.callbacks import _callbacks_module, _StopOnSignal
from esocbf_gym.experiments.training.checkpoints import (_atomic_save, _checkpoint_markers, _save_checkpoint,
                                                         _truncate_csv)
from esocbf_gym.experiments.training.config import _algo_class, _versions, resolve_train_config
from esocbf_gym.experiments.training.envs import _make_vec_env, _wrap_normalize, check_env_stack
from esocbf_gym.io import atomic_write_json, atomic_write_text


def _save_vecnormalize(vn: Any, path: Path) -> None:
    """VecNormalize's statistics only (its `venv` is detached while pickling, as SB3's own save
    does), atomically."""
    _atomic_save(vn.save, path)


def _check_device(device: str) -> None:
    import torch

    try:
        torch.device(device)
    except (RuntimeError, TypeError, ValueError) as exc:
        raise UsageError("--device", f"{one_line(exc)} (e.g. cpu or cuda:0)") from None


def _build_model(cfg: dict[str, Any], args: argparse.Namespace, run_dir: Path, meta: dict[str, Any] | None,
                 done_steps: int, first_env: Any = None) -> tuple[Any, Any]:
    """The vectorised envs and the model (new, or loaded from the checkpoint `meta`); nothing is
    written. The algorithm's constructor rejecting the settings is a UsageError naming --algo-kwarg."""
    algo_cls = _algo_class(cfg["algo"])
    venv = _make_vec_env(cfg, cfg["filter"], first=first_env)
    if cfg["algo"] == "ppo-lag":
        from esocbf_gym.experiments.training.lagrangian import VecCostPenalty

        lam = float(cfg["lagrange_init"])
        state = run_dir / "lagrange.json"
        if meta is not None and state.is_file():
            lam = float(json.loads(state.read_text(encoding="utf-8"))["multiplier"])
        venv = VecCostPenalty(venv, lam)
    ck = run_dir / "checkpoints"
    try:
        if meta is not None:
            from stable_baselines3.common.vec_env import VecNormalize

            if meta.get("vecnormalize"):
                venv = VecNormalize.load(str(ck / meta["vecnormalize"]), venv)
                venv.training = True
            model = algo_cls.load(str(ck / meta["model"]), env=venv, device=cfg["device"],
                                  tensorboard_log=str(run_dir / "tb"))
            if meta.get("replay_buffer"):
                model.load_replay_buffer(str(ck / meta["replay_buffer"]))
            # New episodes after a resume must not replay the first ones of the run.
            model.set_random_seed(int(cfg["seed"]) + done_steps)
        else:
            gamma = float(cfg["algo_kwargs"].get("gamma", 0.99))
            venv = _wrap_normalize(venv, cfg["normalize"], gamma)
            try:
                model = algo_cls("MlpPolicy", venv, seed=int(cfg["seed"]), device=cfg["device"], verbose=0,
                                 tensorboard_log=str(run_dir / "tb"), **cfg["algo_kwargs"])
            except (TypeError, ValueError, AssertionError) as exc:
                if not getattr(args, "algo_kwarg", None):
                    raise
                raise UsageError("--algo-kwarg", f"{cfg['algo'].upper()} rejects the settings "
                                 f"{dict(args.algo_kwarg)}: {one_line(exc)}") from None
            if cfg.get("store_applied"):
                model.store_applied = True  # an instance attribute: saved with the model
    except BaseException:
        venv.close()
        raise
    return venv, model


def train(args: argparse.Namespace) -> int:
    """Train (or resume) one run; see the package docstring for the run directory.

    Everything is checked before the run directory is written: the options, the env stack (one
    env is built), the device and the algorithm's settings (the model is built). If the run then
    fails before its first checkpoint, what this invocation created is removed.
    """
    import yaml

    run_dir = Path(args.out)
    cfg_path = run_dir / "config.yaml"
    previous = None
    meta = None
    if args.resume:
        if not cfg_path.is_file():
            raise UsageError("--resume", f"no run to continue in {str(run_dir)!r} ({cfg_path.name} not found); "
                             "start it without --resume")
        try:
            previous = yaml.safe_load(cfg_path.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as exc:
            raise UsageError("--resume", f"{cfg_path} cannot be read: {one_line(exc)}") from None
        if not isinstance(previous, dict) or "algo" not in previous:
            raise UsageError("--resume", f"{cfg_path} is not the config of an esocbf-gym train run")
        markers = _checkpoint_markers(run_dir)
        meta = markers[-1] if markers else None
    elif cfg_path.exists() and (run_dir / "checkpoints").exists():
        raise UsageError("--out", f"{str(run_dir)!r} already holds a run; use --resume to continue it or a new --out")
    cfg = resolve_train_config(args, previous)
    target = int(cfg["timesteps"])
    done_steps = int(meta["num_timesteps"]) if meta else 0
    if done_steps >= target and (run_dir / "model.zip").exists():
        print(f"{run_dir}: already at {done_steps} >= {target} timesteps; nothing to do")
        return 0
    first_env = check_env_stack(cfg)
    try:
        _check_device(cfg["device"])
    except UsageError:
        first_env.close()
        raise
    import torch  # after the checks: a bad option is reported without loading torch

    cfg["versions"] = _versions()
    cfg = json.loads(json.dumps(cfg))  # plain lists/dicts/str only, so safe_load reads it back
    torch.set_num_threads(max(1, int(cfg["torch_threads"])))
    venv, model = _build_model(cfg, args, run_dir, meta, done_steps, first_env)

    with OutputGuard(run_dir) as guard:
        try:
            return _learn(args, cfg, run_dir, cfg_path, meta, done_steps, target, venv, model, guard)
        finally:
            venv.close()


def _learn(args: argparse.Namespace, cfg: dict[str, Any], run_dir: Path, cfg_path: Path,
           meta: dict[str, Any] | None, done_steps: int, target: int, venv: Any, model: Any,
           guard: OutputGuard) -> int:
    import yaml

    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(cfg_path, yaml.safe_dump(cfg, sort_keys=False))
    csv_path = run_dir / "episodes.csv"
    if meta is None and not args.resume:
        csv_path.unlink(missing_ok=True)
    kept_rows = _truncate_csv(csv_path, done_steps) if meta else 0
    if args.resume and meta is None:  # resumed before any checkpoint: start over, keep nothing
        csv_path.unlink(missing_ok=True)
    if meta is not None:
        wall0, ep0 = float(meta["wall_time_s"]), int(meta["episodes"])
        print(f"resuming {run_dir} from checkpoint at {done_steps} timesteps ({kept_rows} episodes logged)")
    else:
        wall0, ep0 = 0.0, 0

    from esocbf_gym.experiments.training.lagrangian import find_cost_penalty, lagrange_callback

    penalty = find_cost_penalty(venv)
    CSVcb, Ckptcb, Tqdmcb = _callbacks_module()
    csv_cb = CSVcb(csv_path, wall0, ep0, multiplier=(lambda: penalty.multiplier) if penalty is not None else None)

    def save(m: Any, wall: float, episodes: int) -> dict[str, Any]:
        if penalty is not None:  # before the checkpoint marker: a complete checkpoint has its λ
            atomic_write_json(run_dir / "lagrange.json", {"multiplier": penalty.multiplier,
                                                          "num_timesteps": int(m.num_timesteps)})
        out = _save_checkpoint(run_dir, m, wall, episodes)
        guard.keep()  # a complete checkpoint can be resumed: never removed on a later failure
        return out

    ckpt_cb = Ckptcb(run_dir, cfg["checkpoint_every"], csv_cb, save, stop_at=args.stop_at_timesteps)
    callbacks = [csv_cb, ckpt_cb]
    if penalty is not None:
        callbacks.insert(0, lagrange_callback(penalty, cfg["cost_limit"], cfg["lagrange_lr"]))
    if not args.no_progress:
        callbacks.append(Tqdmcb(target, done_steps))
    remaining = target - done_steps
    t0 = time.perf_counter()
    with _StopOnSignal(ckpt_cb):
        model.learn(total_timesteps=remaining, callback=callbacks, reset_num_timesteps=meta is None,
                    tb_log_name=cfg["algo"].upper(), progress_bar=False)
    elapsed = time.perf_counter() - t0
    steps_now = int(model.num_timesteps)
    if ckpt_cb.stopped:
        print(f"{run_dir}: stopped at {steps_now} timesteps; continue with --resume")
        return 0
    final_meta = save(model, csv_cb.wall_time(), csv_cb.episodes)
    _atomic_save(model.save, run_dir / "model.zip")
    from stable_baselines3.common.vec_env import VecNormalize

    if isinstance(model.get_env(), VecNormalize):
        _save_vecnormalize(model.get_env(), run_dir / "vecnormalize.pkl")
    summary = {
        "num_timesteps": steps_now, "sim_steps_per_agent_step": cfg["repeat"],
        "wall_time_s": final_meta["wall_time_s"], "episodes": csv_cb.episodes,
        "this_session": {"timesteps": steps_now - done_steps, "wall_time_s": elapsed,
                         "steps_per_s": (steps_now - done_steps) / max(elapsed, 1e-9)},
    }
    atomic_write_json(run_dir / "summary.json", summary)
    print(f"{run_dir}: {steps_now} timesteps, {csv_cb.episodes} episodes, "
          f"{final_meta['wall_time_s']:.1f} s wall ({summary['this_session']['steps_per_s']:.0f} steps/s this session)")
    return 0
