"""The two-link reach task of FlexArm2-v0: its arm, torque limits and timing, joints, scales and bounds.

Why these defaults is written in :mod:`flexarm_env.envs.two_link_config` (and measured in
docs/two_link_stator.md). The env (:class:`~flexarm_env.envs.two_link_config.FlexArm2Config`,
:mod:`flexarm_env.envs.reach_task`) and the two-link controllers (:mod:`controllers.two_link`)
read them from here. The reach shares the slew's angle and tip scales and its settling bands
(:mod:`.slew`), re-exported here.
"""

from __future__ import annotations

import math

from ..model.two_link import TwoLinkParameters
from .slew import ANGLE_BAND_FRACTION, ANGLE_SCALE, MIN_ANGLE_BAND, TIP_BAND, TIP_SCALE

__all__ = [
    "DEFAULT_PARAMETERS", "DEFAULT_MAX_TORQUES", "DEFAULT_HORIZON", "DEFAULT_CONTROL_DT", "MAX_EPISODE_STEPS",
    "JOINTS", "JOINT_ANGLE_BOUND", "RATE_SCALE", "RATE_BOUND", "TIP_BOUND", "MODAL_RATE_FACTOR", "ANGLE_SCALE",
    "TIP_SCALE", "TIP_BAND", "ANGLE_BAND_FRACTION", "MIN_ANGLE_BAND",
]

#: De Luca and Siciliano's arm with a 1e-2 kg m^2 joint-2 stator and 2 + 2 clamped-mass modes.
DEFAULT_PARAMETERS = TwoLinkParameters(stator_inertia=1e-2, n_modes=(2, 2))
DEFAULT_MAX_TORQUES = (0.3, 0.1)  # [N m] shoulder, elbow
DEFAULT_HORIZON = 8.0  # [s]
DEFAULT_CONTROL_DT = 0.01  # [s]
#: The steps of the default horizon (the registration's max_episode_steps).
MAX_EPISODE_STEPS = round(DEFAULT_HORIZON / DEFAULT_CONTROL_DT)
JOINTS = ("shoulder", "elbow")
#: Joint angles, targets and their errors stay within +-2 pi [rad].
JOINT_ANGLE_BOUND = 2 * math.pi
RATE_SCALE = 1.0  # [rad/s]
RATE_BOUND = 10.0  # [rad/s]
#: Either tip beyond 0.15 m (30 % of a link) ends the episode: far past the deflections where the
#: second-order foreshortening is accurate (test_two_link_geometry: 1e-3 at 5 %).
TIP_BOUND = 0.15  # [m]
#: The bound of a modal rate: this factor times its frequency times its coordinate's bound.
MODAL_RATE_FACTOR = 10.0
