"""Stable-Baselines3 ``VecEnv`` over the batched FlexArm-v0 (needs stable-baselines3).

    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv
    venv = FlexArmSB3VecEnv(num_envs=64, payload_mass_range=(0.0, 0.3))
    model = PPO("MlpPolicy", venv).learn(1_000_000)

SB3's conventions: ``step_wait`` returns ``(obs, rewards, dones, infos)`` with ``infos`` a
list of dicts; a finished sub-environment is reset in the same step, its last observation
in ``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` true when
the horizon (not a termination) ended it. Per-step infos carry only what SB3 reads (plus
``theta``, ``tip_deflection`` and ``torque`` of finished episodes); the full info arrays of
the last step are in :attr:`last_infos`.
"""

from __future__ import annotations

import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as e:  # pragma: no cover
    from gymnasium.error import DependencyNotInstalled

    raise DependencyNotInstalled('the SB3 adapter needs stable-baselines3: pip install "flexarm[rl]"') from e

from gymnasium.vector import AutoresetMode

from .vector import FlexArmVectorEnv, batch_actions

__all__ = ["FlexArmSB3VecEnv"]


class FlexArmSB3VecEnv(VecEnv):
    def __init__(self, num_envs: int = 8, **kwargs):
        self.venv = FlexArmVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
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
        """``actions`` of shape (num_envs, 1) or (num_envs,), as SB3's policies give them."""
        N = self.num_envs
        self._actions = batch_actions(actions, N, np.float32).reshape(N, 1)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = terminated | truncated
        out = [{} for _ in range(self.num_envs)]
        if dones.any():
            final = infos["final_info"]
            for i in np.flatnonzero(dones):
                out[i] = {
                    "terminal_observation": infos["final_obs"][i],
                    "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                    "theta": float(final["theta"][i]),
                    "tip_deflection": float(final["tip_deflection"][i]),
                    "torque": float(final["torque"][i]),
                }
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
