"""The typed bundles the compiled integrators take, in place of long argument lists.

:class:`StepSettings` (the method's coefficients, step, Newton tolerance and iterations),
:class:`StateViews` (one state: positions, velocities, accelerations, multipliers and the
force history of the alpha methods) and :class:`Workspace` (scratch arrays: one flat buffer
a simulator allocates once, :func:`workspace_size` floats and ``n + m`` pivot indices,
viewed by name, so that no step allocates).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._jit import cached_njit

__all__ = ["StepSettings", "StateViews", "Workspace", "workspace_size", "workspace_views"]


class StepSettings(NamedTuple):
    """What one step of the generalized-alpha family needs besides the state."""

    coefficients: np.ndarray  # (alpha_m, alpha_f, beta, gamma) of the method
    h: float  # step [s]
    tol: float  # Newton stops at a position correction beta h^2 |delta qdd|_inf <= tol [m or rad]
    max_iterations: int  # Newton iterations before NOT_CONVERGED


class StateViews(NamedTuple):
    """One state of an n-coordinate, m-constraint system (views into a simulator's buffer)."""

    q: np.ndarray  # (n,) generalized coordinates [m, rad]
    qd: np.ndarray  # (n,) velocities
    qdd: np.ndarray  # (n,) accelerations (the method's algorithmic accelerations for HHT / alpha)
    inertial: np.ndarray  # (n,) M(q) qdd, kept for the alpha methods' weighted equation
    internal: np.ndarray  # (n,) f(q, qd, lambda, t), likewise
    lam: np.ndarray  # (m,) Lagrange multipliers lambda


class Workspace(NamedTuple):
    """Outputs of one ``evaluate`` and the Newton iteration's arrays (n coordinates, m constraints)."""

    M: np.ndarray  # (n, n) mass matrix M(q)
    f: np.ndarray  # (n,) f = K q + C qd - Q_v - Q_e(u) + phi_q^T lambda
    dMa: np.ndarray  # (n, n) d(M a)/dq
    dfq: np.ndarray  # (n, n) df/dq
    dfv: np.ndarray  # (n, n) df/dqd
    phi: np.ndarray  # (m,) constraints phi(q, t)
    phiq: np.ndarray  # (m, n) constraint Jacobian phi_q
    gamma: np.ndarray  # (m,) acceleration right-hand side gamma(q, qd, t)
    work: np.ndarray  # (6, modal work size) the kernel's scratch
    J: np.ndarray  # (n + m, n + m) iteration matrix, LU-factored in place
    rhs: np.ndarray  # (n + m,) residual, then the Newton correction
    piv: np.ndarray  # (n + m,) int64 pivots of J


def workspace_size(n: int, m: int, nm: int) -> int:
    """Floats of the flat buffer for ``n`` coordinates, ``m`` constraints, kernel work ``nm``."""
    return 4 * n * n + n + 2 * m + m * n + 6 * nm + (n + m) ** 2 + (n + m)


@cached_njit(no_cpython_wrapper=True)
def workspace_views(wf, piv, n, m, nm):
    """View the flat buffer ``wf`` (and the pivots ``piv``) as a :class:`Workspace`."""
    N = n + m
    o = 0
    M = wf[o:o + n * n].reshape((n, n))
    o += n * n
    f = wf[o:o + n]
    o += n
    dMa = wf[o:o + n * n].reshape((n, n))
    o += n * n
    dfq = wf[o:o + n * n].reshape((n, n))
    o += n * n
    dfv = wf[o:o + n * n].reshape((n, n))
    o += n * n
    phi = wf[o:o + m]
    o += m
    phiq = wf[o:o + m * n].reshape((m, n))
    o += m * n
    gamma = wf[o:o + m]
    o += m
    work = wf[o:o + 6 * nm].reshape((6, nm))
    o += 6 * nm
    J = wf[o:o + N * N].reshape((N, N))
    o += N * N
    rhs = wf[o:o + N]
    return Workspace(M, f, dMa, dfq, dfv, phi, phiq, gamma, work, J, rhs, piv)
