r"""Readable reference for the kernel: M and Q_v straight from the material points.

Nothing here uses the inertia shape integrals. Every body is a set of material points
(Gauss points of each beam with their mass, its lumped attachments, rigid bodies at their
centre of mass) whose inertial velocity is

.. math::

    \dot r = \dot R + \dot\theta A \tilde J \bar u + A \dot{\bar u}, \qquad
    \bar u = [x - \tfrac12 q_f^T H(x) q_f,\ \phi(x)^T q_f],

so the exact mass matrix is :math:`\sum_p m_p J_p^T J_p + \sum_p J_{r,p} j_p^T j_p` with the
velocity Jacobians :math:`J_p = \partial\dot r_p/\partial\dot q` and the cross-section rates
:math:`j_p = \partial(\dot\theta + \phi'^T\dot q_f)/\partial\dot q`. The model keeps the
kinetic energy to second order in the deformation :math:`(q_f, \dot q_f)`; that truncation is
taken exactly: scaling the deformation by :math:`\varepsilon` makes every entry a polynomial
of degree four in :math:`\varepsilon`, and five samples give its coefficients. :math:`Q_v`
then follows eq. 4 with central differences of :math:`M`. Slow, for tests only.
"""

from __future__ import annotations

import numpy as np

from .beam import span_quadrature
from .system import MultibodySystem

__all__ = ["ReferenceEnergy"]

_EPS = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
_VANDER_INV = np.linalg.inv(np.vander(_EPS, 5, increasing=True))
_JT = np.array([[0.0, -1.0], [1.0, 0.0]])


class ReferenceEnergy:
    def __init__(self, system: MultibodySystem, n_panels: int = 12, order: int = 12):
        self.system = system
        self.bodies = []
        stiff = system.geometric_stiffening
        for b, name in enumerate(system.body_names):
            beam = system.beams.get(name)
            if beam is None:
                self.bodies.append((b, None))
                continue
            x, w = span_quadrature(0.0, beam.length, n_panels, order)
            mass = beam.mass / beam.length * w
            inertia = np.zeros_like(x)
            for att in system.attachments.get(name, []):
                x = np.append(x, att.x)
                mass = np.append(mass, att.mass)
                inertia = np.append(inertia, att.inertia)
            k = beam.n_modes
            H = np.array([beam.slope_integral(xi) for xi in x]) if stiff else np.zeros((x.size, k, k))
            pts = dict(x=x, m=mass, J=inertia, phi=beam.modes.shape(x, 0).T, dphi=beam.modes.shape(x, 1).T, H=H)
            self.bodies.append((b, pts))
        self._flex = np.zeros(system.n_coordinates, dtype=bool)
        for b in range(len(system.body_names)):
            f0, k = system.model.body_f[b], system.model.body_nm[b]
            self._flex[f0 : f0 + k] = True

    def _mass_matrix_exact(self, q):
        n = self.system.n_coordinates
        M = np.zeros((n, n))
        for b, pts in self.bodies:
            r = 3 * b
            if pts is None:  # rigid body, frame at its centre of mass
                inv = self.system.invariants[b]
                M[r, r] += inv.mass
                M[r + 1, r + 1] += inv.mass
                M[r + 2, r + 2] += inv.J0
                continue
            f0 = self.system.model.body_f[b]
            k = pts["phi"].shape[1]
            qf = q[f0 : f0 + k]
            th = q[r + 2]
            A = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
            P = pts["x"].size
            Hq = pts["H"] @ qf  # (P, k)
            u = np.stack([pts["x"] - 0.5 * Hq @ qf, pts["phi"] @ qf], axis=1)  # (P, 2)
            Jp = np.zeros((P, 2, n))
            Jp[:, :, r : r + 2] = np.eye(2)
            Jp[:, :, r + 2] = u @ (A @ _JT).T
            D = np.stack([-Hq, pts["phi"]], axis=1)  # (P, 2, k)
            Jp[:, :, f0 : f0 + k] = np.einsum("ij,pjk->pik", A, D)
            M += np.einsum("p,pin,pim->nm", pts["m"], Jp, Jp)
            jr = np.zeros((P, n))
            jr[:, r + 2] = 1.0
            jr[:, f0 : f0 + k] = pts["dphi"]
            M += np.einsum("p,pn,pm->nm", pts["J"], jr, jr)
        return M

    def mass_matrix(self, q):
        """Mass matrix of the kinetic energy truncated to second order in the deformation."""
        q = np.asarray(q, dtype=float)
        samples = []
        for e in _EPS:
            s = np.where(self._flex, e, 1.0)
            samples.append(s[:, None] * self._mass_matrix_exact(q * s) * s[None, :])
        coeffs = np.tensordot(_VANDER_INV, np.array(samples), axes=1)
        return coeffs[0] + coeffs[1] + coeffs[2]

    def kinetic_energy(self, q, qd):
        qd = np.asarray(qd, dtype=float)
        return 0.5 * qd @ self.mass_matrix(q) @ qd

    def quadratic_velocity_vector(self, q, qd, h=1e-6):
        """Eq. 4: Q_v = -dM/dt qd + 1/2 d/dq (qd^T M qd)."""
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        n = self.system.n_coordinates
        dM = []
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            dM.append((self.mass_matrix(q + e) - self.mass_matrix(q - e)) / (2 * h))
        Mdot = sum(dM[k] * qd[k] for k in range(n))
        grad = np.array([qd @ dM[k] @ qd for k in range(n)])
        return -Mdot @ qd + 0.5 * grad
