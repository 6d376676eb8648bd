"""PPO-Lagrangian on Stable-Baselines3 and SAC that learns from the applied action.

PPO-Lagrangian (Ray, Achiam & Amodei 2019, "Benchmarking safe exploration in deep RL"): maximise
J_r(π) subject to J_c(π) ≤ d, J_c the expected episode cost (here: 1 ms simulator steps with the
true end-effector point inside an obstacle), through the Lagrangian
L(π, λ) = J_r(π) − λ (J_c(π) − d), λ ≥ 0. PPO ascends L in π with the per-step reward
r − λ c (`VecCostPenalty`); the multiplier follows projected gradient ascent on −L in λ,

    λ ← max(0, λ + η (Ĵ_c − d)),

once per rollout with Ĵ_c the mean cost of the episodes that ended in it (`lagrange_update`,
`LagrangeCallback`). λ only grows while the cost exceeds the limit and decays back towards 0
when it is below.

SAC with ``store_applied``: the replay buffer holds the action that was *applied* (the filter's
safe torque mapped back into the agent's action space, ``info["applied_action"]``) instead of the
action the actor proposed, so the critic learns Q of what happened (`applied_action_sac`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def lagrange_update(multiplier: float, mean_episode_cost: float, cost_limit: float, lr: float) -> float:
    """One projected gradient step of the Lagrange multiplier: max(0, λ + η (Ĵ_c − d)).

    `mean_episode_cost` Ĵ_c and `cost_limit` d in the cost's units per episode (1 ms steps in an
    obstacle); `lr` η in 1/(cost units). NaN Ĵ_c (no episode ended) leaves λ unchanged.
    """
    for name, v in (("multiplier", multiplier), ("cost_limit", cost_limit), ("lr", lr)):
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    if math.isnan(mean_episode_cost):
        return float(multiplier)
    return max(0.0, float(multiplier) + float(lr) * (float(mean_episode_cost) - float(cost_limit)))


def _vec_wrapper_base() -> Any:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    return VecEnvWrapper


class VecCostPenalty(_vec_wrapper_base()):  # type: ignore[misc]
    """Reward r − λ·c per agent step, c = ``info["cost_sum"]`` (the substeps in violation of the
    agent step, `ActionRepeat`) or ``info["cost"]``. λ is `multiplier`, set by `LagrangeCallback`.

    Runs in the main process on the batched rewards, so it works with DummyVecEnv and
    SubprocVecEnv alike; place it below VecNormalize (the penalised reward is what is normalised).
    The unpenalised reward stays in each env's Monitor and episode record.
    """

    def __init__(self, venv: Any, multiplier: float = 0.0) -> None:
        super().__init__(venv)
        self.multiplier = float(multiplier)

    def reset(self) -> Any:
        return self.venv.reset()

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        costs = np.array([float(i.get("cost_sum", i.get("cost", 0.0))) for i in infos], dtype=np.float64)
        return obs, rewards - self.multiplier * costs.astype(rewards.dtype), dones, infos


def lagrange_callback(penalty: VecCostPenalty, cost_limit: float, lr: float) -> Any:
    """An SB3 callback that updates `penalty.multiplier` with `lagrange_update` after each rollout."""
    from stable_baselines3.common.callbacks import BaseCallback

    class LagrangeCallback(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.penalty, self.cost_limit, self.lr = penalty, float(cost_limit), float(lr)
            self._costs: list[float] = []
            self.history: list[tuple[int, float, float]] = []  # (timesteps, Ĵ_c, λ after the update)

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                ep = info.get("safety_episode")
                if ep is not None:
                    self._costs.append(float(ep["cost"]))
            return True

        def _on_rollout_end(self) -> None:
            jc = float(np.mean(self._costs)) if self._costs else math.nan
            self._costs = []
            self.penalty.multiplier = lagrange_update(self.penalty.multiplier, jc, self.cost_limit, self.lr)
            self.history.append((int(self.num_timesteps), jc, self.penalty.multiplier))
            self.logger.record("lagrange/multiplier", self.penalty.multiplier)
            if not math.isnan(jc):
                self.logger.record("lagrange/episode_cost", jc)

    return LagrangeCallback()


def find_cost_penalty(venv: Any) -> VecCostPenalty | None:
    """The `VecCostPenalty` in a chain of VecEnv wrappers, or None."""
    v = venv
    while v is not None:
        if isinstance(v, VecCostPenalty):
            return v
        v = getattr(v, "venv", None)
    return None


_SAC_CLASS: Any = None


def applied_action_sac() -> Any:
    """SB3's SAC whose replay buffer stores ``info["applied_action"]`` (agent-space, in [−1, 1])
    in place of the proposed action when the run sets ``store_applied`` (attribute
    `store_applied`, saved with the model); otherwise SB3's SAC unchanged."""
    global _SAC_CLASS
    if _SAC_CLASS is not None:
        return _SAC_CLASS
    from stable_baselines3 import SAC

    class AppliedActionSAC(SAC):
        store_applied: bool = False

        def _store_transition(self, replay_buffer: Any, buffer_action: np.ndarray, new_obs: Any,
                              reward: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]) -> None:
            if self.store_applied:
                buffer_action = np.array(buffer_action, copy=True)
                for i, info in enumerate(infos):
                    a = info.get("applied_action")
                    if a is not None:
                        # The env's action space is the policy's [−1, 1] box: scale_action is the identity map.
                        buffer_action[i] = self.policy.scale_action(np.asarray(a, dtype=np.float32))
            super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)

    AppliedActionSAC.__name__ = "SAC"
    _SAC_CLASS = AppliedActionSAC
    return AppliedActionSAC
