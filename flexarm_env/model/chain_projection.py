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

For compiled code, :class:`RigidChainSeries` writes the same terms as finite trigonometric series
fitted once from the projection. At rest shape every point of link k moves with the links' frame angles
:math:`\alpha_j = \theta_1 + \dots + \theta_j` only through the unit vectors :math:`e(\alpha_j)`,
:math:`e^\perp(\alpha_j)` (the frame origins are sums of :math:`L_j e(\alpha_j)`, the modal
displacements lie along :math:`e^\perp(\alpha_k)`), with constant coefficients; every entry of
:math:`M_L` is an integral of inner products of such vectors, and every entry of h a sum of the same
inner products times products of two rates (:math:`Q_v`, and :math:`\gamma` through g, are quadratic in
the rates at :math:`\dot q_f = 0`). The inner products are :math:`\cos(\alpha_k - \alpha_j)` and
:math:`\pm\sin(\alpha_k - \alpha_j)`. So, exactly, with :math:`d_{jk} = \theta_{j+1} + \dots + \theta_k`
(j < k) and the basis :math:`b(\theta) = (1, \cos d_{jk}, \sin d_{jk})_{j<k}` (1 + n(n-1) functions),

.. math::  M_L(\theta) = \sum_p b_p(\theta)\, C_p, \qquad
           h(\theta, \dot\theta) = \sum_p b_p(\theta) \sum_{a \le b} D_{p,ab}\, \dot\theta_a\dot\theta_b

(the shoulder angle drops out: the arm is the same turned about the shoulder). The coefficients are
solved by least squares from the projection at 2 (1 + n(n-1)) configurations and checked at others;
the series equals the projection to 1e-14 (``tests/model/test_chain_projection.py``), evaluated in a
few hundred multiply-adds by :func:`rigid_series_terms` (compiled, for
:mod:`controllers.composite_kernel`), where one multibody evaluation and its projection take ten times
as long.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import cached_njit
from .chain import as_chain, chain_arm

__all__ = ["RigidChainTerms", "RigidChainSeries", "rigid_series_terms", "SERIES_CHECK_TOL"]

#: Largest difference between :class:`RigidChainSeries` and the projection it is fitted to, at the
#: configurations it is checked at, relative to the terms' size (else its constructor raises).
SERIES_CHECK_TOL = 1e-11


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


class RigidChainSeries:
    """(M_L, h) of a chain at rest shape as trigonometric series in the joint angles (module docstring).

    ``terms``: the :class:`RigidChainTerms` to fit (``terms(angles, rates) -> (M_L, h)``). :attr:`floats` and
    :attr:`ints` are what :func:`rigid_series_terms` reads; :meth:`terms` evaluates the series in numpy.

    Raises
    ------
    ValueError
        If the series misses the projection by more than :data:`SERIES_CHECK_TOL` at the check points
        (a model that is not a planar chain of revolute joints).
    """

    def __init__(self, terms: RigidChainTerms, seed: int = 0):
        nj, n = terms.n_joints, terms.n
        self.n_joints, self.n = nj, n
        self.pairs = [(j, k) for k in range(nj) for j in range(k)]
        self.rate_pairs = [(a, b) for a in range(nj) for b in range(a, nj)]
        n_basis = 1 + 2 * len(self.pairs)
        rng = np.random.default_rng(seed)
        samples = rng.uniform(-np.pi, np.pi, (2 * n_basis, nj))
        basis = np.array([self.basis(angles) for angles in samples])
        M, H = zip(*(self.quadratic_form(terms, angles) for angles in samples), strict=True)
        self.C = np.linalg.lstsq(basis, np.reshape(M, (len(samples), -1)), rcond=None)[0].reshape(n_basis, n, n)
        self.D = np.linalg.lstsq(basis, np.reshape(H, (len(samples), -1)), rcond=None)[0].reshape(
            n_basis, len(self.rate_pairs), n)
        self.C = 0.5 * (self.C + self.C.transpose(0, 2, 1))  # M_L is symmetric
        for _ in range(3):
            angles, rates = rng.uniform(-np.pi, np.pi, nj), rng.normal(0.0, 2.0, nj)
            (M_ref, h_ref), (M_fit, h_fit) = terms.terms(angles, rates), self.terms(angles, rates)
            size = np.abs(M_ref).max()  # h's scale: M times a rate squared (h may vanish: one link)
            miss = max(np.abs(M_fit - M_ref).max(), np.abs(h_fit - h_ref).max() / np.max(rates ** 2)) / size
            if not miss <= SERIES_CHECK_TOL:
                raise ValueError(f"the trigonometric series misses the projected terms by {miss:.1e} (relative)")
        self.floats = np.concatenate([self.C.ravel(), self.D.ravel()])
        self.ints = np.array([nj, n, len(self.pairs), len(self.rate_pairs), *np.ravel(self.pairs),
                              *np.ravel(self.rate_pairs)], dtype=np.int64)

    def basis(self, angles) -> np.ndarray:
        """(1, cos d_jk, sin d_jk for each pair j < k), d_jk = theta_{j+1} + ... + theta_k."""
        out = [1.0]
        for j, k in self.pairs:
            d = float(np.sum(angles[j + 1:k + 1]))
            out += [np.cos(d), np.sin(d)]
        return np.array(out)

    def quadratic_form(self, terms: RigidChainTerms, angles):
        """(M_L, the coefficients of h's rate products (n_rate_pairs, n)) at ``angles``: h at unit rates and
        at pairs of them (h is a quadratic form of the rates)."""
        eye = np.eye(self.n_joints)
        M, _ = terms.terms(angles, np.zeros(self.n_joints))
        single = [terms.terms(angles, eye[a])[1] for a in range(self.n_joints)]
        H = [single[a] if a == b else terms.terms(angles, eye[a] + eye[b])[1] - single[a] - single[b]
             for a, b in self.rate_pairs]
        return M, np.array(H)

    def terms(self, angles, rates) -> tuple[np.ndarray, np.ndarray]:
        """(M_L, h) from the series (numpy)."""
        b = self.basis(np.asarray(angles, dtype=float))
        products = np.array([rates[a] * rates[c] for a, c in self.rate_pairs])
        return np.tensordot(b, self.C, 1), np.tensordot(b, self.D, 1).T @ products


@cached_njit(no_cpython_wrapper=True)
def rigid_series_terms(floats, ints, angles, rates, M_L, h) -> None:
    """Fill M_L (n, n) and h (n,) from the series ``floats``, ``ints`` (:attr:`RigidChainSeries.floats`,
    :attr:`RigidChainSeries.ints`) at joint angles and rates [rad, rad/s]: the compiled
    :meth:`RigidChainSeries.terms`, for compiled callers."""
    n, n_pairs, n_rates = ints[1], ints[2], ints[3]
    n_basis = 1 + 2 * n_pairs
    C = floats[:n_basis * n * n]  # (n_basis, n, n), C-ordered
    D = floats[n_basis * n * n:n_basis * n * n + n_basis * n_rates * n]  # (n_basis, n_rates, n)
    b = np.empty(n_basis)
    b[0] = 1.0
    for p in range(n_pairs):
        d = 0.0
        for i in range(ints[4 + 2 * p] + 1, ints[5 + 2 * p] + 1):
            d += angles[i]
        b[1 + 2 * p] = math.cos(d)
        b[2 + 2 * p] = math.sin(d)
    products = np.empty(n_rates)
    for r in range(n_rates):
        products[r] = rates[ints[4 + 2 * n_pairs + 2 * r]] * rates[ints[5 + 2 * n_pairs + 2 * r]]
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for p in range(n_basis):
                acc += b[p] * C[(p * n + i) * n + j]
            M_L[i, j] = acc
            M_L[j, i] = acc
        acc = 0.0
        for p in range(n_basis):
            inner = 0.0
            for r in range(n_rates):
                inner += D[(p * n_rates + r) * n + i] * products[r]
            acc += b[p] * inner
        h[i] = acc
