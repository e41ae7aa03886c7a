"""The controller's own multibody model of the arm, evaluated at the measured state.

A controller never reads the environment's true parameters: it builds this model from
nominal :class:`~flexarm_env.model.ArmParameters` (replaceable) and evaluates the paper's
terms, M(q), K, Q_v(q, qd), phi_q(q) and the joint's input direction, at the configuration
assembled from the measured joint angle and modal coordinates.
"""

from __future__ import annotations

import numpy as np

from flexarm_env.model import ArmParameters, chain_arm
from flexarm_env.model.chain import joint_names

__all__ = ["ArmModel"]


class ArmModel:
    """``system`` (default: the one-link arm of ``params``) driven by the revolute ``joint``.

    The joint coordinate is the angle of the joint's child body; the flexible coordinates
    are all modal coordinates of the system.
    """

    def __init__(self, params: ArmParameters = ArmParameters(), system=None, joint: str = joint_names(1)[0]):
        self.params = params
        self.system = chain_arm(params) if system is None else system
        s = self.system
        self.n = s.n_coordinates
        self.i_theta = s.rotation_index(s.joint_bodies(joint)[1])
        self.flex = s.modal_indices()
        self.rigid = np.setdiff1d(np.arange(self.n), self.flex)
        self.independent = [self.i_theta, *self.flex]
        self.dependent = [i for i in range(self.n) if i not in self.independent]
        self.B_u = s.generalized_force(np.ones(1))  # generalized force of a unit joint torque
        self.K = s.stiffness_matrix()
        self.K_ff = self.K[np.ix_(self.flex, self.flex)]

    def configuration(self, theta, q_f, theta_dot, q_f_dot):
        """Full (q, qd) consistent with the constraints, from the measured coordinates."""
        q = np.zeros(self.n)
        qd = np.zeros(self.n)
        q[self.i_theta], qd[self.i_theta] = theta, theta_dot
        q[self.flex], qd[self.flex] = q_f, q_f_dot
        if self.dependent:
            e = self.system.evaluate(q, tangents=False)
            scale = max(1.0, float(np.abs(q).max()), float(np.abs(qd).max()))
            if np.abs(e.phi).max() > 1e-13 * scale or np.abs(e.phi_q @ qd).max() > 1e-13 * scale:
                q, qd = self.system.assemble(q, qd, self.independent)
        return q, qd

    def terms(self, q, qd):
        """M(q), Q_v(q, qd), phi_q(q), gamma(q, qd) of the model."""
        e = self.system.evaluate(q, qd, tangents=False)
        Qv = self.K @ q + self.system.damping_matrix() @ qd - e.f  # f = K q + C qd - Q_v (no lambda, no torque)
        return e.M, Qv, e.phi_q, e.gamma

    def constrained_compliance(self, q, terms=None) -> np.ndarray:
        """P_c: accelerations per generalized force with the constraints enforced,
        the top-left block of [M phi_q^T; phi_q 0]^-1 (eq. 10 with the multipliers of eq. 11
        eliminated)."""
        M, _, phi_q, _ = self.terms(q, np.zeros(self.n)) if terms is None else terms
        m = phi_q.shape[0]
        aug = np.block([[M, phi_q.T], [phi_q, np.zeros((m, m))]])
        return np.linalg.inv(aug)[: self.n, : self.n]

    def inverse_dynamics(self, q, qd, a_independent, rigid_only: bool = False, terms=None):
        """Eqs. 3, 6: the joint torque and multipliers for accelerations a_q.

        ``a_independent`` = (joint, modal) accelerations; the dependent ones follow from the
        acceleration-level constraint phi_q a = gamma. With F = B_u T the equations read
        M a + K q + phi_q^T lambda - Q_v = B_u T: the constrained rows give lambda, the
        actuated direction T (the flexible rows are not actuated and are left to respond).
        ``rigid_only``: the rigid model (q_f = 0, no stiffness), as for the slow control.
        ``terms``: M, Q_v, phi_q, gamma already evaluated at (q, qd).
        """
        if rigid_only:
            q = q.copy()
            qd = qd.copy()
            q[self.flex] = 0.0
            qd[self.flex] = 0.0
        M, Qv, phi_q, gamma = self.terms(q, qd) if terms is None else terms
        a = np.zeros(self.n)
        a[self.independent] = a_independent
        if self.dependent:
            D = self.dependent
            a[D] = np.linalg.solve(phi_q[:, D], gamma - phi_q[:, self.independent] @ a[self.independent])
        r = M @ a - Qv + (0.0 if rigid_only else self.K @ q)
        if self.dependent:
            lam = np.linalg.lstsq(phi_q[:, self.dependent].T, -r[self.dependent], rcond=None)[0]
        else:
            lam = np.zeros(0)
        r = r + phi_q.T @ lam
        T = float(self.B_u @ r / (self.B_u @ self.B_u))
        return T, lam, r
