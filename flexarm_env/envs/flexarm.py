"""FlexArm-v0: slew a one-link flexible arm to a target angle without exciting its beam."""

from __future__ import annotations

import collections
import collections.abc
import dataclasses
import inspect
import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import SimulationError
from ..model.parameters import PARAMETER_RANGES, ArmParameters
from ..simulation.arm import ODE_METHODS, LagrangeArm, MBDArm
from ..simulation.integrators import make_integrator
from ..validation import MAX_DURATION, MAX_STEP, MAX_SUBSTEPS, MIN_STEP, duration, real, steps_in, time_step
from .rendering import ArmRenderer
from .task import (
    ANGLE_ERROR_BOUND,
    ANGLE_SCALE,
    BOUND_NAMES,
    RATE_SCALE,
    REWARD_TERMS,
    ObservationSpec,
    SlewTask,
    angle_band,
    check_bounds,
    evaluate_task,
    sensor_readings,
)

__all__ = ["FlexArmEnv"]

# Sensor model of observation="sensors": (standard deviation, scale, bound) per channel.
ENCODER_ANGLE_NOISE = 1.5e-3  # [rad], about a 12-bit encoder
ENCODER_RATE_NOISE = 0.02  # [rad/s]
STRAIN_NOISE = 1e-6  # [-], 1 microstrain
ACCEL_NOISE = 0.05  # [m/s^2]
GAUGE_HALF_THICKNESS = 2.5e-3  # [m], strain = half thickness x root curvature (a 5 mm beam)
STRAIN_SCALE = 1e-4
ACCEL_SCALE = 10.0  # [m/s^2]
ACCEL_BOUND = 1000.0  # [m/s^2]

# Ranges of the env's own numbers (the arm's are ArmParameters' PARAMETER_RANGES).
#: max_torque [N m]: a micro-actuator to beyond the largest electric joint drives (1e5 N m).
TORQUE_RANGE = (1e-6, 1e6)
#: Reward weights: at most 1e6, so that a week at the state bounds costs below 1e16.
MAX_WEIGHT = 1e6
#: observation_noise [observation units] and sensor_noise [-]: observations are of order
#: one, and a thousand times that is noise only.
MAX_NOISE = 1e3
#: render_exaggeration: 1e4 draws a 10 um vibration 10 cm tall.
MAX_EXAGGERATION = 1e4
RESET_OPTIONS = ("target", "initial_angle", "payload_mass", "payload_inertia")


def _angle(name, value) -> float:
    return real(name, value, -ANGLE_ERROR_BOUND, ANGLE_ERROR_BOUND, unit="rad")


def _payload(name, value, field) -> float:
    """A payload mass or inertia, in the range of ArmParameters' ``field``."""
    low, high, unit = PARAMETER_RANGES[field]
    return real(name, value, low, high, unit=unit)


def _range(name, value, field):
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or np.ndim(value) != 1 or len(value) != 2:
        raise ValueError(f"{name} must be None or a (low, high) pair, got {value!r}")
    lo, hi = (_payload(f"{name}[{i}]", v, field) for i, v in enumerate(value))
    if hi < lo:
        raise ValueError(f"{name} must be a (low, high) pair with low <= high, got {value!r}")
    return lo, hi


def _check_step_size(target: float, initial: float) -> None:
    if abs(target - initial) > ANGLE_ERROR_BOUND:
        raise ValueError(f"the step from initial_angle {initial} to target {target} exceeds 2 pi")


class FlexArmEnv(gym.Env):
    """
    ## Description

    A one-link flexible arm in the horizontal plane, the numerical example of Elbadawy and
    Mehrez: a hub (0.5 kg m^2) pinned to the ground and driven by a joint torque, a 1.2 m
    beam (0.2 kg, EI = 60 N m^2) clamped to it, and a payload (0.1 kg, 0.001 kg m^2) at the
    tip. The task is the paper's: slew from rest at 0 to the target angle (90 degrees) and
    stop there with the beam at rest, as fast as possible. Underneath runs the multibody
    DAE model (floating frame of reference, clamped-mass modes, geometric stiffening)
    integrated by HHT-alpha with Newton-Raphson to tolerance (``model="mbd"``), or the
    Lagrange ODE model (``model="lagrange"``), both validated against each other.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the joint torque divided by ``max_torque``.

    | index | action       | unit          | range   |
    |-------|--------------|---------------|---------|
    | 0     | joint torque | max_torque N m| [-1, 1] |

    The torque is held over the control period (``control_dt``, a whole number of
    simulator steps ``dt``). An action has shape (1,) (or is a scalar); finite values
    outside [-1, 1] are clipped; NaN, infinity or another shape raises ``ValueError``
    before anything changes. The default ``max_torque`` = 20 N m
    lets the time-optimal rest-to-rest slew of 90 degrees take 0.49 s, about two and a
    half periods of the first flexible mode (5.1 Hz): fast enough that vibration is the
    problem to solve, with room to spare for the classical controllers' peak torques.

    ## Observation Space

    ``Box(float32)``, finite bounds. With ``observation="state"`` (default) it is the full
    state, each entry a physical value divided by a fixed scale (``n`` modes):

    | index     | observation                        | unit  | scale          | bound  |
    |-----------|------------------------------------|-------|----------------|--------|
    | 0         | angle error theta - theta*         | rad   | pi/2           | 2 pi   |
    | 1         | joint rate                         | rad/s | 10             | 20     |
    | 2..1+n    | modal coordinates q_i              | m     | q_s,i          | q_b,i  |
    | 2+n..1+2n | modal rates                        | m/s   | omega_i q_s,i  | omega_i q_b,i |
    | 2+2n      | tip deflection (hub frame, CCW +)  | m     | 0.01           | 0.25   |
    | 3+2n      | target angle theta*                | rad   | pi/2           | 2 pi   |

    ``q_s,i`` is mode i's quasi-static deflection under the full torque's acceleration
    (4.9 cm, 0.12 mm for the paper's arm), ``omega_i`` its clamped frequency, and ``q_b,i``
    = 0.25 m sqrt(K_11 / K_ii). ``env.unwrapped.observation_spec.decode(obs)`` gives the
    physical values back, so a controller can act on observations alone.
    ``observation_noise`` adds Gaussian noise of that standard deviation (in observation
    units) to every entry but the target.

    With ``observation="sensors"``, what a laboratory arm measures, each channel with
    Gaussian noise (standard deviations times ``sensor_noise``):

    | index | observation                                  | unit  | scale | noise std |
    |-------|----------------------------------------------|-------|-------|-----------|
    | 0     | hub encoder angle minus target               | rad   | pi/2  | 1.5e-3    |
    | 1     | hub encoder rate                             | rad/s | 10    | 0.02      |
    | 2     | root bending strain (5 mm thick beam)        | -     | 1e-4  | 1e-6      |
    | 3     | tip acceleration along the beam (hub frame)  | m/s^2 | 10    | 0.05      |
    | 4     | tip acceleration across the beam (hub frame) | m/s^2 | 10    | 0.05      |
    | 5     | target angle                                 | rad   | pi/2  | 0         |

    Values beyond the bounds are clipped to them.

    ## Rewards

    Per control step of length dt_c, with e = theta - theta*, delta the tip deflection,
    tau the torque, the settling bands e_b = 2 % of the commanded step (at least 1e-3 rad)
    and delta_b = 1 mm:

        r = -dt_c [ w_angle |e|/e_b + w_tip |delta|/delta_b + w_rate (dtheta/10)^2
                    + w_torque (tau/max_torque)^2 + w_settle 1(|e| > e_b or |delta| > delta_b) ]

    The last term costs ``w_settle`` (10) per second spent outside the settling band, so
    the return counts settling time, the quantity the evaluation metrics reward; the L1
    terms guide towards it. (With a weight of 1 the returns of composite control and of
    the ZVD-shaped slew, which settles 0.43 s sooner, differed by 0.2; with 10 the
    classical baselines rank by settling time, vibration still counted.) Each term is in
    ``info`` (``reward_angle``, ``reward_tip``, ``reward_rate``, ``reward_torque``,
    ``reward_settle``, ``reward_termination``) and the reward is their sum.

    ## Starting State

    At rest, beam undeformed, at ``initial_angle`` (0), target ``target`` (pi/2), nominal
    payload; ``reset(options=...)`` accepts ``target``, ``initial_angle`` [rad],
    ``payload_mass`` [kg] and ``payload_inertia`` [kg m^2] (in the ranges of
    ``ArmParameters``), all checked before anything changes. With ``payload_mass_range`` or
    ``payload_inertia_range`` the payload is drawn uniformly from them at every reset
    (domain randomisation, off by default). All randomness comes from ``self.np_random``.
    The clamped-mass modes stay those of the nominal payload, so observations mean the
    same for every payload.

    ## Episode End

    * Truncation: at ``horizon`` (3 s, 600 steps; ``max_episode_steps`` is set at
      registration: pass ``max_episode_steps=round(horizon / control_dt)`` to
      ``gym.make`` with another horizon or control period).
    * Termination: the state leaves its bounds (``info["out_of_bounds"]`` names which), or
      the simulator fails (``SimulationError``, its message in
      ``info["simulation_error"]``); the observation and ``info`` then show the state
      of the last good simulator step (``info["time"]`` its time). The terminal step
      pays ``reward_termination`` = -(time left) x (cost rate at the state bounds), so
      ending early never pays.

    ``step`` raises only for an invalid action; a valid one always returns.

    ## Arguments

    ``gym.make("FlexArm-v0", **kwargs)``; numbers may be Python or numpy scalars, each is
    checked at construction (``ValueError`` naming it and its value), with the observation
    bounds that follow from them (finite float32 numbers); defaults:

    {arguments}

    ## Version History

    * v0: initial version (what bumps the version: ``CHANGELOG.md``, "Versions of the environments").
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 200}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        target: float = math.pi / 2,
        initial_angle: float = 0.0,
        horizon: float = 3.0,
        control_dt: float = 5e-3,
        dt: float = 1e-3,
        max_torque: float = 20.0,
        model: str = "mbd",
        integrator: str | None = None,
        params: ArmParameters | None = None,
        n_modes: int | None = None,
        geometric_stiffening: bool | None = None,
        observation: str = "state",
        observation_noise: float = 0.0,
        sensor_noise: float = 1.0,
        payload_mass_range: tuple[float, float] | None = None,
        payload_inertia_range: tuple[float, float] | None = None,
        angle_weight: float = 1.0,
        tip_weight: float = 0.5,
        rate_weight: float = 0.1,
        torque_weight: float = 0.01,
        settle_weight: float = 10.0,
        render_exaggeration: float = 5.0,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        if params is None:
            params = ArmParameters()
        if not isinstance(params, ArmParameters):
            raise ValueError(f"params must be an ArmParameters, got {params!r}")
        overrides = {}
        if n_modes is not None:
            overrides["n_modes"] = n_modes
        if geometric_stiffening is not None:
            overrides["geometric_stiffening"] = geometric_stiffening
        try:
            params = dataclasses.replace(params, **overrides)
        except ValueError as e:
            name = "n_modes" if "n_modes" in str(e) else "geometric_stiffening"
            raise ValueError(f"{name}: {e}") from None
        self.params = params
        self.target = _angle("target", target)
        self.initial_angle = _angle("initial_angle", initial_angle)
        _check_step_size(self.target, self.initial_angle)
        self.dt = time_step(dt, "dt")
        self.control_dt = time_step(control_dt, "control_dt")
        self.horizon = duration(horizon, "horizon")
        self.substeps = steps_in(self.control_dt, self.dt, "control_dt", "dt", max_steps=MAX_SUBSTEPS)
        self.horizon_steps = steps_in(self.horizon, self.control_dt, "horizon", "control_dt")
        self.max_torque = real("max_torque", max_torque, *TORQUE_RANGE, unit="N m")
        if model not in ("mbd", "lagrange"):
            raise ValueError(f"model must be 'mbd' or 'lagrange', got {model!r}")
        self.model = model
        if integrator is not None and not isinstance(integrator, str):
            raise ValueError(f"integrator must be a name, got {integrator!r}")
        self.integrator = integrator or ("hht" if model == "mbd" else "RK45")
        try:
            if model == "mbd":
                make_integrator(self.integrator)
            elif self.integrator not in ODE_METHODS:
                raise ValueError(f"unknown ODE method {self.integrator!r}; use one of {ODE_METHODS}")
        except ValueError as e:
            raise ValueError(f"integrator: {e}") from None
        if observation not in ("state", "sensors"):
            raise ValueError(f"observation must be 'state' or 'sensors', got {observation!r}")
        self.observation = observation
        self.observation_noise = real("observation_noise", observation_noise, 0.0, MAX_NOISE)
        self.sensor_noise = real("sensor_noise", sensor_noise, 0.0, MAX_NOISE)
        self.payload_mass_range = _range("payload_mass_range", payload_mass_range, "payload_mass")
        self.payload_inertia_range = _range("payload_inertia_range", payload_inertia_range, "payload_inertia")
        weights = {}
        for name, value in (("angle_weight", angle_weight), ("tip_weight", tip_weight), ("rate_weight", rate_weight),
                            ("torque_weight", torque_weight), ("settle_weight", settle_weight)):
            weights[name] = real(name, value, 0.0, MAX_WEIGHT)
        self.task = SlewTask(**weights)
        self.render_exaggeration = real("render_exaggeration", render_exaggeration, 0.0, MAX_EXAGGERATION,
                                        low_open=True)
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self.control_dt)))

        self._physics_cache = collections.OrderedDict()
        self.physics = self._physics_for(params.payload_mass, params.payload_inertia)
        self.observation_spec = ObservationSpec.for_arm(params, self.max_torque)
        self._task_vector = self.task.vector(self.observation_spec, self.max_torque, self.control_dt)
        n = params.n_modes
        if observation == "state":
            bounds = self.observation_spec.bounds
        else:
            strain_bound = GAUGE_HALF_THICKNESS * float(
                np.abs(self.physics.modes.shape(0.0, 2)[:, 0]) @ self.observation_spec.q_bound
            )
            bounds = np.array([ANGLE_ERROR_BOUND / ANGLE_SCALE, 2.0, strain_bound / STRAIN_SCALE,
                               ACCEL_BOUND / ACCEL_SCALE, ACCEL_BOUND / ACCEL_SCALE, ANGLE_ERROR_BOUND / ANGLE_SCALE])
            check_bounds(bounds, ("angle_error", "joint_rate", "root_strain", "tip_accel_along", "tip_accel_across",
                                  "target"), f"{params!r}")
        self._obs_bounds = bounds
        self.observation_space = spaces.Box(-bounds.astype(np.float32), bounds.astype(np.float32), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._obs = np.zeros(4 + 2 * n)
        self._terms = np.zeros(len(REWARD_TERMS))
        self._readout = np.zeros(3)
        self._sensor_out = np.zeros(6)
        self._no_noise = np.zeros(5)
        self._sensor_std = self.sensor_noise * np.array(
            [ENCODER_ANGLE_NOISE, ENCODER_RATE_NOISE, STRAIN_NOISE, ACCEL_NOISE, ACCEL_NOISE]
        )
        self._sensor_scales = np.array([ANGLE_SCALE, RATE_SCALE, STRAIN_SCALE, ACCEL_SCALE, ACCEL_SCALE, ANGLE_SCALE])
        self._renderer = None
        self._render_xs = np.linspace(0.0, params.length, 41)
        self._render_shapes = self.physics.modes.shape(self._render_xs)
        self._strain_shape = GAUGE_HALF_THICKNESS * self.physics.modes.shape(0.0, 2)[:, 0]
        self._tip_H = self.physics.tip_H
        self._episode_target = self.target
        self._episode_initial = self.initial_angle
        self._band = angle_band(self.target, self.initial_angle)
        self._steps = 0
        self._torque = 0.0

    # -- physics ----------------------------------------------------------------------
    def _physics_for(self, payload_mass: float, payload_inertia: float):
        key = (payload_mass, payload_inertia)
        physics = self._physics_cache.get(key)
        if physics is None:
            p = dataclasses.replace(self.params, payload_mass=payload_mass, payload_inertia=payload_inertia)
            if self.model == "mbd":
                physics = MBDArm(p, self.integrator, self.dt, basis=self.params)
            else:
                physics = LagrangeArm(p, self.integrator, self.dt, basis=self.params)
            self._physics_cache[key] = physics
            if len(self._physics_cache) > 8:
                self._physics_cache.popitem(last=False)
        else:
            self._physics_cache.move_to_end(key)
        return physics

    def episode_options(self, options) -> dict:
        """The reset ``options``, each checked (ValueError naming the option), as a dict of
        floats with ``target`` and ``initial_angle`` always present; draws nothing."""
        if options is None:
            options = {}
        elif not isinstance(options, collections.abc.Mapping):
            raise ValueError(f"options must be None or a dict, got {options!r}")
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown, key=str)}; use {', '.join(RESET_OPTIONS)}")
        out = {
            "target": _angle("options['target']", options.get("target", self.target)),
            "initial_angle": _angle("options['initial_angle']", options.get("initial_angle", self.initial_angle)),
        }
        _check_step_size(out["target"], out["initial_angle"])
        for name in ("payload_mass", "payload_inertia"):
            if name in options:
                out[name] = _payload(f"options[{name!r}]", options[name], name)
        return out

    def episode_settings(self, options, rng) -> tuple[float, float, float, float]:
        """(target, initial angle, payload mass, payload inertia) of a new episode.

        Checks the options (:meth:`episode_options`, which its own result passes
        unchanged), draws the randomised payload from ``rng`` (mass, then inertia), then
        applies the options.
        """
        options = self.episode_options(options)
        mass, inertia = self.params.payload_mass, self.params.payload_inertia
        if self.payload_mass_range is not None:
            mass = float(rng.uniform(*self.payload_mass_range))
        if self.payload_inertia_range is not None:
            inertia = float(rng.uniform(*self.payload_inertia_range))
        mass = options.get("payload_mass", mass)
        inertia = options.get("payload_inertia", inertia)
        return options["target"], options["initial_angle"], mass, inertia

    def termination_penalty(self, steps_done: int, band: float) -> float:
        """reward_termination of a step ending the episode after ``steps_done`` steps."""
        remaining = max(self.horizon_steps - steps_done, 1) * self.control_dt
        return -remaining * self.task.max_cost_rate(band)

    # -- gym API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = self.episode_options(options)  # before anything changes, the generator included
        super().reset(seed=seed)
        target, initial, mass, inertia = self.episode_settings(options, self.np_random)
        self.physics = self._physics_for(mass, inertia)
        self.physics.reset(theta=initial)
        self._episode_target = target
        self._episode_initial = initial
        self._band = angle_band(target, initial)
        self._steps = 0
        self._torque = 0.0
        code = self._evaluate()
        if code:  # pragma: no cover - the start is at rest inside every bound
            raise RuntimeError("the initial state is outside the state bounds")
        info = self._info(0.0, "", "")
        if self.render_mode == "human":
            self.render()
        return self._observe(), info

    def step(self, action):
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action must be a number or an array of shape (1,), got {action!r}") from None
        if a.shape not in ((1,), ()):
            raise ValueError(f"action must have shape (1,), got shape {a.shape}")
        a = float(a.reshape(()))
        if not math.isfinite(a):
            raise ValueError(f"action must be finite, got {a!r}")
        a = min(max(a, -1.0), 1.0)
        self._torque = torque = a * self.max_torque
        error = ""
        try:
            self.physics.step(torque, self.substeps)
        except SimulationError as e:
            error = str(e)
        self._steps += 1
        code = self._evaluate()
        terminated = bool(code) or bool(error)
        penalty = self.termination_penalty(self._steps, self._band) if terminated else 0.0
        reward = float(self._terms.sum()) + penalty
        truncated = (not terminated) and self._steps >= self.horizon_steps
        info = self._info(penalty, BOUND_NAMES[code], error)
        if error:  # the state is that of the last good simulator step
            info["time"] = self.physics.t
        if self.render_mode == "human":
            self.render()
        return self._observe(), reward, terminated, truncated, info

    def _evaluate(self) -> int:
        q, qd = self.physics.state_arrays()
        return evaluate_task(
            q, qd, self.physics.index_theta, self.physics.index_modes, self.params.n_modes, self.physics.tip_shape,
            self._torque, self._episode_target, self._band, self._task_vector, self._obs, self._terms, self._readout,
        )

    def _observe(self) -> np.ndarray:
        if self.observation == "state":
            obs = self._obs
            if self.observation_noise > 0:
                obs = obs.copy()
                obs[:-1] += self.np_random.normal(0.0, self.observation_noise, obs.size - 1)
                np.clip(obs, -self._obs_bounds, self._obs_bounds, out=obs)
            return obs.astype(np.float32)
        return self._sensors().astype(np.float32)

    def _sensors(self) -> np.ndarray:
        ph = self.physics
        q, qd = ph.state_arrays()
        qdd = ph.acceleration_array()
        noise = self.np_random.normal(0.0, 1.0, 5) if self.sensor_noise > 0 else self._no_noise
        sensor_readings(
            q, qd, qdd, ph.index_theta, ph.index_modes, self.params.n_modes, ph.tip_shape, self._tip_H,
            self._strain_shape, self.params.length, self._episode_target, self._sensor_std, noise,
            self._sensor_scales, self._obs_bounds, self._sensor_out,
        )
        return self._sensor_out

    def _info(self, penalty: float, out_of_bounds: str, error: str) -> dict:
        ph = self.physics
        t = self._terms
        theta, theta_dot, tip = float(self._readout[0]), float(self._readout[1]), float(self._readout[2])
        e = theta - self._episode_target
        return {
            "time": self._steps * self.control_dt,
            "theta": theta,
            "theta_dot": theta_dot,
            "tip_deflection": tip,
            "torque": self._torque,
            "target": self._episode_target,
            "payload_mass": ph.params.payload_mass,
            "multipliers": ph.multipliers(),
            "constraint_residual": ph.constraint_residual(),
            "settled": bool(abs(e) <= self._band and abs(tip) <= 1e-3),
            "reward_angle": float(t[0]),
            "reward_tip": float(t[1]),
            "reward_rate": float(t[2]),
            "reward_torque": float(t[3]),
            "reward_settle": float(t[4]),
            "reward_termination": penalty,
            "out_of_bounds": out_of_bounds,
            "simulation_error": error,
        }

    # -- rendering --------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode at initialization, e.g. gym.make("FlexArm-v0", render_mode="rgb_array")'
            )
            return None
        if self._renderer is None:
            self._renderer = ArmRenderer(self.params.length, exaggeration=self.render_exaggeration)
        deflection = self.physics.modal_coordinates() @ self._render_shapes
        frame = self._renderer.frame(self.physics.joint_angle(), deflection, self._episode_target, self._render_xs)
        if self.render_mode == "rgb_array":
            return frame
        self._renderer.show(frame, self.metadata["render_fps"])
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None  # a window does not travel between processes
        return state


_DESCRIPTIONS = {
    "render_mode": 'None, "rgb_array" (uint8 H x W x 3 frames) or "human" (a window, needs pygame)',
    "target": "target angle theta* [rad]",
    "initial_angle": "joint angle at reset [rad]",
    "horizon": f"episode length [s], at most {MAX_DURATION:g} (a week)",
    "control_dt": f"control period [s], in [{MIN_STEP:g}, {MAX_STEP:g}], a whole multiple of dt (at most "
                  f"{MAX_SUBSTEPS} of them)",
    "dt": f"simulator step [s], in [{MIN_STEP:g}, {MAX_STEP:g}]",
    "max_torque": f"torque at action 1 [N m], in [{TORQUE_RANGE[0]:g}, {TORQUE_RANGE[1]:g}]",
    "model": '"mbd" (multibody DAE) or "lagrange" (reduced ODE)',
    "integrator": 'None ("hht" for mbd, "RK45" for lagrange), "newmark", "generalized-alpha", or a solve_ivp method',
    "params": "ArmParameters of the arm; None: the paper's",
    "n_modes": "number of clamped-mass modes (None: from params, 2)",
    "geometric_stiffening": "keep the foreshortening of the beam (None: from params, True)",
    "observation": '"state" (full state) or "sensors" (encoder, strain gauge, accelerometer)',
    "observation_noise": f"std of Gaussian noise on the state observation, in observation units (at most "
                         f"{MAX_NOISE:g})",
    "sensor_noise": f"multiplier of the sensor noise standard deviations (at most {MAX_NOISE:g})",
    "payload_mass_range": "None or (low, high) [kg]: payload mass drawn at every reset (bounds as ArmParameters')",
    "payload_inertia_range": "None or (low, high) [kg m^2]: payload inertia drawn at every reset",
    "angle_weight": f"w_angle (each weight in [0, {MAX_WEIGHT:g}])",
    "tip_weight": "w_tip",
    "rate_weight": "w_rate",
    "torque_weight": "w_torque",
    "settle_weight": "w_settle",
    "render_exaggeration": f"factor on the drawn transverse deflection, in (0, {MAX_EXAGGERATION:g}]",
}


def _argument_table() -> str:
    rows = ["| argument | default | meaning |", "|---|---|---|"]
    for name, p in inspect.signature(FlexArmEnv.__init__).parameters.items():
        if name == "self":
            continue
        default = "pi/2" if name == "target" else repr(p.default)
        rows.append(f"| `{name}` | `{default}` | {_DESCRIPTIONS[name]} |")
    return "\n    ".join(rows)


FlexArmEnv.__doc__ = FlexArmEnv.__doc__.replace("{arguments}", _argument_table())
