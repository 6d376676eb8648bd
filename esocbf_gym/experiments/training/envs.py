"""The environment stack of training and evaluation (see the package docstring) and the
vectorised, optionally normalised, envs SB3 learns on."""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from typing import Any

from esocbf_gym.experiments.cli_args import UsageError, one_line
from esocbf_gym.experiments.training.config import _PROJECT_ENVS, FILTERS, _env_id


def _layers(filter: str, filter_config: Any, repeat: int, pd: Mapping[str, Any] | None,
            rescale: bool, osc: Mapping[str, Any] | None = None,
            intervention_penalty: float = 0.0) -> list[tuple[str, Callable[[Any], Any]]]:
    """The wrappers of the stack, innermost first, each named after what configures it."""
    from gymnasium.wrappers import RescaleAction

    from esocbf_gym.experiments.rl_wrappers import (ActionRepeat, AppliedAction, EndEffectorTargetOSC,
                                                    InterventionPenalty, JointTargetPD, SafetyEpisodeStats)

    if pd and osc:
        raise ValueError("pd (joint-target interface) and osc (end-effector interface) exclude each other")
    if filter not in FILTERS:
        raise ValueError(f"filter must be one of {FILTERS}, got {filter!r}")
    layers: list[tuple[str, Callable[[Any], Any]]] = []
    if filter == "eso-cbf":
        from esocbf_gym.filter.config import FilterConfig
        from esocbf_gym.filter.wrapper import ESOCBFSafetyFilter

        def add_filter(env: Any) -> Any:
            fc = FilterConfig.from_dict(filter_config) if isinstance(filter_config, Mapping) else filter_config
            return ESOCBFSafetyFilter(env, fc)

        layers.append(("filter", add_filter))
        if intervention_penalty > 0:
            layers.append(("penalty", lambda env: InterventionPenalty(env, float(intervention_penalty))))
    if pd:
        layers.append(("pd", lambda env: JointTargetPD(env, **dict(pd))))
    if osc:
        layers.append(("osc", lambda env: EndEffectorTargetOSC(env, **dict(osc))))
    layers.append(("repeat", lambda env: ActionRepeat(env, int(repeat))))
    if rescale:
        layers.append(("rescale", lambda env: RescaleAction(env, -1.0, 1.0)))
        layers.append(("applied", AppliedAction))
    layers.append(("stats", SafetyEpisodeStats))
    return layers


def make_env(
    env_id: str,
    *,
    filter: str = "none",
    filter_config: Mapping[str, Any] | Any | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    repeat: int = 1,
    pd: Mapping[str, Any] | None = None,
    rescale: bool = True,
    osc: Mapping[str, Any] | None = None,
    intervention_penalty: float = 0.0,
) -> Any:
    """Build the stack ``SafetyEpisodeStats → AppliedAction → RescaleAction → ActionRepeat →
    [JointTargetPD | EndEffectorTargetOSC] → [InterventionPenalty] → [filter] → env``.

    `filter` is "none" or "eso-cbf"; `filter_config` a FilterConfig or its dict; `pd` the keyword
    arguments of `JointTargetPD`, `osc` those of `EndEffectorTargetOSC` (at most one of the two;
    neither: a torque-level policy); `intervention_penalty` the weight of
    `InterventionPenalty` (0: none; only with the filter).
    """
    import gymnasium as gym

    import esocbf_gym  # noqa: F401  (registers the envs)

    layers = _layers(filter, filter_config, repeat, pd, rescale, osc, intervention_penalty)
    env = gym.make(_env_id(env_id), **dict(env_kwargs or {}))
    for _, wrap in layers:
        env = wrap(env)
    return env


def check_env_stack(cfg: Mapping[str, Any], filter_name: str | None = None) -> Any:
    """Build one env of the run's stack, layer by layer, so that a bad setting is a `UsageError`
    naming its option before anything is written: the env itself (--env, --env-kwarg), the filter
    (--filter-config, --filter), the joint-target PD (--joint-pd). Returns the env (the first
    sub-env of the run's vectorised env)."""
    import gymnasium as gym

    import esocbf_gym  # noqa: F401  (registers the envs)

    filter_name = cfg["filter"] if filter_name is None else filter_name
    options = {"filter": "--filter-config" if cfg.get("filter_config_file") else "--filter", "pd": "--joint-pd",
               "repeat": "--repeat", "osc": "--interface", "penalty": "--intervention-penalty"}
    kwargs = dict(cfg.get("env_kwargs") or {})
    try:
        env = gym.make(_env_id(cfg["env"]), **kwargs)
    except gym.error.Error as exc:
        raise UsageError("--env", f"{one_line(exc).rstrip('.')}; allowed: {', '.join(_PROJECT_ENVS)} or any "
                         "registered Gymnasium id") from None
    except (TypeError, ValueError) as exc:
        raise UsageError("--env-kwarg" if kwargs else "--env", one_line(exc)) from None
    for name, wrap in _layers(filter_name, cfg["filter_config"], cfg["repeat"], cfg.get("pd"), True,
                              cfg.get("osc"), cfg.get("intervention_penalty", 0.0)):
        try:
            env = wrap(env)
        except (TypeError, ValueError, AttributeError) as exc:
            env.close()
            option = options.get(name)
            if option is None:
                raise
            hint = " (the filter needs an env with a safety_spec, e.g. PandaReach-v0; or --filter none)" \
                if option == "--filter" else ""
            raise UsageError(option, f"{one_line(exc)}{hint}") from None
    return env


def _env_factory(cfg: Mapping[str, Any], filter_name: str, *, monitor: bool,
                 training: bool = True) -> Callable[[], Any]:
    """A thunk building one env of the run's stack; `training` False (evaluation) leaves the
    intervention penalty out, so that returns compare across runs."""
    def _thunk() -> Any:
        env = make_env(cfg["env"], filter=filter_name, filter_config=cfg["filter_config"],
                       env_kwargs=cfg["env_kwargs"], repeat=cfg["repeat"], pd=cfg.get("pd"), osc=cfg.get("osc"),
                       intervention_penalty=cfg.get("intervention_penalty", 0.0) if training else 0.0)
        if monitor:
            from stable_baselines3.common.monitor import Monitor

            env = Monitor(env)  # feeds SB3's rollout/ep_rew_mean in TensorBoard
        return env

    return _thunk


def _make_vec_env(cfg: Mapping[str, Any], filter_name: str, first: Any = None) -> Any:
    """The vectorised env of a run; `first`: an env of the stack already built (by
    `check_env_stack`), used as sub-env 0 of a DummyVecEnv (closed otherwise)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [_env_factory(cfg, filter_name, monitor=True) for _ in range(int(cfg["n_envs"]))]
    if cfg["vec_env"] == "subproc" and len(fns) > 1:
        if first is not None:
            first.close()
        return SubprocVecEnv(fns, start_method="forkserver" if sys.platform != "win32" else "spawn")
    if first is not None:
        def _first() -> Any:
            from stable_baselines3.common.monitor import Monitor

            return Monitor(first)

        fns[0] = _first
    return DummyVecEnv(fns)


def _wrap_normalize(venv: Any, mode: str, gamma: float) -> Any:
    if mode == "none":
        return venv
    from stable_baselines3.common.vec_env import VecNormalize

    return VecNormalize(venv, norm_obs=True, norm_reward=(mode == "obs+reward"), gamma=gamma)
