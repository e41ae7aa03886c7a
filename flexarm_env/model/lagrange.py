r"""The Lagrange (ODE) model of the one-link arm: the paper's comparison model.

Reduced coordinates :math:`z = (\theta, q_f)`: the hub angle and the modal coordinates of the
same clamped-mass modes. With the hub pinned at the beam root, the kinetic and strain
energies are (hub and payload included)

.. math::

    T = \tfrac12 [J_0 + q_f^T (M_{tt} - G) q_f]\,\dot\theta^2 + \dot\theta\, s^T \dot q_f
        + \tfrac12 \dot q_f^T M_{ff} \dot q_f, \qquad U = \tfrac12 q_f^T K q_f,

and Lagrange's equations give :math:`M_L(q_f)\,\ddot z = r(z, \dot z, \tau)` with

.. math::

    M_L = \begin{bmatrix} J_0 + q_f^T (M_{tt}-G) q_f & s^T \\ s & M_{ff} \end{bmatrix},\qquad
    r = \begin{bmatrix} \tau - 2\dot\theta\, q_f^T (M_{tt}-G)\dot q_f \\
        \dot\theta^2 (M_{tt}-G) q_f - K q_f - C \dot q_f \end{bmatrix}.

``G = 0`` (stiffening off) is the paper's linear-elastic model. This is derived by hand in
the reduced coordinates and shares with the multibody model only the modal integrals, so
agreement of the two is a check of the multibody assembly, its constraints and
multipliers, and of the DAE integrators. First-order state
``x = [theta, q_1..q_n, dtheta, dq_1..dq_n]``.
"""

from __future__ import annotations

import numpy as np

from .arms import ArmParameters
from .bodies import BodyInvariants, FlexibleBeam, Lumped

__all__ = ["LagrangeModel"]


class LagrangeModel:
    """ODE of the one-link arm in (theta, q_f); see the module docstring."""

    def __init__(self, params: ArmParameters = ArmParameters(), basis: ArmParameters | None = None):
        """``basis``: the arm whose payload defines the clamped-mass modes (default: params)."""
        self.params = params
        basis = params if basis is None else basis
        self.beam = FlexibleBeam(
            "beam",
            params.length,
            params.beam_mass,
            params.flexural_rigidity,
            params.n_modes,
            params.damping_ratio,
            basis.payload_mass,
            basis.payload_inertia,
        )
        inv = BodyInvariants.beam(
            self.beam,
            [Lumped(0.0, 0.0, params.hub_inertia), Lumped(params.length, params.payload_mass, params.payload_inertia)],
            params.geometric_stiffening,
        )
        self.n_modes = params.n_modes
        self.J0 = inv.J0
        self.s = inv.s
        self.M_ff = inv.M_ff
        self.MG = inv.M_tt - inv.G
        self.K = inv.K
        self.C = inv.C
        self.tip_shape = self.beam.modes.shape(params.length)[:, 0]

    @property
    def n_states(self) -> int:
        return 2 * (1 + self.n_modes)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        n = self.n_modes
        M = np.empty((n + 1, n + 1))
        M[0, 0] = self.J0 + q @ self.MG @ q
        M[0, 1:] = self.s
        M[1:, 0] = self.s
        M[1:, 1:] = self.M_ff
        return M

    def _forces(self, x: np.ndarray, tau: float) -> np.ndarray:
        n = self.n_modes
        q, w, v = x[1 : n + 1], x[n + 1], x[n + 2 :]
        r = np.empty(n + 1)
        r[0] = tau - 2.0 * w * (q @ self.MG @ v)
        r[1:] = w * w * (self.MG @ q) - self.K @ q - self.C @ v
        return r

    def accelerations(self, x: np.ndarray, tau: float) -> np.ndarray:
        """(theta'', q_f'') at state x under joint torque tau."""
        n = self.n_modes
        return np.linalg.solve(self.mass_matrix(x[1 : n + 1]), self._forces(x, tau))

    def rhs(self, t: float, x: np.ndarray, tau: float) -> np.ndarray:
        """dx/dt, for scipy.integrate.solve_ivp."""
        n = self.n_modes
        return np.concatenate([x[n + 1 :], self.accelerations(x, tau)])

    def linearize(self, x: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Analytic A = d(dx/dt)/dx, B = d(dx/dt)/d tau at (x, tau)."""
        n = self.n_modes
        q, w, v = x[1 : n + 1], x[n + 1], x[n + 2 :]
        M = self.mass_matrix(q)
        zdd = np.linalg.solve(M, self._forces(x, tau))
        MGq, MGv = self.MG @ q, self.MG @ v
        dr_dz = np.zeros((n + 1, n + 1))  # r does not depend on theta
        dr_dz[0, 1:] = -2.0 * w * MGv - 2.0 * zdd[0] * MGq  # incl. -d(M zdd)/dq
        dr_dz[1:, 1:] = w * w * self.MG - self.K
        dr_dv = np.zeros((n + 1, n + 1))
        dr_dv[0, 0] = -2.0 * (q @ MGv)
        dr_dv[0, 1:] = -2.0 * w * MGq
        dr_dv[1:, 0] = 2.0 * w * MGq
        dr_dv[1:, 1:] = -self.C
        N = n + 1
        A = np.zeros((2 * N, 2 * N))
        A[:N, N:] = np.eye(N)
        A[N:, :N] = np.linalg.solve(M, dr_dz)
        A[N:, N:] = np.linalg.solve(M, dr_dv)
        B = np.zeros((2 * N, 1))
        e = np.zeros(N)
        e[0] = 1.0
        B[N:, 0] = np.linalg.solve(M, e)
        return A, B

    def tip_deflection(self, q: np.ndarray) -> float:
        return float(self.tip_shape @ q)
