"""Exceptions and warnings of the simulator."""

from __future__ import annotations

__all__ = ["SimulationError", "CorruptCacheWarning", "ModeBasisWarning"]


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


class ModeBasisWarning(UserWarning):
    """A mode basis known to be poor for the loads the model will see (the message says why
    and what converges); the model is built all the same."""
