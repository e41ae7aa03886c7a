"""Many copies of one system, stepped by compiled code of the caller's (a batched env).

:func:`allocate` makes the per-member arrays (:class:`BatchArrays`); inside a compiled
loop over the members, :func:`member_model` unpacks member k's model once,
:func:`advance_member` runs the single simulator's step on it
(:func:`~flexarm_env.simulation.simulator.advance_model`: the same numbers as an
:class:`~flexarm_env.simulation.MBDSimulator`) and :func:`member_residual` reads its
constraint residual. The members' state vectors are laid out by
:class:`~flexarm_env.simulation.layout.StateLayout`.

Numba's parallel loops lose writes made through a tuple's attribute (``arrays.x[k, 0] = v``
inside ``prange`` does nothing, numba 0.6x): unpack a :class:`BatchArrays` into local names
before the loop, as :class:`~flexarm_env.envs.vector.FlexArmVectorEnv`'s kernel does.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import cached_njit
from ..model.packing import unpack_model
from .integrators.arrays import workspace_size, workspace_views
from .layout import BAD_INPUT, StateLayout
from .simulator import advance_model, residual_model

__all__ = ["BatchArrays", "allocate", "member_model", "advance_member", "member_residual", "INFO_COLUMNS",
           "ITERATIONS", "CORRECTION", "RESIDUAL", "STEPS_DONE"]

#: Columns of BatchArrays.info: Newton's (iterations, last correction, residual), steps done.
INFO_COLUMNS = ("iterations", "correction", "residual", "steps_done")
#: The index of each of INFO_COLUMNS in a row of BatchArrays.info.
ITERATIONS, CORRECTION, RESIDUAL, STEPS_DONE = range(len(INFO_COLUMNS))


class BatchArrays(NamedTuple):
    """The arrays of ``N`` members of one system (row k is member k)."""

    fb: np.ndarray  # (N, floats) packed model of each member (:mod:`flexarm_env.model.packing`)
    ib: np.ndarray  # (ints,) the integer part of the packed model, shared
    x: np.ndarray  # (N, layout.size) state vectors
    wf: np.ndarray  # (N, workspace) integrator workspaces
    piv: np.ndarray  # (N, n + m) int64 pivots
    info: np.ndarray  # (N, 4) see INFO_COLUMNS


def allocate(system, n_members: int, float_buffer_size: int, int_buffer: np.ndarray) -> BatchArrays:
    """Zeroed arrays for ``n_members`` copies of ``system`` whose packed models have
    ``float_buffer_size`` floats and share ``int_buffer``."""
    layout = StateLayout.of(system)
    n, m = system.n_coordinates, system.n_constraints
    N = int(n_members)
    return BatchArrays(
        np.zeros((N, int(float_buffer_size))),
        np.asarray(int_buffer),
        np.zeros((N, layout.size)),
        np.zeros((N, workspace_size(n, m, system.model.phibar.shape[1]))),
        np.zeros((N, n + m), dtype=np.int64),
        np.zeros((N, len(INFO_COLUMNS))),
    )


@cached_njit(inline="always")
def member_model(fb_row, ib):
    """The kernel model of one member (views of its packed buffers)."""
    return unpack_model(fb_row, ib)


@cached_njit(inline="always")
def advance_member(model, settings, n_steps, u, restart, drives, x_row, wf_row, piv_row, info_row):
    """Advance one member ``n_steps`` with ``u`` held; returns the status, ``info_row[STEPS_DONE]`` the steps done.

    A non-finite ``u`` returns BAD_INPUT before anything changes.
    """
    for k in range(u.shape[0]):
        if not np.isfinite(u[k]):
            return BAD_INPUT
    ws = workspace_views(wf_row, piv_row, model.n, model.m, model.phibar.shape[1])
    status, done = advance_model(model, ws, settings, n_steps, u.reshape((1, u.shape[0])), restart, drives, x_row,
                                 info_row, None, 0, False)
    info_row[STEPS_DONE] = done
    return status


@cached_njit(inline="always")
def member_residual(model, x_row, drive):
    """max |phi(q, t)| of one member's current state."""
    return residual_model(model, x_row, drive)
