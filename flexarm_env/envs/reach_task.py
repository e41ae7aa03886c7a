"""The reach task on a flexible chain (FlexArm2-v0, FlexArm3-v0), as dm_control's ``Task``: bring every joint
to its target angle and hold the arm there.

:class:`ReachTask` is built from a :class:`~flexarm_env.envs.chain_config.ChainConfig` and the
assembled arm, for any number of joints. It says how an episode starts
(:meth:`ReachTask.episode_settings`), computes from the arm's state (compiled,
:func:`~flexarm_env.envs.reach_kernel.evaluate_reach`) the read-outs, the observation, the reward
terms and the state bounds (:meth:`ReachTask.evaluate_state`), what the terminal step pays and
what ``info`` holds; it holds the simulated arm and implements the
:class:`~flexarm_env.envs.arm_env.Task` protocol the env runs. The tables are in
:class:`~flexarm_env.envs.chain.ChainEnv`'s docstring.
"""

from __future__ import annotations

import collections.abc

import numpy as np

from ..errors import SimulationError
from ..model.chain import chain_arm
from ..simulation import MBDSimulator
from ..tasks.observation import ObservationSpec2, check_bounds
from ..tasks.reach import (
    ANGLE_BAND_FRACTION,
    ANGLE_SCALE,
    JOINT_ANGLE_BOUND,
    MIN_ANGLE_BAND,
    MODAL_RATE_FACTOR,
    RATE_BOUND,
    RATE_SCALE,
    TIP_BAND,
    TIP_BOUND,
    TIP_SCALE,
)
from .chain_config import RESET_OPTIONS, ChainConfig, check_joint_steps, joint_angles
from .reach_kernel import (
    BOUND_NAMES,
    INFO_KEYS,
    REWARD_TERMS,
    ReachArrays,
    evaluate_reach,
    reach_advance,
    readout_names,
)
from .rendering import ChainRenderer
from .sensors import (
    ACCEL_BOUND,
    ACCEL_NOISE,
    ACCEL_SCALE,
    ENCODER_ANGLE_NOISE,
    ENCODER_RATE_NOISE,
    GAUGE_HALF_THICKNESS,
    STRAIN_NOISE,
    STRAIN_SCALE,
)

__all__ = ["ReachTask", "ObservationSpec2", "ReachArrays", "evaluate_reach", "readout_names", "REWARD_TERMS",
           "BOUND_NAMES", "INFO_KEYS"]

# The scales, bounds and bands of the reach (RATE_SCALE, RATE_BOUND, TIP_BOUND, MODAL_RATE_FACTOR, ...) are
# defined in flexarm_env.tasks.reach; the observation's layout (ObservationSpec2) in flexarm_env.tasks.observation.
# The sensor channels and the read-out row are named per arm (ReachTask.sensor_spec.names, ReachTask.readout_names).
REWARD_KEYS = tuple(f"reward_{n}" for n in REWARD_TERMS)


class ReachTask:
    """Reach the target joint angles and stop there, every link at rest (see :class:`~flexarm_env.envs.chain.ChainEnv`).

    Parameters
    ----------
    config : the env's configuration.
    system : the assembled arm (default: :func:`~flexarm_env.model.chain.chain_arm` of ``config.params``).

    Attributes
    ----------
    physics : the :class:`~flexarm_env.simulation.MBDSimulator` of the arm.
    target, bands : the episode's target joint angles and settling bands [rad].
    torques : the last step's joint torques [N m].
    obs, terms, readout : what :func:`~flexarm_env.envs.reach_kernel.evaluate_reach` wrote last.
    """

    config_class = ChainConfig

    def __init__(self, config: ChainConfig, system=None):
        self.config = config
        self.system = system = chain_arm(config.params) if system is None else system
        self.physics = MBDSimulator(system, config.physics.integrator, config.dt)
        p = config.params
        self.joints, self.links = p.joints, p.links
        self.n_joints = p.n_links
        c = system.coordinate_index
        self.i_theta = tuple(c(f"{link}.theta") for link in self.links)
        self.i_origin = tuple((c(f"{link}.R_x"), c(f"{link}.R_y")) for link in self.links)
        self.modal = [system.modal_slice(link) for link in self.links]
        self.modal_index = np.r_[tuple(np.arange(s.start, s.stop) for s in self.modal)]
        self.lengths = p.lengths
        points = [system.point_data(link, L) for link, L in zip(self.links, self.lengths, strict=True)]
        self.tip_shape = [pd.S.copy() for pd in points]
        self.tip_H = [pd.H.copy() if pd.H.size else np.zeros((len(pd.S),) * 2) for pd in points]
        beams = [system.beams[link] for link in self.links]
        self.root_strain = [GAUGE_HALF_THICKNESS * b.modes.shape(0.0, 2)[:, 0] for b in beams]
        K = system.stiffness_matrix()
        omega = np.concatenate([b.modes.natural_frequencies for b in beams])
        # a mode's scale: the amplitude storing the strain energy of 1 cm of its link's first mode
        ratio = np.concatenate([np.sqrt(K[s.start, s.start] / np.diag(K)[s]) for s in self.modal])
        self.q_bound = TIP_BOUND * ratio
        # a mode's rate bound: ten times that of a harmonic swing at its bound (the rates take the
        # joints' accelerations too: a slew at the torque limits reaches the harmonic bound)
        self.qd_bound = MODAL_RATE_FACTOR * omega * self.q_bound
        self.n_modes = len(ratio)
        self.state_spec = self._state_spec(system, ratio, omega, f"{p!r}")
        self.sensor_spec, self.sensor_noise = self._sensor_spec(config.observation.sensor_noise)
        self.observation_spec = self.state_spec if config.observation.kind == "state" else self.sensor_spec
        w = config.task.weights
        self._w = np.array([w["angle_weight"], w["tip_weight"], w["rate_weight"], w["torque_weight"],
                            w["settle_weight"]])
        self._inv_torque = 1.0 / np.asarray(config.task.max_torque)
        self.readout_names = readout_names(self.joints, self.links)
        self.arrays = self._arrays(points)
        self._arrays_tuple = tuple(self.arrays)  # what evaluate_reach is called with (dispatched faster)
        self.max_torque = tuple(config.task.max_torque)
        self.observation_bounds = self.observation_spec.bounds
        self.target = np.array(config.task.target)
        self.bands = self.angle_bands(config.task.target, config.task.initial)
        self.torques = np.zeros(self.n_joints)
        self.obs = np.zeros(self.state_spec.dim)
        self.terms = np.zeros(len(REWARD_TERMS))
        self.readout = np.zeros(len(self.readout_names))
        self._residual = 0.0

    def _state_spec(self, system, ratio, omega, inputs: str) -> ObservationSpec2:
        nj = self.n_joints
        modal = tuple(name for name in system.coordinate_names if ".q" in name)
        names = (tuple(f"{j}_error" for j in self.joints) + tuple(f"{j}_rate" for j in self.joints) + modal
                 + tuple(f"{name}_rate" for name in modal) + tuple(f"{link}_tip_deflection" for link in self.links)
                 + tuple(f"{j}_target" for j in self.joints))
        scales = np.concatenate([[ANGLE_SCALE] * nj, [RATE_SCALE] * nj, TIP_SCALE * ratio, omega * TIP_SCALE * ratio,
                                 [TIP_SCALE] * nj, [ANGLE_SCALE] * nj])
        bounds = np.concatenate([[JOINT_ANGLE_BOUND] * nj, [RATE_BOUND] * nj, self.q_bound, self.qd_bound,
                                 [TIP_BOUND] * nj, [JOINT_ANGLE_BOUND] * nj]) / scales
        check_bounds(bounds, names, inputs)
        return ObservationSpec2(names, scales, bounds)

    def _sensor_spec(self, sensor_noise: float) -> tuple[ObservationSpec2, np.ndarray]:
        nj = self.n_joints
        names = (tuple(f"{j}_error" for j in self.joints) + tuple(f"{j}_rate" for j in self.joints)
                 + tuple(f"{link}_root_strain" for link in self.links)
                 + tuple(f"{link}_tip_accel" for link in self.links)
                 + tuple(f"{j}_target" for j in self.joints))
        strain_bounds = [float(np.abs(s) @ self.q_bound[sl]) for s, sl in
                         zip(self.root_strain, self._link_slices(), strict=True)]
        bounds_si = np.array([JOINT_ANGLE_BOUND] * nj + [RATE_BOUND] * nj + strain_bounds + [ACCEL_BOUND] * nj
                             + [JOINT_ANGLE_BOUND] * nj)
        scales = np.array([ANGLE_SCALE] * nj + [RATE_SCALE] * nj + [STRAIN_SCALE] * nj + [ACCEL_SCALE] * nj
                          + [ANGLE_SCALE] * nj)
        noise = sensor_noise * np.array([ENCODER_ANGLE_NOISE] * nj + [ENCODER_RATE_NOISE] * nj + [STRAIN_NOISE] * nj
                                        + [ACCEL_NOISE] * nj + [0.0] * nj)
        return ObservationSpec2(names, scales, bounds_si / scales), noise

    def _arrays(self, points) -> ReachArrays:
        nj = self.n_joints
        nm = max(len(s) for s in self.tip_shape)
        shapes, slopes = np.zeros((nj, nm)), np.zeros((nj, nm))
        for k, pd in enumerate(points):
            shapes[k, :len(pd.S)] = pd.S
            slopes[k, :len(pd.psi)] = pd.psi  # joint k+1's stator turns with link k's tip slope
        H = np.zeros((nm, nm))
        last = self.tip_H[-1]
        H[:last.shape[0], :last.shape[1]] = last
        first = np.concatenate([[0], np.cumsum([s.stop - s.start for s in self.modal])]).astype(np.int64)
        return ReachArrays(
            np.array(self.i_theta, dtype=np.int64), np.array(self.i_origin[-1], dtype=np.int64),
            self.modal_index.astype(np.int64), first, shapes, slopes, H, float(self.lengths[-1]),
            self.state_spec.scales, self.state_spec.bounds, self.q_bound, self.qd_bound, self._inv_torque,
            self._w.copy())

    def _link_slices(self):
        first = np.concatenate([[0], np.cumsum([s.stop - s.start for s in self.modal])])
        return [slice(int(a), int(b)) for a, b in zip(first[:-1], first[1:], strict=True)]

    # -- episode start ----------------------------------------------------------------
    def episode_options(self, options) -> dict:
        """Checked reset options (before anything changes): ``target``, ``initial``; draws nothing.

        As on FlexArm-v0, a joint step over 2 pi is refused: from the pinned initial angles
        (or the configured ones, or any of ``initial_range``) to the pinned target (or the
        configured one, or any of ``target_range``), so that no draw can make it.
        """
        if options is None:
            return {}
        if not isinstance(options, collections.abc.Mapping):
            raise ValueError(f"options must be a dict, got {options!r}")
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown, key=str)}; use {RESET_OPTIONS}")
        out = {k: joint_angles(f"options[{k!r}]", v, self.joints) for k, v in options.items()}
        if out:
            c = self.config.task
            ends = {}
            for key, drawn in (("target", c.target_range), ("initial", c.initial_range)):
                if key in out:
                    ends[key] = (tuple((a, a) for a in out[key]), f"options[{key!r}]")
                elif drawn is not None:
                    ends[key] = (drawn, f"{key}_range")
                else:
                    ends[key] = (tuple((a, a) for a in getattr(c, key)), key)
            (target, target_name), (initial, initial_name) = ends["target"], ends["initial"]
            check_joint_steps(target, initial, self.joints, target_name, initial_name)
        return out

    def episode_settings(self, options: dict, rng) -> tuple[np.ndarray, np.ndarray]:
        """(target, initial) joint angles [rad]: drawn (initial first, then target) where the config
        says so, then replaced by what ``options`` names."""
        c = self.config.task
        initial = np.array(c.initial)
        target = np.array(c.target)
        if c.initial_range is not None:
            initial = np.array([rng.uniform(lo, hi) for lo, hi in c.initial_range])
        if c.target_range is not None:
            target = np.array([rng.uniform(lo, hi) for lo, hi in c.target_range])
        if "initial" in options:
            initial = np.array(options["initial"])
        if "target" in options:
            target = np.array(options["target"])
        check_joint_steps(tuple((t, t) for t in target.tolist()), tuple((a, a) for a in initial.tolist()),
                          self.joints)
        return target, initial

    def initial_state(self, initial) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the arm at rest, undeformed, at joint angles ``initial``."""
        q = np.zeros(self.system.n_coordinates)
        alpha = 0.0
        origin = np.zeros(2)
        for k, angle in enumerate(initial):
            if k:
                origin = origin + self.lengths[k - 1] * np.array([np.cos(alpha), np.sin(alpha)])
                q[self.i_origin[k][0]], q[self.i_origin[k][1]] = origin
            alpha = alpha + angle if k else angle
            q[self.i_theta[k]] = alpha
        return q, np.zeros_like(q)

    @staticmethod
    def angle_bands(target, initial) -> np.ndarray:
        """Settling bands of the joints [rad]: 2 % of each commanded step, at least 1e-3 rad."""
        return np.maximum(ANGLE_BAND_FRACTION * np.abs(np.asarray(target) - initial), MIN_ANGLE_BAND)

    # -- observation, reward, bounds (compiled: evaluate_reach), sensors ---------------
    def evaluate_state(self, q, qd, torques, target, bands, obs, terms, readout) -> int:
        """Fill ``obs``, ``terms`` and ``readout`` (see :func:`evaluate_reach`); returns the bound code."""
        return evaluate_reach(q, qd, self._arrays_tuple, torques, target, bands, obs, terms, readout)

    def _tip_acceleration(self, k, q, qd, qdd) -> float:
        """Link k's tip acceleration across the link, in its frame [m/s^2] (exact for the model's kinematics)."""
        th = self.i_theta[k]
        m = self.modal[k]
        S, H = self.tip_shape[k], self.tip_H[k]
        qk, vk, ak = q[m], qd[m], qdd[m]
        theta, w, a = q[th], qd[th], qdd[th]
        ux = self.lengths[k] - 0.5 * qk @ H @ qk
        uy = S @ qk
        ux_rate = -(qk @ H @ vk)
        if k == 0:
            across = 0.0  # link 1's frame is pinned at the origin
        else:
            ax, ay = qdd[self.i_origin[k][0]], qdd[self.i_origin[k][1]]
            across = -np.sin(theta) * ax + np.cos(theta) * ay
        return float(across + a * ux + S @ ak - w * w * uy + 2.0 * w * ux_rate)

    def sensors(self, readout, q, qd, qdd, target, noise: np.ndarray) -> np.ndarray:
        """The sensor channels (``sensor_spec.names``) in observation units, noisy, clipped to their bounds;
        ``readout`` the row of :func:`evaluate_reach`, ``noise`` 5 n_joints standard normal draws (or zeros)."""
        nj = self.n_joints
        strains = [self.root_strain[k] @ q[m] for k, m in enumerate(self.modal)]
        accelerations = [self._tip_acceleration(k, q, qd, qdd) for k in range(nj)]
        si = np.concatenate([readout[0:nj] - target, readout[nj:2 * nj], strains, accelerations, target])
        si += self.sensor_noise * noise
        b = self.sensor_spec.bounds
        return np.clip(si / self.sensor_spec.scales, -b, b)

    def cost_rate_at_bounds(self, bands) -> float:
        """The reward-term rate [1/s] at the state bounds, every term at its worst."""
        w = self._w
        nj = self.n_joints
        return float(w[0] * np.sum(JOINT_ANGLE_BOUND / bands) + w[1] * nj * TIP_BOUND / TIP_BAND
                     + w[2] * nj * (RATE_BOUND / RATE_SCALE) ** 2 + w[3] * float(nj) + w[4])

    def termination_penalty(self, steps: int, bands=None) -> float:
        """-(time left) x (the cost rate at the state bounds): ending early never pays (``bands``: the
        episode's settling bands, by default this episode's)."""
        left = max(self.config.horizon_steps - steps, 0) * self.config.control_dt
        return -left * self.cost_rate_at_bounds(self.bands if bands is None else bands)

    # -- the env's protocol (flexarm_env.envs.arm_env.Task) ------------------------------
    def start(self, options: dict, rng) -> None:
        """Begin an episode (:meth:`episode_settings`): the arm at rest, undeformed, at its start."""
        target, initial = self.episode_settings(options, rng)
        sim = self.physics
        sim.reset(*self.initial_state(initial))
        self.target = target
        self.bands = self.angle_bands(target, initial)
        self.torques = np.zeros(self.n_joints)
        if self._evaluate():  # pragma: no cover - the start is at rest inside every bound
            raise RuntimeError("the initial state is outside the state bounds")
        self._residual = sim.constraint_residual()

    def _evaluate(self) -> int:
        sim = self.physics
        return self.evaluate_state(sim.q, sim.qd, self.torques, self.target, self.bands, self.obs, self.terms,
                                   self.readout)

    def advance(self, torques, n_steps: int) -> tuple[int, str]:
        """Hold ``torques`` [N m] over ``n_steps`` steps and evaluate, in one compiled call
        (:func:`~flexarm_env.envs.reach_kernel.reach_advance`): (bound code, error). After a
        SimulationError the state is the last good step's, evaluated."""
        tau = self.torques
        for j, v in enumerate(torques):
            tau[j] = v
        error = ""
        try:
            code, self._residual = self.physics.step_with(reach_advance, tau, n_steps, self._arrays_tuple,
                                                          self.target, self.bands, self.obs, self.terms, self.readout)
        except SimulationError as e:
            error = str(e)
            code, self._residual = self._evaluate(), self.physics.constraint_residual()
        return code, error

    def reward(self) -> float:
        """-control_dt times the kernel's sum of the reward terms."""
        return -self.config.control_dt * float(self.readout[-1])

    def observation(self, rng) -> np.ndarray:
        """The state (``observation_noise`` from ``rng``, clipped to its bounds) or the sensors, float32."""
        c = self.config.observation
        nj = self.n_joints
        if c.kind == "state":  # clipped to its bounds by evaluate_reach
            if c.noise > 0:
                b = self.state_spec.bounds
                obs = self.obs.copy()
                obs[:-nj] += rng.normal(0.0, c.noise, obs.size - nj)
                return np.clip(obs, -b, b).astype(np.float32)
            return self.obs.astype(np.float32)
        sim = self.physics
        k = self.sensor_spec.dim
        noise = rng.normal(0.0, 1.0, k) if c.sensor_noise > 0 else np.zeros(k)
        return self.sensors(self.readout, sim.q, sim.qd, sim.qdd, self.target, noise).astype(np.float32)

    def episode_info(self, steps: int, penalty: float, code: int, error: str) -> dict:
        """The step's ``info`` (:data:`~flexarm_env.envs.reach_kernel.INFO_KEYS`)."""
        r = self.readout.copy()  # one copy, whose slices the info holds (nothing else writes it)
        nj = self.n_joints
        sim = self.physics
        dt_c = self.config.control_dt
        terms = [-dt_c * v for v in self.terms.tolist()]  # as (-dt_c * self.terms).tolist(), without the array
        info = {"time": steps * dt_c if not error else sim.t, "joint_angles": r[0:nj],
                "joint_rates": r[nj:2 * nj], "tip_deflections": r[2 * nj:3 * nj],
                "tip_position": r[3 * nj:3 * nj + 2], "torques": self.torques.copy(),
                "target": self.target.copy(), "multipliers": sim.lam.copy(),
                "constraint_residual": self._residual, "settled": bool(r[3 * nj + 2])}
        info.update(zip(REWARD_KEYS, terms, strict=True))
        info["reward_termination"] = penalty
        info["out_of_bounds"] = BOUND_NAMES[code]
        info["simulation_error"] = error
        return info

    def make_renderer(self) -> ChainRenderer:
        return ChainRenderer(sum(self.lengths))

    def frame(self, renderer: ChainRenderer) -> np.ndarray:
        """The links (deflections drawn 5x) and the target configuration, rigid."""
        return renderer.chain_frame(self._drawn_links(), self._target_points())

    def _drawn_links(self) -> list[np.ndarray]:
        """Each link's axis points in the plane [m] (deflections exaggerated), each drawn from the last drawn tip."""
        q = self.physics.q
        links = []
        for k, (link, length) in enumerate(zip(self.links, self.lengths, strict=True)):
            xs = np.linspace(0.0, length, 21)
            i = self.i_theta[k]
            R = np.zeros(2) if k == 0 else q[list(self.i_origin[k])]
            shapes = self.system.beams[link].modes.shape(xs).T
            v = self.config.rendering.exaggeration * (shapes @ q[self.system.modal_slice(link)])
            c, s = np.cos(q[i]), np.sin(q[i])
            points = R + np.column_stack([c * xs - s * v, s * xs + c * v])
            links.append(points if k == 0 else points - points[0] + links[-1][-1])
        return links

    def _target_points(self) -> np.ndarray:
        """The target configuration's joints and tip, rigid, (n_j + 1, 2) [m]."""
        points = [np.zeros(2)]
        angle = 0.0
        for length, target in zip(self.lengths, self.target, strict=True):
            angle += target
            points.append(points[-1] + length * np.array([np.cos(angle), np.sin(angle)]))
        return np.array(points)
