r"""Composite control from singular perturbation theory (eqs. 9-20 of the paper).

The multibody model (eq. 9) gives, with the multipliers eliminated by the constraints,
accelerations :math:`\ddot q = P_c(q)\,[F + Q_v - K q]`, where the constrained compliance
:math:`P_c` is the top-left block of :math:`[M\ \varphi_q^T;\ \varphi_q\ 0]^{-1}` and plays the
role of :math:`P = M^{-1}` of eqs. 10-11; its blocks :math:`P_{11}, P_{12}, P_{21}, P_{22}`
split the actuated joint coordinate from the modal ones.

* Singular perturbation (eqs. 12-13): :math:`k = \min_i K_{ii}`, :math:`\tilde K = K_{ff}/k`,
  elastic forces :math:`\zeta = K_{ff} q_f`, :math:`\mu = 1/k`, :math:`\varepsilon = \sqrt\mu`.
  Then :math:`\mu\ddot\zeta = \tilde K[P_{21}(F_r + Q_{vr}) + P_{22} Q_{vf} - P_{22}\zeta]` (14.b).
* Slow control (eq. 16): feedback linearization of the rigid model (:math:`q_f = 0`,
  :math:`\mu = 0`): :math:`\bar T = [M_{rr} a_r + \varphi_{qr}^T\lambda - Q_{vr}]_\theta`, the same
  eq. 8 commanded acceleration as :class:`~controllers.FeedbackLinearization`.
* Quasi-steady elastic forces (14.b with :math:`\mu = 0`):
  :math:`\bar\zeta = P_{22}^{-1}[P_{21}(\bar F_r + Q_{vr}) + P_{22} Q_{vf}]` at :math:`q_f = 0`.
* Fast variables (eq. 18): :math:`\eta_1 = \zeta - \bar\zeta`, :math:`\eta_2 = \varepsilon\dot\zeta`.
* Fast subsystem (eq. 19), in the fast time :math:`\tau = t/\varepsilon`, frozen slow state:
  :math:`d\eta_1/d\tau = \eta_2`, :math:`d\eta_2/d\tau = \tilde K[-P_{22}\eta_1 + P_{21} T_f]`
  (the paper writes it with the :math:`\tilde K` scaling absorbed).
* Fast control: LQR on eq. 19 with :math:`Q = 35 I`, :math:`R = 8 I`:
  ``K, S, E = lqr(A_f, B_f, Q, R)``, :math:`T_f = -K[\eta_1; \eta_2]`.
  Sampled at the control period (``discretization="zoh"``, default), the gain is the
  sampled-data regulator of the same cost (:func:`~controllers.lqr.sampled_lqr`, period
  ``control_dt / epsilon`` in the fast time): the continuous gain puts the second mode's
  closed-loop poles near 180 rad/s, where a 5 ms hold adds 0.45 rad of lag, and the loop
  breaks down (we measured the joint ending at 97.8 degrees instead of 90).
  ``discretization="continuous"`` keeps the continuous gain.
* Composite control (eq. 20): :math:`T = \bar T + T_f`.

The fast subsystem is evaluated at the measured slow state with :math:`q_f = 0`,
:math:`P(\bar w_1, 0)` as in eq. 19; the gain is recomputed when the slow configuration
changes (for the one-link arm it does not: :math:`P_c(\theta, 0)` is the same at every
angle, by rotational symmetry).

:meth:`CompositeControl.control` is the law as the paper writes it, the reference.
:meth:`CompositeControl.predict` computes the same torques (to 1e-14 relative) in one compiled call
(:func:`~controllers.composite_kernel.one_link_composite_predict`, about 3 us against 180 us): by the
same symmetry, at :math:`q_f = 0` the slow torque and :math:`\bar\zeta` are
:math:`\bar T = J a_\theta + c\,\dot\theta^2` and :math:`\bar\zeta = z_T\bar T + z_\omega\dot\theta^2`
at every angle, with constants that :meth:`CompositeControl.compiled_constants` reads off the reference
law once (and checks against it at another state: a model without the symmetry keeps the reference
path).
"""

from __future__ import annotations

import numpy as np

from .composite_kernel import one_link_composite_predict
from .lqr import lqr, sampled_lqr
from .one_link import OneLinkController

__all__ = ["CompositeControl"]


class CompositeControl(OneLinkController):
    r"""Composite control: slow feedback linearization plus a fast LQR on the elastic forces.

    .. math::

        T = \bar T + T_f, \qquad T_f = -K \begin{bmatrix} \eta_1 \\ \eta_2 \end{bmatrix}

    (eq. 20; see the module docstring for the slow torque :math:`\bar T` and the fast
    variables :math:`\eta_1, \eta_2`). Below, m is the number of modal coordinates and n
    the number of all the model's coordinates.

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`~controllers.one_link.OneLinkController` (target [rad], initial angle [rad],
        ``max_torque`` [N m], ``params``, ``observation_spec``, ``control_dt`` [s], ``model``).
    kp : float, optional
        Joint-loop proportional gain of the slow control [1/s^2] (default: the rule of
        :func:`~controllers.gains.gains_from_first_mode`).
    kv : float, optional
        Joint-loop rate gain [1/s] (default: the same rule).
    separation : float, optional
        :math:`\omega_1 / \omega_c` of the gain rule [-] (default 5), when kp or kv is not given.
    Q : float, optional
        Weight of the fast state, :math:`Q I` with I the (2 m, 2 m) identity (default 35).
    R : float, optional
        Weight of the fast torque, :math:`R` as a 1 x 1 matrix (default 8).
    discretization : {"zoh", "continuous"}, optional
        ``"zoh"`` (default): the sampled-data gain of :func:`~controllers.lqr.sampled_lqr`
        for the hold period ``control_dt`` (``control_dt / epsilon`` in the fast time);
        ``"continuous"``: the gain of :func:`~controllers.lqr.lqr`.

    Attributes
    ----------
    k : float
        Smallest diagonal term of the modal stiffness matrix :math:`K_{ff}` [N/m] (eq. 12).
    K_tilde : (m, m) ndarray
        :math:`\tilde K = K_{ff} / k` [-].
    mu : float
        :math:`\mu = 1/k` [m/N].
    epsilon : float
        :math:`\varepsilon = \sqrt\mu` [(m/N)^(1/2)]: the fast time is :math:`\tau = t/\varepsilon`.
    last_split : tuple of float
        ``(T_slow, T_fast)`` [N m] of the last :meth:`control` call or the last row of the last
        :meth:`predict` call.

    Raises
    ------
    ValueError
        If ``discretization`` is neither "zoh" nor "continuous".
    """

    name = "composite control"
    time_invariant = True  # a law of the observation: predict() needs no state

    def __init__(
        self,
        *args,
        kp: float | None = None,
        kv: float | None = None,
        separation: float = 5.0,
        Q: float = 35.0,
        R: float = 8.0,
        discretization: str = "zoh",
        **kwargs,
    ):
        super().__init__(*args, **kwargs)
        if discretization not in ("zoh", "continuous"):
            raise ValueError(f"discretization must be 'zoh' or 'continuous', got {discretization!r}")
        self.discretization = discretization
        self._joint_gains(kp, kv, separation)
        m = len(self.model.flex)
        self.Q = Q * np.eye(2 * m)
        self.R = R * np.eye(1)
        K_ff = self.model.K_ff
        self.k = float(np.min(np.diag(K_ff)))  # eq. 12: the smallest stiffness term
        self.K_tilde = K_ff / self.k
        self.mu = 1.0 / self.k
        self.epsilon = np.sqrt(self.mu)
        self._cache_key = None
        self._zeros = np.zeros(m)
        self._split = np.zeros(2)
        self._law = self.compiled_constants()
        self._no_state = np.zeros((0, self.state_size))
        self._no_start = np.zeros(0, dtype=bool)

    @property
    def last_split(self) -> tuple[float, float]:
        """``(T_slow, T_fast)`` [N m] of the last :meth:`control` call or :meth:`predict` row."""
        return float(self._split[0]), float(self._split[1])

    @last_split.setter
    def last_split(self, split) -> None:
        self._split[:] = split

    def compiled_constants(self) -> np.ndarray | None:
        r"""The constants of the compiled law (module docstring), or None if the model lacks its symmetry.

        :math:`J = \partial\bar T/\partial a_\theta` and :math:`c = \bar T(\dot\theta = 1, a_\theta = 0)`
        from :meth:`~controllers.arm_model.ArmModel.inverse_dynamics` at :math:`\theta = 0`,
        :math:`z_T = \bar\zeta(\bar T = 1, \dot\theta = 0)` and :math:`z_\omega = \bar\zeta(\bar T = 0, \dot\theta = 1)`
        from :meth:`quasi_steady_forces`, then :math:`\varepsilon`, the fast gain K and :math:`K_{ff}`:
        ``[J, c, epsilon, z_T (m), z_omega (m), K (2 m), K_ff (m * m)]``. The compiled law is checked against
        :meth:`control` at two other states (1e-10 relative); if it differs, None (``predict`` then runs the
        reference law).
        """
        m, zeros = len(self.model.flex), self._zeros
        rest, spinning = self.slow_state(0.0, 0.0), self.slow_state(0.0, 1.0)
        K, _, _ = self.fast_gain(0.0, rest[3])
        J = self.model.inverse_dynamics(*rest[:2], np.r_[1.0, zeros], rigid_only=True, terms=rest[2])[0]
        c = self.model.inverse_dynamics(*spinning[:2], np.r_[0.0, zeros], rigid_only=True, terms=spinning[2])[0]
        law = np.concatenate([[J, c, self.epsilon], self.quasi_steady_forces(0.0, 0.0, 1.0, rest),
                              self.quasi_steady_forces(0.0, 1.0, 0.0, spinning), np.ravel(K), self.model.K_ff.ravel()])
        rng = np.random.default_rng(0)
        for theta, rate in ((1.3, -0.7), (-2.6, 2.1)):
            q, qd = rng.normal(0.0, 0.01, m), rng.normal(0.0, 0.1, m)
            reference = self.control(0.0, theta, rate, q, qd, 0.4, 0.0)
            obs = np.concatenate([[theta - 0.4, rate], q, qd, [0.0, 0.4]])[None]
            _, _ = one_link_composite_predict(obs, np.ones(obs.shape[1]), law, self.kp, self.kv, np.inf, 0.0,
                                              np.zeros((0, self.state_size)), np.zeros(0, dtype=bool), self._split)
            if not abs(sum(self._split) - reference) <= 1e-10 * max(1.0, abs(reference)):
                return None
        return law

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """:meth:`OneLinkController.predict`, the law compiled (module docstring): the same actions and policy state."""
        spec = self.observation_spec
        if self._law is None or spec is None or spec.n_modes != len(self.model.flex):
            return super().predict(observation, state, episode_start, deterministic)
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        obs = np.ascontiguousarray(obs[None] if single else obs)
        n_env = obs.shape[0]
        state = self._no_state if state is None else np.array(state, dtype=float).reshape(n_env, self.state_size)
        start = self._no_start if episode_start is None else np.asarray(episode_start, dtype=bool).reshape(n_env)
        actions, state = one_link_composite_predict(obs, spec.scales, self._law, self.kp, self.kv, self.max_torque,
                                                    self.control_dt, state, start, self._split)
        self.memory = state[n_env - 1, 2:]
        return (actions[0] if single else actions), state

    # -- the singularly perturbed model at the slow state --------------------------------
    def fast_subsystem(self, theta: float):
        r"""The fast subsystem (eq. 19) at the slow configuration ``theta`` (:math:`q_f = 0`).

        .. math::

            \frac{d}{d\tau}\begin{bmatrix} \eta_1 \\ \eta_2 \end{bmatrix} =
            \begin{bmatrix} 0 & I \\ -\tilde K P_{22} & 0 \end{bmatrix}
            \begin{bmatrix} \eta_1 \\ \eta_2 \end{bmatrix} +
            \begin{bmatrix} 0 \\ \tilde K P_{21} \end{bmatrix} T_f

        Parameters
        ----------
        theta : float
            Joint angle of the slow configuration [rad].

        Returns
        -------
        A_f : (2 m, 2 m) ndarray
            State matrix, per unit of the fast time :math:`\tau`.
        B_f : (2 m, 1) ndarray
            Input matrix of the fast torque :math:`T_f`.
        P21 : (m, 1) ndarray
            Block of the constrained compliance :math:`P_c`: modal rows, joint column.
        P22 : (m, m) ndarray
            Block of :math:`P_c`: modal rows and columns.
        """
        q, _ = self.model.configuration(theta, self._zeros, 0.0, self._zeros)
        P = self.model.constrained_compliance(q)
        i, f = self.model.i_theta, self.model.flex
        P21 = P[np.ix_(f, [i])]
        P22 = P[np.ix_(f, f)]
        m = len(f)
        A = np.block([[np.zeros((m, m)), np.eye(m)], [-self.K_tilde @ P22, np.zeros((m, m))]])
        B = np.vstack([np.zeros((m, 1)), self.K_tilde @ P21])
        return A, B, P21, P22

    def fast_gain(self, theta: float, P=None):
        r"""K, S, E of the fast LQR at the slow configuration (recomputed when P22 changes).

        Parameters
        ----------
        theta : float
            Joint angle of the slow configuration [rad].
        P : (n, n) ndarray, optional
            The constrained compliance at that configuration, if already evaluated.

        Returns
        -------
        K : (1, 2 m) ndarray
            Fast gain, :math:`T_f = -K [\eta_1; \eta_2]`.
        S : (2 m, 2 m) ndarray
            Solution of the Riccati equation (:func:`~controllers.lqr.sampled_lqr` or
            :func:`~controllers.lqr.lqr`, as ``discretization`` says).
        E : (2 m,) ndarray
            Closed-loop eigenvalues: over one hold period (z-plane) for ``"zoh"``, per unit
            of the fast time for ``"continuous"``.
        """
        if P is None:
            q, _ = self.model.configuration(theta, self._zeros, 0.0, self._zeros)
            P = self.model.constrained_compliance(q)
        f = self.model.flex
        key = np.round(P[np.ix_(f, f)], 12).tobytes()
        if key != self._cache_key:
            A, B, _, _ = self.fast_subsystem(theta)
            if self.discretization == "zoh":
                self._lqr = sampled_lqr(A, B, self.Q, self.R, self.control_dt / self.epsilon)
            else:
                self._lqr = lqr(A, B, self.Q, self.R)
            self._cache_key = key
        return self._lqr

    def slow_state(self, theta, theta_dot):
        """The slow configuration (q_f = 0), its model terms and constrained compliance.

        Parameters
        ----------
        theta : float
            Joint angle [rad].
        theta_dot : float
            Joint rate [rad/s].

        Returns
        -------
        q, qd : (n,) ndarray
            Generalized coordinates and velocities of the model, the modal ones zero.
        terms : tuple
            ``(M, Q_v, phi_q, gamma)`` at ``(q, qd)`` (:meth:`~controllers.arm_model.ArmModel.terms`).
        P : (n, n) ndarray
            Constrained compliance :math:`P_c` at ``q``.
        """
        q, qd = self.model.configuration(theta, self._zeros, theta_dot, self._zeros)
        terms = self.model.terms(q, qd)
        return q, qd, terms, self.model.constrained_compliance(q, terms)

    def slow_torque(self, theta, theta_dot, target, slow=None) -> float:
        r"""The slow control (eq. 16): feedback linearization of the rigid model.

        .. math::

            \bar T = [M_{rr} a_r + \varphi_{qr}^T\lambda - Q_{vr}]_\theta, \qquad
            a_\theta = k_p(\theta_d - \theta) - k_v\dot\theta

        Parameters
        ----------
        theta : float
            Joint angle [rad].
        theta_dot : float
            Joint rate [rad/s].
        target : float
            Joint angle to reach [rad].
        slow : tuple, optional
            :meth:`slow_state` of ``(theta, theta_dot)``, if already evaluated.

        Returns
        -------
        float
            Slow torque :math:`\bar T` [N m].
        """
        q, qd, terms, _ = self.slow_state(theta, theta_dot) if slow is None else slow
        a_theta = self.kp * (target - theta) - self.kv * theta_dot
        T, _, _ = self.model.inverse_dynamics(q, qd, np.concatenate([[a_theta], self._zeros]), rigid_only=True,
                                              terms=terms)
        return T

    def quasi_steady_forces(self, theta, theta_dot, T_slow, slow=None) -> np.ndarray:
        r"""The quasi-steady elastic forces :math:`\bar\zeta`: eq. 14.b with :math:`\mu = 0` at the slow state.

        .. math::

            \bar\zeta = P_{22}^{-1}[P_{21}(\bar F_r + Q_{vr}) + P_{22} Q_{vf}]

        Parameters
        ----------
        theta : float
            Joint angle [rad].
        theta_dot : float
            Joint rate [rad/s].
        T_slow : float
            Slow torque :math:`\bar T` [N m].
        slow : tuple, optional
            :meth:`slow_state` of ``(theta, theta_dot)``, if already evaluated.

        Returns
        -------
        (m,) ndarray
            :math:`\bar\zeta` [N], one per modal coordinate.
        """
        _, _, (_, Qv, _, _), P = self.slow_state(theta, theta_dot) if slow is None else slow
        g = self.model.B_u * T_slow + Qv
        f = self.model.flex
        return np.linalg.solve(P[np.ix_(f, f)], (P @ g)[f])

    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        r"""Composite torque :math:`T = \bar T - K [\eta_1; \eta_2]` [N m], before saturation.

        :math:`\eta_1 = K_{ff} q - \bar\zeta`, :math:`\eta_2 = \varepsilon K_{ff} \dot q`;
        the parameters are those of :meth:`OneLinkController.control` (``t`` and
        ``initial_angle`` are not read). Sets :attr:`last_split`.
        """
        slow = self.slow_state(theta, theta_dot)
        K, _, _ = self.fast_gain(theta, slow[3])
        T_slow = self.slow_torque(theta, theta_dot, target, slow)
        zeta_bar = self.quasi_steady_forces(theta, theta_dot, T_slow, slow)
        eta1 = self.model.K_ff @ q - zeta_bar
        eta2 = self.epsilon * (self.model.K_ff @ q_dot)
        T_fast = -float((K @ np.concatenate([eta1, eta2]))[0])
        self.last_split = (T_slow, T_fast)
        return T_slow + T_fast
