"""The configuration of FlexArm-v0: one frozen, validated dataclass every variant is built from.

:class:`FlexArmConfig` holds each argument of ``gym.make("FlexArm-v0", ...)`` with its
default and its meaning (the ``doc`` of its field, from which the env's argument table is
written); ``__post_init__`` checks every one (``ValueError`` naming it and its value) and
resolves ``params`` (with ``n_modes`` and ``geometric_stiffening`` applied) and the
integrator's name. The single env (:class:`~flexarm_env.envs.flexarm.FlexArmEnv`) and the
batched one (:class:`~flexarm_env.envs.vector.FlexArmVectorEnv`) read nothing else.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..model.arms import ArmParameters
from ..model.parameters import PARAMETER_RANGES
from ..simulation import ODE_METHODS, make_integrator
from ..tasks.limits import TORQUE_RANGE
from ..tasks.slew import ANGLE_ERROR_BOUND, DEFAULT_CONTROL_DT, DEFAULT_HORIZON, DEFAULT_MAX_TORQUE
from ..validation import MAX_DURATION, MAX_STEP, MAX_SUBSTEPS, MIN_STEP, integer, real
from .env_arguments import MAX_NOISE, EpisodeTiming, check_observation

__all__ = ["FlexArmConfig", "RESET_OPTIONS", "TORQUE_RANGE", "MAX_WEIGHT", "MAX_NOISE", "MAX_EXAGGERATION"]

#: Reward weights: at most 1e6, so that a week at the state bounds costs below 1e16.
MAX_WEIGHT = 1e6
#: render_exaggeration: 1e4 draws a 10 um vibration 10 cm tall.
MAX_EXAGGERATION = 1e4
RESET_OPTIONS = ("target", "initial_angle", "payload_mass", "payload_inertia")
#: step_sign: the direction of the slew target - initial_angle.
STEP_SIGNS = ("positive", "negative", "either")
WEIGHTS = ("angle_weight", "tip_weight", "rate_weight", "torque_weight", "settle_weight")


def angle(name, value) -> float:
    """A target or initial angle [rad], within +-2 pi."""
    return real(name, value, -ANGLE_ERROR_BOUND, ANGLE_ERROR_BOUND, unit="rad")


def payload(name, value, field) -> float:
    """A payload mass or inertia, in the range of ArmParameters' ``field``."""
    low, high, unit = PARAMETER_RANGES[field]
    return real(name, value, low, high, unit=unit)


def payload_range(name, value, field):
    """None or a checked (low, high) pair of payload values."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or np.ndim(value) != 1 or len(value) != 2:
        raise ValueError(f"{name} must be None or a (low, high) pair, got {value!r}")
    lo, hi = (payload(f"{name}[{i}]", v, field) for i, v in enumerate(value))
    if hi < lo:
        raise ValueError(f"{name} must be a (low, high) pair with low <= high, got {value!r}")
    return lo, hi


def angle_range(name, value, low_bound, high_bound):
    """None or a checked (low, high) pair of angles [rad] in [low_bound, high_bound]."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or np.ndim(value) != 1 or len(value) != 2:
        raise ValueError(f"{name} must be None or a (low, high) pair [rad], got {value!r}")
    lo, hi = (real(f"{name}[{i}]", v, low_bound, high_bound, unit="rad") for i, v in enumerate(value))
    if hi < lo:
        raise ValueError(f"{name} must be a (low, high) pair with low <= high, got {value!r}")
    return lo, hi


def check_step_size(target: float, initial: float) -> None:
    if abs(target - initial) > ANGLE_ERROR_BOUND:
        raise ValueError(f"the step from initial_angle {initial} to target {target} exceeds 2 pi")


def _field(default, doc: str):
    return dataclasses.field(default=default, metadata={"doc": doc})


@dataclasses.dataclass(frozen=True)
class FlexArmConfig(EpisodeTiming):
    """Every argument of FlexArm-v0 (but ``render_mode``), checked; derived values as properties."""

    target: float = _field(math.pi / 2, "target angle theta* [rad]")
    initial_angle: float = _field(0.0, "joint angle at reset [rad]")
    horizon: float = _field(DEFAULT_HORIZON, f"episode length [s], at most {MAX_DURATION:g} (a week)")
    control_dt: float = _field(DEFAULT_CONTROL_DT, f"control period [s], in [{MIN_STEP:g}, {MAX_STEP:g}], a whole "
                                                   f"multiple of dt (at most {MAX_SUBSTEPS} of them)")
    dt: float = _field(1e-3, f"simulator step [s], in [{MIN_STEP:g}, {MAX_STEP:g}]")
    max_torque: float = _field(DEFAULT_MAX_TORQUE,
                               f"torque at action 1 [N m], in [{TORQUE_RANGE[0]:g}, {TORQUE_RANGE[1]:g}]")
    model: str = _field("mbd", '"mbd" (multibody DAE) or "lagrange" (reduced ODE)')
    integrator: str | None = _field(None, 'None ("hht" for mbd, "RK45" for lagrange), "newmark", '
                                          '"generalized-alpha", or a solve_ivp method')
    params: ArmParameters | None = _field(None, "ArmParameters of the arm; None: the paper's")
    n_modes: int | None = _field(None, "number of clamped-mass modes (None: from params, 2)")
    geometric_stiffening: bool | None = _field(None, "keep the foreshortening of the beam (None: from params, True)")
    observation: str = _field("state", '"state" (full state) or "sensors" (encoder, strain gauge, accelerometer)')
    observation_noise: float = _field(0.0, f"std of Gaussian noise on the state observation, in observation units "
                                           f"(at most {MAX_NOISE:g})")
    sensor_noise: float = _field(1.0, f"multiplier of the sensor noise standard deviations (at most {MAX_NOISE:g})")
    initial_angle_range: tuple[float, float] | None = _field(
        None, "None or (low, high) [rad], within +-pi: the initial angle drawn at every reset")
    step_range: tuple[float, float] | None = _field(
        None, "None or (low, high) [rad], within [0, pi]: the slew |target - initial_angle| drawn at every reset "
              "(None: the step of target and initial_angle)")
    step_values: tuple[float, ...] | None = _field(
        None, "None or slews [rad], each in (0, pi]: |target - initial_angle| drawn among them at every reset (a grid "
              "family; exclusive with step_range)")
    step_sign: str | None = _field(None, 'None (the direction of target - initial_angle; positive with step_range), '
                                         '"positive", "negative" or "either" (drawn at every reset)')
    observed_modes: int | None = _field(None, "modes in the state observation, at most n_modes (None: all); fewer "
                                              "simulate dynamics the policy does not observe")
    payload_mass_range: tuple[float, float] | None = _field(
        None, "None or (low, high) [kg]: payload mass drawn at every reset (bounds as ArmParameters')")
    payload_inertia_range: tuple[float, float] | None = _field(
        None, "None or (low, high) [kg m^2]: payload inertia drawn at every reset")
    angle_weight: float = _field(1.0, f"w_angle (each weight in [0, {MAX_WEIGHT:g}])")
    tip_weight: float = _field(0.5, "w_tip")
    rate_weight: float = _field(0.1, "w_rate")
    torque_weight: float = _field(0.01, "w_torque")
    settle_weight: float = _field(10.0, "w_settle")
    render_exaggeration: float = _field(5.0, f"factor on the drawn transverse deflection, in (0, "
                                             f"{MAX_EXAGGERATION:g}]")

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        params = ArmParameters() if self.params is None else self.params
        if not isinstance(params, ArmParameters):
            raise ValueError(f"params must be an ArmParameters, got {params!r}")
        overrides = {}
        if self.n_modes is not None:
            overrides["n_modes"] = self.n_modes
        if self.geometric_stiffening is not None:
            overrides["geometric_stiffening"] = self.geometric_stiffening
        try:
            params = dataclasses.replace(params, **overrides)
        except ValueError as e:
            name = "n_modes" if "n_modes" in str(e) else "geometric_stiffening"
            raise ValueError(f"{name}: {e}") from None
        put("params", params)
        put("target", angle("target", self.target))
        put("initial_angle", angle("initial_angle", self.initial_angle))
        check_step_size(self.target, self.initial_angle)
        self._check_timing()  # dt, control_dt, horizon and the whole multiples a step reads
        put("max_torque", real("max_torque", self.max_torque, *TORQUE_RANGE, unit="N m"))
        if self.model not in ("mbd", "lagrange"):
            raise ValueError(f"model must be 'mbd' or 'lagrange', got {self.model!r}")
        if self.integrator is not None and not isinstance(self.integrator, str):
            raise ValueError(f"integrator must be a name, got {self.integrator!r}")
        put("integrator", self.integrator or ("hht" if self.model == "mbd" else "RK45"))
        try:
            if self.model == "mbd":
                make_integrator(self.integrator)
            elif self.integrator not in ODE_METHODS:
                raise ValueError(f"unknown ODE method {self.integrator!r}; use one of {ODE_METHODS}")
        except ValueError as e:
            raise ValueError(f"integrator: {e}") from None
        check_observation(self)
        put("initial_angle_range", angle_range("initial_angle_range", self.initial_angle_range, -math.pi, math.pi))
        put("step_range", angle_range("step_range", self.step_range, 0.0, math.pi))
        if self.step_values is not None:
            values = self.step_values
            if isinstance(values, (str, bytes)) or np.ndim(values) != 1 or len(values) == 0:
                raise ValueError(f"step_values must be None or a non-empty sequence of slews [rad], got {values!r}")
            values = tuple(real(f"step_values[{i}]", v, 0.0, math.pi, low_open=True, unit="rad")
                           for i, v in enumerate(values))
            if len(set(values)) != len(values):
                raise ValueError(f"step_values holds a slew twice: {values!r}")
            if self.step_range is not None:
                raise ValueError("give step_range or step_values, not both")
            put("step_values", values)
        if self.step_sign is not None and self.step_sign not in STEP_SIGNS:
            raise ValueError(f"step_sign must be None or one of {STEP_SIGNS}, got {self.step_sign!r}")
        starts = self.initial_angle_range or (self.initial_angle, self.initial_angle)
        if self.drawn_step:  # target = initial angle + signed step
            largest = (self.step_range[1] if self.step_range else max(self.step_values) if self.step_values
                       else abs(self.target - self.initial_angle))
            reach = max(abs(a) for a in starts) + largest
            if reach > ANGLE_ERROR_BOUND:
                raise ValueError(f"initial angles in {starts} and steps up to {largest:g} rad reach targets beyond "
                                 f"2 pi ({reach:g} rad)")
        else:  # the target stays
            for start in starts:
                check_step_size(self.target, start)
        if self.observed_modes is not None:
            put("observed_modes", integer("observed_modes", self.observed_modes, 1, params.n_modes))
            if self.observation != "state":
                raise ValueError("observed_modes applies to the state observation (observation='state'); the sensors "
                                 "observe the whole beam")
        put("payload_mass_range", payload_range("payload_mass_range", self.payload_mass_range, "payload_mass"))
        put("payload_inertia_range",
            payload_range("payload_inertia_range", self.payload_inertia_range, "payload_inertia"))
        for name in WEIGHTS:
            put(name, real(name, getattr(self, name), 0.0, MAX_WEIGHT))
        put("render_exaggeration",
            real("render_exaggeration", self.render_exaggeration, 0.0, MAX_EXAGGERATION, low_open=True))

    # -- derived (and substeps, horizon_steps: EpisodeTiming) -------------------------
    @property
    def drawn_step(self) -> bool:
        """True when the target is the start plus a drawn or signed step (``step_range``,
        ``step_values`` or ``step_sign``), not ``target`` itself."""
        return self.step_range is not None or self.step_values is not None or self.step_sign is not None

    @property
    def observed_mode_count(self) -> int:
        """Modes in the state observation (``observed_modes``, or every simulated one)."""
        return self.params.n_modes if self.observed_modes is None else self.observed_modes

    @property
    def weights(self) -> dict:
        """The reward weights by name."""
        return {name: getattr(self, name) for name in WEIGHTS}
