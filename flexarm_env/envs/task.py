"""The slew task's per-step numbers: observation, reward terms, state bounds, compiled.

What they are is written once, in :class:`~flexarm_env.envs.flexarm.FlexArmEnv`'s docstring
(sections Observation Space, Rewards, Episode End); their constants (scales, bounds, bands,
defaults) and the observation's layout (:class:`~flexarm_env.tasks.observation.ObservationSpec`)
are defined in the tasks layer (:mod:`flexarm_env.tasks.slew`, :mod:`flexarm_env.tasks.observation`)
and re-exported here. Here are the reward weights and the compiled functions that compute
the per-step values from the physical state, on arrays, so that the single environment and
the batched one share the same numbers. The task object that uses them is
:class:`~flexarm_env.envs.slew_task.SlewTask`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._jit import cached_njit
from ..simulation.arm import ArmCoordinates
from ..tasks.observation import ObservationSpec, check_bounds
from ..tasks.slew import (
    ANGLE_BAND_FRACTION,
    ANGLE_ERROR_BOUND,
    ANGLE_SCALE,
    DEFAULT_CONTROL_DT,
    DEFAULT_HORIZON,
    DEFAULT_MAX_TORQUE,
    MAX_EPISODE_STEPS,
    MIN_ANGLE_BAND,
    RATE_BOUND,
    RATE_SCALE,
    TIP_BAND,
    TIP_BOUND,
    TIP_SCALE,
    angle_band,
)

__all__ = [
    "ObservationSpec", "RewardWeights", "evaluate_task", "scale_and_clip", "check_bounds", "DEFAULT_MAX_TORQUE",
    "DEFAULT_HORIZON", "DEFAULT_CONTROL_DT", "MAX_EPISODE_STEPS", "REWARD_TERMS", "BOUND_NAMES", "ANGLE_SCALE",
    "RATE_SCALE", "TIP_SCALE", "ANGLE_ERROR_BOUND", "RATE_BOUND", "TIP_BOUND", "TIP_BAND", "ANGLE_BAND_FRACTION",
    "MIN_ANGLE_BAND", "angle_band",
]

REWARD_TERMS = ("angle", "tip", "rate", "torque", "settle")
#: Reason codes returned by :func:`evaluate_task` (0: inside all bounds).
BOUND_NAMES = ("", "angle error", "joint rate", "modal coordinate", "modal rate", "tip deflection")


@dataclasses.dataclass(frozen=True)
class RewardWeights:
    """Reward weights and the constants of :func:`evaluate_task`."""

    angle_weight: float = 1.0
    tip_weight: float = 0.5
    rate_weight: float = 0.1
    torque_weight: float = 0.01
    settle_weight: float = 10.0

    def max_cost_rate(self, angle_band: float) -> float:
        """Cost per second at the state bounds (used for the termination penalty)."""
        return (
            self.angle_weight * ANGLE_ERROR_BOUND / angle_band
            + self.tip_weight * TIP_BOUND / TIP_BAND
            + self.rate_weight * (RATE_BOUND / RATE_SCALE) ** 2
            + self.torque_weight
            + self.settle_weight
        )

    def vector(self, spec: ObservationSpec, max_torque: float, control_dt: float) -> np.ndarray:
        """Packed constants: weights, torque scale, dt, then scales, bounds, q/qd bounds."""
        head = [self.angle_weight, self.tip_weight, self.rate_weight, self.torque_weight, self.settle_weight,
                max_torque, control_dt]
        return np.concatenate([head, spec.scales, spec.bounds, spec.q_bound, spec.qd_bound])


@cached_njit
def scale_and_clip(values, scales, bounds):
    """values / scales, clipped to [-bounds, bounds], in place."""
    for k in range(values.shape[0]):
        v = values[k] / scales[k]
        if v > bounds[k]:
            v = bounds[k]
        elif v < -bounds[k]:
            v = -bounds[k]
        values[k] = v


@cached_njit
def evaluate_task(q, qd, arm, torque, target, band, task, obs, terms, readout):
    """Observation (clipped to the bounds), reward terms, read-outs and bound check.

    ``q``, ``qd`` hold the joint angle and the modal coordinates where ``arm`` (an
    :class:`~flexarm_env.simulation.ArmCoordinates`) says; ``task`` is
    :meth:`RewardWeights.vector`. ``readout`` receives (theta, dtheta/dt, tip deflection).
    Returns 0 if the state is inside its bounds, else the code of the first bound left
    (see BOUND_NAMES).
    """
    arm = ArmCoordinates(*arm)  # a plain tuple from Python (dispatched faster) or the bundle itself
    i_theta = arm.theta
    i_mode = arm.modes
    n = arm.n_modes
    tip_shape = arm.tip_shape
    dim = 4 + 2 * n
    scales = task[7:7 + dim]
    bounds = task[7 + dim:7 + 2 * dim]
    q_bound = task[7 + 2 * dim:7 + 2 * dim + n]
    qd_bound = task[7 + 2 * dim + n:7 + 2 * dim + 2 * n]
    err = q[i_theta] - target
    rate = qd[i_theta]
    tip = 0.0
    for i in range(n):
        tip += tip_shape[i] * q[i_mode + i]
    readout[0] = q[i_theta]
    readout[1] = rate
    readout[2] = tip
    code = 0
    if abs(tip) > TIP_BOUND:
        code = 5
    for i in range(n):
        if abs(qd[i_mode + i]) > qd_bound[i]:
            code = 4
    for i in range(n):
        if abs(q[i_mode + i]) > q_bound[i]:
            code = 3
    if abs(rate) > RATE_BOUND:
        code = 2
    if abs(err) > ANGLE_ERROR_BOUND:
        code = 1
    obs[0] = err
    obs[1] = rate
    for i in range(n):
        obs[2 + i] = q[i_mode + i]
        obs[2 + n + i] = qd[i_mode + i]
    obs[2 + 2 * n] = tip
    obs[3 + 2 * n] = target
    scale_and_clip(obs, scales, bounds)
    dt = task[6]
    outside = 1.0 if (abs(err) > band or abs(tip) > TIP_BAND) else 0.0
    terms[0] = -dt * task[0] * abs(err) / band
    terms[1] = -dt * task[1] * abs(tip) / TIP_BAND
    terms[2] = -dt * task[2] * (rate / RATE_SCALE) ** 2
    terms[3] = -dt * task[3] * (torque / task[5]) ** 2
    terms[4] = -dt * task[4] * outside
    return code
