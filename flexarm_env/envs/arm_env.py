"""One env for every arm and task: the Gymnasium loop, written once.

An env is a configuration, a task and, inside the task, the simulated arm (dm_control's
environment / task / physics split). :class:`ArmEnv` does what every env does the same way:
check the render mode, build the configuration (a ``config`` or the keyword arguments),
check and scale the action, count steps, end an episode (termination, truncation at the
horizon, the terminal step's penalty), and render. What differs between tasks is behind the
:class:`Task` protocol, implemented by :class:`~flexarm_env.envs.slew_task.SlewTask` (the
paper's slew on the one-link arm: FlexArm-v0 and its variants) and
:class:`~flexarm_env.envs.reach_task.ReachTask` (the reach on any chain: FlexArm2-v0,
FlexArm3-v0); the named env classes (:class:`~flexarm_env.envs.flexarm.FlexArmEnv`,
:class:`~flexarm_env.envs.chain.ChainEnv`) only pick the task and document it.
"""

from __future__ import annotations

import math
from typing import Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..validation import real_array
from .env_arguments import check_render_mode, config_from
from .rendering import Rendered

__all__ = ["ArmEnv", "Task"]


class Task(Protocol):
    """What :class:`ArmEnv` asks of a task. The task holds the simulated arm (``physics``) and the
    episode's state (target, settling bands, the last torques and the buffers its compiled kernel
    writes); every method that changes them is called only after the inputs were checked.
    """

    config_class: type  # the configuration the task is built from (the env's keyword arguments)
    config: object
    physics: object  # the simulated arm
    n_joints: int  # actuated joints: the action's size
    max_torque: tuple[float, ...]  # torque at action 1, per joint [N m]
    observation_spec: object  # decodes observations (``decode``); scales and bounds
    observation_bounds: np.ndarray  # (dim,) bounds of the observation space [observation units]

    def episode_options(self, options) -> dict:
        """The reset options, checked (ValueError naming the option); draws nothing."""

    def start(self, options: dict, rng: np.random.Generator) -> None:
        """Begin an episode: draw its settings from ``rng``, apply ``options``, reset the arm."""

    def advance(self, torques: list[float], n_steps: int) -> tuple[int, str]:
        """Hold ``torques`` [N m] over ``n_steps`` simulator steps and evaluate the task: (bound code, error)
        with ``error`` the message of a SimulationError ("" if none; the state is then the last good step's)."""

    def reward(self) -> float:
        """The reward of the last step, without the terminal penalty."""

    def termination_penalty(self, steps: int, *bands) -> float:
        """reward_termination of a step ending the episode after ``steps`` steps (the episode's bands
        when ``bands`` is not given)."""

    def observation(self, rng: np.random.Generator) -> np.ndarray:
        """The observation of the current state (float32), noise drawn from ``rng``."""

    def episode_info(self, steps: int, penalty: float, code: int, error: str) -> dict:
        """The step's ``info`` (``code``: the bound code :meth:`advance` returned, 0 inside every bound)."""

    def make_renderer(self):
        """A renderer of the arm (:mod:`flexarm_env.envs.rendering`)."""

    def frame(self, renderer) -> np.ndarray:
        """An RGB frame of the arm, (H, W, 3) uint8, drawn by ``renderer``."""


class ArmEnv(Rendered, gym.Env):
    """The env of an arm and a task (module docstring): ``ArmEnv(render_mode, task=SlewTask, **kwargs)``.

    ``task`` is a :class:`Task` class; ``config`` one of its ``config_class`` instances, or the
    keyword arguments it is built from (not both). The action is the joint torques divided by
    the task's ``max_torque``, ``Box(-1, 1, (n_joints,))``: finite values outside [-1, 1] are
    clipped; NaN, infinity, another shape or what is not a real number raises ``ValueError``
    before anything changes (a one-joint arm also takes a scalar).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    def __init__(self, render_mode: str | None = None, *, task: type, config=None, **kwargs):
        check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.config = config = config_from(task.config_class, config, kwargs)
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / config.control_dt)))
        self.task = task(config)
        self.observation_spec = self.task.observation_spec
        bounds = np.asarray(self.task.observation_bounds).astype(np.float32)
        self.observation_space = spaces.Box(-bounds, bounds, dtype=np.float32)
        nj = self.n_joints = self.task.n_joints
        self.action_space = spaces.Box(-1.0, 1.0, shape=(nj,), dtype=np.float32)
        self._max_torque = tuple(self.task.max_torque)
        self._expected = "a number or an array of shape (1,)" if nj == 1 else f"an array of shape ({nj},)"
        self._shapes = ((1,), ()) if nj == 1 else ((nj,),)
        self._substeps, self._horizon_steps = config.substeps, config.horizon_steps  # what every step reads
        self._steps = 0
        self._renderer = None

    @property
    def physics(self):
        """The simulated arm (the task's)."""
        return self.task.physics

    @property
    def substeps(self) -> int:
        """Simulator steps per control step (``config.substeps``)."""
        return self.config.substeps

    @property
    def horizon_steps(self) -> int:
        """Control steps per episode (``config.horizon_steps``)."""
        return self.config.horizon_steps

    # -- gym API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = self.task.episode_options(options)  # before anything changes, the generator included
        super().reset(seed=seed)
        self.task.start(options, self.np_random)
        self._steps = 0
        info = self.task.episode_info(0, 0.0, 0, "")
        if self.render_mode == "human":
            self.render()
        return self.task.observation(self.np_random), info

    def step(self, action):
        torques = self.torques(action)
        code, error = self.task.advance(torques, self._substeps)
        self._steps += 1
        terminated = bool(code) or bool(error)
        penalty = self.task.termination_penalty(self._steps) if terminated else 0.0
        reward = self.task.reward() + penalty
        truncated = (not terminated) and self._steps >= self._horizon_steps
        info = self.task.episode_info(self._steps, penalty, code, error)
        if self.render_mode == "human":
            self.render()
        return self.task.observation(self.np_random), reward, terminated, truncated, info

    def torques(self, action) -> list[float]:
        """The joint torques [N m] of an action, checked (ValueError before anything changes) and clipped."""
        if type(action) is np.ndarray and action.dtype == np.float32 and action.shape == self._shapes[0]:
            values = action.tolist()  # the agents' and the checkers' form: float32 of the action space's shape
        else:
            a = real_array("action", action, self._expected)
            if a.shape not in self._shapes:
                raise ValueError(f"action must have shape ({self.n_joints},), got shape {a.shape}")
            values = a.reshape(-1).tolist()
        for v in values:
            if not math.isfinite(v):
                raise ValueError(f"action must be finite, got {values[0] if len(values) == 1 else values!r}")
        return [min(max(v, -1.0), 1.0) * limit for v, limit in zip(values, self._max_torque, strict=True)]

    # -- rendering --------------------------------------------------------------------
    def render(self):
        """``rgb_array``: a uint8 (H, W, 3) frame of the arm (transverse deflections exaggerated); ``human``: a
        window (needs pygame)."""
        if self.render_mode is None:
            env_id = getattr(self.spec, "id", None) or type(self).__name__
            gym.logger.warn("You are calling render method without specifying any render mode. "
                            f'Set render_mode at initialization, e.g. gym.make("{env_id}", render_mode="rgb_array")')
            return None
        if self._renderer is None:
            self._renderer = self.task.make_renderer()
        return self._present(self.task.frame(self._renderer))
