"""Exceptions and warnings of the simulator."""

from __future__ import annotations

__all__ = ["SimulationError", "CorruptCacheWarning", "CacheNotWritableWarning", "ModeBasisWarning"]


class SimulationError(RuntimeError):
    """The integrator failed: Newton did not converge, or the state became non-finite.

    Attributes: ``time`` [s] of the failed step, ``iterations`` of Newton, ``residual``
    (last position correction or residual norm), ``reason``.
    """

    def __init__(self, reason: str, time: float, iterations: int = 0, residual: float = float("nan")):
        self.reason = reason
        self.time = float(time)
        self.iterations = int(iterations)
        self.residual = float(residual)
        super().__init__(
            f"{reason} at t = {self.time:.6g} s (iterations: {self.iterations}, residual: {self.residual:.3g})"
        )

    def __reduce__(self):  # picklable across processes (SubprocVecEnv)
        return (SimulationError, (self.reason, self.time, self.iterations, self.residual))


class CorruptCacheWarning(RuntimeWarning):
    """An entry of numba's on-disk cache did not load; flexarm discarded it and recompiled.

    Emitted at most once per process by :class:`flexarm_env._jit.GuardedCache`; the message
    names the cache folder.
    """


class CacheNotWritableWarning(RuntimeWarning):
    """numba's cache folder cannot be written (a read-only home or cache folder, an unwritable
    ``NUMBA_CACHE_DIR``): flexarm caches its kernels in a private temporary folder instead, or
    compiles them in memory.

    Emitted at most once per process by :func:`flexarm_env._numba_cache.locate` (on the first compile); the
    message names the folder refused and what is used instead.
    """


class ModeBasisWarning(UserWarning):
    """A mode basis known to be poor for the loads the model will see (the message says why
    and what converges); the model is built all the same."""
