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
    r"""Gains of the joint loop and the frequencies they come from.

    Attributes
    ----------
    kp : float
        Proportional gain [1/s^2], :math:`\omega_c^2`.
    kv : float
        Rate gain [1/s], :math:`2 \zeta \omega_c`.
    omega_c : float
        Natural frequency of the closed joint loop [rad/s].
    omega_1 : float
        Lowest clamped-mass natural frequency of the arm [rad/s].
    """

    kp: float  # [1/s^2]
    kv: float  # [1/s]
    omega_c: float  # [rad/s]
    omega_1: float  # [rad/s]


def gains_from_first_mode(params: ArmParameters = ArmParameters(), separation: float = 5.0,
                          zeta: float = 1.0) -> JointGains:
    r"""Joint-loop gains whose natural frequency is a fixed fraction of the arm's first flexible one.

    The joint loop :math:`\ddot\theta = k_p(\theta_d - \theta) + k_v(\dot\theta_d - \dot\theta)`
    is the second-order system of natural frequency :math:`\omega_c` and damping ratio
    :math:`\zeta`, with

    .. math::

        \omega_c = \frac{\omega_1}{\text{separation}}, \qquad
        k_p = \omega_c^2, \qquad k_v = 2 \zeta \omega_c,

    :math:`\omega_1` the lowest natural frequency of the beam clamped at the hub, with the
    payload at its tip (see the module docstring).

    Parameters
    ----------
    params : ArmParameters, optional
        The arm (default: the paper's): its length [m], linear density [kg/m], flexural
        rigidity [N m^2], payload mass [kg] and inertia [kg m^2] give :math:`\omega_1`.
    separation : float, optional
        :math:`\omega_1 / \omega_c` [-], positive (default 5).
    zeta : float, optional
        Damping ratio of the joint loop [-], positive (default 1: critically damped).

    Returns
    -------
    JointGains
        ``kp`` [1/s^2], ``kv`` [1/s], ``omega_c`` and ``omega_1`` [rad/s]. For the paper's
        arm: :math:`\omega_1` = 26.43 rad/s, :math:`\omega_c` = 5.29 rad/s, ``kp`` = 27.9,
        ``kv`` = 10.6.

    Raises
    ------
    ValueError
        If ``separation`` or ``zeta`` is not positive.
    """
    if not separation > 0 or not zeta > 0:
        raise ValueError(f"separation and zeta must be positive, got {separation!r}, {zeta!r}")
    modes = clamped_mass_modes(
        params.length, params.linear_density, params.flexural_rigidity, 1, params.payload_mass, params.payload_inertia
    )
    omega_1 = float(modes.natural_frequencies[0])
    omega_c = omega_1 / separation
    return JointGains(kp=omega_c**2, kv=2 * zeta * omega_c, omega_c=omega_c, omega_1=omega_1)

