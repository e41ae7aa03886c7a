"""Stable-Baselines3 ``VecEnv`` over the batched env of any flexarm env id (needs stable-baselines3).

    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv
    venv = FlexArmSB3VecEnv(num_envs=64, payload_mass_range=(0.0, 0.3))  # FlexArm-v0
    venv = FlexArmSB3VecEnv(num_envs=64, env_id="FlexArm3-v0")
    model = PPO("MlpPolicy", venv).learn(1_000_000)

``env_id`` is any registered id with a batched version (its registration's
``vector_entry_point``: FlexArm-v0 and its variants, the chain envs), made with the id's
registered keyword arguments updated by ``kwargs``.

SB3's conventions: ``step_wait`` returns ``(obs, rewards, dones, infos)`` with ``infos`` a
list of dicts; a finished sub-environment is reset in the same step, its last observation
in ``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` true when
the horizon (not a termination) ended it. Per-step infos carry only what SB3 reads, plus the
ending step's ``info`` of finished episodes (``theta``, ``tip_deflection``, ``torque`` ... on
FlexArm-v0; ``joint_angles``, ``tip_deflections``, ``torques`` ... on a chain); the full info
arrays of the last step are in :attr:`last_infos`.
"""

from __future__ import annotations

import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as e:  # pragma: no cover
    from gymnasium.error import DependencyNotInstalled

    raise DependencyNotInstalled('the SB3 adapter needs stable-baselines3: pip install "flexarm[rl]"') from e

import gymnasium as gym
from gymnasium.envs.registration import load_env_creator
from gymnasium.vector import AutoresetMode

from ..validation import real_array

__all__ = ["FlexArmSB3VecEnv"]


def batched_env(env_id: str, num_envs: int, autoreset_mode, kwargs: dict):
    """The batched env of a registered id (its ``vector_entry_point``), with the id's keyword arguments
    updated by ``kwargs``; ValueError naming the ids that have one."""
    try:
        spec = gym.spec(env_id)
    except gym.error.Error as e:
        raise ValueError(f"env_id: {e}") from None
    if spec.vector_entry_point is None:
        batched = sorted(i for i, s in gym.registry.items() if i.startswith("FlexArm") and s.vector_entry_point)
        raise ValueError(f"{env_id} has no batched version; these have: {batched}")
    creator = load_env_creator(spec.vector_entry_point)
    return creator(num_envs, autoreset_mode=autoreset_mode, **{**spec.kwargs, **kwargs})


class FlexArmSB3VecEnv(VecEnv):
    def __init__(self, num_envs: int = 8, env_id: str = "FlexArm-v0", **kwargs):
        self.venv = batched_env(env_id, num_envs, AutoresetMode.SAME_STEP, kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._action_shape = (num_envs,) + self.venv.single_action_space.shape
        self.render_mode = None
        self._actions = None
        self.last_infos = {}

    def reset(self):
        seed = self._seeds if any(s is not None for s in self._seeds) else None
        options = {}
        for o in self._options:
            if o:
                raise ValueError("per-env reset options are not supported by the batched VecEnv; use env kwargs")
        obs, infos = self.venv.reset(seed=seed, options=options or None)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        self.last_infos = infos
        return obs

    def step_async(self, actions) -> None:
        """``actions`` of shape (num_envs, n_joints) (or (num_envs,) for one joint), as SB3's policies give them."""
        shape = self._action_shape
        a = real_array("actions", actions, f"an array of numbers of shape {shape}")
        if a.shape != shape and not (shape[1] == 1 and a.shape == shape[:1]):
            raise ValueError(f"actions must have shape {shape}, got shape {a.shape}")
        with np.errstate(over="ignore"):  # beyond float32: infinite, refused by the step
            self._actions = a.astype(np.float32).reshape(shape)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = terminated | truncated
        out = [{} for _ in range(self.num_envs)]
        if dones.any():
            final = infos["final_info"]
            keys = [k for k in final if not k.startswith("_")]
            for i in np.flatnonzero(dones):
                out[i] = {k: _entry(final[k][i]) for k in keys}
                out[i]["terminal_observation"] = infos["final_obs"][i]
                out[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        self.last_infos = infos
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    # -- attributes: the sub-environments are one batched object -------------------------
    def _indices(self, indices):
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name, indices=None):
        value = getattr(self.venv.template, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        raise AttributeError("the batched VecEnv's sub-environments share their settings; set them at creation")

    def env_method(self, method_name, *args, indices=None, **kwargs):
        raise AttributeError("the batched VecEnv has no per-env objects to call methods on")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._indices(indices)]


def _entry(value):
    """One sub-environment's entry of a batched info: a Python scalar, or a copy of its array."""
    if isinstance(value, np.ndarray):
        return value.copy()
    return value.item() if isinstance(value, np.generic) else value
