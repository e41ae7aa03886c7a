"""The task of FlexArm-v0, as dm_control's ``Task``: episode start, observation, reward, info.

:class:`SlewTask` is built from a :class:`~flexarm_env.envs.config.FlexArmConfig` and the
arm's modes; the single env and the batched one ask it how an episode starts
(:meth:`SlewTask.episode_settings`), what is observed (:attr:`SlewTask.observation_bounds`,
the compiled :func:`~flexarm_env.envs.task.evaluate_task` with :attr:`SlewTask.vector`,
the sensors of :attr:`SlewTask.sensors`), what the terminal step pays
(:meth:`SlewTask.termination_penalty`) and what ``info`` holds (:func:`build_info`). Another
task (another target distribution, a two-link reach) is another class with these members.
"""

from __future__ import annotations

import collections.abc

import numpy as np

from .config import RESET_OPTIONS, FlexArmConfig, angle, check_step_size, payload
from .sensors import SensorModel, sensor_model
from .task import REWARD_TERMS, TIP_BAND, ObservationSpec, RewardWeights, angle_band, evaluate_task

__all__ = ["SlewTask", "build_info", "INFO_KEYS"]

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
    modes : the clamped-mass modes of the arm (for the sensors' strain gauge).

    Attributes
    ----------
    weights : :class:`~flexarm_env.envs.task.RewardWeights`.
    full_observation_spec : scales and bounds of the state of every simulated mode.
    observation_spec : the same of the observed modes (``observed_modes``; the observation).
    observed_index : the indices of the observation's entries in the full state's (None: all).
    vector : the packed constants :func:`~flexarm_env.envs.task.evaluate_task` takes.
    sensors : the :class:`~flexarm_env.envs.sensors.SensorModel` (``observation="sensors"``) or None.
    observation_bounds : (dim,) bounds of the observation space [observation units].
    """

    def __init__(self, config: FlexArmConfig, modes):
        self.config = config
        self.weights = RewardWeights(**config.weights)
        #: the state of every simulated mode, as evaluate_task writes it
        self.full_observation_spec = ObservationSpec.for_arm(config.params, config.max_torque)
        self.observation_spec, self.observed_index = self.full_observation_spec.observed(config.observed_mode_count)
        self.vector = self.weights.vector(self.full_observation_spec, config.max_torque, config.control_dt)
        self.sensors: SensorModel | None = None
        if config.observation == "sensors":
            self.sensors = sensor_model(modes, config.params.length, self.observation_spec, config.sensor_noise,
                                        f"{config.params!r}")
            self.observation_bounds = self.sensors.bounds
        else:
            self.observation_bounds = self.observation_spec.bounds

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
        c = self.config
        options = self.episode_options(options)
        mass, inertia = c.params.payload_mass, c.params.payload_inertia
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

    def termination_penalty(self, steps_done: int, band: float) -> float:
        """reward_termination of a step ending the episode after ``steps_done`` steps."""
        c = self.config
        remaining = max(c.horizon_steps - steps_done, 1) * c.control_dt
        return -remaining * self.max_cost_rate(band)

    info = staticmethod(build_info)
