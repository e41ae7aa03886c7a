r"""Classical controllers of the two-link flexible arm (FlexArm2-v0): joint PD, multibody feedback
linearization, and composite control after Siciliano and Book.

Every controller maps the measured joint angles :math:`\theta = (\theta_1, \theta_2)` (the
elbow's relative to link 1's tip cross-section), their rates and the modal coordinates
:math:`q_f` (FlexArm2-v0's state observation, decoded) to the two joint torques, saturated at
``max_torque``. Their models are their own (nominal :class:`~flexarm_env.model.TwoLinkParameters`),
never the env's.

* :class:`TwoLinkPD`: :math:`\tau_j = J_j [\omega_c^2 e_j - 2\omega_c\dot\theta_j]` with
  :math:`e = \theta_d - \theta` and :math:`J_j` the rigid arm's inertia seen by joint j at the
  target.
* :class:`TwoLinkFeedbackLinearization`: the torques that give the commanded joint accelerations
  :math:`a = \omega_c^2 e - 2\omega_c\dot\theta` with zero modal accelerations, by inverse dynamics
  of the multibody model at the measured state,
  :math:`M(q)\ddot q + K q + \varphi_q^T\lambda - Q_v(q, \dot q) = B_u \tau`, solved on the rigid
  coordinates' rows for :math:`(\lambda, \tau)`; the modal rows, which no actuator reaches alone,
  are left to respond (as eq. 8 of the paper does for one link).
* :class:`TwoLinkComposite`: Siciliano and Book (IJRR 7(4), 1988): with
  :math:`P = M_z^{-1}` of the reduced model in :math:`z = (\theta, q_f)` (blocks
  :math:`P_{rr}, P_{rf}, P_{fr}, P_{ff}`), the elastic forces :math:`\zeta = K_{ff} q_f`,
  :math:`k = \min_i K_{ii}`, :math:`\tilde K = K_{ff}/k`, :math:`\varepsilon = k^{-1/2}`:
  the slow control is the rigid arm's computed torque (:math:`q_f = 0`), the quasi-steady
  elastic forces are :math:`\bar\zeta = P_{ff}^{-1} P_{fr}(\bar\tau + h_r)` at :math:`q_f = 0`,
  the fast subsystem (fast time :math:`t/\varepsilon`, slow state frozen)
  :math:`\eta_1'' = \tilde K(-P_{ff}\eta_1 + P_{fr}\tau_f)` with :math:`\eta_1 = \zeta - \bar\zeta`,
  :math:`\eta_2 = \varepsilon\dot\zeta`, is stabilised by the sampled-data LQR of the paper's
  weights (Q = 35 I, R = 8 I), and :math:`\tau = \bar\tau + \tau_f`. For two links
  :math:`P` depends on the elbow angle: the gain is scheduled on it (recomputed per 0.01 rad).

The reduced model is :class:`~flexarm_env.model.two_link_lagrange.TwoLinkLagrangeModel`, whose
accelerations equal the multibody model's to 1e-12 (tests/model/test_two_link_lagrange.py).
"""

from __future__ import annotations

import math

import numpy as np

from flexarm_env.model.two_link import TwoLinkParameters, two_link_arm
from flexarm_env.model.two_link_lagrange import TwoLinkLagrangeModel
from flexarm_env.tasks.reach import DEFAULT_CONTROL_DT, DEFAULT_MAX_TORQUES, DEFAULT_PARAMETERS
from flexarm_env.validation import real, time_step

from .lqr import sampled_lqr

__all__ = ["TwoLinkController", "TwoLinkPD", "TwoLinkFeedbackLinearization", "TwoLinkComposite",
           "DEFAULT_BANDWIDTH"]

#: The joint loops' natural frequency [rad/s]: a third of the arm's first (locked-joint) frequency
#: at the target... the locked arm's first mode is 0.44 Hz (2.8 rad/s): 1 rad/s keeps the loops below it.
DEFAULT_BANDWIDTH = 1.0


class TwoLinkController:
    """Base of the two-link controllers: measured state -> joint torques [N m], an SB3-style ``predict``.

    Parameters
    ----------
    target : (2,) joint angles to reach [rad] (shoulder, elbow).
    max_torque : (2,) torque limits [N m].
    params : the controller's nominal arm (default: FlexArm2-v0's).
    control_dt : the control period [s] (the composite's sampled-data gain).
    bandwidth : the joint loops' natural frequency omega_c [rad/s], critically damped.
    observation_spec : FlexArm2-v0's ``observation_spec`` (state observation), for :meth:`predict`.
    """

    name = "two-link controller"

    def __init__(self, target=(math.pi / 2, math.pi / 4), max_torque=DEFAULT_MAX_TORQUES,
                 params: TwoLinkParameters = DEFAULT_PARAMETERS, control_dt: float = DEFAULT_CONTROL_DT,
                 bandwidth: float = DEFAULT_BANDWIDTH, observation_spec=None):
        if not isinstance(params, TwoLinkParameters):
            raise ValueError(f"params must be a TwoLinkParameters, got {params!r}")
        self.target = np.array([real(f"target[{i}]", v, unit="rad") for i, v in enumerate(np.ravel(target))])
        self.max_torque = np.array([real(f"max_torque[{i}]", v, 0.0, low_open=True, unit="N m")
                                    for i, v in enumerate(np.ravel(max_torque))])
        if self.target.shape != (2,) or self.max_torque.shape != (2,):
            raise ValueError("target and max_torque must each hold two values (shoulder, elbow)")
        self.params = params
        self.control_dt = time_step(control_dt, "control_dt")
        self.omega_c = real("bandwidth", bandwidth, 0.0, low_open=True, unit="rad/s")
        self.model = TwoLinkLagrangeModel(params)
        self.n1, self.n2 = params.n_modes
        self.observation_spec = observation_spec
        z = np.zeros(self.model.n)
        z[:2] = self.target
        self.joint_inertia = np.diag(self.model.mass_matrix(z))[:2].copy()  # rigid, at the target [kg m^2]

    @classmethod
    def for_env(cls, env, **kwargs):
        """Built for a FlexArm2-v0 ``env``: its target, torque limits, control period and observation."""
        u = env.unwrapped
        if u.config.observation != "state":
            raise ValueError("the two-link controllers act on the state observation (observation='state')")
        kwargs.setdefault("params", u.config.params)
        return cls(target=u.config.target, max_torque=u.config.max_torque, control_dt=u.config.control_dt,
                   observation_spec=u.observation_spec, **kwargs)

    def commanded_acceleration(self, angles, rates) -> np.ndarray:
        """a = omega_c^2 (theta_d - theta) - 2 omega_c dtheta/dt [rad/s^2]."""
        w = self.omega_c
        return w * w * (self.target - angles) - 2.0 * w * rates

    def control(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        """Joint torques [N m], unsaturated."""
        raise NotImplementedError

    def torques(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        """:meth:`control`, saturated at ``max_torque``."""
        tau = np.asarray(self.control(t, np.asarray(angles), np.asarray(rates), np.asarray(q_f),
                                      np.asarray(q_f_dot)), dtype=float)
        return np.clip(tau, -self.max_torque, self.max_torque)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's policy interface on FlexArm2-v0's state observation: (action in [-1, 1]^2, None).

        The law depends on the observation only (the target is read from it), so no state is kept.
        """
        if self.observation_spec is None:
            raise ValueError("predict needs the env's observation_spec (build the controller with for_env)")
        obs = np.asarray(observation, dtype=float)
        batch = obs.ndim == 2
        rows = obs if batch else obs[None]
        actions = []
        for row in rows:
            d = self.observation_spec.decode(row)
            target = np.array([d["shoulder_target"], d["elbow_target"]])
            if not np.allclose(target, self.target, atol=1e-6):
                self.retarget(target)
            angles = target + np.array([d["shoulder_error"], d["elbow_error"]])
            rates = np.array([d["shoulder_rate"], d["elbow_rate"]])
            names = self.observation_spec.names
            q_f = np.array([d[n] for n in names if ".q" in n and not n.endswith("_rate")])
            q_f_dot = np.array([d[n] for n in names if ".q" in n and n.endswith("_rate")])
            actions.append(self.torques(0.0, angles, rates, q_f, q_f_dot) / self.max_torque)
        a = np.array(actions, dtype=np.float32)
        return (a if batch else a[0]), None

    def retarget(self, target) -> None:
        """Aim at another target [rad] (the goal-conditioned env draws one per episode)."""
        self.target = np.asarray(target, dtype=float).copy()
        z = np.zeros(self.model.n)
        z[:2] = self.target
        self.joint_inertia = np.diag(self.model.mass_matrix(z))[:2].copy()


class TwoLinkPD(TwoLinkController):
    """Joint PD, each loop critically damped at omega_c for the rigid arm's inertia at the target."""

    name = "joint PD"

    def control(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        return self.joint_inertia * self.commanded_acceleration(angles, rates)


class TwoLinkFeedbackLinearization(TwoLinkController):
    """Multibody feedback linearization: inverse dynamics of the assembled arm at the measured
    state, the joint accelerations commanded and the modal ones zero (module docstring)."""

    name = "feedback linearization"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.system = two_link_arm(self.params)
        s = self.system
        self.flex = s.modal_indices()
        self.rigid = np.setdiff1d(np.arange(s.n_coordinates), self.flex)
        self.B_u = np.column_stack([s.generalized_force(np.eye(2)[j]) for j in range(2)])
        self.K = s.stiffness_matrix()

    def control(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        m = self.model
        x = np.r_[angles, q_f, rates, q_f_dot]
        q, qd = m.multibody_state(self.system, x)
        a_z = np.r_[self.commanded_acceleration(angles, rates), np.zeros(m.n1 + m.n2)]
        # the multibody accelerations of these reduced ones: q'' = J_2-style map, through the constraints
        a = self._multibody_accelerations(q, qd, a_z)
        e = self.system.evaluate(q, qd, tangents=False)
        residual = e.M @ a + self.K @ q - (self.K @ q - e.f)  # M a + K q - Q_v (f = K q - Q_v without lambda, u)
        rows = self.rigid
        lhs = np.column_stack([e.phi_q.T[rows], -self.B_u[rows]])
        solution = np.linalg.solve(lhs, -residual[rows])
        return solution[-2:]

    def _multibody_accelerations(self, q, qd, a_z) -> np.ndarray:
        """q'' of the arm whose reduced accelerations are ``a_z``: the independent ones set
        (link2.theta'' = theta1'' + theta2'' + psi^T q1''), the others from phi_q q'' = gamma."""
        s, m = self.system, self.model
        n = s.n_coordinates
        i1, i2 = s.coordinate_index("link1.theta"), s.coordinate_index("link2.theta")
        a = np.zeros(n)
        a[i1] = a_z[0]
        a[i2] = a_z[0] + a_z[1] + m.link1.slope @ a_z[2:2 + m.n1]
        a[self.flex] = a_z[2:]
        independent = [i1, i2, *self.flex]
        dependent = [i for i in range(n) if i not in independent]
        e = s.evaluate(q, qd, tangents=False)
        a[dependent] = np.linalg.solve(e.phi_q[:, dependent], e.gamma - e.phi_q[:, independent] @ a[independent])
        return a


class TwoLinkComposite(TwoLinkController):
    """Siciliano and Book's composite control: slow rigid computed torque + fast LQR on the elastic
    forces, scheduled on the elbow angle (module docstring).

    Parameters (beyond :class:`TwoLinkController`'s)
    -------------------------------------------------
    Q, R : weights of the fast LQR, Q I on (eta_1, eta_2), R I on the two fast torques (the paper's 35, 8).
    """

    name = "composite control"
    SCHEDULE_STEP = 0.01  # [rad] of elbow angle between recomputed fast gains

    def __init__(self, *args, Q: float = 35.0, R: float = 8.0, **kwargs):
        super().__init__(*args, **kwargs)
        m = self.model
        nf = m.n1 + m.n2
        self.K_ff = m.K[2:, 2:]
        self.k = float(np.min(np.diag(self.K_ff)))
        self.K_tilde = self.K_ff / self.k
        self.epsilon = 1.0 / math.sqrt(self.k)
        self.Q = real("Q", Q, 0.0, low_open=True) * np.eye(2 * nf)
        self.R = real("R", R, 0.0, low_open=True) * np.eye(2)
        self._gains = {}
        self.last_split = (np.zeros(2), np.zeros(2))

    def _blocks(self, elbow):
        z = np.zeros(self.model.n)
        z[1] = elbow
        P = np.linalg.inv(self.model.mass_matrix(z))
        return P[:2, :2], P[:2, 2:], P[2:, :2], P[2:, 2:]

    def fast_gain(self, elbow: float) -> np.ndarray:
        """The sampled-data LQR gain of the fast subsystem at this elbow angle, (2, 2 n_f)."""
        key = round(float(elbow) / self.SCHEDULE_STEP)
        K = self._gains.get(key)
        if K is None:
            _, _, P_fr, P_ff = self._blocks(key * self.SCHEDULE_STEP)
            nf = P_ff.shape[0]
            A = np.zeros((2 * nf, 2 * nf))
            A[:nf, nf:] = np.eye(nf)
            A[nf:, :nf] = -self.K_tilde @ P_ff
            B = np.zeros((2 * nf, 2))
            B[nf:] = self.K_tilde @ P_fr
            K, _, _ = sampled_lqr(A, B, self.Q, self.R, self.control_dt / self.epsilon)
            self._gains[key] = K
        return K

    def _rigid_terms(self, angles, rates):
        """(M_L, h) of the reduced model at the measured joints with q_f = 0: its mass matrix and
        velocity terms (M_L z'' = tau_z + h there; no elastic force)."""
        m = self.model
        x = np.r_[angles, np.zeros(m.n1 + m.n2), rates, np.zeros(m.n1 + m.n2)]
        M = m.mass_matrix(x[:m.n])
        return M, M @ m.accelerations(x, np.zeros(2))

    def slow_torque(self, angles, rates, terms=None) -> np.ndarray:
        """The rigid arm's computed torque (q_f = 0) for the commanded joint accelerations [N m];
        ``terms``: :meth:`_rigid_terms` already evaluated."""
        M, h = self._rigid_terms(angles, rates) if terms is None else terms
        return M[:2, :2] @ self.commanded_acceleration(angles, rates) - h[:2]

    def control(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        M, h = terms = self._rigid_terms(angles, rates)
        slow = self.slow_torque(angles, rates, terms)
        P = np.linalg.inv(M)  # the compliance at q_f = 0 (as _blocks, which the fast gain uses)
        P_fr, P_ff = P[2:, :2], P[2:, 2:]
        zeta_bar = np.linalg.solve(P_ff, P_fr @ (slow + h[:2]) + P_ff @ h[2:])
        eta = np.r_[self.K_ff @ q_f - zeta_bar, self.epsilon * (self.K_ff @ q_f_dot)]
        fast = -self.fast_gain(angles[1]) @ eta
        self.last_split = (slow, fast)
        return slow + fast

