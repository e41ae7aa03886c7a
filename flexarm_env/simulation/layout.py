"""The simulator's public face: its state layout, status codes and step settings.

An :class:`MBDSimulator` (and a batch of them, :mod:`flexarm_env.simulation.batch`) keeps
the whole state of a system in one float64 vector ``x``, laid out by :class:`StateLayout`:

=================  =========  ====================================================
block              length     contents
=================  =========  ====================================================
positions          n          generalized coordinates q [m, rad]
velocities         n          qd
accelerations      n          qdd (the method's algorithmic accelerations)
inertial_forces    n          M(q) qdd, kept for the alpha methods
internal_forces    n          f(q, qd, lambda, t), likewise
multipliers        m          Lagrange multipliers lambda
next_state         5 n + m    the same blocks, the step being solved
held_input         n_inputs   the input held over the last step (joint torques [N m])
=================  =========  ====================================================

Upper layers read a state through these slices (or :meth:`StateLayout.views`), never by
offsets of their own; compiled code gets the same blocks from :func:`state_views`,
:func:`next_state_views` and :func:`held_input_view`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._jit import cached_njit
from .integrators import GeneralizedAlpha
from .integrators.arrays import StateViews, StepSettings
from .integrators.generalized_alpha import NOT_CONVERGED, NOT_FINITE, OK, SINGULAR
from .integrators.generalized_alpha import STATUS_MESSAGES as _INTEGRATOR_MESSAGES

__all__ = [
    "StateLayout", "StateViews", "StepSettings", "step_settings", "state_views", "next_state_views",
    "held_input_view", "block_starts",
    "OK", "NOT_CONVERGED", "SINGULAR", "NOT_FINITE", "BAD_INPUT", "STATUS_MESSAGES",
]

#: A step refused before anything changed: the input is not finite.
BAD_INPUT = -1
#: Status codes of a step (0: ok) and what they mean.
STATUS_MESSAGES = {**_INTEGRATOR_MESSAGES, BAD_INPUT: "non-finite input"}


@cached_njit(inline="always")
def block_starts(n, m):
    """Offsets of (qd, qdd, inertial, internal, lambda, next state, held input) in ``x``; q starts at 0."""
    size = 5 * n + m
    return n, 2 * n, 3 * n, 4 * n, 5 * n, size, 2 * size


@cached_njit(inline="always")
def _views(y, n, m):
    o_v, o_a, o_i, o_f, o_l, o_next, _ = block_starts(n, m)
    return StateViews(y[0:o_v], y[o_v:o_a], y[o_a:o_i], y[o_i:o_f], y[o_f:o_l], y[o_l:o_next])


@cached_njit(inline="always")
def state_views(x, n, m):
    """The current state of ``x`` as :class:`StateViews` (compiled callers)."""
    return _views(x, n, m)


@cached_njit(inline="always")
def next_state_views(x, n, m):
    """The next state of ``x`` (the step being solved) as :class:`StateViews`."""
    start = block_starts(n, m)[5]
    return _views(x[start:2 * start], n, m)


@cached_njit(inline="always")
def held_input_view(x, n, m):
    """The input held over the last step."""
    return x[block_starts(n, m)[6]:]


@dataclasses.dataclass(frozen=True)
class StateLayout:
    """Slices of a simulator's state vector for ``n_coordinates`` n, ``n_constraints`` m, ``n_inputs``."""

    n_coordinates: int
    n_constraints: int
    n_inputs: int

    @classmethod
    def of(cls, system) -> StateLayout:
        """The layout of an assembled :class:`~flexarm_env.model.MultibodySystem`."""
        return cls(system.n_coordinates, system.n_constraints, system.n_inputs)

    def _starts(self):
        return block_starts(self.n_coordinates, self.n_constraints)

    @property
    def positions(self) -> slice:
        return slice(0, self.n_coordinates)

    @property
    def velocities(self) -> slice:
        s = self._starts()
        return slice(s[0], s[1])

    @property
    def accelerations(self) -> slice:
        s = self._starts()
        return slice(s[1], s[2])

    @property
    def inertial_forces(self) -> slice:
        s = self._starts()
        return slice(s[2], s[3])

    @property
    def internal_forces(self) -> slice:
        s = self._starts()
        return slice(s[3], s[4])

    @property
    def multipliers(self) -> slice:
        s = self._starts()
        return slice(s[4], s[5])

    @property
    def next_state(self) -> slice:
        s = self._starts()
        return slice(s[5], s[6])

    @property
    def held_input(self) -> slice:
        s = self._starts()
        return slice(s[6], s[6] + self.n_inputs)

    @property
    def size(self) -> int:
        """Length of the state vector [floats]."""
        return self._starts()[6] + self.n_inputs

    def views(self, x: np.ndarray) -> StateViews:
        """The current state of ``x`` (length :attr:`size`, or a batch ``(..., size)``) by name."""
        return StateViews(x[..., self.positions], x[..., self.velocities], x[..., self.accelerations],
                          x[..., self.inertial_forces], x[..., self.internal_forces], x[..., self.multipliers])


def step_settings(integrator: GeneralizedAlpha, dt: float, newton_tol: float, max_iterations: int) -> StepSettings:
    """The :class:`StepSettings` bundle the compiled step takes."""
    return StepSettings(np.array(integrator.coefficients, dtype=float), float(dt), float(newton_tol),
                        int(max_iterations))
