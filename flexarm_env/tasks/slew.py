"""The one-link slew task of FlexArm-v0: its defaults, observation scales, state bounds and settling bands.

What they mean is written once, in :class:`~flexarm_env.envs.flexarm.FlexArmEnv`'s docstring
(sections Observation Space, Rewards, Episode End). The env's configuration
(:class:`~flexarm_env.envs.config.FlexArmConfig`), its compiled step
(:func:`~flexarm_env.envs.task.evaluate_task`) and the controllers and metrics
(:mod:`controllers`) read them from here.
"""

from __future__ import annotations

import math

__all__ = [
    "DEFAULT_HORIZON", "DEFAULT_CONTROL_DT", "MAX_EPISODE_STEPS", "DEFAULT_MAX_TORQUE", "ANGLE_SCALE", "RATE_SCALE",
    "TIP_SCALE", "ANGLE_ERROR_BOUND", "RATE_BOUND", "TIP_BOUND", "TIP_BAND", "ANGLE_BAND_FRACTION", "MIN_ANGLE_BAND",
    "angle_band",
]

#: Episode length [s] and control period [s] of FlexArm-v0, and the steps they make (its registration's
#: max_episode_steps).
DEFAULT_HORIZON = 3.0
DEFAULT_CONTROL_DT = 5e-3
MAX_EPISODE_STEPS = round(DEFAULT_HORIZON / DEFAULT_CONTROL_DT)
#: Torque at action 1 [N m]: the time-optimal 90 degree slew takes 0.49 s, 2.5 periods of mode 1.
DEFAULT_MAX_TORQUE = 20.0
#: Observation scales (an observation entry is the physical value over its scale).
ANGLE_SCALE = math.pi / 2  # [rad]
RATE_SCALE = 10.0  # [rad/s]
TIP_SCALE = 0.01  # [m]
#: State bounds: beyond any of them the episode ends.
ANGLE_ERROR_BOUND = 2 * math.pi  # [rad]
RATE_BOUND = 20.0  # [rad/s]
TIP_BOUND = 0.25  # [m]
#: Settling bands: the tip within TIP_BAND, the angle within ANGLE_BAND_FRACTION of the step (at least MIN_ANGLE_BAND).
TIP_BAND = 1e-3  # [m]
ANGLE_BAND_FRACTION = 0.02
MIN_ANGLE_BAND = 1e-3  # [rad]


def angle_band(target: float, initial_angle: float) -> float:
    """The settling band of the angle: 2 % of the commanded step, at least 1e-3 rad."""
    return max(ANGLE_BAND_FRACTION * abs(target - initial_angle), MIN_ANGLE_BAND)
