"""The layouts of the tasks' observations: names, scales and bounds, and how an observation decodes.

:class:`ObservationSpec` is FlexArm-v0's full-state observation (built from the arm and the
torque limit, :meth:`ObservationSpec.for_arm`); :class:`ObservationSpec2` is FlexArm2-v0's
(state or sensors; built by :class:`~flexarm_env.envs.reach_task.ReachTask`). The envs
observe through them and the controllers decode with them (:meth:`ObservationSpec.decode`),
so both read one layout. :func:`check_bounds` is the check every spec's bounds pass.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model.arms import ArmParameters
from ..model.lagrange import LagrangeModel
from .slew import ANGLE_ERROR_BOUND, ANGLE_SCALE, RATE_BOUND, RATE_SCALE, TIP_BOUND, TIP_SCALE

__all__ = ["ObservationSpec", "ObservationSpec2", "check_bounds"]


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
class ObservationSpec2:
    """Scales and bounds of FlexArm2-v0's observation (state or sensors); :meth:`decode` inverts it."""

    names: tuple
    scales: np.ndarray
    bounds: np.ndarray  # [observation units]: the space is [-bounds, bounds]

    @property
    def dim(self) -> int:
        return len(self.scales)

    def decode(self, obs) -> dict:
        """Physical values (SI) by name from an observation (or a batch of them, last axis)."""
        v = np.asarray(obs, dtype=float) * self.scales
        return {name: v[..., i] for i, name in enumerate(self.names)}
