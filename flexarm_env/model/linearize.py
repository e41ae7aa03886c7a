r"""Linearization of a multibody system for control design.

About any consistent state :math:`(q, \dot q)` and input :math:`u`, the constraints are
eliminated by coordinate partitioning: independent coordinates :math:`z` (by default the
columns of :math:`\varphi_q` left over by a pivoted QR, or the ones named), dependent ones
following from :math:`\varphi(q) = 0`. Differentiating the DAE

.. math::

    M\ddot q + f(q, \dot q, \lambda, u) = 0, \qquad \varphi_q \ddot q = \gamma(q, \dot q)

with the kernel's exact tangents (and the constraint curvature terms of
:func:`flexarm_env.model.kernel.constraint_tangents`), restricted to consistent
perturbations :math:`\delta q = V\delta z`, :math:`\delta\dot q = V\delta\dot z + W\delta z`,
gives the first-order model :math:`\dot x = A x + B u`, :math:`x = [z, \dot z]`, in the shape
``scipy.signal``, ``scipy.linalg.solve_continuous_are`` and python-control expect.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from . import kernel
from .system import MultibodySystem

__all__ = ["linearize"]


def linearize(system: MultibodySystem, q, qd, u, independent=None, drive=None):
    """(A, B, names): the reduced linear model about (q, qd, u).

    ``independent``: coordinate names or indices to keep as states (default: automatic).
    The state is ``[z, dz/dt]``, named in ``names``.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    u = np.atleast_1d(np.asarray(u, dtype=float))
    n, m, na = system.n_coordinates, system.n_constraints, system.n_inputs
    idx = system.coordinate_indices(independent, q)
    dep = [i for i in range(n) if i not in idx]
    if len(idx) != n - m:
        raise ValueError(f"need {n - m} independent coordinates, got {len(idx)}")
    a, lam = system.consistent_accelerations(q, qd, u, drive)
    e = system.evaluate(q, qd, a, lam, u, drive, tangents=True)
    work = np.zeros(kernel.work_size(system.model))
    dPa, dgq, dgv = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n))
    kernel.constraint_tangents(system.model, q, qd, a, dPa, dgq, dgv, work)
    dPv = np.zeros((m, n))
    scratch = np.zeros((m, n))
    kernel.constraint_tangents(system.model, q, qd, qd, dPv, scratch, scratch.copy(), work)

    # Consistent perturbations: dq = V dz, dqd = V dzd + W dz.
    k = len(idx)
    V = np.zeros((n, k))
    V[idx, np.arange(k)] = 1.0
    W = np.zeros((n, k))
    if m:
        phiD = e.phi_q[:, dep]
        V[dep] = -np.linalg.solve(phiD, e.phi_q[:, idx])
        W[dep] = -np.linalg.solve(phiD, dPv @ V)
    # Input matrix of the generalized forces: F = B_u u.
    Bu = np.column_stack([system.generalized_force(np.eye(na)[j]) for j in range(na)]) if na else np.zeros((n, 0))

    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = e.M
    aug[:n, n:] = e.phi_q.T
    aug[n:, :n] = e.phi_q
    rhs_q = np.vstack([-(e.dMa_dq + e.df_dq), dgq - dPa])
    rhs_v = np.vstack([-e.df_dqd, dgv])
    rhs_u = np.vstack([Bu, np.zeros((m, na))])
    lu = scipy.linalg.lu_factor(aug)
    Xq = scipy.linalg.lu_solve(lu, rhs_q)[:n]
    Xv = scipy.linalg.lu_solve(lu, rhs_v)[:n]
    Xu = scipy.linalg.lu_solve(lu, rhs_u)[:n]
    dz = Xq @ V + Xv @ W  # d qdd / d z
    dzd = Xv @ V  # d qdd / d zd
    A = np.zeros((2 * k, 2 * k))
    A[:k, k:] = np.eye(k)
    A[k:, :k] = dz[idx]
    A[k:, k:] = dzd[idx]
    B = np.zeros((2 * k, na))
    B[k:] = Xu[idx]
    names = [system.coordinate_names[i] for i in idx]
    return A, B, names + [f"d({c})/dt" for c in names]
