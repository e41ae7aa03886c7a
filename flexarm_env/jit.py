"""flexarm's numba decorator for code outside the simulator (the controllers' compiled laws).

:func:`cached_njit` is numba's ``njit(cache=True)`` with flexarm's guarded on-disk cache
(:mod:`flexarm_env._jit`): a corrupt entry is a cache miss, the cache lives in flexarm's folder
and nothing is set up on import. Kernels compiled with it are warmed by ``flexarm warmup``.
"""

from ._jit import cached_njit

__all__ = ["cached_njit"]
