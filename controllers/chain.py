r"""Classical controllers of a flexible chain (FlexArm2-v0, FlexArm3-v0, any number of joints): joint PD,
multibody feedback linearization, and composite control after Siciliano and Book.

Every controller maps the measured joint angles :math:`\theta = (\theta_1 \dots \theta_n)` (joint
k's relative to link k-1's tip cross-section), their rates and the modal coordinates
:math:`q_f` (the env's state observation, decoded) to the n joint torques, saturated at
``max_torque``. Their models are their own (nominal
:class:`~flexarm_env.model.chain.ChainParameters`), never the env's.

* :class:`ChainPD`: :math:`\tau_j = J_j [\omega_c^2 e_j - 2\omega_c\dot\theta_j]` with
  :math:`e = \theta_d - \theta` and :math:`J_j` the rigid arm's inertia seen by joint j at the
  target.
* :class:`ChainFeedbackLinearization`: the torques that give the commanded joint accelerations
  :math:`a = \omega_c^2 e - 2\omega_c\dot\theta` with zero modal accelerations, by inverse dynamics
  of the multibody model at the measured state,
  :math:`M(q)\ddot q + K q + \varphi_q^T\lambda - Q_v(q, \dot q) = B_u \tau`, solved on the rigid
  coordinates' rows for :math:`(\lambda, \tau)`; the modal rows, which no actuator reaches alone,
  are left to respond (as eq. 8 of the paper does for one link).
* :class:`ChainComposite`: Siciliano and Book (IJRR 7(4), 1988): with
  :math:`P = M_z^{-1}` of the reduced model in :math:`z = (\theta, q_f)` (blocks
  :math:`P_{rr}, P_{rf}, P_{fr}, P_{ff}`), the elastic forces :math:`\zeta = K_{ff} q_f`,
  :math:`k = \min_i K_{ii}`, :math:`\tilde K = K_{ff}/k`, :math:`\varepsilon = k^{-1/2}`:
  the slow control is the rigid arm's computed torque (:math:`q_f = 0`), the quasi-steady
  elastic forces are :math:`\bar\zeta = P_{ff}^{-1} P_{fr}(\bar\tau + h_r)` at :math:`q_f = 0`,
  the fast subsystem (fast time :math:`t/\varepsilon`, slow state frozen)
  :math:`\eta_1'' = \tilde K(-P_{ff}\eta_1 + P_{fr}\tau_f)` with :math:`\eta_1 = \zeta - \bar\zeta`,
  :math:`\eta_2 = \varepsilon\dot\zeta`, is stabilised by the sampled-data LQR of the paper's
  weights (Q = 35 I, R = 8 I), and :math:`\tau = \bar\tau + \tau_f`. :math:`P` depends on the
  joint angles beyond the shoulder: the gain is scheduled on them, solved at the nodes of a
  0.049 rad grid the first time the arm comes near them and interpolated multilinearly between
  (:class:`~controllers.gain_schedule.GainSchedule`: second-order accurate, within 0.3 % of the
  gain solved at the angles, where the former rounding to 0.01 rad was first order, 1.5 %).
  :meth:`ChainComposite.control` is the law written out, the reference; :meth:`ChainComposite.predict`
  computes it compiled, in one call per observation batch (:mod:`controllers.composite_kernel`:
  the same torques to 2e-12, about 5 us a step instead of 300 to 500).
  ``slow_frame`` says which joint angles the slow law and the schedule read: ``"joint"`` (the
  measured ones, against the previous link's deformed tip) or ``"root"``, the angles between the
  links' root frames, :math:`\theta_k + \phi_{k-1}'(L)^T q_{k-1}`: the rigid arm's configuration,
  without the tip slopes, which are fast. On the three-link arm the measured angles carry those
  slopes into the slow law's rate feedback and the sampled loop is unstable at the Nyquist rate
  (the closed loop's spectral radius linearised at the target is 1.53 with ``"joint"``, 0.997 with
  ``"root"``); on two links both are stable and ``"joint"`` gives the smaller peaks. The default is
  the arm's (:attr:`~flexarm_env.tasks.reach.ReachArm.composite_slow_frame`).
  ``torque_margin`` (:meth:`ChainComposite.feasible_scale`) scales the slow law's commanded accelerations
  down together until its torque is within a margin of the limits, so that the quasi-steady elastic forces
  are those of a torque the motors can give. On FlexArm3-v0 the unscaled slow law asks for about five times
  the limits at the start and the fast loop, chasing the deflection of a torque never applied, holds every
  joint at its limit for most of the first second: peak tips 52.9 / 25.7 / 4.0 mm, above joint PD's
  39.6 / 13.9 / 2.3 mm at the same bandwidth. With the margin 0.9 (the three-link arm's default) they are
  26.4 / 11.7 / 1.95 mm and the move settles from 8.97 s (8.37 s unscaled). The two-link arm keeps the
  unscaled law (its recorded results); there the margin would lower the peaks from 39.6 / 4.4 to about
  26 / 3 mm and settle 0.3 s later.

The reduced model is :class:`~flexarm_env.model.chain_lagrange.ChainLagrangeModel`, whose
accelerations equal the multibody model's to 1e-12 (tests/model/test_two_link_lagrange.py,
tests/model/test_three_link.py).
"""

from __future__ import annotations

import math

import numpy as np

from flexarm_env.model.chain import as_chain, chain_arm
from flexarm_env.model.chain_lagrange import ChainLagrangeModel
from flexarm_env.model.chain_projection import RigidChainSeries, RigidChainTerms
from flexarm_env.tasks.reach import DEFAULT_ARM, REACH_ARMS
from flexarm_env.validation import real

from .base import Controller
from .composite_kernel import CHAIN_NOT_FINITE, chain_composite_predict, pack_chain_law
from .gain_schedule import NODES_PER_TURN, GainSchedule
from .lqr import sampled_lqr, sampled_lqr_kernel

__all__ = ["ChainController", "ChainPD", "ChainFeedbackLinearization", "ChainComposite", "DEFAULT_BANDWIDTH",
           "SLOW_FRAMES"]

#: The joint loops' natural frequency [rad/s]: below the arm's first (locked-joint) frequency at the
#: target (the two-link arm's locked first mode is 0.44 Hz, 2.8 rad/s; the three-link arm's 0.30 Hz, 1.9 rad/s).
DEFAULT_BANDWIDTH = 1.0
#: The joint angles composite control's slow law may act on (ChainComposite's slow_frame).
SLOW_FRAMES = ("joint", "root")


class ChainController(Controller):
    """Base of the chain controllers, a :class:`~controllers.base.Controller` on n joints: measured state ->
    joint torques [N m], an SB3-style ``predict``.

    Parameters
    ----------
    target : (n,) joint angles to reach [rad] (shoulder first); default: the arm's.
    max_torque : (n,) torque limits [N m]; default: the arm's.
    params : the controller's nominal arm (ChainParameters or an arm description; default: FlexArm2-v0's).
    control_dt : the control period [s] (the composite's sampled-data gain).
    bandwidth : the joint loops' natural frequency omega_c [rad/s], critically damped.
    observation_spec : the env's ``observation_spec`` (state observation), for :meth:`predict`.
    """

    name = "chain controller"
    time_invariant = True  # laws of the observation alone: predict() keeps no state

    def __init__(self, target=None, max_torque=None, params=None, control_dt: float | None = None,
                 bandwidth: float = DEFAULT_BANDWIDTH, observation_spec=None):
        defaults = REACH_ARMS[DEFAULT_ARM]
        try:
            self.params = as_chain(defaults.params if params is None else params)
        except ValueError:
            raise ValueError(f"params must be a ChainParameters or an arm description with a chain(), "
                             f"got {params!r}") from None
        nj = self.n_joints = self.params.n_links
        same = nj == defaults.n_joints
        if (target is None or max_torque is None) and not same:
            raise ValueError(f"give target and max_torque for a {nj}-link arm (the defaults are the two-link arm's)")
        target = defaults.target if target is None else target
        max_torque = defaults.max_torque if max_torque is None else max_torque
        self.target = np.array([real(f"target[{i}]", v, unit="rad") for i, v in enumerate(np.ravel(target))])
        if self.target.shape != (nj,) or np.size(max_torque) != nj:
            raise ValueError(f"target and max_torque must each hold {nj} values ({', '.join(self.params.joints)})")
        limits = list(np.ravel(np.asarray(max_torque, dtype=object)))  # each value as given, for the checks
        self.init_interface(limits, defaults.control_dt if control_dt is None else control_dt, observation_spec, nj)
        self.omega_c = real("bandwidth", bandwidth, 0.0, low_open=True, unit="rad/s")
        self.model = ChainLagrangeModel(self.params)
        self._names = None
        self.retarget(self.target)

    @classmethod
    def env_arguments(cls, env) -> dict:
        """What :meth:`~controllers.base.Controller.for_env` reads from a chain env (FlexArm2-v0, FlexArm3-v0; its
        observation the state): its arm (the model, by default), target, torque limits, control period and
        observation spec."""
        c = env.config
        return dict(params=c.params, target=c.task.target, max_torque=c.task.max_torque, control_dt=c.control_dt,
                    observation_spec=env.observation_spec)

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

    def _observation_names(self):
        """(target, error, rate, modal, modal-rate) entries of the state observation, by index."""
        if self._names is None:
            names = list(self.observation_spec.names)
            joints = self.params.joints
            idx = [[names.index(f"{j}_{kind}") for j in joints] for kind in ("target", "error", "rate")]
            idx.append([i for i, n in enumerate(names) if ".q" in n and not n.endswith("_rate")])
            idx.append([i for i, n in enumerate(names) if ".q" in n and n.endswith("_rate")])
            self._names = [np.array(i, dtype=np.int64) for i in idx]
        return self._names

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's policy interface on the env's state observation: (action in [-1, 1]^n, None).

        The law depends on the observation only (the target is read from it), so no state is kept.
        """
        self.require_observation_spec()
        obs = np.asarray(observation, dtype=float)
        batch = obs.ndim == 2
        rows = obs if batch else obs[None]
        a = np.array([self.row_action(row) for row in rows], dtype=np.float32)
        return (a if batch else a[0]), None

    def row_action(self, row) -> np.ndarray:
        """The action of one state observation row (retargeting first if its target is new)."""
        i_target, i_error, i_rate, i_q, i_qd = self._observation_names()
        v = row * self.observation_spec.scales
        target = v[i_target]
        if not np.allclose(target, self.target, atol=1e-6):
            self.retarget(target)
        angles = target + v[i_error]
        return self.torques(0.0, angles, v[i_rate], v[i_q], v[i_qd]) / self.max_torque

    def retarget(self, target) -> None:
        """Aim at another target [rad] (the goal-conditioned env draws one per episode)."""
        self.target = np.asarray(target, dtype=float).copy()
        z = np.zeros(self.model.n)
        z[:self.n_joints] = self.target
        self.joint_inertia = np.diag(self.model.mass_matrix(z))[:self.n_joints].copy()  # rigid, at the target


class ChainPD(ChainController):
    """Joint PD, each loop critically damped at omega_c for the rigid arm's inertia at the target."""

    name = "joint PD"

    def control(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        return self.joint_inertia * self.commanded_acceleration(angles, rates)


class ChainFeedbackLinearization(ChainController):
    """Multibody feedback linearization: inverse dynamics of the assembled arm at the measured
    state, the joint accelerations commanded and the modal ones zero (module docstring)."""

    name = "feedback linearization"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.system = chain_arm(self.params)
        s = self.system
        nj = self.n_joints
        self.flex = s.modal_indices()
        self.rigid = np.setdiff1d(np.arange(s.n_coordinates), self.flex)
        self.B_u = np.column_stack([s.generalized_force(np.eye(nj)[j]) for j in range(nj)])
        self.K = s.stiffness_matrix()
        self.i_theta = [s.coordinate_index(f"{link}.theta") for link in self.params.links]
        independent = [*self.i_theta, *self.flex]
        self.dependent = [i for i in range(s.n_coordinates) if i not in independent]
        self.independent = independent

    def control(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        m = self.model
        x = np.r_[angles, q_f, rates, q_f_dot]
        q, qd = m.multibody_state(self.system, x)
        a_z = np.r_[self.commanded_acceleration(angles, rates), np.zeros(m.n - self.n_joints)]
        e = self.system.evaluate(q, qd, tangents=False)
        a = self._multibody_accelerations(e, a_z)
        residual = e.M @ a + self.K @ q - (self.K @ q - e.f)  # M a + K q - Q_v (f = K q - Q_v without lambda, u)
        rows = self.rigid
        lhs = np.column_stack([e.phi_q.T[rows], -self.B_u[rows]])
        solution = np.linalg.solve(lhs, -residual[rows])
        return solution[-self.n_joints:]

    def _multibody_accelerations(self, e, a_z) -> np.ndarray:
        """q'' of the arm whose reduced accelerations are ``a_z``: the independent ones set (link k's
        alpha'' = alpha_{k-1}'' + psi_{k-1}^T q_{k-1}'' + theta_k''), the others from phi_q q'' = gamma."""
        m = self.model
        a = np.zeros(self.system.n_coordinates)
        alpha = 0.0
        for k, i in enumerate(self.i_theta):
            alpha = a_z[0] if k == 0 else alpha + a_z[k] + m.links[k - 1].slope @ a_z[m.modal_slices[k - 1]]
            a[i] = alpha
        a[self.flex] = a_z[self.n_joints:]
        dependent, independent = self.dependent, self.independent
        a[dependent] = np.linalg.solve(e.phi_q[:, dependent], e.gamma - e.phi_q[:, independent] @ a[independent])
        return a


class ChainComposite(ChainController):
    """Siciliano and Book's composite control: slow rigid computed torque + fast LQR on the elastic
    forces, scheduled on the joint angles beyond the shoulder (module docstring).

    Parameters (beyond :class:`ChainController`'s)
    ----------------------------------------------
    Q, R : weights of the fast LQR, Q I on (eta_1, eta_2), R I on the fast torques (the paper's 35, 8;
        R may also be one weight per joint).
    slow_frame : "joint" or "root", the joint angles of the slow law (module docstring); :meth:`for_env`
        takes the env's arm's.
    torque_margin : None, or m in (0, 1]: the slow law's commanded accelerations are scaled down together
        until its torque is within m times the limits (:meth:`feasible_scale`); :meth:`for_env` takes the
        env's arm's (0.9 on the three-link arm, none on the two-link arm).

    Attributes
    ----------
    schedule : :class:`~controllers.gain_schedule.GainSchedule` of the fast gain, its nodes solved by
        :meth:`node_gain`.
    last_split : (slow, fast) joint torques [N m] of the last :meth:`control` call or :meth:`predict` row.
    """

    name = "composite control"
    #: [rad] between the fast gain's schedule nodes in each joint angle beyond the shoulder (2 pi / 128 =
    #: 0.049 rad; another value is rounded to the nearest that divides a turn): the gain is solved at the
    #: nodes and interpolated multilinearly between them (:mod:`controllers.gain_schedule`).
    SCHEDULE_STEP = 2.0 * math.pi / NODES_PER_TURN

    @classmethod
    def env_arguments(cls, env) -> dict:
        """As :meth:`ChainController.env_arguments`, with the slow law's joint angles of the env's arm."""
        arm = REACH_ARMS[env.config.arm]
        return {**super().env_arguments(env), "slow_frame": arm.composite_slow_frame,
                "torque_margin": arm.composite_torque_margin}

    def root_angles(self, angles, q_f) -> np.ndarray:
        """The angles between the links' root frames, theta_k + phi_{k-1}'(L)^T q_{k-1} (or their rates, given
        the joint rates and the modal rates)."""
        m, nj = self.model, self.n_joints
        out = np.array(angles, dtype=float)
        for k in range(1, nj):
            sl = m.modal_slices[k - 1]
            out[k] += m.links[k - 1].slope @ q_f[sl.start - nj:sl.stop - nj]
        return out

    def __init__(self, *args, Q: float = 35.0, R: float = 8.0, slow_frame: str = "joint",
                 torque_margin: float | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        if slow_frame not in SLOW_FRAMES:
            raise ValueError(f"slow_frame must be one of {SLOW_FRAMES}, got {slow_frame!r}")
        self.slow_frame = slow_frame
        self.torque_margin = None if torque_margin is None else real("torque_margin", torque_margin, 0.0, 1.0,
                                                                     low_open=True)
        m, nj = self.model, self.n_joints
        nf = m.n - nj
        self.K_ff = m.K[nj:, nj:]
        self.k = float(np.min(np.diag(self.K_ff)))
        self.K_tilde = self.K_ff / self.k
        self.epsilon = 1.0 / math.sqrt(self.k)
        self.Q = real("Q", Q, 0.0, low_open=True) * np.eye(2 * nf)
        weights = np.ravel(np.asarray(R, dtype=object))
        if weights.size == 1:
            weights = np.repeat(weights, nj)
        if weights.size != nj:
            raise ValueError(f"R must be one weight or {nj} (one per joint), got {R!r}")
        self.R = np.diag([real(f"R[{j}]", r, 0.0, low_open=True) for j, r in enumerate(weights)])
        self._split = np.zeros((2, nj))
        self.rigid = RigidChainTerms(self.params)  # M_L and h at q_f = 0, from the compiled multibody kernel
        self.series = RigidChainSeries(self.rigid)  # the same as trigonometric series, for the compiled law
        nodes = max(1, round(2.0 * math.pi / self.SCHEDULE_STEP))
        self.schedule = GainSchedule(self.node_gain, nj - 1, (nj, 2 * nf), nodes)
        self._missing = np.zeros((2 ** (nj - 1), nj - 1), dtype=np.int64)
        self._law = None  # (observation spec, packed law) of the compiled predict
        self.load_compiled_law()

    def load_compiled_law(self) -> None:
        """Load (or compile) :meth:`predict`'s kernels now, as the env loads its own at reset: the law on no rows,
        the regulator on a 1 x 1 system. Loading takes a few tens of ms once per process (numba reads the
        code from its cache)."""
        floats = np.zeros(0)
        ints = np.array([0, 0, 2, 0, 0, 0], dtype=np.int64)  # a law of no joints
        s = self.schedule
        chain_composite_predict(floats, ints, np.zeros((0, 1)), 0, self.target, 1.0, self.max_torque, s.table, s.gains,
                                np.zeros((0, self.n_joints), dtype=np.float32), self._split, self._missing)
        one = np.ones((1, 1))
        sampled_lqr_kernel(0.0 * one, one, one, one, 1.0)

    @property
    def last_split(self) -> tuple[np.ndarray, np.ndarray]:
        """(slow, fast) joint torques [N m] of the last :meth:`control` call or :meth:`predict` row."""
        return self._split[0].copy(), self._split[1].copy()

    @last_split.setter
    def last_split(self, split) -> None:
        self._split[0], self._split[1] = split

    def _blocks(self, scheduled):
        """The compliance's blocks at the joint angles beyond the shoulder ``scheduled`` (q_f = 0)."""
        nj = self.n_joints
        angles = np.zeros(nj)
        angles[1:] = scheduled
        P = np.linalg.inv(self.series.terms(angles, np.zeros(nj))[0])  # the projection's M_L to 1e-14
        return P[:nj, :nj], P[:nj, nj:], P[nj:, :nj], P[nj:, nj:]

    def fast_subsystem(self, scheduled) -> tuple[np.ndarray, np.ndarray]:
        """(A_f, B_f) of the fast subsystem at the joint angles beyond the shoulder ``scheduled`` [rad], in the
        fast time: eta' = A_f eta + B_f tau_f, A_f = [0 I; -K~ P_ff 0], B_f = [0; K~ P_fr]."""
        _, _, P_fr, P_ff = self._blocks(np.ravel(scheduled))
        nf = P_ff.shape[0]
        A = np.zeros((2 * nf, 2 * nf))
        A[:nf, nf:] = np.eye(nf)
        A[nf:, :nf] = -self.K_tilde @ P_ff
        B = np.zeros((2 * nf, self.n_joints))
        B[nf:] = self.K_tilde @ P_fr
        return A, B

    def solved_gain(self, scheduled) -> np.ndarray:
        """The sampled-data LQR gain (n, 2 n_f) solved at exactly these angles (scipy's
        :func:`~controllers.lqr.sampled_lqr`): what the schedule interpolates."""
        A, B = self.fast_subsystem(scheduled)
        return sampled_lqr(A, B, self.Q, self.R, self.control_dt / self.epsilon)[0]

    def node_gain(self, scheduled) -> np.ndarray:
        """:meth:`solved_gain` by the compiled regulator (:func:`~controllers.lqr.sampled_lqr_kernel`, the
        same gain to 1e-11 in 0.1 to 0.3 ms, where scipy takes 1 to 2), scipy's if its doubling does not
        converge: the schedule's nodes."""
        A, B = self.fast_subsystem(scheduled)
        K, _, doublings = sampled_lqr_kernel(A, B, self.Q, self.R, self.control_dt / self.epsilon)
        if doublings < 0 or not np.all(np.isfinite(K)):
            return self.solved_gain(scheduled)
        return K

    def fast_gain(self, scheduled) -> np.ndarray:
        """The fast subsystem's sampled-data LQR gain (n, 2 n_f) at these joint angles beyond the shoulder
        [rad], interpolated in :attr:`schedule` (its nodes solved on first use)."""
        return self.schedule.gain(np.ravel(np.asarray(scheduled, dtype=float)))

    def _rigid_terms(self, angles, rates):
        """(M_L, h) of the reduced model at the measured joints with q_f = 0: its mass matrix and
        velocity terms (M_L z'' = tau_z + h there; no elastic force), projected from the multibody
        model (:class:`~flexarm_env.model.chain_projection.RigidChainTerms`: the reduced model's to 1e-14)."""
        return self.rigid.terms(angles, rates)

    def slow_torque(self, angles, rates, terms=None) -> np.ndarray:
        """The rigid arm's computed torque (q_f = 0) for the commanded joint accelerations [N m], scaled by
        :meth:`feasible_scale` under a ``torque_margin``; ``terms``: :meth:`_rigid_terms` already evaluated."""
        nj = self.n_joints
        M, h = self._rigid_terms(angles, rates) if terms is None else terms
        inertial = M[:nj, :nj] @ self.commanded_acceleration(angles, rates)
        return self.feasible_scale(inertial, h[:nj]) * inertial - h[:nj]

    def feasible_scale(self, inertial, h_r) -> float:
        r"""The largest :math:`s \in [0, 1]` with :math:`|s\,(M_{rr} a)_j - h_j| \le m\,\tau_{max,j}` on every
        joint, m the ``torque_margin`` (1 without one: the law unscaled). ``inertial`` is :math:`M_{rr} a`.

        Scaling the commanded accelerations together keeps their direction (the rigid joints still move
        together) and asks for a torque the motors can give, which the singular-perturbation design assumes:
        its quasi-steady elastic forces are those of the slow torque. Unscaled, on FlexArm3-v0 the slow law
        asks for about five times the limits at the start, the quasi-steady forces are those of a torque that
        is never applied, and the fast loop, chasing them, holds every joint at its limit for most of the
        first second.
        """
        if self.torque_margin is None:
            return 1.0
        s = 1.0
        for j, t_a in enumerate(inertial):
            if abs(t_a) > 1e-15:
                limit = self.torque_margin * self.max_torque[j]
                s = min(s, max((math.copysign(limit, t_a) + h_r[j]) / t_a, 0.0))
        return s

    def control(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        """The composite torques [N m], unsaturated (module docstring): the reference law, which
        :meth:`predict` computes compiled."""
        nj = self.n_joints
        if self.slow_frame == "root":
            angles, rates = self.root_angles(angles, q_f), self.root_angles(rates, q_f_dot)
        M, h = terms = self._rigid_terms(angles, rates)
        slow = self.slow_torque(angles, rates, terms)
        P = np.linalg.inv(M)  # the compliance at q_f = 0 (as _blocks, which the fast gain uses)
        P_fr, P_ff = P[nj:, :nj], P[nj:, nj:]
        zeta_bar = np.linalg.solve(P_ff, P_fr @ (slow + h[:nj]) + P_ff @ h[nj:])
        eta = np.r_[self.K_ff @ q_f - zeta_bar, self.epsilon * (self.K_ff @ q_f_dot)]
        fast = -self.fast_gain(angles[1:]) @ eta
        self.last_split = (slow, fast)
        return slow + fast

    def compiled_law(self) -> tuple[np.ndarray, np.ndarray]:
        """The law's constants for :func:`~controllers.composite_kernel.chain_composite_predict`
        (:func:`~controllers.composite_kernel.pack_chain_law`), packed once per observation spec."""
        if self._law is None or self._law[0] is not self.observation_spec:
            self.require_observation_spec()
            m, nj = self.model, self.n_joints
            slopes = np.zeros((nj, m.n - nj))
            for k in range(1, nj):
                sl = m.modal_slices[k - 1]
                slopes[k, sl.start - nj:sl.stop - nj] = m.links[k - 1].slope
            law = pack_chain_law(self.epsilon, self.observation_spec.scales, slopes, self.K_ff,
                                 self._observation_names(), self.slow_frame, self.schedule.nodes_per_turn, self.series,
                                 self.torque_margin)
            self._law = (self.observation_spec, *law)
        return self._law[1:]

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """:meth:`ChainController.predict` with the law compiled: the same actions (module docstring)."""
        law = self._law
        floats, ints = self.compiled_law() if law is None or law[0] is not self.observation_spec else law[1:]
        obs = np.asarray(observation, dtype=float)
        batch = obs.ndim == 2
        rows = np.ascontiguousarray(obs if batch else obs.reshape(1, -1))
        actions = np.empty((rows.shape[0], self.n_joints), dtype=np.float32)
        s = self.schedule
        first, status, changed = chain_composite_predict(floats, ints, rows, 0, self.target, self.omega_c,
                                                         self.max_torque, s.table, s.gains, actions, self._split,
                                                         self._missing)
        while status:
            if status == CHAIN_NOT_FINITE:  # the reference law says what is wrong (it raises)
                actions[first] = self.row_action(rows[first])
                first += 1
            else:  # the nodes of the row's cell that the schedule lacks
                s.add_missing(self._missing, status)
            first, status, more = chain_composite_predict(floats, ints, rows, first, self.target, self.omega_c,
                                                          self.max_torque, s.table, s.gains, actions, self._split,
                                                          self._missing)
            changed |= more
        if changed:
            self.retarget(self.target)
        return (actions if batch else actions[0]), None
