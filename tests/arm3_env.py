"""The 3-joint MuJoCo arm of the tests: the shipped example env (`esocbf_gym.envs.arm3`,
``envs/assets/arm3.xml``), a plain Gymnasium env with no safety_spec — a user's own arm."""

from __future__ import annotations

from esocbf_gym.envs.arm3 import ARM3_JOINTS, ARM3_XML, Arm3ObstacleEnv

__all__ = ["ARM3_XML", "ARM3_JOINTS", "Arm3Env"]


class Arm3Env(Arm3ObstacleEnv):
    """`Arm3ObstacleEnv` with the tests' long default episode (3 s)."""

    def __init__(self, xml: str = ARM3_XML, episode_steps: int = 3000, **kwargs) -> None:
        super().__init__(xml=xml, episode_duration=episode_steps * 1e-3, **kwargs)
