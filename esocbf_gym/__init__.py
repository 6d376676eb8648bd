"""esocbf_gym: ESO-based control-barrier-function safety filter for torque-controlled arms.

Importing the package registers the environments through string entry points and stays cheap:
no torch, no robosuite, and the filter modules load on first attribute access.

>>> import gymnasium as gym
>>> import esocbf_gym
>>> env = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"))  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

_ENVS = {
    "esocbf_gym/PandaObstacle-v0": "esocbf_gym.envs.panda_obstacle:PandaObstacleEnv",
    "esocbf_gym/PandaReach-v0": "esocbf_gym.envs.panda_reach:PandaReachEnv",
}
for _id, _entry in _ENVS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry)

_LAZY = {
    "ESOCBFSafetyFilter": "esocbf_gym.wrapper",
    "FilterConfig": "esocbf_gym.config",
}

if TYPE_CHECKING:  # pragma: no cover
    from esocbf_gym.config import FilterConfig
    from esocbf_gym.wrapper import ESOCBFSafetyFilter

__all__ = ["ESOCBFSafetyFilter", "FilterConfig", "__version__"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'esocbf_gym' has no attribute {name!r}")
