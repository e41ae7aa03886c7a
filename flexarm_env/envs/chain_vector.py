"""Batched reach on a flexible chain (FlexArm2-v0, FlexArm3-v0): N arms stepped together in one compiled, parallel loop.

``gym.make_vec("FlexArm3-v0", num_envs=N, vectorization_mode="vector_entry_point")`` returns a
:class:`ChainVectorEnv`, a :class:`gymnasium.vector.VectorEnv`, with the numbers of N
single envs of the same id: the substeps run the single simulator's compiled step
(:mod:`flexarm_env.simulation.batch`) and the task the single env's compiled kernel
(:func:`~flexarm_env.envs.reach_kernel.evaluate_reach`); each sub-environment has its own random
generator (seeded ``seed + i``, as :class:`gymnasium.vector.SyncVectorEnv` does), so its
drawn targets are a single env's. Autoreset ``NEXT_STEP`` (default) or ``SAME_STEP`` (with
``info["final_obs"]`` / ``info["final_info"]``), ``info`` a dict of arrays with Gymnasium's
``_key`` masks, a ``SimulationError`` ending its sub-environment only, actions of shape (N, n_j),
every option and seed checked before anything changes: FlexArm-v0's batched conventions.
The state observation only (``observation="sensors"``: use ``vectorization_mode="sync"``).
"""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from numba import prange

from .._jit import cached_njit
from ..model.packing import pack_model
from ..simulation import StateLayout
from ..simulation.batch import (
    advance_member,
    allocate,
    member_model,
    member_residual,
)
from ..simulation.layout import state_views
from ..validation import real_array
from .chain import ChainEnv
from .reach_kernel import BOUND_NAMES, INFO_KEYS, REWARD_TERMS, evaluate_reach
from .vector import BatchedVectorEnv

__all__ = ["ChainVectorEnv", "batch_reach_step"]

_BOUND_NAMES = np.array(BOUND_NAMES, dtype=object)


@cached_njit(parallel=True)
def batch_reach_step(sim, settings, n_steps, restart, active, drives, arrays, torques, targets, bands, obs, terms,
                     readout, codes, status, residual):
    """Step the ``active`` arms ``n_steps`` with their torques held, then evaluate every arm's task."""
    fb, ib, x, wf, piv, info = sim  # prange loses writes through a tuple's attributes: unpack first
    for k in prange(x.shape[0]):
        model = member_model(fb[k], ib)
        if active[k]:
            status[k] = advance_member(model, settings, n_steps, torques[k], restart[k], drives, x[k], wf[k], piv[k],
                                       info[k])
        state = state_views(x[k], model.n, model.m)
        codes[k] = evaluate_reach(state.q, state.qd, arrays, torques[k], targets[k], bands[k], obs[k], terms[k],
                                  readout[k])
        residual[k] = member_residual(model, x[k], drives[0])


class ChainVectorEnv(BatchedVectorEnv):
    """N sub-environments of one chain env (FlexArm2-v0, FlexArm3-v0) on the batched kernel; kwargs as for the env."""

    env_class = ChainEnv

    def __init__(self, num_envs: int = 1, autoreset_mode=AutoresetMode.NEXT_STEP, render_mode=None,
                 max_episode_steps: int | None = None, **kwargs):
        t = self._setup(num_envs, autoreset_mode, render_mode, max_episode_steps, kwargs)
        c, N = self.config, self.num_envs
        if c.observation.kind != "state":
            raise ValueError("the batched chain env observes the state; for observation='sensors' use "
                             "vectorization_mode='sync'")
        system = t.system
        fb, ib = pack_model(system.model)
        self._sim = allocate(system, N, fb.size, ib)
        self._sim.fb[:] = fb
        self._settings = t.simulator.settings
        self._layout = StateLayout.of(system)
        self._x_saved = np.zeros_like(self._sim.x)
        self._drives = np.zeros((c.substeps + 1, 0, 3))
        self._restart = np.ones(N, dtype=bool)
        self._steps = np.zeros(N, dtype=np.int64)
        nj = self.n_joints = t.n_joints
        self._torques = np.zeros((N, nj))
        self._targets = np.tile(np.asarray(c.task.target, dtype=float), (N, 1))
        self._bands = np.ones((N, nj))
        self._obs = np.zeros((N, self.task.state_spec.dim))
        self._terms = np.zeros((N, len(REWARD_TERMS)))
        self._readout = np.zeros((N, len(t.task.readout_names)))
        self._codes = np.zeros(N, dtype=np.int64)
        self._status = np.zeros(N, dtype=np.int64)
        self._residual = np.zeros(N)
        self._autoreset = np.zeros(N, dtype=bool)
        self._last_obs = np.zeros((N, t.observation_space.shape[0]), dtype=np.float32)
        self._rngs = [seeding.np_random()[0] for _ in range(N)]
        self._times = np.zeros(N)  # each sub-environment's info["time"] [s]

    # -- per sub-environment ------------------------------------------------------------
    def _reset_one(self, i: int, seed, options) -> None:
        if seed is not None:
            self._rngs[i], _ = seeding.np_random(seed)
        target, initial = self.task.episode_settings(options or {}, self._rngs[i])
        q, qd = self.template.system.assemble(*self.task.initial_state(initial))  # as the single env's reset
        x = self._sim.x
        x[i] = 0.0
        x[i, self._layout.positions] = q
        x[i, self._layout.velocities] = qd
        self._restart[i] = True
        self._steps[i] = 0
        self._torques[i] = 0.0
        self._targets[i] = target
        self._bands[i] = self.task.angle_bands(target, initial)

    def _checked_actions(self, actions) -> np.ndarray:
        N, nj = self.num_envs, self.n_joints
        a = real_array("actions", actions, f"an array of numbers of shape ({N}, {nj})")
        if a.shape != (N, nj):
            raise ValueError(f"actions must have shape ({N}, {nj}), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1)).tolist()
            raise ValueError(f"actions must be finite; sub-environments {bad} are not")
        return a

    def _hold(self, actions: np.ndarray, active: np.ndarray) -> None:
        self._torques[active] = (np.clip(actions, -1.0, 1.0) * np.asarray(self.config.task.max_torque))[active]

    def _band(self, i: int) -> np.ndarray:
        return self._bands[i]

    def _step_rewards(self) -> np.ndarray:
        return -self.config.control_dt * self._terms.sum(axis=1)

    def _evaluate(self, active: np.ndarray, n_steps: int, observed: np.ndarray | None = None) -> None:
        """Step the ``active`` arms, evaluate all (``observed``: no sensor noise to draw here)."""
        batch_reach_step(self._sim, self._settings, n_steps, self._restart, active, self._drives, self.task.arrays,
                         self._torques, self._targets, self._bands, self._obs, self._terms, self._readout,
                         self._codes, self._status, self._residual)

    def _observation(self, i: int) -> np.ndarray:
        """Sub-environment i's observation (its noise from its own generator, as a single env's)."""
        sigma = self.config.observation.noise
        if sigma <= 0:
            return self._obs[i].astype(np.float32)
        obs = self._obs[i].copy()
        obs[:-self.n_joints] += self._rngs[i].normal(0.0, sigma, obs.size - self.n_joints)
        b = self.task.state_spec.bounds
        return np.clip(obs, -b, b).astype(np.float32)

    def _observations(self) -> np.ndarray:
        if self.config.observation.noise <= 0:  # no per-env randomness: one cast for the batch
            return self._obs.astype(np.float32)
        return np.stack([self._observation(i) for i in range(self.num_envs)])

    def _infos(self, mask: np.ndarray, penalty: np.ndarray, errors) -> dict:
        times = self._times
        r = self._readout
        nj = self.n_joints
        targets = self._targets
        angles, rates, tips = r[:, 0:nj], r[:, nj:2 * nj], r[:, 2 * nj:3 * nj]
        settled = r[:, 3 * nj + 2] == 1.0
        dt_c = self.config.control_dt
        values = (times, angles.copy(), rates.copy(), tips.copy(), r[:, 3 * nj:3 * nj + 2].copy(), self._torques.copy(),
                  targets.copy(), self._sim.x[:, self._layout.multipliers].copy(), self._residual.copy(), settled,
                  *(-dt_c * self._terms[:, k] for k in range(len(REWARD_TERMS))), penalty,
                  _BOUND_NAMES[self._codes], errors)
        out = dict(zip(INFO_KEYS, values, strict=True))
        for k in list(out):
            out["_" + k] = mask.copy()
        return out

    @staticmethod
    def _per_env_option(value, n: int) -> bool:
        """Options are joint angles: one set per sub-environment is an (n, n_j) array."""
        return not isinstance(value, (str, bytes)) and np.ndim(value) == 2 and np.shape(value)[0] == n
