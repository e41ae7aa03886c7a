"""FlexArm2-v0: bring De Luca and Siciliano's two-link flexible arm to a target configuration and hold it there.

Thin, as FlexArm-v0 is: its configuration is a
:class:`~flexarm_env.envs.two_link_config.FlexArm2Config`, its physics an
:class:`~flexarm_env.simulation.MBDSimulator` on the assembled arm
(:func:`~flexarm_env.model.two_link.two_link_arm`), its task a
:class:`~flexarm_env.envs.reach_task.ReachTask`.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import SimulationError
from ..model.two_link import two_link_arm
from ..simulation import MBDSimulator
from ..validation import real_array
from .env_arguments import argument_table, check_render_mode, config_from, env_signature
from .reach_task import BOUND_NAMES, INFO_KEYS, READOUT, REWARD_TERMS, TIP_BAND, ReachTask
from .rendering import Rendered
from .two_link_config import FlexArm2Config

__all__ = ["FlexArm2Env"]

RENDER_EXAGGERATION = 5.0  # the drawn transverse deflections, times the true ones


class FlexArm2Env(Rendered, gym.Env):
    """
    ## Description

    The two-link flexible arm of De Luca and Siciliano (IEEE Trans. SMC 21(4), 1991) in the
    horizontal plane: two 0.5 m links (0.1 kg each, EI = 1 N m^2), a hub (0.1 kg m^2) at the
    shoulder, a 1 kg joint-2 motor at link 1's tip (rotor 0.1 kg m^2; stator 1e-2 kg m^2,
    which the paper does not have: docs/two_link_stator.md), a 0.1 kg payload. Each link
    bends in two clamped-mass modes (0.47, 1.77 Hz and 2.18, 15.91 Hz), with geometric
    stiffening, on the validated multibody
    model (HHT-alpha, Newton to tolerance). The task: from rest at ``initial`` joint
    angles, reach the ``target`` joint angles and stop there with both links at rest.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: the shoulder and elbow torques divided by ``max_torque``
    (0.3 and 0.1 N m: why, in :mod:`flexarm_env.envs.two_link_config`), held over the
    control period. Finite values outside [-1, 1] are clipped; NaN, infinity, another
    shape or what is not a real number (complex, a string, bytes, a boolean, an object)
    raises ``ValueError`` before anything changes.

    ## Observation Space

    ``Box(float32)``, finite bounds. With ``observation="state"`` (default), the full state,
    each entry a physical value divided by a fixed scale (n = 4 modes):

    | index     | observation                                  | unit  | scale         | bound |
    |-----------|----------------------------------------------|-------|---------------|-------|
    | 0, 1      | joint angle errors (shoulder, elbow)         | rad   | pi/2          | 2 pi  |
    | 2, 3      | joint rates                                  | rad/s | 1             | 10    |
    | 4..3+n    | modal coordinates (link 1's, then link 2's)  | m     | 0.01 r_i      | 0.15 r_i |
    | 4+n..3+2n | modal rates                                  | m/s   | 0.01 omega_i r_i | 1.5 omega_i r_i |
    | 4+2n, 5+2n| tip deflections (each in its hub frame)      | m     | 0.01          | 0.15  |
    | 6+2n, 7+2n| target joint angles                          | rad   | pi/2          | 2 pi  |

    The elbow angle is link 2's root against link 1's tip cross-section; ``r_i =
    sqrt(K_11 / K_ii)`` of the mode's link (the amplitude with the strain energy of the same
    deflection of its first mode), ``omega_i`` its clamped frequency.
    ``env.unwrapped.observation_spec.decode(obs)`` gives the physical values back.
    ``observation_noise`` adds Gaussian noise (observation units) to all but the targets.

    With ``observation="sensors"``: the encoders (angle minus target, rate) of both joints,
    a strain gauge at each link's root, an accelerometer at each link's tip (across the link,
    in its hub frame) and the targets: ten channels, the noise of FlexArm-v0's sensors
    (:mod:`flexarm_env.envs.sensors`) times ``sensor_noise``, clipped to their bounds.

    ## Rewards

    Per control step of length dt_c, with e_j the joint errors, delta_k the tip deflections,
    u_j the actions, the settling bands e_b,j = 2 % of each joint's commanded step (at least
    1e-3 rad) and delta_b = 1 mm:

        r = -dt_c [ w_angle sum |e_j|/e_b,j + w_tip sum |delta_k|/delta_b + w_rate sum dtheta_j^2
                    + w_torque sum u_j^2 + w_settle 1(not settled) ]

    each term in ``info`` (``reward_angle`` ... ``reward_settle``, ``reward_termination``);
    settled is every joint in its band and both tips within 1 mm (``info["settled"]``).

    ## Starting State

    At rest, undeformed, at ``initial`` (0, 0), target ``target`` (90, 45 degrees);
    ``initial_range`` and ``target_range`` draw them at every reset from ``self.np_random``
    (initial first): ``FlexArm2Goals-v0`` draws targets in +-90 degrees for both joints.
    ``reset(options={"target": ..., "initial": ...})`` pins them, checked before anything changes.
    As on FlexArm-v0, a joint step (target minus initial angle) over 2 pi is a ``ValueError``,
    from the arguments, or from reset options against any start or target the config may draw.

    ## Episode End

    * Truncation at ``horizon`` (8 s, 800 steps).
    * Termination: the state leaves its bounds (``info["out_of_bounds"]``), or the simulator
      fails (``info["simulation_error"]``; the state is then the last good step's). The
      terminal step pays -(time left) x (the cost rate at the state bounds).

    ## Arguments

    ``gym.make("FlexArm2-v0", **kwargs)``; each is checked at construction (``ValueError``
    naming it); defaults:

    {arguments}

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100}
    task_class = ReachTask

    def __init__(self, render_mode: str | None = None, *, config: FlexArm2Config | None = None, **kwargs):
        check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self._renderer = None
        config = config_from(FlexArm2Config, config, kwargs)
        self.config = config
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / config.control_dt)))
        self.system = two_link_arm(config.params)
        self.simulator = MBDSimulator(self.system, config.integrator, config.dt)
        self.task = self.task_class(config, self.system)
        self.observation_spec = self.task.observation_spec
        bounds = self.observation_spec.bounds.astype(np.float32)
        self.observation_space = spaces.Box(-bounds, bounds, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._max_torque = tuple(config.max_torque)
        self._substeps = config.substeps
        self._target = np.array(config.target)
        self._bands = self.task.angle_bands(config.target, config.initial)
        self._torques = np.zeros(2)
        self._steps = 0
        self._obs = np.zeros(self.task.state_spec.dim)
        self._terms = np.zeros(len(REWARD_TERMS))
        self._readout = np.zeros(len(READOUT))

    # -- gym API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = self.task.episode_options(options)
        super().reset(seed=seed)
        target, initial = self.task.episode_settings(options, self.np_random)
        self.simulator.reset(*self.task.initial_state(initial))
        self._target = target
        self._bands = self.task.angle_bands(target, initial)
        self._torques = np.zeros(2)
        self._steps = 0
        code = self._evaluate()
        if code:  # pragma: no cover - the start is at rest inside every bound
            raise RuntimeError("the initial state is outside the state bounds")
        if self.render_mode == "human":
            self.render()
        return self._observe(), self._info(0.0, "", "")

    def step(self, action):
        a = real_array("action", action, "an array of shape (2,)")
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got shape {a.shape}")
        a0, a1 = a.tolist()
        if not (math.isfinite(a0) and math.isfinite(a1)):
            raise ValueError(f"action must be finite, got {[a0, a1]!r}")
        tau = self._torques
        tau[0] = min(max(a0, -1.0), 1.0) * self._max_torque[0]
        tau[1] = min(max(a1, -1.0), 1.0) * self._max_torque[1]
        torques = tau
        error = ""
        try:
            self.simulator.step(torques, self._substeps)
        except SimulationError as e:
            error = str(e)
        self._steps += 1
        code = self._evaluate()
        terminated = bool(code) or bool(error)
        penalty = self.task.termination_penalty(self._steps, self._bands) if terminated else 0.0
        reward = -self.config.control_dt * float(self._terms.sum()) + penalty
        truncated = (not terminated) and self._steps >= self.config.horizon_steps
        if self.render_mode == "human":
            self.render()
        return self._observe(), reward, terminated, truncated, self._info(penalty, BOUND_NAMES[code], error)

    def _evaluate(self) -> int:
        sim = self.simulator
        return self.task.evaluate(sim.q, sim.qd, self._torques, self._target, self._bands, self._obs, self._terms,
                                  self._readout)

    def _observe(self) -> np.ndarray:
        c = self.config
        if c.observation == "state":  # clipped to its bounds by evaluate_reach
            if c.observation_noise > 0:
                b = self.task.state_spec.bounds
                obs = self._obs.copy()
                obs[:-2] += self.np_random.normal(0.0, c.observation_noise, obs.size - 2)
                return np.clip(obs, -b, b).astype(np.float32)
            return self._obs.astype(np.float32)
        sim = self.simulator
        noise = self.np_random.normal(0.0, 1.0, 10) if c.sensor_noise > 0 else np.zeros(10)
        return self.task.sensors(self._readout, sim.q, sim.qd, sim.qdd, self._target, noise).astype(np.float32)

    def _info(self, penalty: float, out_of_bounds: str, error: str) -> dict:
        r = self._readout
        sim = self.simulator
        th1, th2, w1, w2, d1, d2, x, y = r.tolist()
        target = self._target
        bands = self._bands
        settled = bool(abs(th1 - target[0]) <= bands[0] and abs(th2 - target[1]) <= bands[1]
                       and abs(d1) <= TIP_BAND and abs(d2) <= TIP_BAND)
        dt_c = self.config.control_dt
        values = (self._steps * dt_c if not error else sim.t, r[0:2].copy(), r[2:4].copy(), r[4:6].copy(),
                  r[6:8].copy(), self._torques.copy(), target.copy(), sim.lam.copy(),
                  sim.constraint_residual(), settled, *(-dt_c * self._terms).tolist(), penalty, out_of_bounds, error)
        return dict(zip(INFO_KEYS, values, strict=True))

    # -- rendering --------------------------------------------------------------------
    def render(self):
        """``rgb_array``: a uint8 (500, 500, 3) frame (transverse deflections drawn 5x); ``human``: a window."""
        if self.render_mode is None:
            gym.logger.warn('call render with a render mode: gym.make("FlexArm2-v0", render_mode="rgb_array")')
            return None
        from .rendering import TwoLinkRenderer

        p = self.config.params
        if self._renderer is None:
            self._renderer = TwoLinkRenderer(p.link1_length + p.link2_length)
        q = self.simulator.q
        links = []
        for link, length in (("link1", p.link1_length), ("link2", p.link2_length)):
            xs = np.linspace(0.0, length, 21)
            i = self.system.coordinate_index(f"{link}.theta")
            R = np.zeros(2) if link == "link1" else q[[self.task.i_R2[0], self.task.i_R2[1]]]
            v = RENDER_EXAGGERATION * (self.system.beams[link].modes.shape(xs).T @ q[self.system.modal_slice(link)])
            c, s = np.cos(q[i]), np.sin(q[i])
            links.append(R + np.column_stack([c * xs - s * v, s * xs + c * v]))
        links[1] = links[1] - links[1][0] + links[0][-1]  # drawn from link 1's drawn tip
        t1, t2 = self._target
        elbow = p.link1_length * np.array([np.cos(t1), np.sin(t1)])
        target = np.array([[0.0, 0.0], elbow, elbow + p.link2_length * np.array([np.cos(t1 + t2), np.sin(t1 + t2)])])
        frame = self._renderer.frame2(links[0], links[1], target)
        return self._present(frame)

    def tip_position(self) -> np.ndarray:
        """The payload's position in the plane [m] (link 2's deformed tip)."""
        return self._readout[6:8].copy()


FlexArm2Env.__init__.__signature__ = env_signature(FlexArm2Config)
FlexArm2Env.__doc__ = FlexArm2Env.__doc__.replace("{arguments}", argument_table(
    FlexArm2Config, 'None, "rgb_array" (uint8 H x W x 3 frames) or "human" (a window, needs pygame)'))
