"""The policy interface shared by the PID controller and Stable-Baselines3 models."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["PolicyPredictor"]


@runtime_checkable
class PolicyPredictor(Protocol):
    """Anything with Stable-Baselines3's ``predict``: SB3 models, `PIDController`, ...

    ``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``;
    `obs` is one observation (shape of the observation space) or a batch with a leading
    dimension, `episode_start` a bool array marking observations that start a new episode.
    Evaluation code written against this protocol runs SB3 policies and classical controllers
    alike.
    """

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]: ...


def _is_policy(obj: Any) -> bool:  # pragma: no cover - convenience for callers
    return isinstance(obj, PolicyPredictor)
