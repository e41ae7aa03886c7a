"""The laboratory sensors of ``observation="sensors"``: encoder, strain gauge, accelerometer.

==================================================  =======  =====  =============================
channel                                             unit     scale  noise std (x ``sensor_noise``)
==================================================  =======  =====  =============================
0  hub encoder angle minus target                   rad      pi/2   1.5e-3 (about a 12-bit encoder)
1  hub encoder rate                                 rad/s    10     0.02
2  root bending strain (5 mm thick beam)            -        1e-4   1e-6 (1 microstrain)
3  tip acceleration along the beam (hub frame)      m/s^2    10     0.05
4  tip acceleration across the beam (hub frame)     m/s^2    10     0.05
5  target angle                                     rad      pi/2   0
==================================================  =======  =====  =============================

Values beyond the bounds are clipped to them. :func:`sensor_model` builds the constants of
an arm, :func:`sensor_readings` (compiled) reads them, for the single and the batched env.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import cached_njit
from ..simulation.arm import ArmCoordinates
from .task import ANGLE_ERROR_BOUND, ANGLE_SCALE, RATE_SCALE, ObservationSpec, check_bounds, scale_and_clip

__all__ = ["SensorModel", "sensor_model", "sensor_readings", "SENSOR_NAMES"]

ENCODER_ANGLE_NOISE = 1.5e-3  # [rad], about a 12-bit encoder
ENCODER_RATE_NOISE = 0.02  # [rad/s]
STRAIN_NOISE = 1e-6  # [-], 1 microstrain
ACCEL_NOISE = 0.05  # [m/s^2]
GAUGE_HALF_THICKNESS = 2.5e-3  # [m], strain = half thickness x root curvature (a 5 mm beam)
STRAIN_SCALE = 1e-4
ACCEL_SCALE = 10.0  # [m/s^2]
ACCEL_BOUND = 1000.0  # [m/s^2]
SENSOR_NAMES = ("angle_error", "joint_rate", "root_strain", "tip_accel_along", "tip_accel_across", "target")


class SensorModel(NamedTuple):
    """Constants of the sensor channels of one arm."""

    strain_shape: np.ndarray  # (n_modes,) root strain per modal coordinate [1/m]
    length: float  # beam length [m]
    noise_std: np.ndarray  # (5,) noise standard deviations of channels 0-4 [channel units]
    scales: np.ndarray  # (6,) observation = value / scale
    bounds: np.ndarray  # (6,) observation bounds [observation units]


def sensor_model(modes, length: float, spec: ObservationSpec, sensor_noise: float, inputs: str) -> SensorModel:
    """The sensors of an arm with clamped-mass ``modes`` and beam ``length`` [m].

    The strain bound is that of the modal coordinates at their bounds (``spec.q_bound``);
    ``sensor_noise`` multiplies every standard deviation; ``inputs`` names the arguments
    for the error if a bound is not a finite float32 number.
    """
    root_curvature = modes.shape(0.0, 2)[:, 0]
    strain_shape = GAUGE_HALF_THICKNESS * root_curvature
    strain_bound = GAUGE_HALF_THICKNESS * float(np.abs(root_curvature) @ spec.q_bound)
    bounds = np.array([ANGLE_ERROR_BOUND / ANGLE_SCALE, 2.0, strain_bound / STRAIN_SCALE,
                       ACCEL_BOUND / ACCEL_SCALE, ACCEL_BOUND / ACCEL_SCALE, ANGLE_ERROR_BOUND / ANGLE_SCALE])
    check_bounds(bounds, SENSOR_NAMES, inputs)
    noise_std = float(sensor_noise) * np.array(
        [ENCODER_ANGLE_NOISE, ENCODER_RATE_NOISE, STRAIN_NOISE, ACCEL_NOISE, ACCEL_NOISE]
    )
    scales = np.array([ANGLE_SCALE, RATE_SCALE, STRAIN_SCALE, ACCEL_SCALE, ACCEL_SCALE, ANGLE_SCALE])
    return SensorModel(strain_shape, float(length), noise_std, scales, bounds)


@cached_njit
def sensor_readings(q, qd, qdd, arm, sensors, target, noise, out):
    """The six channels (table above) at (q, qd, qdd), with ``noise`` (5 standard normal
    draws, or zeros), scaled and clipped to the bounds, into ``out``.

    ``arm`` is an :class:`~flexarm_env.simulation.ArmCoordinates`, ``sensors`` a
    :class:`SensorModel`. Tip acceleration in the hub frame, from r = R + A(theta) u(q_f),
    u = [L - q^T H q / 2, phi(L)^T q]: A^T r'' = J u theta'' - u theta'^2 + 2 theta' J u' + u''.
    """
    arm = ArmCoordinates(*arm)  # plain tuples from Python (dispatched faster) or the bundles
    sensors = SensorModel(*sensors)
    i_theta = arm.theta
    i_mode = arm.modes
    n = arm.n_modes
    tip_shape = arm.tip_shape
    tip_H = arm.tip_H
    strain_shape = sensors.strain_shape
    length = sensors.length
    noise_std = sensors.noise_std
    th = q[i_theta]
    w = qd[i_theta]
    al = qdd[i_theta]
    uy = 0.0
    vy = 0.0
    ay_f = 0.0
    qHq = 0.0
    qHv = 0.0
    vHv = 0.0
    qHa = 0.0
    strain = 0.0
    for i in range(n):
        qi = q[i_mode + i]
        uy += tip_shape[i] * qi
        vy += tip_shape[i] * qd[i_mode + i]
        ay_f += tip_shape[i] * qdd[i_mode + i]
        strain += strain_shape[i] * qi
        for j in range(n):
            h = tip_H[i, j]
            qHq += qi * h * q[i_mode + j]
            qHv += qi * h * qd[i_mode + j]
            vHv += qd[i_mode + i] * h * qd[i_mode + j]
            qHa += qi * h * qdd[i_mode + j]
    ux = length - 0.5 * qHq
    ax = -uy * al - ux * w * w - 2.0 * w * vy - vHv - qHa
    ay = ux * al - uy * w * w - 2.0 * w * qHv + ay_f
    raw0 = th + noise_std[0] * noise[0] - target
    raw1 = w + noise_std[1] * noise[1]
    raw2 = strain + noise_std[2] * noise[2]
    raw3 = ax + noise_std[3] * noise[3]
    raw4 = ay + noise_std[4] * noise[4]
    out[0] = raw0
    out[1] = raw1
    out[2] = raw2
    out[3] = raw3
    out[4] = raw4
    out[5] = target
    scale_and_clip(out, sensors.scales, sensors.bounds)
