"""The task of FlexArm-v0, as dm_control's ``Task``: episode start, observation, reward, info.

:class:`SlewTask` is built from a :class:`~flexarm_env.envs.config.FlexArmConfig`; it holds
the simulated arm (one per payload) and implements the
:class:`~flexarm_env.envs.arm_env.Task` protocol the env runs
(:class:`~flexarm_env.envs.arm_env.ArmEnv`). The single env and the batched one ask it how an
episode starts
(:meth:`SlewTask.episode_settings`), what is observed (:attr:`SlewTask.observation_bounds`,
the compiled :func:`~flexarm_env.envs.task.evaluate_task` with :attr:`SlewTask.vector`,
the sensors of :attr:`SlewTask.sensors`), what the terminal step pays
(:meth:`SlewTask.termination_penalty`) and what ``info`` holds (:func:`build_info`). Another
task (another target distribution, a two-link reach) is another class with these members.
"""

from __future__ import annotations

import collections
import collections.abc
import dataclasses

import numpy as np

from ..errors import SimulationError
from ..simulation import LagrangeArm, MBDArm
from .config import RESET_OPTIONS, FlexArmConfig, angle, check_step_size, payload
from .rendering import ArmRenderer
from .sensors import SensorModel, sensor_model, sensor_readings
from .task import BOUND_NAMES, REWARD_TERMS, TIP_BAND, ObservationSpec, RewardWeights, angle_band, evaluate_task

__all__ = ["SlewTask", "build_info", "INFO_KEYS", "PHYSICS_CACHE_SIZE"]

#: Simulated arms kept per task, one per payload (a randomised payload makes new ones).
PHYSICS_CACHE_SIZE = 8

#: The keys of every ``info`` (both envs; the batched one adds Gymnasium's ``_key`` masks), in
#: the order :func:`build_info` writes them; the reward terms are those of ``REWARD_TERMS``.
INFO_KEYS = (
    "time", "theta", "theta_dot", "tip_deflection", "torque", "target", "payload_mass", "multipliers",
    "constraint_residual", "settled", *(f"reward_{name}" for name in REWARD_TERMS), "reward_termination",
    "out_of_bounds", "simulation_error",
)


def build_info(*, time, readout, torque, target, payload_mass, multipliers, constraint_residual, band, terms,
               penalty, out_of_bounds, simulation_error) -> dict:
    """The ``info`` of one env (``readout`` of shape (3,): Python scalars) or of a batch
    (``readout`` (N, 3): arrays, one entry per sub-environment, copies of the inputs).

    ``readout`` is (theta [rad], dtheta/dt [rad/s], tip deflection [m]) and ``terms`` the
    reward terms of :data:`~flexarm_env.envs.task.REWARD_TERMS`, both from
    :func:`~flexarm_env.envs.task.evaluate_task`. The keys are :data:`INFO_KEYS`, for both.
    """
    if np.ndim(readout) == 1:  # one env: Python scalars (the hot path of every step)
        theta, theta_dot, tip = readout.tolist()
        settled = bool(abs(theta - target) <= band and abs(tip) <= TIP_BAND)
        rewards = terms.tolist()
    else:  # a batch: copies, so that the next step does not change them
        torque, target, payload_mass, multipliers, constraint_residual = (
            torque.copy(), target.copy(), payload_mass.copy(), multipliers.copy(), constraint_residual.copy())
        theta, theta_dot, tip = readout[:, 0].copy(), readout[:, 1].copy(), readout[:, 2].copy()
        settled = (np.abs(theta - target) <= band) & (np.abs(tip) <= TIP_BAND)
        rewards = [terms[:, k].copy() for k in range(terms.shape[1])]
    values = (time, theta, theta_dot, tip, torque, target, payload_mass, multipliers, constraint_residual, settled,
              *rewards, penalty, out_of_bounds, simulation_error)
    return dict(zip(INFO_KEYS, values, strict=True))

class SlewTask:
    """Slew from rest at the initial angle to the target and stop there, the beam at rest.

    Parameters
    ----------
    config : the env's configuration (targets, payload randomisation, weights, noise).

    Attributes
    ----------
    physics : the simulated arm of the episode (an :class:`~flexarm_env.simulation.MBDArm` or
        :class:`~flexarm_env.simulation.LagrangeArm`, of its payload).
    target, initial_angle, band : the episode's target and start [rad] and its angle band [rad].
    torque : the last step's joint torque [N m].
    obs, terms, readout : what the compiled :func:`~flexarm_env.envs.task.evaluate_task` wrote last:
        the full-state observation, the reward terms, (theta, dtheta/dt, tip deflection).
    weights : :class:`~flexarm_env.envs.task.RewardWeights`.
    full_observation_spec : scales and bounds of the state of every simulated mode.
    observation_spec : the same of the observed modes (``observed_modes``; the observation).
    observed_index : the indices of the observation's entries in the full state's (None: all).
    vector : the packed constants :func:`~flexarm_env.envs.task.evaluate_task` takes.
    sensors : the :class:`~flexarm_env.envs.sensors.SensorModel` (``observation="sensors"``) or None.
    observation_bounds : (dim,) bounds of the observation space [observation units].
    """

    config_class = FlexArmConfig
    n_joints = 1

    def __init__(self, config: FlexArmConfig):
        self.config = config
        self._physics_cache = collections.OrderedDict()
        self.physics = self.physics_for(config.params.payload_mass, config.params.payload_inertia)
        modes = self.physics.modes
        self.max_torque = (config.task.max_torque,)
        self.weights = RewardWeights(**config.task.weights)
        #: the state of every simulated mode, as evaluate_task writes it
        self.full_observation_spec = ObservationSpec.for_arm(config.params, config.task.max_torque)
        self.observation_spec, self.observed_index = self.full_observation_spec.observed(config.observed_mode_count)
        self.vector = self.weights.vector(self.full_observation_spec, config.task.max_torque, config.control_dt)
        self.sensors: SensorModel | None = None
        if config.observation.kind == "sensors":
            self.sensors = sensor_model(modes, config.params.length, self.observation_spec,
                                        config.observation.sensor_noise, f"{config.params!r}")
            self.observation_bounds = self.sensors.bounds
        else:
            self.observation_bounds = self.observation_spec.bounds
        self._coordinates = tuple(self.physics.coordinates)  # plain tuples: numba dispatches them faster
        self._sensor_model = tuple(self.sensors) if self.sensors is not None else None
        self.obs = np.zeros(self.observation_size)
        self.terms = np.zeros(len(REWARD_TERMS))
        self.readout = np.zeros(3)
        self._sensor_out = np.zeros(6)
        self._no_noise = np.zeros(5)
        self._render_xs = np.linspace(0.0, config.params.length, 41)
        self._render_shapes = modes.shape(self._render_xs)
        self.target, self.initial_angle = config.task.target, config.task.initial_angle
        self.band = self.angle_band(self.target, self.initial_angle)
        self.torque = 0.0

    def physics_for(self, payload_mass: float, payload_inertia: float):
        """The simulated arm with this payload (kept among the last :data:`PHYSICS_CACHE_SIZE`), on the
        nominal payload's mode basis."""
        key = (payload_mass, payload_inertia)
        cache = self._physics_cache
        physics = cache.get(key)
        c = self.config.physics
        if physics is None:
            p = dataclasses.replace(c.params, payload_mass=payload_mass, payload_inertia=payload_inertia)
            arm = MBDArm if c.model == "mbd" else LagrangeArm
            physics = cache[key] = arm(p, c.integrator, c.dt, basis=c.params)
            if len(cache) > PHYSICS_CACHE_SIZE:
                cache.popitem(last=False)
        else:
            cache.move_to_end(key)
        return physics

    @property
    def observation_size(self) -> int:
        """Entries of the full-state observation evaluate_task writes (every simulated mode)."""
        return self.full_observation_spec.dim

    def observed(self, full):
        """The observation (last axis) of the state ``full`` evaluate_task wrote: the entries
        of the observed modes (``observed_modes``), a new array; ``full`` itself if all are."""
        return full if self.observed_index is None else full[..., self.observed_index]

    def max_cost_rate(self, band: float) -> float:
        """Cost per second at the state bounds [1/s] for the angle band ``band`` [rad]."""
        return self.weights.max_cost_rate(band)

    # -- episode start ----------------------------------------------------------------
    def episode_options(self, options) -> dict:
        """The reset ``options``, each checked (ValueError naming the option), as a dict of
        floats holding the options given; draws nothing."""
        if options is None:
            options = {}
        elif not isinstance(options, collections.abc.Mapping):
            raise ValueError(f"options must be None or a dict, got {options!r}")
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown, key=str)}; use {', '.join(RESET_OPTIONS)}")
        out = {}
        for name in ("target", "initial_angle"):
            if name in options:
                out[name] = angle(f"options[{name!r}]", options[name])
        if "target" in out and "initial_angle" in out:
            check_step_size(out["target"], out["initial_angle"])
        for name in ("payload_mass", "payload_inertia"):
            if name in options:
                out[name] = payload(f"options[{name!r}]", options[name], name)
        return out

    def episode_settings(self, options, rng) -> tuple[float, float, float, float]:
        """(target, initial angle, payload mass, payload inertia) of a new episode.

        Checks the options (:meth:`episode_options`, which its own result passes
        unchanged), then draws from ``rng``, in this order and whatever the options: the
        payload mass, the payload inertia (each where its range is set), the initial angle
        (``initial_angle_range``), the step (``step_range``, or one of ``step_values``) and its
        sign (``step_sign`` "either"). Options then replace what they name. The target is the
        configured one unless the step is drawn or signed (``step_range``, ``step_values`` or
        ``step_sign`` set): then it is the initial angle (an option's, if given) plus the
        signed step.
        """
        c = self.config.task
        options = self.episode_options(options)
        mass, inertia = self.config.params.payload_mass, self.config.params.payload_inertia
        if c.payload_mass_range is not None:
            mass = float(rng.uniform(*c.payload_mass_range))
        if c.payload_inertia_range is not None:
            inertia = float(rng.uniform(*c.payload_inertia_range))
        initial = c.initial_angle
        if c.initial_angle_range is not None:
            initial = float(rng.uniform(*c.initial_angle_range))
        step = c.target - c.initial_angle
        if c.step_range is not None:
            step = float(rng.uniform(*c.step_range))
        elif c.step_values is not None:
            step = c.step_values[int(rng.integers(len(c.step_values)))]
        if c.step_sign == "either":
            step = abs(step) if rng.random() < 0.5 else -abs(step)
        elif c.step_sign == "positive":
            step = abs(step)
        elif c.step_sign == "negative":
            step = -abs(step)
        initial = options.get("initial_angle", initial)
        if "target" in options:
            target = options["target"]
        elif c.drawn_step:
            target = angle("the drawn target (initial angle + step)", initial + step)
        else:
            target = c.target
        check_step_size(target, initial)
        return (target, initial, options.get("payload_mass", mass), options.get("payload_inertia", inertia))

    @staticmethod
    def angle_band(target: float, initial_angle: float) -> float:
        """The settling band of the episode's angle [rad]."""
        return angle_band(target, initial_angle)

    # -- per step ---------------------------------------------------------------------
    def evaluate(self, q, qd, arm, torque, target, band, obs, terms, readout) -> int:
        """Observation, reward terms and read-outs of the state (q, qd); the bound code (0: inside)."""
        return evaluate_task(q, qd, arm, torque, target, band, self.vector, obs, terms, readout)

    def termination_penalty(self, steps_done: int, band: float | None = None) -> float:
        """reward_termination of a step ending the episode after ``steps_done`` steps (``band``: the
        episode's angle band, by default this episode's)."""
        c = self.config
        remaining = max(c.horizon_steps - steps_done, 1) * c.control_dt
        return -remaining * self.max_cost_rate(self.band if band is None else band)

    info = staticmethod(build_info)

    # -- the env's protocol (flexarm_env.envs.arm_env.Task) ------------------------------
    def start(self, options: dict, rng) -> None:
        """Begin an episode (:meth:`episode_settings`): the arm of its payload at rest at its start."""
        target, initial, mass, inertia = self.episode_settings(options, rng)
        self.physics = self.physics_for(mass, inertia)
        self._coordinates = tuple(self.physics.coordinates)
        self.physics.reset(theta=initial)
        self.target, self.initial_angle = target, initial
        self.band = self.angle_band(target, initial)
        self.torque = 0.0
        if self._evaluate():  # pragma: no cover - the start is at rest inside every bound
            raise RuntimeError("the initial state is outside the state bounds")

    def advance(self, torques, n_steps: int) -> tuple[int, str]:
        """Hold the joint torque ``torques[0]`` [N m] over ``n_steps`` steps, then evaluate: (bound code, error)."""
        self.torque = torque = torques[0]
        error = ""
        try:
            self.physics.step(torque, n_steps)
        except SimulationError as e:
            error = str(e)
        return self._evaluate(), error

    def _evaluate(self) -> int:
        q, qd = self.physics.state_arrays()
        return evaluate_task(q, qd, self._coordinates, self.torque, self.target, self.band, self.vector, self.obs,
                             self.terms, self.readout)

    def reward(self) -> float:
        """The sum of the last step's reward terms."""
        return float(self.terms.sum())

    def observation(self, rng) -> np.ndarray:
        """The state (``observed_modes``; ``observation_noise`` from ``rng``, clipped) or the sensors, float32."""
        c = self.config.observation
        if c.kind == "state":
            obs = self.observed(self.obs)
            if c.noise > 0:
                obs = obs.copy()
                obs[:-1] += rng.normal(0.0, c.noise, obs.size - 1)
                np.clip(obs, -self.observation_bounds, self.observation_bounds, out=obs)
            return obs.astype(np.float32)
        ph = self.physics
        q, qd = ph.state_arrays()
        noise = rng.normal(0.0, 1.0, 5) if c.sensor_noise > 0 else self._no_noise
        sensor_readings(q, qd, ph.acceleration_array(), self._coordinates, self._sensor_model, self.target, noise,
                        self._sensor_out)
        return self._sensor_out.astype(np.float32)

    def episode_info(self, steps: int, penalty: float, code: int, error: str) -> dict:
        """:func:`build_info` of the current state (``time`` the last good simulator step's after an error)."""
        ph = self.physics
        info = build_info(
            time=steps * self.config.control_dt, readout=self.readout, torque=self.torque, target=self.target,
            payload_mass=ph.params.payload_mass, multipliers=ph.multipliers(),
            constraint_residual=ph.constraint_residual(), band=self.band, terms=self.terms, penalty=penalty,
            out_of_bounds=BOUND_NAMES[code], simulation_error=error)
        if error:
            info["time"] = ph.t
        return info

    def make_renderer(self) -> ArmRenderer:
        return ArmRenderer(self.config.params.length, exaggeration=self.config.rendering.exaggeration)

    def frame(self, renderer: ArmRenderer) -> np.ndarray:
        """The arm (its deflection exaggerated) and the target line."""
        deflection = self.physics.modal_coordinates() @ self._render_shapes
        return renderer.frame(self.physics.joint_angle(), deflection, self.target, self._render_xs)
