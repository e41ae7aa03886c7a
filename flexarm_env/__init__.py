"""flexarm: validated flexible-manipulator dynamics, a Gymnasium environment and baselines.

``import flexarm_env`` registers ``FlexArm-v0`` with Gymnasium. The physics
(``flexarm_env.model``, ``flexarm_env.simulation``) does not need Gymnasium: without it
installed, the registration is skipped and the rest imports as usual.
"""

from . import _numba_cache

_numba_cache.configure()  # before any kernel is compiled or loaded

from .errors import SimulationError  # noqa: E402
from .model import ArmParameters  # noqa: E402

__all__ = ["ArmParameters", "SimulationError"]
__version__ = "0.1.0"

try:
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:  # pragma: no cover - the model runs without Gymnasium
    pass
else:
    from .envs import register_envs as _register

    _register()
