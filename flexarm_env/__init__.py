"""flexarm: validated flexible-manipulator dynamics, a Gymnasium environment and baselines.

``import flexarm_env`` registers ``FlexArm-v0`` with Gymnasium. The physics
(``flexarm_env.model``, ``flexarm_env.simulation``) does not need Gymnasium: without it
installed, the registration is skipped and the rest imports as usual.

Importing changes nothing in the process: numba's cache for flexarm's kernels is set up on
their first compile or cache load, for them alone (:mod:`flexarm_env._numba_cache`); numba's
configuration and ``NUMBA_CACHE_DIR`` are left as they are.
"""

from .errors import SimulationError
from .model import ArmParameters

__all__ = ["ArmParameters", "SimulationError"]
__version__ = "0.1.0"

try:
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:  # pragma: no cover - the model runs without Gymnasium
    pass
else:
    from .envs import register_envs as _register

    _register()
