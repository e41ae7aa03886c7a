r"""The Lagrange (ODE) model of a flexible chain: the reference the multibody model is checked against.

Reduced coordinates :math:`z = (\theta_1 \dots \theta_n, q_1 \dots q_n)`: the joint angles
(joint k's relative to link k-1's tip cross-section) and the modal coordinates of the same
clamped-mass modes as :func:`~flexarm_env.model.chain.chain_arm`
(:func:`~flexarm_env.model.chain.link_mode_bases`). Link 1's frame sits at the shoulder at
angle :math:`\alpha_1 = \theta_1`; link k's frame at link k-1's deformed tip,

.. math::

    R_k = R_{k-1} + A(\alpha_{k-1}) \begin{bmatrix} L_{k-1} - \tfrac12 q_{k-1}^T H_{k-1}(L_{k-1}) q_{k-1} \\
    \phi_{k-1}(L_{k-1})^T q_{k-1} \end{bmatrix}, \qquad
    \alpha_k = \alpha_{k-1} + \phi_{k-1}'(L_{k-1})^T q_{k-1} + \theta_k .

Each link's kinetic energy (with what rides on it: hub 1 or joint k's rotor at its root,
joint k+1's motor and stator or the payload at its tip) is the floating-frame energy kept to
second order in the link's own modal coordinates, the assumption of
:mod:`flexarm_env.model.bodies`; the rotors and stators turn with their cross-sections. With
:math:`T = \tfrac12 \dot z^T M_L(z) \dot z`, :math:`M_L = \sum_k J_k^T M_k J_k` (link k's
quadratic form in its frame velocities :math:`(\dot R_k, \dot\alpha_k, \dot q_k)`, and
:math:`J_k = \partial(R_k, \alpha_k, q_k)/\partial z`, built link by link from the frame map
above), Lagrange's equations are

.. math::

    M_L \ddot z = \tau_z - \dot M_L \dot z + \tfrac12 \partial_z(\dot z^T M_L \dot z) - K z,
    \qquad \tau_z = (\tau_1 \dots \tau_n, 0 \dots 0),

joint k's torque doing work on its relative angle :math:`\theta_k` only. The derivatives of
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
from .chain import as_chain, link_mode_bases

__all__ = ["ChainLagrangeModel", "LinkIntegrals"]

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


def _riders(p, k: int):
    """(x [m], mass [kg], inertia [kg m^2]) riding on link k (0-based): its root's rotor, its tip's motor or payload."""
    root = (0.0, 0.0, p.hub_inertia if k == 0 else p.rotor_inertias[k - 1])
    if k < p.n_links - 1:
        tip = (p.lengths[k], p.joint_masses[k], p.stator_inertias[k])
    else:
        tip = (p.lengths[k], p.payload_mass, p.payload_inertia)
    return [root, tip]


class ChainLagrangeModel:
    """ODE of a flexible chain in z = (joint angles, modal coordinates of each link); see the module docstring.

    ``params``: a :class:`~flexarm_env.model.chain.ChainParameters` or an arm description
    (:class:`~flexarm_env.model.arms.TwoLinkParameters`).
    """

    def __init__(self, params):
        p = as_chain(params)
        self.params = p
        self.n_links = nl = p.n_links
        self.n_modes = p.n_modes
        self.links = [LinkIntegrals.compute(modes, _riders(p, k), p.geometric_stiffening)
                      for k, modes in enumerate(link_mode_bases(p))]
        first = nl + np.concatenate([[0], np.cumsum(p.n_modes)]).astype(int)
        #: where each link's modal coordinates sit in z
        self.modal_slices = [slice(int(first[k]), int(first[k + 1])) for k in range(nl)]
        self.n = int(first[-1])
        self.K = np.zeros((self.n, self.n))
        for link, sl in zip(self.links, self.modal_slices, strict=True):
            self.K[sl, sl] = link.K

    @property
    def n_states(self) -> int:
        return 2 * self.n

    def split(self, z) -> tuple[np.ndarray, list[np.ndarray]]:
        """(joint angles (..., n_links), [modal coordinates of each link (..., n_k)]) of z."""
        z = np.asarray(z)
        return z[..., :self.n_links], [z[..., sl] for sl in self.modal_slices]

    def _tip_offset(self, k: int, q):
        """(u_x, u_y, du_x/dq) of link k's deformed tip in its frame; batched, complex-safe."""
        link = self.links[k]
        ux = self.params.lengths[k] - 0.5 * np.einsum("...i,ij,...j->...", q, link.H_tip, q)
        return ux, q @ link.tip, -(q @ link.H_tip)

    def frames(self, z) -> list[tuple[np.ndarray, np.ndarray]]:
        """[(R_k (..., 2), alpha_k)] of every link: its frame origin [m] and angle [rad]."""
        angles, qs = self.split(z)
        R = np.zeros(np.shape(z)[:-1] + (2,), dtype=np.result_type(z, float))
        alpha = angles[..., 0]
        out = [(R, alpha)]
        for k in range(1, self.n_links):
            ux, uy, _ = self._tip_offset(k - 1, qs[k - 1])
            c, s = np.cos(alpha), np.sin(alpha)
            R = R + np.stack([c * ux - s * uy, s * ux + c * uy], axis=-1)
            alpha = alpha + qs[k - 1] @ self.links[k - 1].slope + angles[..., k]
            out.append((R, alpha))
        return out

    def _frame_coordinates(self, z, k: int):
        """Link k's (R_x, R_y, alpha, q_k) as one vector (complex-safe)."""
        R, alpha = self.frames(z)[k]
        return np.concatenate([R, np.asarray(alpha)[..., None], np.asarray(z)[..., self.modal_slices[k]]], axis=-1)

    def frame_jacobians(self, z) -> list[np.ndarray]:
        """[J_k = d(R_k, alpha_k, q_k)/dz (..., 3 + n_k, n)] written out link by link; complex-safe."""
        z = np.asarray(z)
        angles, qs = self.split(z)
        dtype = np.result_type(z, float)
        lead = z.shape[:-1]
        dR = np.zeros(lead + (2, self.n), dtype=dtype)
        dalpha = np.zeros(lead + (self.n,), dtype=dtype)
        dalpha[..., 0] = 1.0
        alpha = angles[..., 0]
        out = []
        for k in range(self.n_links):
            if k:
                ux, uy, dux = self._tip_offset(k - 1, qs[k - 1])
                c, s = np.cos(alpha), np.sin(alpha)
                sl = self.modal_slices[k - 1]
                tip = self.links[k - 1].tip
                dR = dR.copy()
                dR[..., 0, :] += (-s * ux - c * uy)[..., None] * dalpha
                dR[..., 1, :] += (c * ux - s * uy)[..., None] * dalpha
                dR[..., 0, sl] += c[..., None] * dux - s[..., None] * tip
                dR[..., 1, sl] += s[..., None] * dux + c[..., None] * tip
                alpha = alpha + qs[k - 1] @ self.links[k - 1].slope + angles[..., k]
                dalpha = dalpha.copy()
                dalpha[..., sl] += self.links[k - 1].slope
                dalpha[..., k] += 1.0
            nk = self.n_modes[k]
            J = np.zeros(lead + (3 + nk, self.n), dtype=dtype)
            J[..., 0:2, :] = dR
            J[..., 2, :] = dalpha
            J[..., 3:, self.modal_slices[k]] = np.eye(nk)
            out.append(J)
        return out

    def frame_jacobian_by_complex_step(self, z, k: int) -> np.ndarray:
        """d(R_k, alpha_k, q_k)/dz of the frame map itself (the check of :meth:`frame_jacobians`)."""
        zc = np.asarray(z, dtype=complex) + 1j * COMPLEX_STEP * np.eye(self.n)
        return (self._frame_coordinates(zc, k).imag / COMPLEX_STEP).T

    def mass_matrix(self, z) -> np.ndarray:
        """M_L(z), symmetric positive definite [kg m^2, kg m, kg]; batched over leading axes of z."""
        z = np.asarray(z)
        M = np.zeros(z.shape[:-1] + (self.n, self.n), dtype=np.result_type(z, float))
        _, qs = self.split(z)
        for link, (_, alpha), J, q in zip(self.links, self.frames(z), self.frame_jacobians(z), qs, strict=True):
            M += np.swapaxes(J, -1, -2) @ link.frame_mass_matrix(alpha, q) @ J
        return M

    def mass_matrix_and_velocity_terms(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(M_L(z), h) at state x = [z, z']: h = -dM_L/dt z' + 1/2 d(z'^T M_L z')/dz, the velocity terms
        of Lagrange's equations (M_L z'' = tau_z + h - K z). One batched complex-step evaluation gives
        both: its real part is M_L, its imaginary parts the derivatives."""
        n = self.n
        z, v = x[:n], x[n:]
        Mc = self.mass_matrix(np.asarray(z, dtype=complex) + 1j * COMPLEX_STEP * np.eye(n))
        dM = Mc.imag / COMPLEX_STEP  # dM[k] = dM_L/dz_k
        h = -np.einsum("kij,k,j->i", dM, v, v) + 0.5 * np.einsum("kij,i,j->k", dM, v, v)
        return np.ascontiguousarray(Mc[0].real), h

    def accelerations(self, x, tau) -> np.ndarray:
        """z'' at state x = [z, z'] under the joint torques tau (shoulder first) [N m]."""
        M, f = self.mass_matrix_and_velocity_terms(x)
        f = f - self.K @ x[:self.n]
        f[:self.n_links] += tau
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

    def tip_deflections(self, z) -> tuple[float, ...]:
        """Each link's tip deflection in its own frame, phi(L)^T q [m]."""
        _, qs = self.split(z)
        return tuple(float(link.tip @ q) for link, q in zip(self.links, qs, strict=True))

    def tip_position(self, z) -> np.ndarray:
        """The payload's position [m]."""
        R, alpha = self.frames(z)[-1]
        ux, uy, _ = self._tip_offset(self.n_links - 1, self.split(z)[1][-1])
        c, s = np.cos(alpha), np.sin(alpha)
        return R + np.array([c * ux - s * uy, s * ux + c * uy])

    # -- the multibody model's state, and back -------------------------------------
    def _modal_names(self):
        return [f"link{k + 1}.q{i + 1}" for k in range(self.n_links) for i in range(self.n_modes[k])]

    def multibody_state(self, system, x) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the assembled arm ``system`` (:func:`~flexarm_env.model.chain.chain_arm`,
        the same parameters) at this model's state ``x``, assembled to its constraints."""
        x = np.asarray(x, dtype=float)
        z, v = x[:self.n], x[self.n:]
        nl = self.n_links
        angles = [system.coordinate_index(f"link{k + 1}.theta") for k in range(nl)]
        idx = angles + [system.coordinate_index(c) for c in self._modal_names()]
        q, qd = np.zeros(system.n_coordinates), np.zeros(system.n_coordinates)
        frames, jacobians = self.frames(z), self.frame_jacobians(z)
        q[idx] = np.r_[[alpha for _, alpha in frames], z[nl:]]
        qd[idx] = np.r_[[J[2] @ v for J in jacobians], v[nl:]]
        for k in range(1, nl):  # a good first guess of the dependent frame origins
            for axis in range(2):
                i = system.coordinate_index(f"link{k + 1}.{('R_x', 'R_y')[axis]}")
                q[i] = frames[k][0][axis]
                qd[i] = jacobians[k][axis] @ v
        return system.assemble(q, qd, idx)

    def reduced_state(self, system, q, qd) -> np.ndarray:
        """This model's state x of the arm ``system``'s (q, qd)."""
        modal = [system.coordinate_index(c) for c in self._modal_names()]
        joints = [system.joint_angle(name, q, qd) for name in self.params.joints]
        return np.r_[[a for a, _ in joints], np.asarray(q)[modal], [r for _, r in joints], np.asarray(qd)[modal]]
