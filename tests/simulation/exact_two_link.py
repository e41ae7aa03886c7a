r"""A geometrically exact model of the two-link arm, to measure what second-order foreshortening costs.

Each link is an inextensible Euler-Bernoulli beam whose cross-section angle is expanded in the
slopes of the same clamped-mass modes, :math:`\psi(s) = \psi_0 + a^T \phi'(s)`, and whose axis
is integrated exactly, :math:`r(s) = r_0 + \int_0^s (\cos\psi, \sin\psi)\, d\sigma`, with the
strain energy :math:`\frac12 \int EI \psi'^2 ds = \frac12 a^T K a`. The multibody model keeps
:math:`r` and the kinetic energy to second order in the modal coordinates
(:math:`u = (x - \frac12 q^T H q, \phi^T q)`); this model keeps every order, with the same modes,
stiffness and masses, so that the two differ by the geometric truncation only.

Coordinates :math:`z = (\theta_1, \theta_2, a_1, a_2)` as in
:class:`~flexarm_env.model.chain_lagrange.ChainLagrangeModel`; the axes are integrated
spectrally (24 Chebyshev nodes: 40 change the tips by 3e-12 relative), the equations of
motion come from :math:`M(z)` and its complex-step derivatives. Written for the tests, from
the mode shapes only.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import chebyshev as C
from scipy import integrate

from flexarm_env.model.chain import link_mode_bases

STEP = 1e-30  # complex step


def _chebyshev(n: int, length: float):
    """Nodes on [0, L], Clenshaw-Curtis weights, and the matrix S with (S f)(s_i) = int_0^{s_i} f."""
    k = np.arange(n + 1)
    x = -np.cos(np.pi * k / n)  # ascending on [-1, 1]
    V = C.chebvander(x, n)
    Vint = np.column_stack([C.chebval(x, C.chebint(np.eye(n + 1)[j], lbnd=-1)) for j in range(n + 1)])
    S = Vint @ np.linalg.inv(V) * (length / 2)
    w = S[-1]  # int_0^L f = last row
    return (x + 1) * length / 2, w, S


class ExactTwoLinkModel:
    """The two-link arm with geometrically exact link kinematics (see the module docstring)."""

    def __init__(self, params, nodes: int = 24):
        self.params = p = params
        self.n1, self.n2 = p.n_modes
        self.n = 2 + self.n1 + self.n2
        modes1, modes2 = link_mode_bases(p)
        self.s1, self.w1, self.S1 = _chebyshev(nodes, p.link1_length)
        self.s2, self.w2, self.S2 = _chebyshev(nodes, p.link2_length)
        self.d1 = modes1.shape(self.s1, 1)  # (n1, N) slopes
        self.d2 = modes2.shape(self.s2, 1)
        k1 = (modes1.shape(self.s1, 2) * self.w1) @ modes1.shape(self.s1, 2).T * p.link1_flexural_rigidity
        k2 = (modes2.shape(self.s2, 2) * self.w2) @ modes2.shape(self.s2, 2).T * p.link2_flexural_rigidity
        self.K = np.zeros((self.n, self.n))
        self.K[2:2 + self.n1, 2:2 + self.n1] = k1
        self.K[2 + self.n1:, 2 + self.n1:] = k2

    def _angles(self, z):
        """Cross-section angles along both links and d(angle)/dz, batched over leading axes of z:
        (psi1 (..., N), dpsi1 (..., N, n), psi2, dpsi2)."""
        n1 = self.n1
        N = self.s1.size
        psi1 = z[..., :1] + z[..., 2:2 + n1] @ self.d1
        dpsi1 = np.zeros(z.shape[:-1] + (N, self.n), dtype=np.result_type(z, float))
        dpsi1[..., 0] = 1.0
        dpsi1[..., 2:2 + n1] = self.d1.T
        root2 = psi1[..., -1:] + z[..., 1:2]  # link 2 clamped to the rotor: link 1's tip angle plus the elbow's
        psi2 = root2 + z[..., 2 + n1:] @ self.d2
        dpsi2 = np.zeros_like(dpsi1)
        dpsi2[:] = dpsi1[..., -1:, :]
        dpsi2[..., 1] = 1.0
        dpsi2[..., 2 + n1:] = self.d2.T
        return psi1, dpsi1, psi2, dpsi2

    def positions(self, z):
        """Axis points of link 1 and link 2, (N, 2) each [m]."""
        psi1, _, psi2, _ = self._angles(np.asarray(z))
        r1 = np.stack([self.S1 @ np.cos(psi1), self.S1 @ np.sin(psi1)], axis=-1)
        r2 = r1[-1] + np.stack([self.S2 @ np.cos(psi2), self.S2 @ np.sin(psi2)], axis=-1)
        return r1, r2

    @staticmethod
    def _axis_jacobian(S, psi, dpsi):
        """dr/dz along an axis, (..., N, 2, n): int_0^s (-sin psi, cos psi) dpsi/dz."""
        return np.stack([S @ (-np.sin(psi)[..., None] * dpsi), S @ (np.cos(psi)[..., None] * dpsi)], axis=-2)

    @staticmethod
    def _weighted_gram(J, w):
        """sum_k w_k J_k^T J_k over the nodes k of J (..., N, 2, n)."""
        flat = J.reshape(J.shape[:-3] + (-1, J.shape[-1]))
        weighted = (J * w[:, None, None]).reshape(flat.shape)
        return np.swapaxes(flat, -1, -2) @ weighted

    def mass_matrix(self, z):
        """M(z), batched over leading axes of z; complex-safe."""
        p = self.params
        z = np.asarray(z)
        psi1, dpsi1, psi2, dpsi2 = self._angles(z)
        J1 = self._axis_jacobian(self.S1, psi1, dpsi1)
        J2 = J1[..., -1:, :, :] + self._axis_jacobian(self.S2, psi2, dpsi2)
        M = self._weighted_gram(J1, p.link1_density * self.w1) + self._weighted_gram(J2, p.link2_density * self.w2)
        tip1, tip2 = J1[..., -1, :, :], J2[..., -1, :, :]
        M = M + p.joint2_mass * np.swapaxes(tip1, -1, -2) @ tip1 + p.payload_mass * np.swapaxes(tip2, -1, -2) @ tip2
        M[..., 0, 0] += p.hub_inertia
        for inertia, row in ((p.stator_inertia, dpsi1[..., -1, :]), (p.rotor2_inertia, dpsi2[..., 0, :]),
                             (p.payload_inertia, dpsi2[..., -1, :])):
            M = M + inertia * row[..., :, None] * row[..., None, :]
        return M

    def accelerations(self, x, tau):
        n = self.n
        z, v = x[:n], x[n:]
        M = self.mass_matrix(z)
        dM = self.mass_matrix(z.astype(complex) + 1j * STEP * np.eye(n)).imag / STEP  # dM[k] = dM/dz_k
        f = -np.einsum("kij,k,j->i", dM, v, v) + 0.5 * np.einsum("kij,i,j->k", dM, v, v) - self.K @ z
        f[0] += tau[0]
        f[1] += tau[1]
        return np.linalg.solve(M, f)

    def simulate(self, torque, t_eval, x0=None, rtol=1e-9, atol=1e-11):
        x0 = np.zeros(2 * self.n) if x0 is None else np.asarray(x0, dtype=float)

        def rhs(t, x):
            return np.concatenate([x[self.n:], self.accelerations(x, np.asarray(torque(t), dtype=float))])

        sol = integrate.solve_ivp(rhs, (t_eval[0], t_eval[-1]), x0, method="DOP853", t_eval=t_eval, rtol=rtol,
                                  atol=atol)
        assert sol.success, sol.message
        return sol.y.T

    def tip_deflections(self, z):
        """Each link's tip, transverse in its hub frame (link 1: the shoulder's; link 2: the rotor's) [m]."""
        psi1, _, psi2, _ = self._angles(np.asarray(z))
        r1, r2 = self.positions(z)
        root1, root2 = z[0], psi2[0]
        d1 = -np.sin(root1) * r1[-1, 0] + np.cos(root1) * r1[-1, 1]
        rel = r2[-1] - r1[-1]
        d2 = -np.sin(root2) * rel[0] + np.cos(root2) * rel[1]
        return float(d1), float(d2)
