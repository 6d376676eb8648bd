"""MuJoCo Panda environments of esocbf_gym (installed as ``esocbf_gym.envs``).

Registered on ``import esocbf_gym``:

| id | class | task |
|---|---|---|
| ``esocbf_gym/PandaObstacle-v0`` | `PandaObstacleEnv` | the paper's experiment: track a reference through a sphere |
| ``esocbf_gym/PandaReach-v0`` | `PandaReachEnv` | learning task: reach a random goal around a random sphere |
| ``esocbf_gym/PandaShelf-v0`` | `PandaShelfEnv` | reach under a shelf board: the wrist hits it, the end effector does not |
| ``esocbf_gym/PandaCrossing-v0`` | `PandaCrossingEnv` | the paper's reference while a sphere crosses the path at 0.3 m/s |
| ``esocbf_gym/Arm3Obstacle-v0`` | `arm3.Arm3ObstacleEnv` | an example of a user's own arm: 3 joints, no safety_spec (docs/any_arm.md) |

Both are torque-controlled (N*m) at 1 kHz, observe joint positions only, report ``info["cost"]``
and ``info["h_true"]`` from the true state and expose ``env.unwrapped.safety_spec``.

What a real Franka adds (joint friction, the gravity-compensated torque interface, libfranka's
low-pass and torque-rate limit, encoder resolution, command and sensor faults) is switched on by
keyword arguments of `PandaBaseEnv`, all off by default; the models are in `realrobot`.

Whole-arm safety: ``safety_geometry="arm"`` counts every collision sphere of the arm
(`CollisionSpheres`, ``envs/assets/panda_spheres.json``) against every obstacle; the obstacle
types (static and moving spheres, planes, rounded boxes) and their barriers are in `obstacles`
(docs/whole_arm.md).
"""

from .base import DEFAULT_DISTURBANCE, PandaBaseEnv
from .disturbance import (
    ConstantDisturbance,
    Disturbance,
    RampedDisturbance,
    RandomWalkDisturbance,
    SinusoidDisturbance,
    SumDisturbance,
    make_disturbance,
)
from .obstacles import (
    BarrierTerms,
    Box,
    MinJerkPath,
    MovingSphere,
    ObstacleBase,
    Path,
    Plane,
    SinusoidPath,
    barrier_along,
)
from .panda_crossing import PandaCrossingEnv
from .panda_obstacle import PandaObstacleEnv
from .panda_reach import PandaReachEnv
from .panda_shelf import PandaShelfEnv, shelf_scene
from .reference import Reference, ReferenceSample, make_line_reference
from .spec import (
    MODEL_PATH,
    PANDA_Q0,
    PANDA_QD_MAX,
    PANDA_QDD_MAX,
    PANDA_TORQUE_LIMITS,
    PAPER_DISTURBANCE,
    PAPER_OBSTACLE_CENTER,
    PAPER_OBSTACLE_RADIUS,
    CollisionSpheres,
    Obstacle,
    SafetySpec,
    panda_collision_spheres,
)

__all__ = [
    "PandaBaseEnv",
    "PandaObstacleEnv",
    "PandaReachEnv",
    "PandaShelfEnv",
    "PandaCrossingEnv",
    "shelf_scene",
    "SafetySpec",
    "Obstacle",
    "ObstacleBase",
    "MovingSphere",
    "Plane",
    "Box",
    "Path",
    "MinJerkPath",
    "SinusoidPath",
    "BarrierTerms",
    "barrier_along",
    "CollisionSpheres",
    "panda_collision_spheres",
    "Reference",
    "ReferenceSample",
    "make_line_reference",
    "Disturbance",
    "ConstantDisturbance",
    "SinusoidDisturbance",
    "RandomWalkDisturbance",
    "SumDisturbance",
    "RampedDisturbance",
    "make_disturbance",
    "DEFAULT_DISTURBANCE",
    "MODEL_PATH",
    "PANDA_Q0",
    "PANDA_TORQUE_LIMITS",
    "PANDA_QD_MAX",
    "PANDA_QDD_MAX",
    "PAPER_DISTURBANCE",
    "PAPER_OBSTACLE_CENTER",
    "PAPER_OBSTACLE_RADIUS",
]
