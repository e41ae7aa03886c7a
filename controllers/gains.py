"""Joint-loop gains from the smallest natural frequency of the arm (the paper's ref. 12).

Rule: the joint loop is a critically damped second-order system, theta'' = a_q with
a_q = kp (theta_d - theta) + kv (dtheta_d - dtheta), whose natural frequency is a fixed
fraction of the smallest natural frequency of the flexible arm,

    omega_c = omega_1 / separation,   kp = omega_c^2,   kv = 2 zeta omega_c,  zeta = 1,

so that the commanded joint motion stays below the first flexible mode (Meirovitch,
Fundamentals of Vibrations, on exciting a mode below its natural frequency) and the slow
and fast time scales of the singular-perturbation design stay separated. omega_1 is the
lowest clamped-mass frequency (the beam clamped at the hub, 26.43 rad/s = 4.207 Hz for the
paper's arm), the lowest of the arm's candidate "first" frequencies (5.097 Hz with the hub
free). With separation = 5: omega_c = 5.29 rad/s, kp = 27.9 s^-2, kv = 10.6 s^-1.
"""

from __future__ import annotations

import dataclasses

from flexarm_env.model import ArmParameters
from flexarm_env.model.beam import clamped_mass_modes

__all__ = ["JointGains", "gains_from_first_mode"]


@dataclasses.dataclass(frozen=True)
class JointGains:
    kp: float  # [1/s^2]
    kv: float  # [1/s]
    omega_c: float  # [rad/s]
    omega_1: float  # [rad/s]


def gains_from_first_mode(params: ArmParameters = ArmParameters(), separation: float = 5.0,
                          zeta: float = 1.0) -> JointGains:
    if not separation > 0 or not zeta > 0:
        raise ValueError(f"separation and zeta must be positive, got {separation!r}, {zeta!r}")
    modes = clamped_mass_modes(
        params.length, params.linear_density, params.flexural_rigidity, 1, params.payload_mass, params.payload_inertia
    )
    omega_1 = float(modes.natural_frequencies[0])
    omega_c = omega_1 / separation
    return JointGains(kp=omega_c**2, kv=2 * zeta * omega_c, omega_c=omega_c, omega_1=omega_1)

