"""Batched FlexArm-v0: N arms stepped together in one compiled, parallel loop.

``gym.make_vec("FlexArm-v0", num_envs=N, vectorization_mode="vector_entry_point")`` returns a
:class:`FlexArmVectorEnv`, a :class:`gymnasium.vector.VectorEnv`. Every sub-environment
has its own parameters (the payload, drawn per sub-environment when randomised), its own
random generator (seeded ``seed + i`` as :class:`gymnasium.vector.SyncVectorEnv` does), and
the same numbers as a single FlexArm-v0: the substeps run the single simulator's compiled
step (:mod:`flexarm_env.simulation.batch`) and the task the single env's compiled
observation and reward (:mod:`flexarm_env.envs.task`). Payloads change by the affine
:class:`~flexarm_env.model.payload.PayloadFamily`, without re-assembling.

Truncation at the horizon (or at ``max_episode_steps``, which ``gym.make_vec`` passes from
the registration, if smaller). Autoreset: ``autoreset_mode`` is Gymnasium 1.x's
``NEXT_STEP`` by default (the step after an episode ends resets that sub-environment,
ignores its action and returns its first
observation with reward 0), or ``SAME_STEP`` (it resets in the step that ended the episode;
``info["final_obs"]`` and ``info["final_info"]`` hold what the ending step returned), the
mode the SB3 adapter (:mod:`flexarm_env.envs.sb3`) uses. ``info`` is a dict of arrays with
Gymnasium's ``_key`` masks. A ``SimulationError`` in one sub-environment terminates that
one only, its state (observation, multipliers, ``info["time"]``) left at its last good
simulator step as in FlexArm-v0. Actions are real numbers (as FlexArm-v0's) of shape (N, 1)
or (N,); ``reset`` checks the seeds and every option of every sub-environment before it
changes any. The MBD model
only (``model="lagrange"`` has no batched kernel: use ``vectorization_mode="sync"``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba import prange

from .._jit import cached_njit
from ..errors import SimulationError
from ..model.payload import PayloadFamily
from ..simulation import STATUS_MESSAGES, StateLayout
from ..simulation.batch import (
    CORRECTION,
    ITERATIONS,
    STEPS_DONE,
    BatchArrays,
    advance_member,
    allocate,
    member_model,
    member_residual,
)
from ..simulation.layout import OK, state_views
from ..validation import integer, real_array
from .flexarm import FlexArmEnv
from .sensors import SensorModel, sensor_readings
from .task import BOUND_NAMES, REWARD_TERMS, evaluate_task

__all__ = ["MAX_NUM_ENVS", "BatchedVectorEnv", "FlexArmVectorEnv", "batch_actions", "batch_step", "TaskArrays"]

_BOUND_NAMES = np.array(BOUND_NAMES, dtype=object)
#: Most sub-environments: each holds 3 kB (2 modes) to 12 kB (8 modes) of model, state and
#: workspace, so the largest batch takes at most 0.8 GB, and one step of it some seconds.
MAX_NUM_ENVS = 65_536


class TaskArrays(NamedTuple):
    """Per sub-environment task inputs and outputs of :func:`batch_step` (row k: sub-environment k)."""

    torque: np.ndarray  # (N,) held joint torque [N m]
    target: np.ndarray  # (N,) target angle [rad]
    band: np.ndarray  # (N,) settling band of the angle [rad]
    obs: np.ndarray  # (N, dim) full-state observation
    terms: np.ndarray  # (N, 5) reward terms
    readout: np.ndarray  # (N, 3) theta, dtheta/dt, tip deflection
    codes: np.ndarray  # (N,) int64 bound codes (0: inside)
    status: np.ndarray  # (N,) int64 simulator status (0: ok)
    residual: np.ndarray  # (N,) constraint residual
    noise: np.ndarray  # (N, 5) standard normal draws for the sensors
    sensor_obs: np.ndarray  # (N, 6) sensor observation


def batch_actions(actions, num_envs: int, dtype) -> np.ndarray:
    """``actions`` as an array of shape (num_envs, 1) or (num_envs,), or a ValueError naming the
    shape, or the actions and their dtype if they are not real numbers (complex, strings, ...:
    :func:`~flexarm_env.validation.real_array`)."""
    N = num_envs
    a = real_array("actions", actions, f"an array of numbers of shape ({N}, 1) or ({N},)")
    if a.dtype != dtype:
        with np.errstate(over="ignore"):  # beyond float32: infinite, refused by the step
            a = a.astype(dtype)
    if a.shape not in ((N, 1), (N,)):
        raise ValueError(f"actions must have shape ({N}, 1) or ({N},), got shape {a.shape}")
    return a


@cached_njit(parallel=True)
def batch_step(sim, settings, n_steps, restart, active, drives, arm, task_vector, sensors, use_sensors, out):
    """Step the ``active`` arms ``n_steps`` with their torques held, then evaluate every arm's task.

    ``sim`` is the simulator's :class:`~flexarm_env.simulation.batch.BatchArrays`,
    ``settings`` its :class:`~flexarm_env.simulation.layout.StepSettings`, ``arm`` the
    :class:`~flexarm_env.simulation.ArmCoordinates`, ``sensors`` the
    :class:`~flexarm_env.envs.sensors.SensorModel`, ``out`` the :class:`TaskArrays`.
    ``sim.info[k]`` receives Newton's (iterations, correction, residual) and the steps done (the columns
    :data:`~flexarm_env.simulation.batch.INFO_COLUMNS`).
    """
    # Numba's prange loses writes made through a tuple's attributes: unpack into names first.
    fb, ib, x, wf, piv, info = sim
    torque, target, band, obs, terms, readout, codes, status, residual, noise, sensor_obs = out
    for k in prange(x.shape[0]):
        model = member_model(fb[k], ib)  # once per arm and step
        if active[k]:
            status[k] = advance_member(model, settings, n_steps, torque[k:k + 1], restart[k], drives, x[k], wf[k],
                                       piv[k], info[k])
        state = state_views(x[k], model.n, model.m)
        q = state.q
        qd = state.qd
        codes[k] = evaluate_task(q, qd, arm, torque[k], target[k], band[k], task_vector, obs[k], terms[k],
                                 readout[k])
        residual[k] = member_residual(model, x[k], drives[0])
        if use_sensors:
            sensor_readings(q, qd, state.qdd, arm, sensors, target[k], noise[k], sensor_obs[k])


class BatchedVectorEnv(VectorEnv):
    """The batched env of every arm and task: ``reset`` and ``step`` (autoreset, failed
    sub-environments put back, termination, truncation, the terminal penalty), seeds and reset
    options checked for every sub-environment before any changes. A subclass holds the arm's
    arrays and implements, per task: ``_checked_actions(actions)`` ((N, n_j) checked values),
    ``_hold(actions, active)`` (the torques of the ``active`` ones), ``_reset_one(i, seed,
    options)``, ``_evaluate(active, n_steps, observed)`` (step the active arms, evaluate all,
    writing ``_status`` and ``_codes``), ``_band(i)`` (sub-environment i's settling band(s)),
    ``_step_rewards()`` ((N,) rewards without the penalty), ``_observation(i)``,
    ``_observations()`` and ``_infos(mask, penalty, errors)`` (reading ``_times``)."""

    def _setup(self, num_envs, autoreset_mode, render_mode, max_episode_steps, kwargs: dict):
        """The checks and attributes every batched env starts with: ``template`` (a single env of
        ``env_class`` made from ``kwargs``), ``config``, ``task``, ``num_envs``, ``max_steps``, the
        autoreset mode, metadata and the spaces. Returns the template."""
        num_envs = integer("num_envs", num_envs, 1, MAX_NUM_ENVS)
        if render_mode is not None:
            raise ValueError(f"the batched env does not render; use the single env ({self.env_class.__name__}) "
                             "with render_mode=...")
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode!r}") from None
        if self.autoreset_mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode must be NEXT_STEP or SAME_STEP")
        self.template = t = self.env_class(**kwargs)  # also the attributes SB3's get_attr reads
        self.config = c = t.config
        self.task = t.task
        self.num_envs = N = int(num_envs)
        if max_episode_steps is not None:
            max_episode_steps = integer("max_episode_steps", max_episode_steps, 1)
        # truncation like gym.make's TimeLimit on top of the env's own horizon
        self.max_steps = c.horizon_steps if max_episode_steps is None else min(int(max_episode_steps), c.horizon_steps)
        self.render_mode = None
        self.metadata = dict(t.metadata, autoreset_mode=self.autoreset_mode)
        self.single_observation_space = t.observation_space
        self.single_action_space = t.action_space
        self.observation_space = batch_space(t.observation_space, N)
        self.action_space = batch_space(t.action_space, N)
        return t

    def _seeds(self, seed) -> list:
        """One seed (None or an integer >= 0) per sub-environment, checked."""
        N = self.num_envs
        if seed is None:
            return [None] * N
        if not isinstance(seed, (str, bytes)) and np.ndim(seed) == 0:
            seed = integer("seed", seed, 0)
            return [seed + i for i in range(N)]
        seeds = list(seed) if not isinstance(seed, (str, bytes)) else None
        if seeds is None or len(seeds) != N:
            raise ValueError(f"seed must be None, an integer or a list of {N} of them, got {seed!r}")
        return [None if s is None else integer(f"seed[{i}]", s, 0) for i, s in enumerate(seeds)]

    @staticmethod
    def _per_env_option(value, n: int) -> bool:
        """True if an option's value holds one entry per sub-environment (scalar options)."""
        return not isinstance(value, (str, bytes)) and np.ndim(value) == 1 and len(value) == n

    def _reset_selection(self, seed, options) -> tuple[np.ndarray, list, dict]:
        """(reset mask, seeds, {sub-environment: its checked options}): all checked before any change."""
        N = self.num_envs
        seeds = self._seeds(seed)
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"options must be None or a dict, got {options!r}")
        options = {} if options is None else dict(options)
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(N, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (N,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a boolean array of shape ({N},) with a True")
        per_env = {k for k, v in options.items() if self._per_env_option(v, N)}
        checked = {}
        for i in np.flatnonzero(mask):
            opts = {k: (v[i] if k in per_env else v) for k, v in options.items()}
            try:
                checked[i] = self.task.episode_options(opts)
            except ValueError as e:
                raise ValueError(f"sub-environment {i}: {e}") from None
        return mask, seeds, checked

    def _put_back_failed(self, failed: np.ndarray, status: np.ndarray) -> tuple[np.ndarray, dict]:
        """As MBDSimulator.step: a sub-environment that failed in its first substep gets back what
        the restart or the jump changed (from ``_x_saved``). Returns the error messages (N,) and
        {sub-environment: time of its last good simulator step [s]} of the ``failed`` ones."""
        c, sim = self.config, self._sim
        errors = np.array([""] * self.num_envs, dtype=object)
        good_time = {}
        for i in np.flatnonzero(failed):
            done = int(sim.info[i, STEPS_DONE])
            if done == 0:
                sim.x[i] = self._x_saved[i]
            good_time[i] = t_good = (int(self._steps[i]) * c.substeps + done) * c.dt
            errors[i] = str(SimulationError(STATUS_MESSAGES[int(status[i])], t_good + c.dt,
                                            int(sim.info[i, ITERATIONS]), float(sim.info[i, CORRECTION])))
        return errors, good_time

    def _evaluate_reset(self, mask: np.ndarray) -> None:
        """Evaluate every sub-environment without stepping (the ``mask`` ones just reset)."""
        self._evaluate(np.zeros(self.num_envs, dtype=bool), 0, mask)

    # -- VectorEnv API ------------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        N = self.num_envs
        mask, seeds, checked = self._reset_selection(seed, options)
        for i in np.flatnonzero(mask):
            self._reset_one(i, seeds[i], checked[i])
        self._autoreset[mask] = False
        self._evaluate_reset(mask)
        for i in np.flatnonzero(mask):
            self._last_obs[i] = self._observation(i)
        self._times = self._steps * self.config.control_dt
        return self._last_obs.copy(), self._infos(mask, np.zeros(N), np.array([""] * N, dtype=object))

    def step(self, actions):
        N = self.num_envs
        a = self._checked_actions(actions)
        c = self.config
        sim = self._sim
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        resetting = self._autoreset.copy() if next_step else np.zeros(N, dtype=bool)
        for i in np.flatnonzero(resetting):
            self._reset_one(i, None, None)
        active = ~resetting
        self._hold(a, active)
        np.copyto(self._x_saved, sim.x)
        self._evaluate(active, c.substeps, np.ones(N, dtype=bool))
        ok = self._status == OK
        failed = active & ~ok
        # the failed ones put back, and every one evaluated at its last good step
        errors, good_time = self._put_back_failed(failed, self._status)
        if failed.any():
            self._evaluate(np.zeros(N, dtype=bool), 0, np.zeros(N, dtype=bool))
        self._restart[active] = ~ok[active]
        self._steps[active] += 1
        self._times = times = self._steps * c.control_dt  # as the single env's info["time"]
        for i, t_good in good_time.items():
            times[i] = t_good
        terminated = active & ((self._codes != 0) | failed)
        truncated = active & ~terminated & (self._steps >= self.max_steps)
        penalty = np.zeros(N)
        for i in np.flatnonzero(terminated):
            penalty[i] = self.task.termination_penalty(int(self._steps[i]), self._band(i))
        rewards = np.where(active, self._step_rewards() + penalty, 0.0)
        obs = self._observations()
        infos = self._infos(np.ones(N, dtype=bool), penalty, errors)
        rewards[resetting] = 0.0
        self._status[:] = OK
        done = terminated | truncated
        if next_step:
            self._autoreset = done
        elif done.any():
            self._times = np.where(done, 0.0, self._times)  # the reset sub-environments start again
            self._same_step_autoreset(obs, infos, done)
        self._last_obs = obs
        return obs.copy(), rewards, terminated, truncated, infos

    def close_extras(self, **kwargs):
        self.template.close()

    def _same_step_autoreset(self, obs, infos: dict, done: np.ndarray) -> None:
        """Reset the ``done`` sub-environments in this step: their first observation and info go
        into ``obs`` and ``infos``, what the ending step returned into ``final_obs`` / ``final_info``."""
        N = self.num_envs
        final_obs = np.full(N, None, dtype=object)
        final_info = {k: v.copy() for k, v in infos.items()}
        for i in np.flatnonzero(done):
            final_obs[i] = obs[i].copy()
            self._reset_one(i, None, None)
        self._evaluate_reset(done)
        reset_infos = self._infos(done, np.zeros(N), np.array([""] * N, dtype=object))
        for i in np.flatnonzero(done):
            obs[i] = self._observation(i)
            for k, v in reset_infos.items():
                if not k.startswith("_"):
                    infos[k][i] = v[i]
        infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
        infos["final_info"], infos["_final_info"] = final_info, done.copy()


class FlexArmVectorEnv(BatchedVectorEnv):
    """N FlexArm-v0 sub-environments on the batched kernel; kwargs as for FlexArm-v0."""

    #: The single env whose configuration, task and physics every sub-environment shares.
    env_class = FlexArmEnv

    def __init__(self, num_envs: int = 1, autoreset_mode=AutoresetMode.NEXT_STEP, render_mode=None,
                 max_episode_steps: int | None = None, **kwargs):
        t = self._setup(num_envs, autoreset_mode, render_mode, max_episode_steps, kwargs)
        c, N = self.config, self.num_envs
        if c.physics.model != "mbd":
            raise ValueError("the batched env runs the MBD model; for model='lagrange' use vectorization_mode='sync'")
        self.family = PayloadFamily(c.params)
        physics = t.physics
        self._arm = physics.coordinates
        self._settings = physics.sim.settings
        self._layout = StateLayout.of(physics.system)
        self._buffers = {}
        self._sim: BatchArrays = allocate(physics.system, N, self.family.buffer(0.0, 0.0).size, self.family.int_buffer)
        self._x_saved = np.zeros_like(self._sim.x)  # the states before a step, put back where it fails
        self._drives = np.zeros((c.substeps + 1, 0, 3))
        self._restart = np.ones(N, dtype=bool)
        self._payload = np.zeros((N, 2))
        self._steps = np.zeros(N, dtype=np.int64)
        self._out = TaskArrays(
            torque=np.zeros(N), target=np.full(N, c.task.target), band=np.ones(N),
            obs=np.zeros((N, self.task.observation_size)), terms=np.zeros((N, len(REWARD_TERMS))),
            readout=np.zeros((N, 3)), codes=np.zeros(N, dtype=np.int64), status=np.zeros(N, dtype=np.int64),
            residual=np.zeros(N), noise=np.zeros((N, 5)), sensor_obs=np.zeros((N, 6)),
        )
        self._use_sensors = self.task.sensors is not None
        # batch_step's argument when there are no sensors: a model of the right types
        self._sensors = self.task.sensors or SensorModel(np.zeros(c.params.n_modes), 1.0, np.zeros(5), np.ones(6),
                                                          np.ones(6))
        self._status, self._codes = self._out.status, self._out.codes  # the arrays batch_step writes
        self._autoreset = np.zeros(N, dtype=bool)
        self._last_obs = np.zeros((N, t.observation_space.shape[0]), dtype=np.float32)
        self._rngs = [seeding.np_random()[0] for _ in range(N)]
        self._times = np.zeros(N)  # each sub-environment's info["time"] [s]

    # -- per sub-environment ------------------------------------------------------------
    def _buffer(self, mass: float, inertia: float) -> np.ndarray:
        key = (mass, inertia)
        b = self._buffers.get(key)
        if b is None:
            if len(self._buffers) > 4096:
                self._buffers.clear()
            b = self._buffers[key] = self.family.buffer(mass, inertia)
        return b

    def _reset_one(self, i: int, seed, options) -> None:
        if seed is not None:
            self._rngs[i], _ = seeding.np_random(seed)
        target, initial, mass, inertia = self.task.episode_settings(options, self._rngs[i])
        self._sim.fb[i] = self._buffer(mass, inertia)
        self._payload[i] = (mass, inertia)
        x = self._sim.x
        x[i] = 0.0
        x[i, self._layout.positions][self._arm.theta] = initial
        self._restart[i] = True
        self._steps[i] = 0
        self._out.torque[i] = 0.0
        self._out.target[i] = target
        self._out.band[i] = self.task.angle_band(target, initial)

    def _evaluate(self, active: np.ndarray, n_steps: int, observed: np.ndarray) -> None:
        """Step the ``active`` arms, evaluate all; sensor noise for the ``observed`` ones."""
        noise = self._out.noise
        if self._use_sensors and self.config.observation.sensor_noise > 0:
            for i in np.flatnonzero(observed):
                noise[i] = self._rngs[i].normal(0.0, 1.0, 5)
        batch_step(self._sim, self._settings, n_steps, self._restart, active, self._drives, self._arm,
                   self.task.vector, self._sensors, self._use_sensors, self._out)

    def _checked_actions(self, actions) -> np.ndarray:
        N = self.num_envs
        a = batch_actions(actions, N, np.float64).reshape(N)
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a)).tolist()
            raise ValueError(f"actions must be finite; sub-environments {bad} are not")
        return a

    def _hold(self, actions: np.ndarray, active: np.ndarray) -> None:
        self._out.torque[active] = (np.clip(actions, -1.0, 1.0) * self.config.task.max_torque)[active]

    def _band(self, i: int) -> float:
        return float(self._out.band[i])

    def _step_rewards(self) -> np.ndarray:
        return self._out.terms.sum(axis=1)

    def _observations(self) -> np.ndarray:
        if self._use_sensors or self.config.observation.noise > 0:
            return np.stack([self._observation(i) for i in range(self.num_envs)])
        return self.task.observed(self._out.obs).astype(np.float32)  # no per-env randomness: one cast

    def _observation(self, i: int) -> np.ndarray:
        if self._use_sensors:
            return self._out.sensor_obs[i].astype(np.float32)
        obs = self.task.observed(self._out.obs[i])
        sigma = self.config.observation.noise
        if sigma > 0:
            obs = obs.copy()
            obs[:-1] += self._rngs[i].normal(0.0, sigma, obs.size - 1)
            bounds = self.task.observation_bounds
            np.clip(obs, -bounds, bounds, out=obs)
        return obs.astype(np.float32)

    def _infos(self, mask: np.ndarray, penalty: np.ndarray, errors) -> dict:
        o = self._out
        out = self.task.info(
            time=self._times.copy(), readout=o.readout, torque=o.torque, target=o.target,
            payload_mass=self._payload[:, 0], multipliers=self._sim.x[:, self._layout.multipliers],
            constraint_residual=o.residual, band=o.band, terms=o.terms, penalty=penalty,
            out_of_bounds=_BOUND_NAMES[o.codes], simulation_error=errors,
        )
        for k in list(out):
            out["_" + k] = mask.copy()
        return out
