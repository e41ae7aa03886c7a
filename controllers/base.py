"""Common interface of the classical controllers.

Every controller has two forms:

* ``torque(t, state) -> float`` [N m], with ``state`` an
  :class:`~flexarm_env.physics.ArmState`, for :func:`flexarm_env.simulate.simulate` on either
  formulation;
* ``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``,
  Stable-Baselines3's policy interface, acting on FlexArm-v0 observations (full state,
  decoded with the env's :class:`~flexarm_env.envs.task.ObservationSpec`), so that
  ``stable_baselines3.common.evaluation.evaluate_policy`` evaluates it like an agent.

The output is saturated at ``max_torque``, as the environment clips its action.
The policy state carried between ``predict`` calls is, per environment, the time since the
episode started and the joint angle it started from (``episode_start`` resets it), so
time-dependent references work inside ``evaluate_policy``.
"""

from __future__ import annotations

import math

import numpy as np

from flexarm_env.model import ArmParameters

from .arm_model import ArmModel
from .gains import gains_from_first_mode

__all__ = ["Controller"]


class Controller:
    """Base class: subclasses implement :meth:`control` in physical units."""

    name = "controller"

    def __init__(
        self,
        target: float = math.pi / 2,
        initial_angle: float = 0.0,
        max_torque: float = 20.0,
        params: ArmParameters | None = None,
        observation_spec=None,
        control_dt: float = 5e-3,
        model: ArmModel | None = None,
    ):
        self.target = float(target)
        self.initial_angle = float(initial_angle)
        self.max_torque = float(max_torque)
        if not (math.isfinite(self.max_torque) and self.max_torque > 0):
            raise ValueError(f"max_torque must be positive, got {max_torque!r}")
        self.model = model if model is not None else ArmModel(params or ArmParameters())
        self.observation_spec = observation_spec
        self.control_dt = float(control_dt)

    @classmethod
    def for_env(cls, env, params: ArmParameters | None = None, **kwargs):
        """A controller for ``env``'s task and observation, with its own (nominal) model.

        Only the interface is read from the env (target, torque scale, observation scales,
        control period); the model is ``params`` (default: the paper's nominal arm).
        """
        e = env.unwrapped
        if getattr(e, "observation", "state") != "state":
            raise ValueError("the classical controllers need the full-state observation (observation='state')")
        return cls(
            target=e.target,
            initial_angle=e.initial_angle,
            max_torque=e.max_torque,
            params=params,
            observation_spec=e.observation_spec,
            control_dt=e.control_dt,
            **kwargs,
        )

    def _joint_gains(self, kp, kv, separation) -> None:
        """kp, kv from the rule of :mod:`controllers.gains` unless given."""
        g = gains_from_first_mode(self.model.params, separation)
        self.kp = g.kp if kp is None else float(kp)
        self.kv = g.kv if kv is None else float(kv)

    # -- the control law, physical units -------------------------------------------------
    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        raise NotImplementedError

    def saturate(self, torque: float) -> float:
        return min(max(torque, -self.max_torque), self.max_torque)

    # -- simulate() form ---------------------------------------------------------------------
    def torque(self, t, state) -> float:
        T = self.control(t, state.theta, state.theta_dot, np.asarray(state.q), np.asarray(state.q_dot),
                         self.target, self.initial_angle)
        return self.saturate(T)

    def __call__(self, t, state) -> float:
        return self.torque(t, state)

    # -- SB3 policy form -------------------------------------------------------------------------
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if self.observation_spec is None:
            raise ValueError("predict() needs the env's observation spec: build the controller with for_env(env)")
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs)
        n_env = obs.shape[0]
        d = self.observation_spec.decode(obs)
        if state is None:
            state = np.zeros((n_env, 2))
            state[:, 1] = d["theta"]
            fresh = np.ones(n_env, dtype=bool)
        else:
            state = np.array(state, dtype=float).reshape(n_env, 2)
            fresh = np.zeros(n_env, dtype=bool)
        if episode_start is not None:
            fresh |= np.asarray(episode_start, dtype=bool).reshape(n_env)
        state[fresh, 0] = 0.0
        state[fresh, 1] = d["theta"][fresh]
        actions = np.empty((n_env, 1), dtype=np.float32)
        for k in range(n_env):
            T = self.control(state[k, 0], d["theta"][k], d["theta_dot"][k], d["q"][k], d["q_dot"][k],
                             d["target"][k], state[k, 1])
            actions[k, 0] = self.saturate(T) / self.max_torque
        state[:, 0] += self.control_dt
        return (actions[0] if single else actions), state
