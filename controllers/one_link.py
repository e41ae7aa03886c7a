"""The one-link arm's controllers (FlexArm-v0 and its variants): :class:`OneLinkController`.

A :class:`~controllers.base.Controller` on one joint. Every one-link controller has two forms:

* ``torque(t, state) -> float`` [N m], with ``state`` an
  :class:`~flexarm_env.simulation.arm.ArmState`, for :func:`flexarm_env.simulation.simulate` on either
  formulation;
* ``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``,
  Stable-Baselines3's policy interface, acting on FlexArm-v0 observations (full state,
  decoded with the env's :class:`~flexarm_env.tasks.observation.ObservationSpec`), so that
  ``stable_baselines3.common.evaluation.evaluate_policy`` evaluates it like an agent.

The output is saturated at ``max_torque``, as the environment clips its action.
The policy state carried between ``predict`` calls is, per environment, the time since the
episode started and the joint angle it started from (``episode_start`` resets it), so
time-dependent references work inside ``evaluate_policy``. The shaped slews and the
optimal-control policies read it; the laws of the observation alone (feedback
linearization, composite control, PD) say so with ``time_invariant = True``, and give the
same actions with or without a state. A controller that remembers more (an estimate made
during the episode) has ``state_size > 2`` columns, NaN at the start, which its
:meth:`OneLinkController.control` reads and writes through :attr:`OneLinkController.memory`.

Without a state (``action, _ = policy.predict(obs)``, the usual SB3 loop) a time-dependent
controller keeps the state itself, per environment, as a recurrent SB3 policy would have
to, and starts a new episode where ``episode_start`` says so or the observation shows one:

* the env's starting state: joint rate, modal coordinates, modal rates and tip deflection
  all exactly zero (at rest, beam undeformed). Mid-episode only an arm that has not moved
  shows it, and from rest a new slew is the right reference anyway. This check also runs
  when the state is passed, so a forgotten ``episode_start`` does not run the old clock on;
* a target other than the previous observation's;
* a joint angle that jumped from the previous observation's, beyond what the joint rates
  explain, by more than half the commanded step (at least :data:`NEW_EPISODE_JUMP`).

With observation noise the first check never fires and the others miss a new episode that
starts within that jump of where the last one ended: pass ``episode_start`` there (as
``evaluate_policy`` does). A batch of another size than the previous call's raises
``ValueError`` unless every environment in it is starting an episode.
"""

from __future__ import annotations

import math

import numpy as np

from flexarm_env.model import ArmParameters
from flexarm_env.tasks.slew import DEFAULT_CONTROL_DT, DEFAULT_MAX_TORQUE

from .arm_model import ArmModel
from .base import Controller
from .gains import gains_from_first_mode

__all__ = ["NEW_EPISODE_JUMP", "OneLinkController"]

#: Smallest jump of the joint angle between two observations [rad], beyond what the joint
#: rate explains, that a controller without a state takes for a new episode (nine standard
#: deviations of the difference of two angles observed with noise 0.01, the largest of
#: ``flexarm evaluate``).
NEW_EPISODE_JUMP = 0.2


class OneLinkController(Controller):
    """Base class of the one-link controllers: subclasses implement :meth:`control` in SI units.

    Parameters
    ----------
    target : float, optional
        Joint angle to reach [rad] (default pi/2); ``predict`` reads it from the
        observation instead.
    initial_angle : float, optional
        Joint angle the slew starts from [rad] (default 0), for :meth:`torque`.
    max_torque : float, optional
        Torque limit [N m], positive and finite (default 20): the output is saturated at
        it, and ``predict``'s actions are the torque divided by it.
    params : ArmParameters, optional
        The controller's own (nominal) arm model (default: the paper's arm); never the
        environment's true parameters.
    observation_spec : ObservationSpec, optional
        The env's observation scales, which ``predict`` needs to decode observations
        (:meth:`for_env` supplies it).
    control_dt : float, optional
        Control period [s] (default 0.005, the env's): the time step of ``predict``'s
        policy state and of the shaped slews' feedforward.
    model : ArmModel, optional
        A ready model of the arm, used instead of one built from ``params``.

    Attributes
    ----------
    name : str
        Display name.
    time_invariant : bool
        True when :meth:`control` reads neither ``t`` nor ``initial_angle``.

    Raises
    ------
    ValueError
        If ``max_torque`` is not a positive finite number, or ``control_dt`` not a real
        number in [:data:`~flexarm_env.validation.MIN_STEP`, :data:`~flexarm_env.validation.MAX_STEP`] s.
    """

    name = "controller"
    #: True when :meth:`control` reads neither ``t`` nor ``initial_angle`` (the policy state).
    time_invariant = False
    #: Columns of the policy state per env: time [s], initial angle [rad], then the
    #: subclass's own (NaN at an episode's start), which :meth:`control` finds in ``memory``.
    state_size = 2

    def __init__(
        self,
        target: float = math.pi / 2,
        initial_angle: float = 0.0,
        max_torque: float = DEFAULT_MAX_TORQUE,
        params: ArmParameters | None = None,
        observation_spec=None,
        control_dt: float = DEFAULT_CONTROL_DT,
        model: ArmModel | None = None,
    ):
        self.target = float(target)
        self.initial_angle = float(initial_angle)
        self.init_interface(max_torque, control_dt, observation_spec)
        self.model = model if model is not None else ArmModel(params or ArmParameters())
        self._memory = None  # (state, theta, theta_dot, target) per env, of the last predict()
        #: The current env's extra policy-state columns (``state_size - 2``), a view that
        #: :meth:`control` may update; for :meth:`torque`, one set kept per run (reset at t = 0).
        self.memory = np.full(self.state_size - 2, np.nan)

    @classmethod
    def env_arguments(cls, env) -> dict:
        """What :meth:`~controllers.base.Controller.for_env` reads from a FlexArm-v0 env (its observation the full
        state): the target [rad], initial angle [rad], ``max_torque`` [N m], observation spec and ``control_dt``
        [s]. The model is not read: it is ``params`` (default: the paper's nominal arm), never the env's."""
        task = env.config.task
        return dict(target=task.target, initial_angle=task.initial_angle, max_torque=task.max_torque,
                    observation_spec=env.observation_spec, control_dt=env.config.control_dt)

    def _joint_gains(self, kp, kv, separation) -> None:
        """kp, kv from the rule of :mod:`controllers.gains` unless given."""
        g = gains_from_first_mode(self.model.params, separation)
        self.kp = g.kp if kp is None else float(kp)
        self.kv = g.kv if kv is None else float(kv)

    # -- the control law, physical units -------------------------------------------------
    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        """The control law: the joint torque before saturation.

        Parameters
        ----------
        t : float
            Time since the slew (episode) started [s].
        theta : float
            Joint angle [rad].
        theta_dot : float
            Joint rate [rad/s].
        q : (n_modes,) ndarray
            Modal coordinates [m].
        q_dot : (n_modes,) ndarray
            Modal rates [m/s].
        target : float
            Joint angle to reach [rad].
        initial_angle : float
            Joint angle the slew started from [rad].

        Returns
        -------
        float
            Joint torque [N m], not yet saturated (see :meth:`saturate`).
        """
        raise NotImplementedError

    def saturate(self, torque: float) -> float:
        """``torque`` [N m] clipped to [-max_torque, max_torque]."""
        return min(max(torque, -self.max_torque), self.max_torque)

    # -- simulate() form ---------------------------------------------------------------------
    def torque(self, t, state) -> float:
        """The saturated joint torque [N m] at time ``t`` [s], the form :func:`~flexarm_env.simulation.simulate` calls.

        Parameters
        ----------
        t : float
            Time since the start of the slew [s].
        state : ArmState
            The measured state: joint angle [rad] and rate [rad/s], modal coordinates [m]
            and rates [m/s]; the target and initial angle are the controller's own.

        Returns
        -------
        float
            Joint torque [N m] in [-max_torque, max_torque].
        """
        return self._run_torque(t, state.theta, state.theta_dot, np.asarray(state.q), np.asarray(state.q_dot))

    def torques(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        """:meth:`torque` in the form of every arm's controllers: (1,) [N m] from the joint angle and rate as
        (1,) arrays, the modal coordinates and rates (see :meth:`~controllers.base.Controller.torques`)."""
        return np.array([self._run_torque(t, float(np.ravel(angles)[0]), float(np.ravel(rates)[0]),
                                          np.asarray(q_f, dtype=float), np.asarray(q_f_dot, dtype=float))])

    def _run_torque(self, t, theta, theta_dot, q, q_dot) -> float:
        """The saturated law on the controller's own target and initial angle, its memory kept per run."""
        if t == 0.0 or self.memory.base is not None:  # a new run, or left pointing into a predict() state
            self.memory = np.full(self.state_size - 2, np.nan)
        return self.saturate(self.control(t, theta, theta_dot, q, q_dot, self.target, self.initial_angle))

    def __call__(self, t, state) -> float:
        return self.torque(t, state)

    # -- SB3 policy form -------------------------------------------------------------------------
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's ``predict``: actions in [-1, 1] and the policy state (n_env, state_size) [s, rad, ...].

        Without ``state``, time-dependent controllers use (and update) their own, starting
        new episodes as the module docstring says.

        Parameters
        ----------
        observation : (obs_dim,) or (n_env, obs_dim) array_like
            FlexArm-v0 full-state observations (scaled, decoded with ``observation_spec``).
        state : (n_env, state_size) array_like, optional
            The policy state returned by the previous call: per env, the time since the
            episode started [s], the joint angle it started from [rad] and (``state_size``
            > 2) the controller's own memory.
        episode_start : (n_env,) array_like of bool, optional
            Which envs start an episode with this observation.
        deterministic : bool, optional
            Ignored: the control laws are deterministic.

        Returns
        -------
        actions : (1,) or (n_env, 1) ndarray of float32
            Saturated torque / ``max_torque`` [-], in [-1, 1]; (1,) for a single observation.
        state : (n_env, state_size) ndarray
            The policy state for the next call, its time advanced by ``control_dt``.

        Raises
        ------
        ValueError
            Without an observation spec, or (without a state) for a batch of another size
            than the previous call's unless every env in it starts an episode.
        """
        self.require_observation_spec()
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs)
        n_env = obs.shape[0]
        d = self.observation_spec.decode(obs)
        fresh = self._at_start(d)
        if episode_start is not None:
            fresh |= np.asarray(episode_start, dtype=bool).reshape(n_env)
        width = self.state_size
        if state is not None:
            state = np.array(state, dtype=float).reshape(n_env, width)
        elif self.time_invariant:
            state = np.zeros((n_env, width))
            fresh[:] = True
        else:
            state, new = self._own_state(d, fresh)
            fresh |= new
        state[fresh, 0] = 0.0
        state[fresh, 1] = d["theta"][fresh]
        state[fresh, 2:] = np.nan
        actions = np.empty((n_env, 1), dtype=np.float32)
        for k in range(n_env):
            self.memory = state[k, 2:]
            T = self.control(state[k, 0], d["theta"][k], d["theta_dot"][k], d["q"][k], d["q_dot"][k],
                             d["target"][k], state[k, 1])
            actions[k, 0] = self.saturate(T) / self.max_torque
        state[:, 0] += self.control_dt
        if not self.time_invariant:
            self._memory = (state.copy(), d["theta"].copy(), d["theta_dot"].copy(), d["target"].copy())
        return (actions[0] if single else actions), state

    @staticmethod
    def _at_start(d) -> np.ndarray:
        """Per env: the observation is the env's starting state (at rest, beam undeformed)."""
        return ((d["theta_dot"] == 0) & (d["tip_deflection"] == 0)
                & np.all(d["q"] == 0, axis=-1) & np.all(d["q_dot"] == 0, axis=-1))

    def _own_state(self, d, fresh):
        """The state kept from the last call and, per env, whether the observation starts an episode."""
        n_env = fresh.size
        if self._memory is None or self._memory[0].shape[0] != n_env:
            if self._memory is not None and not fresh.all():
                raise ValueError(
                    f"predict() without a state got {n_env} observations after {self._memory[0].shape[0]}: "
                    "pass the state it returned, or episode_start, to say which environments start an episode")
            return np.zeros((n_env, self.state_size)), np.ones(n_env, dtype=bool)
        state, theta, theta_dot, target = self._memory
        moved = d["theta"] - theta - 0.5 * self.control_dt * (d["theta_dot"] + theta_dot)
        jumped = np.abs(moved) > np.maximum(0.5 * np.abs(target - state[:, 1]), NEW_EPISODE_JUMP)
        retargeted = np.abs(d["target"] - target) > 1e-6
        return state.copy(), jumped | retargeted
