"""The reach on a flexible chain: FlexArm2-v0 (De Luca and Siciliano's two-link arm) and FlexArm3-v0 (three links).

One env class for every chain: its configuration is a
:class:`~flexarm_env.envs.chain_config.ChainConfig` (``arm`` names the arm), its physics an
:class:`~flexarm_env.simulation.MBDSimulator` on the assembled arm
(:func:`~flexarm_env.model.chain.chain_arm`), its task a
:class:`~flexarm_env.envs.reach_task.ReachTask`. Thin, as FlexArm-v0 is.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import SimulationError
from ..model.chain import chain_arm
from ..simulation import MBDSimulator
from ..validation import real_array
from .chain_config import ChainConfig
from .env_arguments import argument_table, check_render_mode, config_from, env_signature
from .reach_task import BOUND_NAMES, REWARD_TERMS, ReachTask
from .rendering import ChainRenderer, Rendered

__all__ = ["ChainEnv"]

RENDER_EXAGGERATION = 5.0  # the drawn transverse deflections, times the true ones
REWARD_KEYS = tuple(f"reward_{n}" for n in REWARD_TERMS)


class ChainEnv(Rendered, gym.Env):
    """
    ## Description

    A planar chain of flexible links in the horizontal plane (no gravity), on the validated
    multibody model (HHT-alpha, Newton to tolerance), each link bending in its clamped-mass
    modes with geometric stiffening. The task: from rest at ``initial`` joint angles, reach
    the ``target`` joint angles and stop there with every link at rest. The arms (``arm``):

    * ``"two-link"`` (FlexArm2-v0): De Luca and Siciliano (IEEE Trans. SMC 21(4), 1991): two
      0.5 m links (0.1 kg each, EI = 1 N m^2), a hub (0.1 kg m^2) at the shoulder, a 1 kg
      joint-2 motor at link 1's tip (rotor 0.1 kg m^2; stator 1e-2 kg m^2, which the paper
      does not have: docs/two_link_stator.md), a 0.1 kg payload; 2 + 2 modes (0.47, 1.77 Hz
      and 2.18, 15.91 Hz); torques 0.3 and 0.1 N m; target (90, 45) degrees; 8 s.
    * ``"three-link"`` (FlexArm3-v0): :data:`~flexarm_env.model.arms.THREE_LINK`, the two-link
      arm with a third 0.5 m link behind a 0.5 kg wrist motor; 2 + 2 + 2 modes; torques 0.3,
      0.15 and 0.05 N m; target (45, 30, 30) degrees; 10 s.

    ## Action Space

    ``Box(-1, 1, (n_j,), float32)``: the joint torques (shoulder first) divided by
    ``max_torque``, held over the control period. Finite values outside [-1, 1] are clipped;
    NaN, infinity, another shape or what is not a real number (complex, a string, bytes, a
    boolean, an object) raises ``ValueError`` before anything changes.

    ## Observation Space

    ``Box(float32)``, finite bounds. With ``observation="state"`` (default), the full state,
    each entry a physical value divided by a fixed scale (n_j joints, n modes):

    | entries | observation                                  | unit  | scale         | bound |
    |---------|----------------------------------------------|-------|---------------|-------|
    | n_j     | joint angle errors (shoulder first)          | rad   | pi/2          | 2 pi  |
    | n_j     | joint rates                                  | rad/s | 1             | 10    |
    | n       | modal coordinates (link 1's first)           | m     | 0.01 r_i      | 0.15 r_i |
    | n       | modal rates                                  | m/s   | 0.01 omega_i r_i | 1.5 omega_i r_i |
    | n_j     | tip deflections (each in its link's frame)   | m     | 0.01          | 0.15  |
    | n_j     | target joint angles                          | rad   | pi/2          | 2 pi  |

    Joint k's angle is link k's root against link k-1's tip cross-section; ``r_i =
    sqrt(K_11 / K_ii)`` of the mode's link (the amplitude with the strain energy of the same
    deflection of its first mode), ``omega_i`` its clamped frequency.
    ``env.unwrapped.observation_spec.decode(obs)`` gives the physical values back, by name.
    ``observation_noise`` adds Gaussian noise (observation units) to all but the targets.

    With ``observation="sensors"``: the encoders (angle minus target, rate) of every joint,
    a strain gauge at each link's root, an accelerometer at each link's tip (across the link,
    in its frame) and the targets: 5 n_j channels, the noise of FlexArm-v0's sensors
    (:mod:`flexarm_env.envs.sensors`) times ``sensor_noise``, clipped to their bounds.

    ## Rewards

    Per control step of length dt_c, with e_j the joint errors, delta_k the tip deflections,
    u_j the actions, the settling bands e_b,j = 2 % of each joint's commanded step (at least
    1e-3 rad) and delta_b = 1 mm:

        r = -dt_c [ w_angle sum |e_j|/e_b,j + w_tip sum |delta_k|/delta_b + w_rate sum dtheta_j^2
                    + w_torque sum u_j^2 + w_settle 1(not settled) ]

    each term in ``info`` (``reward_angle`` ... ``reward_settle``, ``reward_termination``);
    settled is every joint in its band and every tip within 1 mm (``info["settled"]``).

    ## Starting State

    At rest, undeformed, at ``initial`` (all zero), target ``target``;
    ``initial_range`` and ``target_range`` draw them at every reset from ``self.np_random``
    (initial first): ``FlexArm2Goals-v0`` draws targets in +-90 degrees for both joints.
    ``reset(options={"target": ..., "initial": ...})`` pins them, checked before anything changes.
    As on FlexArm-v0, a joint step (target minus initial angle) over 2 pi is a ``ValueError``,
    from the arguments, or from reset options against any start or target the config may draw.

    ## Episode End

    * Truncation at ``horizon`` (the arm's: 8 s, 800 steps, on two links).
    * Termination: the state leaves its bounds (``info["out_of_bounds"]``), or the simulator
      fails (``info["simulation_error"]``; the state is then the last good step's). The
      terminal step pays -(time left) x (the cost rate at the state bounds).

    ## Arguments

    ``gym.make("FlexArm2-v0", **kwargs)`` (or ``"FlexArm3-v0"``); each is checked at
    construction (``ValueError`` naming it); defaults:

    {arguments}

    ## Version History

    * v0: initial version (FlexArm2-v0, FlexArm2Goals-v0, FlexArm3-v0).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100}
    task_class = ReachTask

    def __init__(self, render_mode: str | None = None, *, config: ChainConfig | None = None, **kwargs):
        check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self._renderer = None
        config = config_from(ChainConfig, config, kwargs)
        self.config = config
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / config.control_dt)))
        self.system = chain_arm(config.params)
        self.simulator = MBDSimulator(self.system, config.integrator, config.dt)
        self.task = self.task_class(config, self.system)
        self.observation_spec = self.task.observation_spec
        bounds = self.observation_spec.bounds.astype(np.float32)
        self.observation_space = spaces.Box(-bounds, bounds, dtype=np.float32)
        nj = self.n_joints = self.task.n_joints
        self.action_space = spaces.Box(-1.0, 1.0, shape=(nj,), dtype=np.float32)
        self._max_torque = tuple(config.max_torque)
        self._substeps = config.substeps
        self._target = np.array(config.target)
        self._bands = self.task.angle_bands(config.target, config.initial)
        self._torques = np.zeros(nj)
        self._steps = 0
        self._obs = np.zeros(self.task.state_spec.dim)
        self._terms = np.zeros(len(REWARD_TERMS))
        self._readout = np.zeros(len(self.task.readout_names))

    # -- gym API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = self.task.episode_options(options)
        super().reset(seed=seed)
        target, initial = self.task.episode_settings(options, self.np_random)
        self.simulator.reset(*self.task.initial_state(initial))
        self._target = target
        self._bands = self.task.angle_bands(target, initial)
        self._torques = np.zeros(self.n_joints)
        self._steps = 0
        code = self._evaluate()
        if code:  # pragma: no cover - the start is at rest inside every bound
            raise RuntimeError("the initial state is outside the state bounds")
        if self.render_mode == "human":
            self.render()
        return self._observe(), self._info(0.0, "", "", self.simulator.constraint_residual())

    def step(self, action):
        nj = self.n_joints
        a = real_array("action", action, f"an array of shape ({nj},)")
        if a.shape != (nj,):
            raise ValueError(f"action must have shape ({nj},), got shape {a.shape}")
        values = a.tolist()
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"action must be finite, got {values!r}")
        tau = self._torques
        for j, v in enumerate(values):
            tau[j] = min(max(v, -1.0), 1.0) * self._max_torque[j]
        error = ""
        try:
            code, residual = self.task.advance(self.simulator, tau, self._substeps, self._target, self._bands,
                                               self._obs, self._terms, self._readout)
        except SimulationError as e:
            error = str(e)
            code, residual = self._evaluate(), self.simulator.constraint_residual()
        self._steps += 1
        terminated = bool(code) or bool(error)
        penalty = self.task.termination_penalty(self._steps, self._bands) if terminated else 0.0
        reward = -self.config.control_dt * float(self._readout[-1]) + penalty  # the kernel's sum of the terms
        truncated = (not terminated) and self._steps >= self.config.horizon_steps
        if self.render_mode == "human":
            self.render()
        return (self._observe(), reward, terminated, truncated,
                self._info(penalty, BOUND_NAMES[code], error, residual))

    def _evaluate(self) -> int:
        sim = self.simulator
        return self.task.evaluate(sim.q, sim.qd, self._torques, self._target, self._bands, self._obs, self._terms,
                                  self._readout)

    def _observe(self) -> np.ndarray:
        c = self.config
        nj = self.n_joints
        if c.observation == "state":  # clipped to its bounds by evaluate_reach
            if c.observation_noise > 0:
                b = self.task.state_spec.bounds
                obs = self._obs.copy()
                obs[:-nj] += self.np_random.normal(0.0, c.observation_noise, obs.size - nj)
                return np.clip(obs, -b, b).astype(np.float32)
            return self._obs.astype(np.float32)
        sim = self.simulator
        k = self.task.sensor_spec.dim
        noise = self.np_random.normal(0.0, 1.0, k) if c.sensor_noise > 0 else np.zeros(k)
        return self.task.sensors(self._readout, sim.q, sim.qd, sim.qdd, self._target, noise).astype(np.float32)

    def _info(self, penalty: float, out_of_bounds: str, error: str, residual: float) -> dict:
        r = self._readout
        nj = self.n_joints
        sim = self.simulator
        dt_c = self.config.control_dt
        terms = (-dt_c * self._terms).tolist()
        info = {"time": self._steps * dt_c if not error else sim.t, "joint_angles": r[0:nj].copy(),
                "joint_rates": r[nj:2 * nj].copy(), "tip_deflections": r[2 * nj:3 * nj].copy(),
                "tip_position": r[3 * nj:3 * nj + 2].copy(), "torques": self._torques.copy(),
                "target": self._target.copy(), "multipliers": sim.lam.copy(),
                "constraint_residual": residual, "settled": bool(r[3 * nj + 2])}
        for name, value in zip(REWARD_KEYS, terms, strict=True):
            info[name] = value
        info["reward_termination"] = penalty
        info["out_of_bounds"] = out_of_bounds
        info["simulation_error"] = error
        return info

    # -- rendering --------------------------------------------------------------------
    def render(self):
        """``rgb_array``: a uint8 (500, 500, 3) frame (transverse deflections drawn 5x); ``human``: a window."""
        if self.render_mode is None:
            env_id = getattr(self.spec, "id", None) or "FlexArm2-v0"
            gym.logger.warn(f'call render with a render mode: gym.make("{env_id}", render_mode="rgb_array")')
            return None
        p = self.config.params
        if self._renderer is None:
            self._renderer = ChainRenderer(sum(p.lengths))
        return self._present(self._renderer.chain_frame(self._drawn_links(), self._target_points()))

    def _drawn_links(self) -> list[np.ndarray]:
        """Each link's axis points in the plane [m] (deflections exaggerated), each drawn from the last drawn tip."""
        q = self.simulator.q
        links = []
        for k, (link, length) in enumerate(zip(self.task.links, self.config.params.lengths, strict=True)):
            xs = np.linspace(0.0, length, 21)
            i = self.task.i_theta[k]
            R = np.zeros(2) if k == 0 else q[list(self.task.i_origin[k])]
            v = RENDER_EXAGGERATION * (self.system.beams[link].modes.shape(xs).T @ q[self.system.modal_slice(link)])
            c, s = np.cos(q[i]), np.sin(q[i])
            points = R + np.column_stack([c * xs - s * v, s * xs + c * v])
            links.append(points if k == 0 else points - points[0] + links[-1][-1])
        return links

    def _target_points(self) -> np.ndarray:
        """The target configuration's joints and tip, rigid, (n_j + 1, 2) [m]."""
        points = [np.zeros(2)]
        angle = 0.0
        for length, target in zip(self.config.params.lengths, self._target, strict=True):
            angle += target
            points.append(points[-1] + length * np.array([np.cos(angle), np.sin(angle)]))
        return np.array(points)

    def tip_position(self) -> np.ndarray:
        """The payload's position in the plane [m] (the last link's deformed tip)."""
        nj = self.n_joints
        return self._readout[3 * nj:3 * nj + 2].copy()


ChainEnv.__init__.__signature__ = env_signature(ChainConfig)
ChainEnv.__doc__ = ChainEnv.__doc__.replace("{arguments}", argument_table(
    ChainConfig, 'None, "rgb_array" (uint8 H x W x 3 frames) or "human" (a window, needs pygame)'))
