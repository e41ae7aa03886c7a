r"""The Lagrange (ODE) model of the two-link arm: the reference the multibody model is checked against.

Reduced coordinates :math:`z = (\theta_1, \theta_2, q_1, q_2)`: the shoulder angle, the
elbow angle (link 2's root relative to link 1's tip cross-section) and the modal
coordinates of the same clamped-mass modes as :func:`~flexarm_env.model.two_link.two_link_arm`
(:func:`~flexarm_env.model.two_link.link_mode_bases`). Link 1's frame sits at the shoulder
at angle :math:`\alpha_1 = \theta_1`; link 2's frame at link 1's deformed tip,

.. math::

    R_2 = A(\theta_1) \begin{bmatrix} L_1 - \tfrac12 q_1^T H_1(L_1) q_1 \\ \phi_1(L_1)^T q_1
    \end{bmatrix}, \qquad \alpha_2 = \theta_1 + \phi_1'(L_1)^T q_1 + \theta_2 .

Each link's kinetic energy (hub 1 with link 1; the joint-2 stator and mass at its tip; the
joint-2 rotor and the payload with link 2) is the floating-frame energy kept to second order
in the link's own modal coordinates, the assumption of
:mod:`flexarm_env.model.bodies`; the rotors and stator turn with their cross-sections. With
:math:`T = \tfrac12 \dot z^T M_L(z) \dot z`, :math:`M_L = \sum_b J_b^T M_b J_b` (the link's
quadratic form in its frame velocities :math:`(\dot R_b, \dot\alpha_b, \dot q_b)`, and
:math:`J_b = \partial(R_b, \alpha_b, q_b)/\partial z`), Lagrange's equations are

.. math::

    M_L \ddot z = \tau_z - \dot M_L \dot z + \tfrac12 \partial_z(\dot z^T M_L \dot z) - K z,
    \qquad \tau_z = (\tau_1, \tau_2, 0, 0),

the elbow torque doing work on the relative angle :math:`\theta_2` only. The derivatives of
:math:`M_L` are taken by complex-step differentiation (exact to rounding, no step to tune),
and the modal integrals are computed here by a quadrature of their own. So this model shares
with the multibody one only the mode shapes: not its invariants, its closed-form
quadratic-velocity vector and tangents, its joints, constraints or multipliers, nor its
integrators. First-order state ``x = [z, dz/dt]``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import integrate

from .beam import BeamModes
from .two_link import TwoLinkParameters, link_mode_bases

__all__ = ["TwoLinkLagrangeModel", "LinkIntegrals"]

#: Complex step [-]: the imaginary part carries the derivative to rounding for any step this small.
COMPLEX_STEP = 1e-30


@dataclasses.dataclass(frozen=True)
class LinkIntegrals:
    """One link with what rides on it, in its frame (n = its modes): the second-order energy's integrals.

    mass; c0 = int x dm; J0 = int x^2 dm + rotary inertias; phibar = int phi dm;
    Hbar = int H(x) dm; s = int x phi dm + sum J_a phi'(x_a); M_tt = int phi phi^T dm;
    M_ff = M_tt + sum J_a phi' phi'^T; G = int x H(x) dm; K = int EI phi'' phi''^T dx;
    tip: phi(L), slope: phi'(L), H_tip: H(L).
    """

    mass: float
    c0: float
    J0: float
    phibar: np.ndarray
    Hbar: np.ndarray
    s: np.ndarray
    M_tt: np.ndarray
    M_ff: np.ndarray
    G: np.ndarray
    K: np.ndarray
    tip: np.ndarray
    slope: np.ndarray
    H_tip: np.ndarray

    @staticmethod
    def compute(modes: BeamModes, points, stiffening: bool, order: int = 48, panels: int = 8) -> LinkIntegrals:
        """``points``: (x [m], mass [kg], inertia [kg m^2]) riding on the link; nested Gauss-Legendre."""
        L, rho = modes.length, modes.linear_density
        g, gw = np.polynomial.legendre.leggauss(order)

        def nodes(a, b):
            edges = np.linspace(a, b, panels + 1)
            h = 0.5 * np.diff(edges)
            m = 0.5 * (edges[1:] + edges[:-1])
            return (m[:, None] + h[:, None] * g).ravel(), (h[:, None] * gw).ravel()

        def H_at(x):  # int_0^x phi' phi'^T, by its own quadrature
            if x <= 0.0:
                return np.zeros((modes.n_modes,) * 2)
            s, w = nodes(0.0, x)
            d1 = modes.shape(s, 1)
            return np.einsum("ik,jk,k->ij", d1, d1, w)

        x, w = nodes(0.0, L)
        phi, d2 = modes.shape(x, 0), modes.shape(x, 2)
        Hx = np.array([H_at(xk) for xk in x])  # (N, n, n)
        dm = rho * w
        mass = float(dm.sum())
        c0 = float(dm @ x)
        J0 = float(dm @ x**2)
        phibar = phi @ dm
        s = phi @ (dm * x)
        M_tt = np.einsum("ik,jk,k->ij", phi, phi, dm)
        Hbar = np.einsum("kij,k->ij", Hx, dm)
        G = np.einsum("kij,k->ij", Hx, dm * x)
        rot = np.zeros_like(M_tt)
        for xa, ma, Ja in points:
            p, dp, Ha = modes.shape(xa, 0)[:, 0], modes.shape(xa, 1)[:, 0], H_at(xa)
            mass += ma
            c0 += ma * xa
            J0 += ma * xa**2 + Ja
            phibar = phibar + ma * p
            s = s + ma * xa * p + Ja * dp
            M_tt = M_tt + ma * np.outer(p, p)
            rot = rot + Ja * np.outer(dp, dp)
            Hbar = Hbar + ma * Ha
            G = G + ma * xa * Ha
        H_tip = H_at(L)
        if not stiffening:
            Hbar, G, H_tip = np.zeros_like(Hbar), np.zeros_like(G), np.zeros_like(H_tip)
        K = np.einsum("ik,jk,k->ij", d2, d2, modes.flexural_rigidity * w)
        return LinkIntegrals(mass, c0, J0, phibar, Hbar, s, M_tt, M_tt + rot, G, K,
                             modes.shape(L, 0)[:, 0], modes.shape(L, 1)[:, 0], H_tip)

    def frame_mass_matrix(self, alpha, q):
        """The link's quadratic form in (R_x', R_y', alpha', q') at (alpha, q); batched over
        leading axes of ``alpha`` (B,) and ``q`` (B, n), complex-safe (complex steps)."""
        alpha = np.asarray(alpha)
        q = np.asarray(q)
        n = len(self.phibar)
        dtype = np.result_type(alpha, q, float)
        M = np.zeros(alpha.shape + (3 + n, 3 + n), dtype=dtype)
        c, s = np.cos(alpha), np.sin(alpha)
        Hq = q @ self.Hbar
        cx = self.c0 - 0.5 * np.einsum("...i,...i->...", q, Hq)  # first moment c(q) [kg m]
        cy = q @ self.phibar
        M[..., 0, 0] = M[..., 1, 1] = self.mass
        M[..., 0, 2] = -c * cy - s * cx  # A J c
        M[..., 1, 2] = -s * cy + c * cx
        M[..., 0, 3:] = -c[..., None] * Hq - s[..., None] * self.phibar  # A dc/dq
        M[..., 1, 3:] = -s[..., None] * Hq + c[..., None] * self.phibar
        M[..., 2, 2] = self.J0 + np.einsum("...i,ij,...j->...", q, self.M_tt - self.G, q)
        M[..., 2, 3:] = self.s
        M[..., 3:, 3:] = self.M_ff
        M[..., 2:, 0:2] = np.swapaxes(M[..., 0:2, 2:], -1, -2)
        M[..., 3:, 2] = self.s
        return M


class TwoLinkLagrangeModel:
    """ODE of the two-link arm in z = (theta1, theta2, q1, q2); see the module docstring."""

    def __init__(self, params: TwoLinkParameters = TwoLinkParameters()):
        self.params = params
        p = params
        modes1, modes2 = link_mode_bases(p)
        self.n1, self.n2 = p.n_modes
        L1, L2 = p.link1_length, p.link2_length
        # hub 1 at link 1's root, the joint-2 mass and stator at its tip;
        # the rotor at link 2's root, the payload at its tip
        self.link1 = LinkIntegrals.compute(modes1, [(0.0, 0.0, p.hub_inertia), (L1, p.joint2_mass, p.stator_inertia)],
                                           p.geometric_stiffening)
        self.link2 = LinkIntegrals.compute(modes2, [(0.0, 0.0, p.rotor2_inertia),
                                                    (L2, p.payload_mass, p.payload_inertia)], p.geometric_stiffening)
        self.n = 2 + self.n1 + self.n2
        self.K = np.zeros((self.n, self.n))
        self.K[2:2 + self.n1, 2:2 + self.n1] = self.link1.K
        self.K[2 + self.n1:, 2 + self.n1:] = self.link2.K

    @property
    def n_states(self) -> int:
        return 2 * self.n

    def split(self, z):
        """(theta1, theta2, q1, q2) of a coordinate vector z."""
        return z[0], z[1], z[2:2 + self.n1], z[2 + self.n1:]

    def link2_frame(self, z):
        """(R_2 (..., 2), alpha_2): link 2's frame origin (link 1's deformed tip) [m] and angle [rad]."""
        z = np.asarray(z)
        th1, th2, q1 = z[..., 0], z[..., 1], z[..., 2:2 + self.n1]
        l1 = self.link1
        c, s = np.cos(th1), np.sin(th1)
        ux = self.params.link1_length - 0.5 * np.einsum("...i,ij,...j->...", q1, l1.H_tip, q1)
        uy = q1 @ l1.tip
        return np.stack([c * ux - s * uy, s * ux + c * uy], axis=-1), th1 + q1 @ l1.slope + th2

    def _frame_coordinates(self, z):
        """Link 2's (R_x, R_y, alpha, q2) as one vector (complex-safe)."""
        R, alpha = self.link2_frame(z)
        return np.concatenate([R, np.asarray(alpha)[..., None], np.asarray(z)[..., 2 + self.n1:]], axis=-1)

    def frame_jacobian(self, z) -> np.ndarray:
        """J_2 = d(R_2, alpha_2, q2)/dz written out, (..., 3 + n2, n); complex-safe."""
        z = np.asarray(z)
        th1, q1 = z[..., 0], z[..., 2:2 + self.n1]
        n, n1, l1 = self.n, self.n1, self.link1
        c, s = np.cos(th1), np.sin(th1)
        ux = self.params.link1_length - 0.5 * np.einsum("...i,ij,...j->...", q1, l1.H_tip, q1)
        uy = q1 @ l1.tip
        dux = -(q1 @ l1.H_tip)
        J = np.zeros(z.shape[:-1] + (3 + self.n2, n), dtype=np.result_type(z, float))
        J[..., 0, 0] = -s * ux - c * uy
        J[..., 1, 0] = c * ux - s * uy
        J[..., 0, 2:2 + n1] = c[..., None] * dux - s[..., None] * l1.tip
        J[..., 1, 2:2 + n1] = s[..., None] * dux + c[..., None] * l1.tip
        J[..., 2, 0] = J[..., 2, 1] = 1.0
        J[..., 2, 2:2 + n1] = l1.slope
        J[..., 3:, 2 + n1:] = np.eye(self.n2)
        return J

    def frame_jacobian_by_complex_step(self, z) -> np.ndarray:
        """d(R_2, alpha_2, q2)/dz of the frame map itself (the check of :meth:`frame_jacobian`)."""
        zc = np.asarray(z, dtype=complex) + 1j * COMPLEX_STEP * np.eye(self.n)
        return (self._frame_coordinates(zc).imag / COMPLEX_STEP).T

    def mass_matrix(self, z) -> np.ndarray:
        """M_L(z), symmetric positive definite [kg m^2, kg m, kg]; batched over leading axes of z."""
        z = np.asarray(z)
        n1 = self.n1
        M = np.zeros(z.shape[:-1] + (self.n, self.n), dtype=np.result_type(z, float))
        th1, q1, q2 = z[..., 0], z[..., 2:2 + n1], z[..., 2 + n1:]
        # link 1: frame fixed at the shoulder (R_1 = 0), alpha_1 = theta1, its modes
        idx1 = np.r_[0, 2:2 + n1]
        M[..., idx1[:, None], idx1] = self.link1.frame_mass_matrix(th1, q1)[..., 2:, 2:]
        # link 2, through its frame map
        J = self.frame_jacobian(z)
        _, alpha2 = self.link2_frame(z)
        M += np.swapaxes(J, -1, -2) @ self.link2.frame_mass_matrix(alpha2, q2) @ J
        return M

    def _mass_matrix_derivatives(self, z) -> np.ndarray:
        """dM_L/dz_k, (n, n, n), by complex steps (all n in one batched evaluation)."""
        zc = np.asarray(z, dtype=complex) + 1j * COMPLEX_STEP * np.eye(self.n)
        return self.mass_matrix(zc).imag / COMPLEX_STEP

    def accelerations(self, x, tau) -> np.ndarray:
        """z'' at state x = [z, z'] under joint torques tau = (shoulder, elbow) [N m]."""
        n = self.n
        z, v = x[:n], x[n:]
        M = self.mass_matrix(z)
        dM = self._mass_matrix_derivatives(z)  # dM[k] = dM_L/dz_k
        Mdot_v = np.einsum("kij,k,j->i", dM, v, v)
        dT = 0.5 * np.einsum("kij,i,j->k", dM, v, v)
        f = -Mdot_v + dT - self.K @ z
        f[0] += tau[0]
        f[1] += tau[1]
        return np.linalg.solve(M, f)

    def rhs(self, t, x, torque) -> np.ndarray:
        """dx/dt with tau = torque(t), for :func:`scipy.integrate.solve_ivp`."""
        return np.concatenate([x[self.n:], self.accelerations(x, np.asarray(torque(t), dtype=float))])

    def simulate(self, torque, t_eval, x0=None, method="DOP853", rtol=1e-11, atol=1e-13):
        """solve_ivp from x0 (default rest) with tau = torque(t); returns the (len(t_eval), n_states) states."""
        x0 = np.zeros(self.n_states) if x0 is None else np.asarray(x0, dtype=float)
        sol = integrate.solve_ivp(self.rhs, (t_eval[0], t_eval[-1]), x0, method=method, t_eval=t_eval,
                                  rtol=rtol, atol=atol, args=(torque,))
        if not sol.success:
            raise RuntimeError(f"the Lagrange reference failed: {sol.message}")
        return sol.y.T

    def energy(self, x) -> tuple[float, float]:
        """(kinetic, strain) [J]."""
        z, v = x[:self.n], x[self.n:]
        return 0.5 * v @ self.mass_matrix(z) @ v, 0.5 * z @ self.K @ z

    def angular_momentum(self, x) -> float:
        """About the shoulder [kg m^2/s]: dT/d(theta1') (theta1 is cyclic)."""
        z, v = x[:self.n], x[self.n:]
        return float(self.mass_matrix(z)[0] @ v)

    def tip_deflections(self, z) -> tuple[float, float]:
        """Each link's tip deflection in its own frame, phi(L)^T q [m]."""
        _, _, q1, q2 = self.split(z)
        return float(self.link1.tip @ q1), float(self.link2.tip @ q2)

    def tip_position(self, z) -> np.ndarray:
        """The payload's position [m]."""
        R, alpha = self.link2_frame(z)
        q2 = self.split(z)[3]
        ux = self.params.link2_length - 0.5 * q2 @ self.link2.H_tip @ q2
        uy = self.link2.tip @ q2
        c, s = np.cos(alpha), np.sin(alpha)
        return R + np.array([c * ux - s * uy, s * ux + c * uy])

    # -- the multibody model's state, and back -------------------------------------
    def _modal_names(self):
        return [f"link1.q{i + 1}" for i in range(self.n1)] + [f"link2.q{i + 1}" for i in range(self.n2)]

    def multibody_state(self, system, x) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the assembled arm ``system`` (:func:`~flexarm_env.model.two_link.two_link_arm`,
        the same parameters) at this model's state ``x``, assembled to its constraints."""
        x = np.asarray(x, dtype=float)
        z, v = x[:self.n], x[self.n:]
        idx = [system.coordinate_index(c) for c in ["link1.theta", "link2.theta"] + self._modal_names()]
        J = self.frame_jacobian(z)
        q, qd = np.zeros(system.n_coordinates), np.zeros(system.n_coordinates)
        R, alpha = self.link2_frame(z)
        q[idx] = np.r_[z[0], alpha, z[2:]]
        qd[idx] = np.r_[v[0], J[2] @ v, v[2:]]
        for axis, value, rate in zip(("R_x", "R_y"), R, J[:2] @ v, strict=True):  # a good first guess
            q[system.coordinate_index(f"link2.{axis}")] = value
            qd[system.coordinate_index(f"link2.{axis}")] = rate
        return system.assemble(q, qd, idx)

    def reduced_state(self, system, q, qd) -> np.ndarray:
        """This model's state x of the arm ``system``'s (q, qd)."""
        from .two_link import ELBOW

        modal = [system.coordinate_index(c) for c in self._modal_names()]
        elbow, elbow_rate = system.joint_angle(ELBOW, q, qd)
        i = system.coordinate_index("link1.theta")
        return np.r_[q[i], elbow, np.asarray(q)[modal], qd[i], elbow_rate, np.asarray(qd)[modal]]
