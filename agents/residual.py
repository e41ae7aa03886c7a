"""Residual RL on any arm: the agent adds a bounded correction to a classical controller.

``FlexArmResidual-v0`` (on FlexArm-v0), ``FlexArm2Residual-v1`` and ``FlexArm3Residual-v1`` (on the chains) are one env,
:class:`ResidualEnv`, whose action a in [-1, 1]^n (n joints) is added to a base controller's
normalized torques (``base``: composite control by default, any controller of
:func:`controllers.make_controller` that applies to the arm) after scaling by
``residual_bound``:

    torques = max_torque * clip(u_base(obs) + residual_bound * a, -1, 1)   (per joint).

At a = 0 the env behaves exactly like its base controller, so learning starts from a policy
that already settles the move and only has to find what improves it. The controller is
built for the env by :func:`controllers.make_controller` (the one-link controllers from their
own nominal model, like every classical baseline).
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator

import flexarm_env  # noqa: F401  (registers the arms' envs, whose episode lengths these envs keep)
from controllers.registry import arm_of, controllers_for, make_controller
from flexarm_env.validation import flag, real, real_array

__all__ = ["ResidualEnv", "make_residual_env", "make_deprecated_env", "RESIDUAL_ID", "RESIDUAL_ENVS", "DEPRECATED_ENVS",
           "BASES", "register"]

RESIDUAL_ID = "FlexArmResidual-v0"
_CHAIN = {"observe_base": True, "observe_time": False}
#: The registered residual envs: id -> (the env they wrap, their defaults).
RESIDUAL_ENVS = {RESIDUAL_ID: ("FlexArm-v0", {}), "FlexArm2Residual-v1": ("FlexArm2-v0", _CHAIN),
                 "FlexArm3Residual-v1": ("FlexArm3-v0", _CHAIN)}
#: Ids replaced by a new version (CHANGELOG.md, "Versions of the environments"), kept for one minor release:
#: old id -> its successor. Made, they warn and are their successor (their old numbers are gone: the chains'
#: composite control now interpolates its fast gain).
DEPRECATED_ENVS = {"FlexArm2Residual-v0": "FlexArm2Residual-v1", "FlexArm3Residual-v0": "FlexArm3Residual-v1"}
#: The classical controllers a residual agent can act on, per arm: cheap for any target (the
#: optimal-control ones solve a plan per slew, see controllers.optimal; NMPC a problem per step).
BASES = {"one-link": ("composite", "zvd", "zv", "fl", "pd", "time_optimal"),
         "chain": tuple(controllers_for("chain"))}


class ResidualEnv(gym.Wrapper):
    """The residual env: ``torques = max_torque * clip(u_base(obs) + residual_bound * a, -1, 1)``.

    ``action_rate_weight`` w adds the smoothness term ``-w |a_k - a_{k-1}|^2`` to the reward
    (``info["reward_action_rate"]``; a_{-1} = 0): it penalises the agent's own step-to-step
    change, not the base controller's planned switches. 0 (the default) leaves the reward
    the env's.

    ``residual_weight`` v adds ``-v |a_k|^2`` (``info["reward_residual"]``): a correction must
    pay for itself, so that the agent stays at its base (a = 0) where its critic knows no
    better (action regularisation; early critics otherwise drag a good base away).

    ``observe_base=True`` appends to the observation what the agent cannot otherwise know of a
    time-varying base (a shaped slew, a tracked plan) once targets and starts vary: the base's
    normalised torques for this step (each in [-1, 1]) and, with ``observe_time`` (default:
    as ``observe_base``), the elapsed fraction of the horizon (in [0, 1]), as residual policy
    learning does (Silver et al. 2018, Johannink et al. 2019).

    ``info`` gains the base's torques [N m]: ``base_torque`` (a number) on a one-joint arm,
    ``base_torques`` (per joint) otherwise.
    """

    def __init__(self, env: gym.Env, residual_bound: float = 0.25, base: str = "composite",
                 action_rate_weight: float = 0.0, observe_base: bool = False, residual_weight: float = 0.0,
                 observe_time: bool | None = None):
        super().__init__(env)
        self.residual_bound = real("residual_bound", residual_bound, 0.0, 2.0, low_open=True)
        self.action_rate_weight = real("action_rate_weight", action_rate_weight, 0.0, 1e6)
        self.residual_weight = real("residual_weight", residual_weight, 0.0, 1e6)
        self.observe_base = flag("observe_base", observe_base)
        self.observe_time = self.observe_base if observe_time is None else flag("observe_time", observe_time)
        bases = BASES[arm_of(env)]
        if base not in bases:
            raise ValueError(f"base must be one of {', '.join(bases)}, got {base!r}")
        self.controller = make_controller(base, env)
        self.n_joints = int(np.prod(env.action_space.shape))
        low, high = [-1.0] * self.n_joints * self.observe_base, [1.0] * self.n_joints * self.observe_base
        if self.observe_time:
            low, high = low + [0.0], high + [1.0]
        if low:
            inner = env.observation_space
            self.observation_space = gym.spaces.Box(np.append(inner.low, low).astype(np.float32),
                                                    np.append(inner.high, high).astype(np.float32), dtype=np.float32)
        self._horizon = float(env.unwrapped.config.task.horizon)
        self._state = None
        self._base = None
        self._last_action = np.zeros(self.n_joints)

    def _next_base(self, obs, start: bool):
        """The base's action for the coming step (its policy state advanced), from ``obs``."""
        base, self._state = self.controller.predict(obs, self._state, np.full(1, start))
        self._base = np.asarray(base, dtype=np.float64).reshape(self.n_joints)

    def _observe(self, obs, time: float):
        extra = []
        if self.observe_base:
            extra += list(np.clip(self._base, -1.0, 1.0))
        if self.observe_time:
            extra.append(min(time / self._horizon, 1.0))
        return np.concatenate([obs, np.array(extra, dtype=np.float32)]) if extra else obs

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._state = None
        self._last_action = np.zeros(self.n_joints)
        self._next_base(obs, True)
        return self._observe(obs, 0.0), info

    def step(self, action):
        count = {1: "one", 2: "two", 3: "three"}.get(self.n_joints, str(self.n_joints))
        what = f"{count} finite number{'s' if self.n_joints > 1 else ''}"
        a = real_array("action", action, what).reshape(-1)
        if a.size != self.n_joints or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be {what}, got {action!r}")
        if self._base is None:
            raise gym.error.ResetNeeded("call reset before step")
        base = self._base
        a = np.clip(a, -1.0, 1.0)
        total = np.clip(base + self.residual_bound * a, -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(total.astype(np.float32))
        if self.n_joints == 1:
            info["base_torque"] = float(base[0]) * self.controller.max_torque
        else:
            info["base_torques"] = base * self.controller.max_torque
        change = a - self._last_action
        rate = -self.action_rate_weight * float(change @ change)
        self._last_action = a
        info["reward_action_rate"] = rate
        size = -self.residual_weight * float(a @ a)
        info["reward_residual"] = size
        self._next_base(obs, False)
        return self._observe(obs, info["time"]), float(reward) + rate + size, terminated, truncated, info


def make_residual_env(env_id: str = "FlexArm-v0", residual_bound: float = 0.25, render_mode=None,
                      base: str = "composite", action_rate_weight: float = 0.0, observe_base: bool = False,
                      residual_weight: float = 0.0, observe_time: bool | None = None, **kwargs) -> gym.Env:
    """Entry point of the residual envs: ``env_id``'s env (made from its registered entry point,
    with ``kwargs``; the state observation) under :class:`ResidualEnv` with the other arguments."""
    if kwargs.get("observation", "state") != "state":
        raise ValueError(f"a residual env's base controller acts on the state observation (observation='state'), "
                         f"got observation={kwargs['observation']!r}")
    spec = gym.spec(env_id)
    inner = load_env_creator(spec.entry_point)(render_mode=render_mode, **{**spec.kwargs, **kwargs})
    return ResidualEnv(inner, residual_bound, base, action_rate_weight, observe_base, residual_weight, observe_time)


def make_deprecated_env(replaced_by: str, **kwargs) -> gym.Env:
    """Entry point of a deprecated id: a DeprecationWarning, then its successor's env (``kwargs`` as for it)."""
    warnings.warn(f"this env id is deprecated: use {replaced_by} (the same env, now versioned; CHANGELOG.md)",
                  DeprecationWarning, stacklevel=2)
    return make_residual_env(**{**gym.spec(replaced_by).kwargs, **kwargs})


def register() -> None:
    for env_id, (inner, defaults) in RESIDUAL_ENVS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="agents.residual:make_residual_env",
                         max_episode_steps=gym.spec(inner).max_episode_steps, kwargs={"env_id": inner, **defaults})
    for env_id, successor in DEPRECATED_ENVS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="agents.residual:make_deprecated_env",
                         max_episode_steps=gym.spec(successor).max_episode_steps, kwargs={"replaced_by": successor})
