"""The configuration of the reach on a flexible chain (FlexArm2-v0, FlexArm3-v0): one frozen, validated dataclass.

Each field is an argument of ``gym.make("FlexArm2-v0", ...)`` (or FlexArm3-v0) with its default
and meaning (the ``doc`` of the field); ``__post_init__`` checks every one (``ValueError``
naming it and its value). ``arm`` names the arm (a key of
:data:`~flexarm_env.tasks.reach.REACH_ARMS`); the fields left ``None`` take that arm's
defaults. The two-link arm's defaults, and why (measured in docs/two_link_stator.md and the tests):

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

The three-link arm's (:data:`~flexarm_env.model.arms.THREE_LINK`) are chosen the same way:
torque steps at the shoulder and elbow limits (0.3 and 0.15 N m) bend link 1 by 39 and 22 mm
(8 and 4 % of its length); the wrist's 0.05 N m is what joint PD at 1 rad/s asks of it on the
(45, 30, 30) degree move when unbounded (0.044 N m: the coupling torques a smaller limit
cannot hold, under which feedback linearization loses the arm). Its free arm's frequencies at
rest, straight, are 1.31, 1.68, 3.00, 4.67, 6.64 and 16.30 Hz, so the 2 ms step resolves the
fastest kept mode as on two links (omega dt = 0.2); the horizon is 10 s (1000 steps).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..model.chain import ChainParameters, as_chain
from ..simulation import make_integrator
from ..tasks.limits import TORQUE_RANGE
from ..tasks.reach import DEFAULT_ARM, JOINT_ANGLE_BOUND, REACH_ARMS
from ..validation import MAX_DURATION, MAX_STEP, MAX_SUBSTEPS, MIN_STEP, duration, real, time_step
from .config import MAX_WEIGHT
from .env_arguments import GroupedConfig, ObservationConfig, RenderingConfig, field, put

__all__ = ["ChainConfig", "ChainPhysicsConfig", "ReachTaskConfig", "RESET_OPTIONS", "WEIGHTS", "check_joint_steps",
           "joint_angles", "joint_ranges"]

RESET_OPTIONS = ("target", "initial")
WEIGHTS = ("angle_weight", "tip_weight", "rate_weight", "torque_weight", "settle_weight")


def joint_angles(name, value, joints, bound=JOINT_ANGLE_BOUND) -> tuple[float, ...]:
    """One angle [rad] per joint of ``joints`` (their names), each within +-bound."""
    if isinstance(value, (str, bytes)) or np.ndim(value) != 1 or len(value) != len(joints):
        raise ValueError(f"{name} must be {len(joints)} joint angles ({', '.join(joints)}) [rad], got {value!r}")
    return tuple(real(f"{name}[{i}]", v, -bound, bound, unit="rad") for i, v in enumerate(value))


def _angles(lo: float, hi: float) -> str:
    return f"= {lo:g}" if lo == hi else f"in [{lo:g}, {hi:g}]"


def check_joint_steps(target, initial, joints, target_name: str = "target", initial_name: str = "initial") -> None:
    """ValueError if a joint's step from an initial angle to a target can exceed 2 pi (its
    angle error would start beyond the state bounds), as FlexArm-v0 refuses a slew over 2 pi.

    ``target`` and ``initial`` hold per joint (names ``joints``) the (low, high) interval the
    angle lies in [rad] (low = high: a fixed angle); ``*_name`` name them for the message.
    """
    for j, joint in enumerate(joints):
        (t_lo, t_hi), (s_lo, s_hi) = target[j], initial[j]
        step = max(t_hi - s_lo, s_hi - t_lo)
        if step > JOINT_ANGLE_BOUND:
            raise ValueError(f"the {joint} step from {initial_name}[{j}] {_angles(s_lo, s_hi)} to {target_name}[{j}] "
                             f"{_angles(t_lo, t_hi)} exceeds 2 pi ({'up to ' if t_lo < t_hi or s_lo < s_hi else ''}"
                             f"{step:g} rad)")


def joint_ranges(name, value, joints):
    """None or one (low, high) [rad] within +-pi per joint of ``joints``."""
    if value is None:
        return None
    n = len(joints)
    if isinstance(value, (str, bytes)) or np.ndim(value) != 2 or np.shape(value) != (n, 2):
        raise ValueError(f"{name} must be None or {n} (low, high) pairs [rad] ({', '.join(joints)}), got {value!r}")
    out = []
    for j, (lo, hi) in enumerate(value):
        lo, hi = (real(f"{name}[{j}][{i}]", v, -math.pi, math.pi, unit="rad") for i, v in enumerate((lo, hi)))
        if hi < lo:
            raise ValueError(f"{name}[{j}] must be a (low, high) pair with low <= high, got {(lo, hi)!r}")
        out.append((lo, hi))
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class ChainPhysicsConfig:
    """The simulated chain: which arm, its parameters, the integrator and the simulator step."""

    arm: str = field(DEFAULT_ARM, f"the arm: one of {tuple(REACH_ARMS)} (the arguments left None take its defaults)")
    params: ChainParameters | None = field(
        None, "ChainParameters (or TwoLinkParameters) of the arm, as many links as the arm's; None: the arm's")
    integrator: str = field("hht", '"hht", "newmark" or "generalized-alpha"')
    dt: float | None = field(None, f"simulator step [s], in [{MIN_STEP:g}, {MAX_STEP:g}]; None: the arm's (2e-3 s)")

    def __post_init__(self):
        if not isinstance(self.arm, str) or self.arm not in REACH_ARMS:
            raise ValueError(f"arm must be one of {tuple(REACH_ARMS)}, got {self.arm!r}")
        defaults = REACH_ARMS[self.arm]
        try:
            params = as_chain(defaults.params if self.params is None else self.params)
        except ValueError:
            raise ValueError(f"params must be a ChainParameters or an arm description with a chain(), "
                             f"got {self.params!r}") from None
        if params.n_links != defaults.n_joints:
            raise ValueError(f"params has {params.n_links} links; the {self.arm} arm has {defaults.n_joints}")
        put(self, "params", params)
        put(self, "dt", time_step(defaults.dt if self.dt is None else self.dt, "dt"))
        if not isinstance(self.integrator, str):
            raise ValueError(f"integrator must be a name, got {self.integrator!r}")
        try:
            make_integrator(self.integrator)
        except ValueError as e:
            raise ValueError(f"integrator: {e}") from None


@dataclasses.dataclass(frozen=True)
class ReachTaskConfig:
    """The reach: target and start joint angles (fixed or drawn), timing, torque limits, reward weights.

    The fields left None take the arm's defaults (:data:`~flexarm_env.tasks.reach.REACH_ARMS`), and
    the joint angles and torques are checked against the arm's joints, when the
    :class:`ChainConfig` is built.
    """

    target: tuple | None = field(None, "target joint angles (shoulder first) [rad]; None: the arm's (90, 45 "
                                       "degrees on two links)")
    initial: tuple | None = field(None, "joint angles at reset (shoulder first) [rad], at rest; None: all zero")
    target_range: tuple | None = field(
        None, "None or one (low, high) [rad] within +-pi per joint: the target joint angles drawn at every reset "
              "(goal-conditioned)")
    initial_range: tuple | None = field(
        None, "None or one (low, high) [rad] within +-pi per joint: the joint angles at reset drawn at every reset")
    horizon: float | None = field(None, f"episode length [s], at most {MAX_DURATION:g}; None: the arm's (8 s on two "
                                        f"links)")
    control_dt: float | None = field(None, f"control period [s], a whole multiple of dt (at most {MAX_SUBSTEPS} of "
                                           f"them); None: the arm's (0.01 s)")
    max_torque: tuple | None = field(
        None, f"torques at action 1 (shoulder first) [N m], each in [{TORQUE_RANGE[0]:g}, {TORQUE_RANGE[1]:g}]; "
              f"None: the arm's ((0.3, 0.1) on two links)")
    angle_weight: float = field(1.0, f"w_angle (each weight in [0, {MAX_WEIGHT:g}])")
    tip_weight: float = field(0.5, "w_tip")
    rate_weight: float = field(0.1, "w_rate")
    torque_weight: float = field(0.01, "w_torque")
    settle_weight: float = field(10.0, "w_settle")

    def __post_init__(self):
        if self.horizon is not None:
            put(self, "horizon", duration(self.horizon, "horizon"))
        if self.control_dt is not None:
            put(self, "control_dt", time_step(self.control_dt, "control_dt"))
        for name in WEIGHTS:
            put(self, name, real(name, getattr(self, name), 0.0, MAX_WEIGHT))

    def for_arm(self, arm: str, joints: tuple[str, ...]) -> ReachTaskConfig:
        """This task with the arm's defaults in the fields left None, every joint angle and torque checked."""
        defaults = REACH_ARMS[arm]
        pick = {name: getattr(defaults, name) if getattr(self, name) is None else getattr(self, name)
                for name in ("target", "horizon", "control_dt", "max_torque")}
        initial = (0.0,) * len(joints) if self.initial is None else self.initial
        target = joint_angles("target", pick["target"], joints)
        initial = joint_angles("initial", initial, joints)
        target_range = joint_ranges("target_range", self.target_range, joints)
        initial_range = joint_ranges("initial_range", self.initial_range, joints)
        check_joint_steps(target_range or tuple((t, t) for t in target),
                          initial_range or tuple((a, a) for a in initial), joints,
                          "target_range" if target_range else "target", "initial_range" if initial_range else "initial")
        torques = pick["max_torque"]
        if isinstance(torques, (str, bytes)) or np.ndim(torques) != 1 or len(torques) != len(joints):
            raise ValueError(f"max_torque must be {len(joints)} torques ({', '.join(joints)}) [N m], got {torques!r}")
        torques = tuple(real(f"max_torque[{i}]", v, *TORQUE_RANGE, unit="N m") for i, v in enumerate(torques))
        return dataclasses.replace(self, target=target, initial=initial, target_range=target_range,
                                   initial_range=initial_range, horizon=pick["horizon"],
                                   control_dt=pick["control_dt"], max_torque=torques)

    @property
    def weights(self) -> dict:
        return {name: getattr(self, name) for name in WEIGHTS}


@dataclasses.dataclass(frozen=True)
class ChainConfig(GroupedConfig):
    """Every argument of FlexArm2-v0 and FlexArm3-v0 (but ``render_mode``), in groups, checked.

    ``ChainConfig.from_arguments(arm="three-link", max_torque=(0.3, 0.2, 0.1))`` builds it from
    ``gym.make``'s flat keyword arguments; the task's fields left None take the arm's defaults.
    """

    physics: ChainPhysicsConfig = dataclasses.field(default_factory=ChainPhysicsConfig)
    task: ReachTaskConfig = dataclasses.field(default_factory=ReachTaskConfig)
    observation: ObservationConfig = dataclasses.field(default_factory=ObservationConfig)
    rendering: RenderingConfig = dataclasses.field(default_factory=RenderingConfig)

    #: Arguments that change ``params`` (applied to it before the groups are built).
    EXTRA_ARGUMENTS = {"geometric_stiffening": (None, "keep the links' foreshortening (None: from params, True)")}

    def __post_init__(self):
        self._check_groups()
        if self.observation.observed_modes is not None:
            raise ValueError("observed_modes applies to FlexArm-v0's slew; a chain env observes every mode")
        put(self, "task", self.task.for_arm(self.physics.arm, self.physics.params.joints))
        self._check_timing(self.physics.dt, self.task.control_dt, self.task.horizon)

    @classmethod
    def _resolve(cls, arguments: dict) -> dict:
        """``geometric_stiffening`` applied to ``params`` (the arm's when not given)."""
        stiffening = arguments.pop("geometric_stiffening", None)
        if stiffening is None:
            return arguments
        if not isinstance(stiffening, (bool, np.bool_)):
            raise ValueError(f"geometric_stiffening must be None, True or False, got {stiffening!r}")
        physics = ChainPhysicsConfig(**{k: arguments[k] for k in ("arm", "params") if k in arguments})
        arguments["params"] = dataclasses.replace(physics.params, geometric_stiffening=bool(stiffening))
        return arguments

    @property
    def arm(self) -> str:
        """The arm's name (``physics.arm``)."""
        return self.physics.arm

    @property
    def joints(self) -> tuple[str, ...]:
        """The arm's joint names, shoulder first."""
        return self.physics.params.joints
