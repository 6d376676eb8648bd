"""esocbf_gym: ESO-based control-barrier-function safety filter for torque-controlled arms.

Importing the package registers the environments through string entry points and stays cheap:
no torch, no robosuite, and the filter modules load on first attribute access.

Module map (a layer imports only the layers above it in this table, never one below):

| layer | package | owns |
|---|---|---|
| 0 | `esocbf_gym.models` | robot models: M, M⁻¹, G, p, J, J̇v (Pinocchio, MuJoCo) |
| 1 | `esocbf_gym.estimation` | the ESO and predictive ESO (eqs. 11, 22), their error bounds (eqs. 14, 20, 26) |
| 2 | `esocbf_gym.safety` | barrier rows (eqs. 15, 21, 28), certified rows, margins, the safety QP |
| 3 | `esocbf_gym.filter` | `FilterConfig`, `ESOCBFSafetyFilter`, the compiled step, batched and vector filters |
| 4 | `esocbf_gym.adapters` | Gymnasium MuJoCo and robosuite environments made filterable |
| 4 | `esocbf_gym.experiments` | paper reproduction, training, benchmark, baselines, evaluation |
| 5 | `esocbf_gym.cli` | the `esocbf-gym` command line |

`esocbf_gym.exceptions`, `esocbf_gym.io` (atomic writes), `esocbf_gym._numba` (what the
compiled kernels of every layer share) and `esocbf_gym.presets` (the configs the commands read by
default, shipped in the package) serve every layer.
`esocbf_gym.envs` (MuJoCo Panda environments) and `esocbf_gym.agents` (PID, policy protocol)
stand beside the layers and import none of them.

>>> import gymnasium as gym
>>> import esocbf_gym
>>> env = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"))  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from gymnasium.envs.registration import register, registry

__version__ = "0.3.0"

_ENVS = {
    "esocbf_gym/PandaObstacle-v0": "esocbf_gym.envs.panda_obstacle:PandaObstacleEnv",
    "esocbf_gym/PandaReach-v0": "esocbf_gym.envs.panda_reach:PandaReachEnv",
    "esocbf_gym/PandaShelf-v0": "esocbf_gym.envs.panda_shelf:PandaShelfEnv",
    "esocbf_gym/PandaCrossing-v0": "esocbf_gym.envs.panda_crossing:PandaCrossingEnv",
    # an example of a user's own arm (3 joints, no safety_spec): docs/any_arm.md
    "esocbf_gym/Arm3Obstacle-v0": "esocbf_gym.envs.arm3:Arm3ObstacleEnv",
}
for _id, _entry in _ENVS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry)

_LAZY = {
    "ESOCBFSafetyFilter": "esocbf_gym.filter.wrapper",
    "FilterConfig": "esocbf_gym.filter.config",
    "SafetyFilterCore": "esocbf_gym.filter.core",
    "PinocchioRobotModel": "esocbf_gym.models.robot_model",
    "MuJoCoRobotModel": "esocbf_gym.models.mujoco_model",
    "RobotModel": "esocbf_gym.models.robot_model",
}

if TYPE_CHECKING:  # pragma: no cover
    from esocbf_gym.filter.config import FilterConfig
    from esocbf_gym.filter.core import SafetyFilterCore
    from esocbf_gym.filter.wrapper import ESOCBFSafetyFilter
    from esocbf_gym.models.mujoco_model import MuJoCoRobotModel
    from esocbf_gym.models.robot_model import PinocchioRobotModel, RobotModel

__all__ = ["ESOCBFSafetyFilter", "FilterConfig", "MuJoCoRobotModel", "PinocchioRobotModel", "RobotModel",
           "SafetyFilterCore", "__version__"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'esocbf_gym' has no attribute {name!r}")
