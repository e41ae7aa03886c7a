"""The reach task on a flexible chain (FlexArm2-v0, FlexArm3-v0): its arms, torque limits and timing, scales and bounds.

A reach brings every joint of a chain (:class:`~flexarm_env.model.chain.ChainParameters`) from
rest at its initial angles to its target angles and holds it there. :data:`REACH_ARMS` holds,
per arm, what the task defaults to (:class:`ReachArm`): the arm itself, the torque limits, the
target, the simulator and control steps and the horizon; everything else (scales, bounds,
bands) is the same for every arm. Why the two-link arm's defaults are what they are is
written in :mod:`flexarm_env.envs.chain_config` (and measured in docs/two_link_stator.md).
The env (:mod:`flexarm_env.envs.chain`, :mod:`flexarm_env.envs.reach_task`) and the chain
controllers (:mod:`controllers.chain`) read them from here. The reach shares the slew's angle
and tip scales and its settling bands (:mod:`.slew`), re-exported here.
"""

from __future__ import annotations

import dataclasses
import math

from ..model.arms import THREE_LINK, TwoLinkParameters
from ..model.chain import ChainParameters
from .slew import ANGLE_BAND_FRACTION, ANGLE_SCALE, MIN_ANGLE_BAND, TIP_BAND, TIP_SCALE

__all__ = [
    "ReachArm", "REACH_ARMS", "DEFAULT_ARM", "DEFAULT_PARAMETERS", "DEFAULT_MAX_TORQUES", "DEFAULT_HORIZON",
    "DEFAULT_CONTROL_DT", "MAX_EPISODE_STEPS", "JOINT_ANGLE_BOUND", "RATE_SCALE", "RATE_BOUND", "TIP_BOUND",
    "MODAL_RATE_FACTOR", "ANGLE_SCALE", "TIP_SCALE", "TIP_BAND", "ANGLE_BAND_FRACTION", "MIN_ANGLE_BAND",
]


@dataclasses.dataclass(frozen=True)
class ReachArm:
    """What a reach on one arm defaults to (every field but the two ``composite_`` ones, which composite control
    reads, is an env argument of the same name)."""

    params: ChainParameters
    max_torque: tuple[float, ...]  # [N m] per joint, shoulder first
    target: tuple[float, ...]  # [rad] per joint
    dt: float  # [s] simulator step
    control_dt: float  # [s]
    horizon: float  # [s]
    #: the joint angles composite control's slow (rigid-arm) law acts on: "joint" (each measured
    #: against the previous link's tip cross-section, Siciliano and Book's) or "root" (between the
    #: links' root frames: the measured angle plus the previous link's tip slope); see controllers.chain
    composite_slow_frame: str = "joint"
    #: composite control's torque margin: None (the slow law as Siciliano and Book write it), or m in (0, 1]:
    #: its commanded joint accelerations are scaled down together until its torque is within m times the
    #: torque limits (controllers.chain.ChainComposite's torque_margin)
    composite_torque_margin: float | None = None

    @property
    def n_joints(self) -> int:
        return self.params.n_links

    @property
    def max_episode_steps(self) -> int:
        """The steps of the default horizon (the registration's max_episode_steps)."""
        return round(self.horizon / self.control_dt)


#: The reach's arms by name: De Luca and Siciliano's two-link arm with a 1e-2 kg m^2 joint-2 stator
#: and 2 + 2 clamped-mass modes (FlexArm2-v0), and the three-link arm derived from it (FlexArm3-v0).
REACH_ARMS = {
    "two-link": ReachArm(TwoLinkParameters(stator_inertia=1e-2, n_modes=(2, 2)).chain(), (0.3, 0.1),
                         (math.pi / 2, math.pi / 4), 2e-3, 0.01, 8.0),
    "three-link": ReachArm(THREE_LINK, (0.3, 0.15, 0.05), (math.pi / 4, math.pi / 6, math.pi / 6), 2e-3, 0.01, 10.0,
                           composite_slow_frame="root", composite_torque_margin=0.9),
}
DEFAULT_ARM = "two-link"
_TWO = REACH_ARMS[DEFAULT_ARM]
#: FlexArm2-v0's arm, torque limits [N m], horizon and control period [s] and episode steps.
DEFAULT_PARAMETERS = _TWO.params
DEFAULT_MAX_TORQUES = _TWO.max_torque
DEFAULT_HORIZON = _TWO.horizon
DEFAULT_CONTROL_DT = _TWO.control_dt
MAX_EPISODE_STEPS = _TWO.max_episode_steps
#: Joint angles, targets and their errors stay within +-2 pi [rad].
JOINT_ANGLE_BOUND = 2 * math.pi
RATE_SCALE = 1.0  # [rad/s]
RATE_BOUND = 10.0  # [rad/s]
#: Any tip beyond 0.15 m (30 % of a 0.5 m link) ends the episode: far past the deflections where the
#: second-order foreshortening is accurate (test_two_link_geometry: 1e-3 at 5 %).
TIP_BOUND = 0.15  # [m]
#: The bound of a modal rate: this factor times its frequency times its coordinate's bound.
MODAL_RATE_FACTOR = 10.0
