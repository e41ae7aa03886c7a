"""Batched FlexArm-v0: N arms stepped together in one compiled, parallel loop.

``gym.make_vec("FlexArm-v0", num_envs=N, vectorization_mode="vector_entry_point")`` returns a
:class:`FlexArmVectorEnv`, a :class:`gymnasium.vector.VectorEnv`. Every sub-environment
has its own parameters (the payload, drawn per sub-environment when randomised), its own
random generator (seeded ``seed + i`` as :class:`gymnasium.vector.SyncVectorEnv` does), and
the same numbers as a single FlexArm-v0: the substeps run the single simulator's compiled
step (:func:`flexarm_env.simulation.simulator.advance_model`) and the task the single env's compiled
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
simulator step as in FlexArm-v0. Actions have shape (N, 1) or (N,); ``reset`` checks the
seeds and every option of every sub-environment before it changes any. The MBD model
only (``model="lagrange"`` has no batched kernel: use ``vectorization_mode="sync"``).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba import prange

from .._jit import cached_njit
from ..errors import SimulationError
from ..model.kernel import constraint_residual
from ..model.packing import unpack_model
from ..model.payload import PayloadFamily
from ..simulation.integrators import STATUS_MESSAGES
from ..simulation.integrators.generalized_alpha import OK
from ..simulation.simulator import advance_model, state_size, workspace_size, workspace_views
from ..validation import integer
from .flexarm import FlexArmEnv
from .task import BOUND_NAMES, REWARD_TERMS, angle_band, evaluate_task, sensor_readings

__all__ = ["MAX_NUM_ENVS", "FlexArmVectorEnv", "batch_actions", "batch_step"]

_BOUND_NAMES = np.array(BOUND_NAMES, dtype=object)
#: Most sub-environments: each holds 3 kB (2 modes) to 12 kB (8 modes) of model, state and
#: workspace, so the largest batch takes at most 0.8 GB, and one step of it some seconds.
MAX_NUM_ENVS = 65_536


def batch_actions(actions, num_envs: int, dtype) -> np.ndarray:
    """``actions`` as an array of shape (num_envs, 1) or (num_envs,), or a ValueError naming the shape."""
    N = num_envs
    try:
        with np.errstate(over="ignore"):  # beyond float32: infinite, refused by the step
            a = np.asarray(actions, dtype=dtype)
    except (TypeError, ValueError):
        raise ValueError(f"actions must be an array of numbers of shape ({N}, 1) or ({N},), got {actions!r}") from None
    if a.shape not in ((N, 1), (N,)):
        raise ValueError(f"actions must have shape ({N}, 1) or ({N},), got shape {a.shape}")
    return a


@cached_njit(parallel=True)
def batch_step(fb, ib, settings, n_steps, torque, restart, active, drives, x, wf, piv, info, nq, i_theta, i_mode,
               n_modes, tip_shape, target, band, task, obs, terms, readout, codes, status, residual,
               sensors, tip_H, strain_shape, length, noise_std, noise, sensor_scales, sensor_bounds, sensor_obs):
    """Step the active arms ``n_steps`` with their torques held, then evaluate every arm's task.

    ``info[k]`` receives Newton's (iterations, correction, residual) and the steps done.
    """
    for k in prange(x.shape[0]):
        model = unpack_model(fb[k], ib)  # once per arm and step
        if active[k]:
            if not np.isfinite(torque[k]):
                status[k] = -1
            else:
                ws = workspace_views(wf[k], piv[k], model.n, model.m, model.phibar.shape[1])
                st, done = advance_model(model, ws, settings, n_steps, torque[k:k + 1], restart[k], drives, x[k],
                                         info[k])
                status[k] = st
                info[k, 3] = done
        q = x[k, 0:nq]
        qd = x[k, nq:2 * nq]
        codes[k] = evaluate_task(q, qd, i_theta, i_mode, n_modes, tip_shape, torque[k], target[k], band[k], task,
                                 obs[k], terms[k], readout[k])
        residual[k] = constraint_residual(model, q, drives[0])
        if sensors:
            sensor_readings(q, qd, x[k, 2 * nq:3 * nq], i_theta, i_mode, n_modes, tip_shape, tip_H, strain_shape,
                            length, target[k], noise_std, noise[k], sensor_scales, sensor_bounds, sensor_obs[k])


class FlexArmVectorEnv(VectorEnv):
    """N FlexArm-v0 sub-environments on the batched kernel; kwargs as for FlexArm-v0."""

    def __init__(self, num_envs: int = 1, autoreset_mode=AutoresetMode.NEXT_STEP, render_mode=None,
                 max_episode_steps: int | None = None, **kwargs):
        num_envs = integer("num_envs", num_envs, 1, MAX_NUM_ENVS)
        if render_mode is not None:
            raise ValueError("the batched env does not render; use gym.make('FlexArm-v0', render_mode=...)")
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode!r}") from None
        if self.autoreset_mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode must be NEXT_STEP or SAME_STEP")
        self.template = t = FlexArmEnv(**kwargs)
        if t.model != "mbd":
            raise ValueError("the batched env runs the MBD model; for model='lagrange' use vectorization_mode='sync'")
        self.num_envs = N = int(num_envs)
        if max_episode_steps is not None:
            max_episode_steps = integer("max_episode_steps", max_episode_steps, 1)
        # truncation like gym.make's TimeLimit on top of the env's own horizon
        self.max_steps = t.horizon_steps if max_episode_steps is None else min(int(max_episode_steps), t.horizon_steps)
        self.render_mode = None
        self.metadata = dict(t.metadata, autoreset_mode=self.autoreset_mode)
        self.single_observation_space = t.observation_space
        self.single_action_space = t.action_space
        self.observation_space = batch_space(t.observation_space, N)
        self.action_space = batch_space(t.action_space, N)
        self.family = PayloadFamily(t.params)
        sim = t.physics.sim
        system = t.physics.system
        self._nq = system.n_coordinates
        n, m, na = system.n_coordinates, system.n_constraints, system.n_inputs
        self._ib = self.family.int_buffer
        self._buffers = {}
        self._fb = np.zeros((N, self.family.buffer(0.0, 0.0).size))
        self._x = np.zeros((N, state_size(n, m, na)))
        self._x_saved = np.zeros_like(self._x)  # the states before a step, put back where it fails
        self._wf = np.zeros((N, workspace_size(n, m, system.model.phibar.shape[1])))
        self._piv = np.zeros((N, n + m), dtype=np.int64)
        self._info = np.zeros((N, 4))  # Newton's (iterations, correction, residual), steps done
        self._settings = sim._settings
        self._drives = np.zeros((t.substeps + 1, 0, 3))
        self._restart = np.ones(N, dtype=bool)
        self._active = np.ones(N, dtype=bool)
        self._torque = np.zeros(N)
        self._target = np.full(N, t.target)
        self._band = np.ones(N)
        self._payload = np.zeros((N, 2))
        self._steps = np.zeros(N, dtype=np.int64)
        dim = t._obs.size
        self._obs = np.zeros((N, dim))
        self._terms = np.zeros((N, len(REWARD_TERMS)))
        self._readout = np.zeros((N, 3))
        self._codes = np.zeros(N, dtype=np.int64)
        self._status = np.zeros(N, dtype=np.int64)
        self._residual = np.zeros(N)
        self._sensors = t.observation == "sensors"
        self._sensor_obs = np.zeros((N, 6))
        self._noise = np.zeros((N, 5))
        self._no_sensor_noise = np.zeros((0, 5))
        self._autoreset = np.zeros(N, dtype=bool)
        self._last_obs = np.zeros((N, t.observation_space.shape[0]), dtype=np.float32)
        self._rngs = [seeding.np_random()[0] for _ in range(N)]
        self._phys = t.physics  # for the layout: theta index, mode index, tip shape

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
        t = self.template
        target, initial, mass, inertia = t.episode_settings(options, self._rngs[i])
        self._fb[i] = self._buffer(mass, inertia)
        self._payload[i] = (mass, inertia)
        self._x[i] = 0.0
        self._x[i, self._phys.index_theta] = initial
        self._restart[i] = True
        self._steps[i] = 0
        self._torque[i] = 0.0
        self._target[i] = target
        self._band[i] = angle_band(target, initial)

    def _evaluate(self, active: np.ndarray, n_steps: int, observed: np.ndarray) -> None:
        """Step the ``active`` arms, evaluate all; sensor noise for the ``observed`` ones."""
        t, ph = self.template, self._phys
        noise = self._noise
        if self._sensors and t.sensor_noise > 0:
            for i in np.flatnonzero(observed):
                noise[i] = self._rngs[i].normal(0.0, 1.0, 5)
        batch_step(
            self._fb, self._ib, self._settings, n_steps, self._torque, self._restart, active, self._drives, self._x,
            self._wf, self._piv, self._info, self._nq, ph.index_theta, ph.index_modes, t.params.n_modes,
            ph.tip_shape, self._target, self._band, t._task_vector, self._obs, self._terms, self._readout,
            self._codes, self._status, self._residual, self._sensors, t._tip_H, t._strain_shape, t.params.length,
            t._sensor_std, noise, t._sensor_scales, t._obs_bounds, self._sensor_obs,
        )

    def _observation(self, i: int) -> np.ndarray:
        t = self.template
        if self._sensors:
            return self._sensor_obs[i].astype(np.float32)
        obs = self._obs[i]
        if t.observation_noise > 0:
            obs = obs.copy()
            obs[:-1] += self._rngs[i].normal(0.0, t.observation_noise, obs.size - 1)
            np.clip(obs, -t._obs_bounds, t._obs_bounds, out=obs)
        return obs.astype(np.float32)

    def _infos(self, mask: np.ndarray, penalty: np.ndarray, errors) -> dict:
        t = self._terms
        theta = self._readout[:, 0].copy()
        tip = self._readout[:, 2].copy()
        out = {
            "time": self._steps * self.template.control_dt,
            "theta": theta,
            "theta_dot": self._readout[:, 1].copy(),
            "tip_deflection": tip,
            "torque": self._torque.copy(),
            "target": self._target.copy(),
            "payload_mass": self._payload[:, 0].copy(),
            "multipliers": self._x[:, 5 * self._nq:5 * self._nq + 2].copy(),
            "constraint_residual": self._residual.copy(),
            "settled": (np.abs(theta - self._target) <= self._band) & (np.abs(tip) <= 1e-3),
            "reward_angle": t[:, 0].copy(),
            "reward_tip": t[:, 1].copy(),
            "reward_rate": t[:, 2].copy(),
            "reward_torque": t[:, 3].copy(),
            "reward_settle": t[:, 4].copy(),
            "reward_termination": penalty,
            "out_of_bounds": _BOUND_NAMES[self._codes],
            "simulation_error": errors,
        }
        for k in list(out):
            out["_" + k] = mask.copy()
        return out

    # -- VectorEnv API ------------------------------------------------------------------------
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

    def reset(self, *, seed=None, options=None):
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
        per_env = {k: v for k, v in options.items()
                   if not isinstance(v, (str, bytes)) and np.ndim(v) == 1 and len(v) == N}
        # Check every option of every sub-environment before any changes.
        checked = {}
        for i in np.flatnonzero(mask):
            opts = {k: (v[i] if k in per_env else v) for k, v in options.items()}
            try:
                checked[i] = self.template.episode_options(opts)
            except ValueError as e:
                raise ValueError(f"sub-environment {i}: {e}") from None
        for i in np.flatnonzero(mask):
            self._reset_one(i, seeds[i], checked[i])
        self._autoreset[mask] = False
        self._evaluate(np.zeros(N, dtype=bool), 0, mask)
        for i in np.flatnonzero(mask):
            self._last_obs[i] = self._observation(i)
        errors = np.array([""] * N, dtype=object)
        return self._last_obs.copy(), self._infos(mask, np.zeros(N), errors)

    def step(self, actions):
        N = self.num_envs
        a = batch_actions(actions, N, np.float64).reshape(N)
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a)).tolist()
            raise ValueError(f"actions must be finite; sub-environments {bad} are not")
        t = self.template
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        resetting = self._autoreset.copy() if next_step else np.zeros(N, dtype=bool)
        for i in np.flatnonzero(resetting):
            self._reset_one(i, None, None)
        active = ~resetting
        torque = np.clip(a, -1.0, 1.0) * t.max_torque
        self._torque[active] = torque[active]
        np.copyto(self._x_saved, self._x)
        self._evaluate(active, t.substeps, np.ones(N, dtype=bool))
        ok = self._status == OK
        failed = active & ~ok
        # As MBDSimulator.step: a sub-environment that failed in its first substep gets back
        # what the restart or the jump changed, and every one is evaluated at its last good step.
        sim_time = {}
        if failed.any():
            for i in np.flatnonzero(failed):
                done = int(self._info[i, 3])
                if done == 0:
                    self._x[i] = self._x_saved[i]
                sim_time[i] = (int(self._steps[i]) * t.substeps + done) * t.dt
            self._evaluate(np.zeros(N, dtype=bool), 0, np.zeros(N, dtype=bool))
        self._restart[active] = ~ok[active]
        self._steps[active] += 1
        errors = np.array([""] * N, dtype=object)
        for i, t_good in sim_time.items():
            errors[i] = str(SimulationError(STATUS_MESSAGES[int(self._status[i])], t_good + t.dt,
                                            int(self._info[i, 0]), float(self._info[i, 1])))
        terminated = active & ((self._codes != 0) | failed)
        truncated = active & ~terminated & (self._steps >= self.max_steps)
        penalty = np.zeros(N)
        for i in np.flatnonzero(terminated):
            penalty[i] = t.termination_penalty(int(self._steps[i]), float(self._band[i]))
        rewards = np.where(active, self._terms.sum(axis=1) + penalty, 0.0)
        if self._sensors or t.observation_noise > 0:
            obs = np.stack([self._observation(i) for i in range(N)])
        else:  # no per-env randomness: one cast for the batch
            obs = self._obs.astype(np.float32)
        infos = self._infos(np.ones(N, dtype=bool), penalty, errors)
        for i, t_good in sim_time.items():
            infos["time"][i] = t_good
        rewards[resetting] = 0.0
        self._status[:] = OK
        done = terminated | truncated
        if next_step:
            self._autoreset = done
        elif done.any():
            final_obs = np.full(N, None, dtype=object)
            final_info = {k: v.copy() for k, v in infos.items()}
            for i in np.flatnonzero(done):
                final_obs[i] = obs[i].copy()
                self._reset_one(i, None, None)
            self._evaluate(np.zeros(N, dtype=bool), 0, done)
            reset_infos = self._infos(done, np.zeros(N), np.array([""] * N, dtype=object))
            for i in np.flatnonzero(done):
                obs[i] = self._observation(i)
                for k, v in reset_infos.items():
                    if not k.startswith("_"):
                        infos[k][i] = v[i]
            infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
            infos["final_info"], infos["_final_info"] = final_info, done.copy()
        self._last_obs = obs
        return obs.copy(), rewards, terminated, truncated, infos

    def close_extras(self, **kwargs):
        self.template.close()
