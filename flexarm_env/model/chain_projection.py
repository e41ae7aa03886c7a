r"""The reduced terms of a chain at rest shape (:math:`q_f = 0`), projected from the assembled multibody model.

The composite controller's slow law needs, at every control step, the reduced mass matrix
:math:`M_L(z)` and velocity terms :math:`h(z, \dot z)` of the arm with its links undeformed
(:math:`q_f = \dot q_f = 0`), in the reduced coordinates of
:class:`~flexarm_env.model.chain_lagrange.ChainLagrangeModel`,
:math:`z = (\theta_1 \dots \theta_n, q_f)`. :class:`RigidChainTerms` computes them from one
evaluation of the compiled multibody kernel instead of the reduced model's complex-step
derivatives: with the links' frame angles
:math:`\alpha_k = \sum_{j \le k}\theta_j + \sum_{j<k}\phi_j'(L_j)^T q_j` and the modal coordinates as
the independent coordinates (a constant map :math:`T_i` from :math:`z`), the dependent ones
(the frame origins) follow from the constraints, :math:`\varphi_{q,d}\,\dot q_d = -\varphi_{q,i}\,\dot q_i`,
so :math:`\dot q = T \dot z` with :math:`T_d = -\varphi_{q,d}^{-1}\varphi_{q,i} T_i`, and
:math:`\ddot q = T\ddot z + g` with :math:`g_d = \varphi_{q,d}^{-1}\gamma`, :math:`g_i = 0`. Projecting
:math:`M\ddot q + Kq + \varphi_q^T\lambda = Q_v + B u` with :math:`T^T` (which annihilates
:math:`\varphi_q^T\lambda`; :math:`T^T B u` is the joint torques on the :math:`\theta` rows):

.. math::  M_L = T^T M T, \qquad h = T^T (Q_v - M g) \quad (K q = 0 \text{ at } q_f = 0).

They equal the reduced model's to 1e-14 (``tests/model/test_chain_projection.py``), at about a
sixth of its cost.
"""

from __future__ import annotations

import numpy as np

from .chain import as_chain, chain_arm

__all__ = ["RigidChainTerms"]


class RigidChainTerms:
    """(M_L, h) of a chain with its links undeformed, from its multibody model (module docstring).

    ``params``: a :class:`~flexarm_env.model.chain.ChainParameters` or an arm description; the
    reduced coordinates are ``ChainLagrangeModel(params)``'s.
    """

    def __init__(self, params):
        p = self.params = as_chain(params)
        s = self.system = chain_arm(p)
        nj = self.n_joints = p.n_links
        self.i_theta = [s.coordinate_index(f"{link}.theta") for link in p.links]
        self.i_origin = [[s.coordinate_index(f"{link}.R_x"), s.coordinate_index(f"{link}.R_y")] for link in p.links]
        flex = s.modal_indices()
        self.independent = np.array([*self.i_theta, *flex])
        self.dependent = np.array([i for i in range(s.n_coordinates) if i not in set(self.independent.tolist())])
        slopes = [s.point_data(link, L).psi for link, L in zip(p.links, p.lengths, strict=True)]
        self.n = nj + len(flex)
        T = np.zeros((len(self.independent), self.n))  # d(alpha, q_f)/dz: constant
        first = np.concatenate([[nj], nj + np.cumsum(p.n_modes)]).astype(int)
        for k in range(nj):
            T[k, :k + 1] = 1.0
            for j in range(k):
                T[k, first[j]:first[j + 1]] = slopes[j]
        T[nj:, nj:] = np.eye(self.n - nj)
        self.T_independent = T

    def state(self, angles, rates) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the multibody arm at joint angles and rates, links undeformed and not bending."""
        s = self.system
        q, qd = np.zeros(s.n_coordinates), np.zeros(s.n_coordinates)
        alpha, omega = np.cumsum(angles), np.cumsum(rates)
        origin, velocity = np.zeros(2), np.zeros(2)
        for k in range(self.n_joints):
            if k:
                L, a, w = self.params.lengths[k - 1], alpha[k - 1], omega[k - 1]
                origin = origin + L * np.array([np.cos(a), np.sin(a)])
                velocity = velocity + L * w * np.array([-np.sin(a), np.cos(a)])
            q[self.i_theta[k]], qd[self.i_theta[k]] = alpha[k], omega[k]
            q[self.i_origin[k]], qd[self.i_origin[k]] = origin, velocity
        return q, qd

    def terms(self, angles, rates) -> tuple[np.ndarray, np.ndarray]:
        """(M_L (n, n), h (n,)) at joint angles and rates [rad, rad/s], q_f = q_f' = 0."""
        q, qd = self.state(np.asarray(angles, dtype=float), np.asarray(rates, dtype=float))
        e = self.system.evaluate(q, qd, tangents=False)
        dependent, independent = self.dependent, self.independent
        phi_d = e.phi_q[:, dependent]
        T = np.zeros((self.system.n_coordinates, self.n))
        T[independent] = self.T_independent
        T[dependent] = -np.linalg.solve(phi_d, e.phi_q[:, independent] @ self.T_independent)
        g = np.zeros(self.system.n_coordinates)
        g[dependent] = np.linalg.solve(phi_d, e.gamma)
        # e.f = K q - Q_v, and K q = 0 with the links undeformed
        return T.T @ e.M @ T, T.T @ (-e.f - e.M @ g)
