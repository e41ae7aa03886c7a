r"""The one base of every controller, on any arm: :class:`Controller`.

A controller maps the measured state of an arm of n joints, the joint angles
:math:`\theta` [rad], their rates [rad/s], the modal coordinates :math:`q_f` [m] and their
rates [m/s], to the n joint torques [N m], saturated at its torque limits. It has two forms:

* :meth:`Controller.torques` ``(t, angles, rates, q_f, q_f_dot) -> (n,)`` [N m], in SI units,
  ``t`` the time since the move started [s];
* :meth:`Controller.predict`, Stable-Baselines3's policy interface on the env's state
  observation, so that ``stable_baselines3.common.evaluation.evaluate_policy`` evaluates a
  controller like an agent; :meth:`Controller.for_env` builds one for an env's task and
  observation.

Two families implement it, one per kind of arm:

* :class:`~controllers.one_link.OneLinkController` (the paper's arm, FlexArm-v0 and its
  variants): a scalar law :math:`T(t, \theta, \dot\theta, q, \dot q)` and a policy state
  (time since the slew began, the angle it began from) for the time-dependent references
  of the shaped and optimal slews;
* :class:`~controllers.chain.ChainController` (any chain of n links: FlexArm2-v0, FlexArm3-v0):
  laws of the observation alone.

At n = 1 the chain family's PD, feedback linearization and composite control are the one-link
family's (the same torques to 1e-13 at any state; tests/controllers/test_one_family.py):
the one-link classes are kept as the paper's equations written out (eqs. 5-20), with the
policy state the one-link slews need.
"""

from __future__ import annotations

import numpy as np

from flexarm_env.validation import real, time_step

__all__ = ["Controller"]


class Controller:
    """Base class of every controller: measured state -> n joint torques [N m], saturated.

    Subclasses set :attr:`n_joints`, :attr:`max_torque` and :attr:`control_dt` (through
    :meth:`init_interface`), and implement :meth:`torques`, :meth:`predict` and
    :meth:`env_arguments`.

    Attributes
    ----------
    name : str
        Display name.
    time_invariant : bool
        True when the law reads the observation alone (no time, no policy state).
    n_joints : int
        Number of actuated joints (the length of :meth:`torques` and of ``predict``'s actions).
    max_torque : float or (n_joints,) ndarray
        Torque limits [N m] (a float on one joint).
    control_dt : float
        Control period [s]: the step of ``predict``'s clock and of any sampled-data gain.
    observation_spec : ObservationSpec or None
        The env's state observation, which :meth:`predict` decodes.
    """

    name = "controller"
    #: True when the law reads the observation alone (no time, no policy state).
    time_invariant = False
    n_joints = 1

    def init_interface(self, max_torque, control_dt, observation_spec, n_joints: int = 1) -> None:
        """Check and set the interface every controller shares: torque limits [N m], positive and finite
        (one value, or one per joint), the control period [s] and the env's observation spec."""
        values = np.ravel(np.asarray(max_torque, dtype=object))
        if values.size != n_joints:
            raise ValueError(f"max_torque must hold {n_joints} values (one per joint), got {max_torque!r}")
        one = np.ndim(max_torque) == 0
        limits = [real("max_torque" if one else f"max_torque[{j}]", v, 0.0, low_open=True, unit="N m")
                  for j, v in enumerate(values)]
        self.n_joints = int(n_joints)
        self.max_torque = limits[0] if one else np.array(limits)
        self.control_dt = time_step(control_dt, "control_dt")
        self.observation_spec = observation_spec

    @property
    def torque_limits(self) -> np.ndarray:
        """(n_joints,) torque limits [N m], on any arm."""
        return np.broadcast_to(np.asarray(self.max_torque, dtype=float), (self.n_joints,)).copy()

    # -- building one for an env ---------------------------------------------------------------
    @classmethod
    def env_arguments(cls, env) -> dict:
        """The constructor's arguments that come from ``env`` (unwrapped, its observation the state): its
        task's target and torque limits, its control period and observation spec."""
        raise NotImplementedError

    @classmethod
    def for_env(cls, env, **kwargs):
        """A controller for ``env``'s task and observation (wrapped or not); ``kwargs`` are the subclass's own
        options and override what the env gives.

        Raises
        ------
        ValueError
            If the env's observation is not the full state, which the controllers decode.
        """
        unwrapped = env.unwrapped
        if unwrapped.config.observation.kind != "state":
            raise ValueError("the classical controllers need the full-state observation (observation='state')")
        return cls(**{**cls.env_arguments(unwrapped), **kwargs})

    def require_observation_spec(self) -> None:
        """Raise the error :meth:`predict` gives without the env's observation spec."""
        if self.observation_spec is None:
            raise ValueError(f"{type(self).__name__}.predict() needs the env's observation spec: "
                             "build the controller with for_env(env)")

    # -- the two forms ---------------------------------------------------------------------------
    def torques(self, t, angles, rates, q_f, q_f_dot) -> np.ndarray:
        """The saturated joint torques (n_joints,) [N m] at ``t`` [s] since the move started, from the joint
        angles [rad] and rates [rad/s] (n_joints,) and the modal coordinates [m] and rates [m/s]."""
        raise NotImplementedError

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's ``predict`` on the env's state observation: (actions in [-1, 1]^n_joints, policy state)."""
        raise NotImplementedError
