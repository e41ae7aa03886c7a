"""The configuration of FlexArm2-v0: one frozen, validated dataclass (as FlexArmConfig is for FlexArm-v0).

Each field is an argument of ``gym.make("FlexArm2-v0", ...)`` with its default and meaning
(the ``doc`` of the field); ``__post_init__`` checks every one (``ValueError`` naming it and
its value). The defaults, and why (measured in docs/two_link_stator.md and the tests):

- the arm is De Luca and Siciliano's with a **joint-2 stator inertia of 1e-2 kg m^2** and the
  paper's **2 + 2 clamped-mass modes**: without a stator inertia a joint-2 torque excites
  every link-1 mode and no truncated basis carries the response; with 1e-2 kg m^2 the paper's
  2 link-1 modes carry an elbow-torque step to 1.5e-4, and the stator's own mode (the tip
  slope against the stator, free joints) sits at 4.7 Hz, which the env's 2 ms step follows:
  against a 0.25 ms reference, 6 s of zero-order-hold torques put the elbow 2.5e-3 rad and
  the tips 0.7 % of their peaks off. With 1e-3 kg m^2 (3 + 2 modes, converged to 6.7e-4)
  that mode is at 12.6 Hz, undamped, and the same 2 ms step is 0.11 rad off on the elbow
  (docs/two_link_stator.md). The cost: link 1's frequencies are 0.47 and 1.77 Hz instead
  of the paper's 0.48 and 1.80, and the stator's radius of gyration is 10 cm for 1 kg;
- **max torques 0.3 N m (shoulder) and 0.1 N m (elbow)**: a torque step at these limits bends
  link 1 by about 37 mm and 14 mm (7 % and 3 % of its length), where the second-order
  foreshortening of the model costs below 0.2 % of link 1's tip deflection (it grows as the
  deflection squared: 1.05e-3 at 5.4 %); the rigid bang-bang of the 90 / 45 degree move at
  these limits takes 3.6 s and 2.05 s, 1.6 and 0.9 periods of the locked arm's first mode
  (0.44 Hz, 2.3 s): vibration is the problem to solve;
- **dt 2 ms, control period 10 ms, horizon 8 s** (800 steps): the fastest mode kept (link
  2's second, 16 Hz) is resolved (omega dt = 0.2), and the move plus its settling fit.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..model.two_link import TwoLinkParameters
from ..simulation import make_integrator
from ..tasks.limits import TORQUE_RANGE
from ..tasks.reach import (
    DEFAULT_CONTROL_DT,
    DEFAULT_HORIZON,
    DEFAULT_MAX_TORQUES,
    DEFAULT_PARAMETERS,
    JOINT_ANGLE_BOUND,
    JOINTS,
    MAX_EPISODE_STEPS,
)
from ..validation import MAX_DURATION, MAX_STEP, MAX_SUBSTEPS, MIN_STEP, real
from .config import MAX_WEIGHT
from .env_arguments import MAX_NOISE, EpisodeTiming, check_observation

__all__ = ["FlexArm2Config", "DEFAULT_PARAMETERS", "DEFAULT_MAX_TORQUES", "DEFAULT_HORIZON", "DEFAULT_CONTROL_DT",
           "MAX_EPISODE_STEPS", "RESET_OPTIONS", "WEIGHTS", "JOINT_ANGLE_BOUND", "JOINTS", "check_joint_steps"]

# DEFAULT_PARAMETERS, DEFAULT_MAX_TORQUES, DEFAULT_HORIZON, DEFAULT_CONTROL_DT, MAX_EPISODE_STEPS, JOINTS and
# JOINT_ANGLE_BOUND are the reach task's, defined in flexarm_env.tasks.reach (re-exported here).
RESET_OPTIONS = ("target", "initial")
WEIGHTS = ("angle_weight", "tip_weight", "rate_weight", "torque_weight", "settle_weight")


def _field(default, doc: str):
    return dataclasses.field(default=default, metadata={"doc": doc})


def joint_pair(name, value, bound=JOINT_ANGLE_BOUND) -> tuple[float, float]:
    """Two joint angles [rad] (shoulder, elbow), each within +-bound."""
    if isinstance(value, (str, bytes)) or np.ndim(value) != 1 or len(value) != 2:
        raise ValueError(f"{name} must be two joint angles (shoulder, elbow) [rad], got {value!r}")
    return tuple(real(f"{name}[{i}]", v, -bound, bound, unit="rad") for i, v in enumerate(value))


def _angles(lo: float, hi: float) -> str:
    return f"= {lo:g}" if lo == hi else f"in [{lo:g}, {hi:g}]"


def check_joint_steps(target, initial, target_name: str = "target", initial_name: str = "initial") -> None:
    """ValueError if a joint's step from an initial angle to a target can exceed 2 pi (its
    angle error would start beyond the state bounds), as FlexArm-v0 refuses a slew over 2 pi.

    ``target`` and ``initial`` hold per joint (shoulder, elbow) the (low, high) interval the
    angle lies in [rad] (low = high: a fixed angle); ``*_name`` name them for the message.
    """
    for j, joint in enumerate(JOINTS):
        (t_lo, t_hi), (s_lo, s_hi) = target[j], initial[j]
        step = max(t_hi - s_lo, s_hi - t_lo)
        if step > JOINT_ANGLE_BOUND:
            raise ValueError(f"the {joint} step from {initial_name}[{j}] {_angles(s_lo, s_hi)} to {target_name}[{j}] "
                             f"{_angles(t_lo, t_hi)} exceeds 2 pi ({'up to ' if t_lo < t_hi or s_lo < s_hi else ''}"
                             f"{step:g} rad)")


def joint_ranges(name, value):
    """None or ((low, high) of the shoulder, (low, high) of the elbow) [rad], within +-pi."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or np.ndim(value) != 2 or np.shape(value) != (2, 2):
        raise ValueError(f"{name} must be None or ((low, high), (low, high)) [rad] for the shoulder and elbow, "
                         f"got {value!r}")
    out = []
    for j, (lo, hi) in enumerate(value):
        lo, hi = (real(f"{name}[{j}][{i}]", v, -math.pi, math.pi, unit="rad") for i, v in enumerate((lo, hi)))
        if hi < lo:
            raise ValueError(f"{name}[{j}] must be a (low, high) pair with low <= high, got {(lo, hi)!r}")
        out.append((lo, hi))
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class FlexArm2Config(EpisodeTiming):
    """Every argument of FlexArm2-v0 (but ``render_mode``), checked; derived values as properties."""

    target: tuple[float, float] = _field((math.pi / 2, math.pi / 4), "target joint angles (shoulder, elbow) [rad]")
    initial: tuple[float, float] = _field((0.0, 0.0), "joint angles at reset (shoulder, elbow) [rad], at rest")
    target_range: tuple | None = _field(
        None, "None or ((low, high), (low, high)) [rad] within +-pi: the target joint angles drawn at every reset "
              "(goal-conditioned)")
    initial_range: tuple | None = _field(
        None, "None or ((low, high), (low, high)) [rad] within +-pi: the joint angles at reset drawn at every reset")
    horizon: float = _field(DEFAULT_HORIZON, f"episode length [s], at most {MAX_DURATION:g}")
    control_dt: float = _field(DEFAULT_CONTROL_DT, f"control period [s], a whole multiple of dt (at most "
                                                   f"{MAX_SUBSTEPS} of them)")
    dt: float = _field(2e-3, f"simulator step [s], in [{MIN_STEP:g}, {MAX_STEP:g}]")
    max_torque: tuple[float, float] = _field(
        DEFAULT_MAX_TORQUES, f"torques at action 1 (shoulder, elbow) [N m], each in [{TORQUE_RANGE[0]:g}, "
                             f"{TORQUE_RANGE[1]:g}]")
    integrator: str = _field("hht", '"hht", "newmark" or "generalized-alpha"')
    params: TwoLinkParameters | None = _field(
        None, "TwoLinkParameters of the arm; None: De Luca and Siciliano's with a 1e-2 kg m^2 stator, 2 + 2 modes")
    geometric_stiffening: bool | None = _field(None, "keep the links' foreshortening (None: from params, True)")
    observation: str = _field("state", '"state" (full state) or "sensors" (encoders, strain gauges, accelerometers)')
    observation_noise: float = _field(0.0, f"std of Gaussian noise on the state observation, in observation units "
                                           f"(at most {MAX_NOISE:g})")
    sensor_noise: float = _field(1.0, f"multiplier of the sensor noise standard deviations (at most {MAX_NOISE:g})")
    angle_weight: float = _field(1.0, f"w_angle (each weight in [0, {MAX_WEIGHT:g}])")
    tip_weight: float = _field(0.5, "w_tip")
    rate_weight: float = _field(0.1, "w_rate")
    torque_weight: float = _field(0.01, "w_torque")
    settle_weight: float = _field(10.0, "w_settle")

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        params = DEFAULT_PARAMETERS if self.params is None else self.params
        if not isinstance(params, TwoLinkParameters):
            raise ValueError(f"params must be a TwoLinkParameters, got {params!r}")
        if self.geometric_stiffening is not None:
            if not isinstance(self.geometric_stiffening, (bool, np.bool_)):
                raise ValueError(f"geometric_stiffening must be None, True or False, got {self.geometric_stiffening!r}")
            params = dataclasses.replace(params, geometric_stiffening=bool(self.geometric_stiffening))
        put("params", params)
        put("target", joint_pair("target", self.target))
        put("initial", joint_pair("initial", self.initial))
        put("target_range", joint_ranges("target_range", self.target_range))
        put("initial_range", joint_ranges("initial_range", self.initial_range))
        check_joint_steps(self.target_range or tuple((t, t) for t in self.target),
                          self.initial_range or tuple((a, a) for a in self.initial),
                          "target_range" if self.target_range else "target",
                          "initial_range" if self.initial_range else "initial")
        self._check_timing()
        torques = self.max_torque
        if isinstance(torques, (str, bytes)) or np.ndim(torques) != 1 or len(torques) != 2:
            raise ValueError(f"max_torque must be two torques (shoulder, elbow) [N m], got {torques!r}")
        put("max_torque", tuple(real(f"max_torque[{i}]", v, *TORQUE_RANGE, unit="N m") for i, v in enumerate(torques)))
        if not isinstance(self.integrator, str):
            raise ValueError(f"integrator must be a name, got {self.integrator!r}")
        try:
            make_integrator(self.integrator)
        except ValueError as e:
            raise ValueError(f"integrator: {e}") from None
        check_observation(self)
        for name in WEIGHTS:
            put(name, real(name, getattr(self, name), 0.0, MAX_WEIGHT))

    @property
    def weights(self) -> dict:
        return {name: getattr(self, name) for name in WEIGHTS}
