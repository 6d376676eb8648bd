"""Controllers and policy interfaces (installed as ``esocbf_gym.agents``)."""

from .pid import PIDController
from .protocol import PolicyPredictor

__all__ = ["PIDController", "PolicyPredictor"]
