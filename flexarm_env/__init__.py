"""flexarm: validated flexible-manipulator dynamics, a Gymnasium environment and baselines."""

from .errors import SimulationError
from .model import ArmParameters

__all__ = ["ArmParameters", "SimulationError"]
__version__ = "0.1.0"
