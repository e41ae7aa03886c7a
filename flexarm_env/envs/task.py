"""The slew task's numbers: observation scales and bounds, reward terms, state bounds.

What they are is written once, in :class:`~flexarm_env.envs.flexarm.FlexArmEnv`'s docstring
(sections Observation Space, Rewards, Episode End); here are their constants and the
compiled functions that compute them per step from the physical state, on arrays, so that
the single environment and the batched one share the same numbers. The task object that
uses them is :class:`~flexarm_env.envs.slew_task.SlewTask`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._jit import cached_njit
from ..model.lagrange import LagrangeModel
from ..model.parameters import ArmParameters
from ..simulation.arm import ArmCoordinates

__all__ = [
    "ObservationSpec", "RewardWeights", "evaluate_task", "scale_and_clip", "check_bounds", "DEFAULT_MAX_TORQUE",
    "DEFAULT_HORIZON", "DEFAULT_CONTROL_DT", "MAX_EPISODE_STEPS", "REWARD_TERMS", "BOUND_NAMES",
]

REWARD_TERMS = ("angle", "tip", "rate", "torque", "settle")
#: Reason codes returned by :func:`evaluate_task` (0: inside all bounds).
BOUND_NAMES = ("", "angle error", "joint rate", "modal coordinate", "modal rate", "tip deflection")

#: Episode length [s] and control period [s] of FlexArm-v0, and the steps they make (its registration's
#: max_episode_steps).
DEFAULT_HORIZON = 3.0
DEFAULT_CONTROL_DT = 5e-3
MAX_EPISODE_STEPS = round(DEFAULT_HORIZON / DEFAULT_CONTROL_DT)
#: Torque at action 1 [N m]: the time-optimal 90 degree slew takes 0.49 s, 2.5 periods of mode 1.
DEFAULT_MAX_TORQUE = 20.0
ANGLE_SCALE = math.pi / 2  # [rad]
RATE_SCALE = 10.0  # [rad/s]
TIP_SCALE = 0.01  # [m]
ANGLE_ERROR_BOUND = 2 * math.pi  # [rad]
RATE_BOUND = 20.0  # [rad/s]
TIP_BOUND = 0.25  # [m]
TIP_BAND = 1e-3  # [m]
ANGLE_BAND_FRACTION = 0.02
MIN_ANGLE_BAND = 1e-3  # [rad]


def check_bounds(bounds: np.ndarray, names, inputs: str) -> None:
    """ValueError unless every observation bound is a positive, finite float32 number.

    ``inputs`` names the arguments the bounds came from, for the message.
    """
    f32 = np.finfo(np.float32)
    bad = ~((bounds >= f32.tiny) & (bounds <= f32.max))  # NaN fails both
    if bad.any():
        which = {names[i]: float(bounds[i]) for i in np.flatnonzero(bad)}
        raise ValueError(
            f"the observation bounds {which} (in observation units) are not positive finite float32 numbers "
            f"for {inputs}: the observation scales of this arm are out of range"
        )


@dataclasses.dataclass(frozen=True)
class ObservationSpec:
    """Scales and bounds of the full-state observation; :meth:`decode` inverts it."""

    n_modes: int
    scales: np.ndarray  # (dim,)
    bounds: np.ndarray  # (dim,) symmetric: the space is [-bounds, bounds]
    q_bound: np.ndarray  # (n,) [m]
    qd_bound: np.ndarray  # (n,) [m/s]
    names: tuple

    @staticmethod
    def for_arm(params: ArmParameters, max_torque: float) -> ObservationSpec:
        lag = LagrangeModel(params)
        n = params.n_modes
        omega = np.sqrt(np.diag(lag.K) / np.diag(lag.M_ff))
        q_s = np.abs(np.linalg.solve(lag.K, lag.s)) * max_torque / params.rigid_inertia
        q_bound = TIP_BOUND * np.sqrt(lag.K[0, 0] / np.diag(lag.K))
        qd_bound = omega * q_bound
        scales = np.concatenate([[ANGLE_SCALE, RATE_SCALE], q_s, omega * q_s, [TIP_SCALE, ANGLE_SCALE]])
        with np.errstate(all="ignore"):  # a zero or infinite scale is reported below
            bounds = np.concatenate(
                [[ANGLE_ERROR_BOUND, RATE_BOUND], q_bound, qd_bound, [TIP_BOUND, ANGLE_ERROR_BOUND]]
            ) / scales
        names = (
            ("angle_error", "joint_rate")
            + tuple(f"q{i + 1}" for i in range(n))
            + tuple(f"q{i + 1}_rate" for i in range(n))
            + ("tip_deflection", "target")
        )
        check_bounds(bounds, names, f"max_torque = {max_torque!r} and {params!r}")
        return ObservationSpec(n, scales, bounds, q_bound, qd_bound, names)

    @property
    def dim(self) -> int:
        return len(self.scales)

    def observed(self, n_observed: int) -> tuple[ObservationSpec, np.ndarray | None]:
        """The spec of the observation that keeps the first ``n_observed`` modes, and the
        indices of its entries in this one's (None: all kept).

        Clamped-mass modes do not depend on how many are kept, so the kept entries mean
        and scale exactly what they do in an arm simulated with ``n_observed`` modes.
        """
        n, m = self.n_modes, int(n_observed)
        if not 1 <= m <= n:
            raise ValueError(f"n_observed must be in [1, {n}], got {n_observed!r}")
        if m == n:
            return self, None
        index = np.r_[0, 1, 2 : 2 + m, 2 + n : 2 + n + m, 2 + 2 * n, 3 + 2 * n]
        spec = ObservationSpec(m, self.scales[index].copy(), self.bounds[index].copy(), self.q_bound[:m].copy(),
                               self.qd_bound[:m].copy(), tuple(self.names[i] for i in index))
        return spec, index

    def decode(self, obs) -> dict:
        """Physical values (SI) from an observation (or a batch of them, last axis)."""
        v = np.asarray(obs, dtype=float) * self.scales
        n = self.n_modes
        target = v[..., 3 + 2 * n]
        return {
            "theta": v[..., 0] + target,
            "theta_dot": v[..., 1],
            "q": v[..., 2 : 2 + n],
            "q_dot": v[..., 2 + n : 2 + 2 * n],
            "tip_deflection": v[..., 2 + 2 * n],
            "target": target,
        }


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


def angle_band(target: float, initial_angle: float) -> float:
    """The settling band of the angle: 2 % of the commanded step, at least 1e-3 rad."""
    return max(ANGLE_BAND_FRACTION * abs(target - initial_angle), MIN_ANGLE_BAND)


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
