r"""Input-shaped minimum-time slews: the industry's standard for flexible rest-to-rest moves.

The reference is the rigid arm's minimum-time (bang-bang) slew at the full torque,
:math:`\pm T_{max}` for :math:`t_b = \sqrt{|\Delta\theta| J / T_{max}}` each (0.482 s in all for 90
degrees), convolved with a shaper tuned to the first flexible mode (the arm's, hub free:
5.097 Hz): ZV, impulses :math:`[1/2, 1/2]` at :math:`[0, T_d/2]`, or ZVD,
:math:`[1/4, 1/2, 1/4]` at :math:`[0, T_d/2, T_d]`, :math:`T_d` the period (undamped mode;
Singer and Seering 1990). The shaped torque is the feedforward, the shaped rigid trajectory
the reference of a PD loop: :math:`T = J[\ddot\theta_r + k_p(\theta_r - \theta) + k_v(\dot\theta_r - \dot\theta)]`.
:func:`time_optimal_slew` computes, for comparison, the minimum-time bang-bang that also
brings the first mode to rest (three switches).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg
from scipy import optimize

from flexarm_env.model import ArmParameters
from flexarm_env.model.lagrange import LagrangeModel
from flexarm_env.tasks.slew import DEFAULT_MAX_TORQUE

from .one_link import OneLinkController

__all__ = ["Shaper", "zv", "zvd", "ShapedSlew", "first_mode", "time_optimal_slew"]


@dataclasses.dataclass(frozen=True)
class Shaper:
    """An input shaper: impulses of ``amplitudes`` (summing to 1) at ``times``.

    Attributes
    ----------
    name : str
        "ZV" or "ZVD".
    amplitudes : (k,) ndarray
        Impulse amplitudes [-], summing to 1.
    times : (k,) ndarray
        Impulse times [s], the first 0.
    """

    name: str
    amplitudes: np.ndarray
    times: np.ndarray

    @property
    def duration(self) -> float:
        """Time of the last impulse [s]: how much the shaper lengthens a move."""
        return float(self.times[-1])


def zv(frequency_hz: float, zeta: float = 0.0) -> Shaper:
    r"""Zero-vibration (ZV) shaper of a mode: two impulses half a damped period apart.

    .. math::

        A = \frac{[1,\ K]}{1 + K}, \qquad t = [0,\ T_d/2], \qquad
        K = e^{-\zeta\pi/\sqrt{1-\zeta^2}}, \qquad T_d = \frac{1}{f\sqrt{1-\zeta^2}}

    Parameters
    ----------
    frequency_hz : float
        Undamped natural frequency :math:`f` of the mode [Hz].
    zeta : float, optional
        Damping ratio of the mode [-], in [0, 1) (default 0).

    Returns
    -------
    Shaper
        Two amplitudes [-] and times [s].
    """
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    Td = 1.0 / (frequency_hz * math.sqrt(1 - zeta**2))
    return Shaper("ZV", np.array([1, K]) / (1 + K), np.array([0.0, Td / 2]))


def zvd(frequency_hz: float, zeta: float = 0.0) -> Shaper:
    r"""Zero-vibration-and-derivative (ZVD) shaper: three impulses over one damped period.

    More robust than :func:`zv` to an error in the frequency, half a period longer.

    .. math::

        A = \frac{[1,\ 2K,\ K^2]}{(1 + K)^2}, \qquad t = [0,\ T_d/2,\ T_d]

    with :math:`K` and :math:`T_d` as in :func:`zv`.

    Parameters
    ----------
    frequency_hz : float
        Undamped natural frequency of the mode [Hz].
    zeta : float, optional
        Damping ratio of the mode [-], in [0, 1) (default 0).

    Returns
    -------
    Shaper
        Three amplitudes [-] and times [s].
    """
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    Td = 1.0 / (frequency_hz * math.sqrt(1 - zeta**2))
    a = np.array([1, 2 * K, K**2]) / (1 + K) ** 2
    return Shaper("ZVD", a, np.array([0.0, Td / 2, Td]))


def first_mode(params: ArmParameters = ArmParameters()) -> float:
    """First flexible frequency of the arm with the hub free [Hz] (5.097 for the paper's).

    Parameters
    ----------
    params : ArmParameters, optional
        The arm (default: the paper's), on its Lagrange model linearized at rest.

    Returns
    -------
    float
        The lowest nonzero natural frequency [Hz] of the free-hub arm.
    """
    lag = LagrangeModel(params)
    n = params.n_modes
    w2 = scipy.linalg.eigh(scipy.linalg.block_diag(0.0, lag.K), lag.mass_matrix(np.zeros(n)), eigvals_only=True)
    return float(np.sqrt(np.sort(np.abs(w2))[1]) / (2 * math.pi))


def _bang_bang(t, step, torque, inertia):
    """Rigid minimum-time slew: (acceleration, rate, angle offset) at times t."""
    tb = math.sqrt(abs(step) * inertia / torque)
    s = math.copysign(1.0, step)
    a0 = s * torque / inertia
    t = np.asarray(t, dtype=float)
    acc = np.where(t < 0, 0.0, np.where(t < tb, a0, np.where(t < 2 * tb, -a0, 0.0)))
    t1 = np.clip(t, 0, tb)
    t2 = np.clip(t - tb, 0, tb)
    rate = a0 * t1 - a0 * t2
    angle = 0.5 * a0 * t1**2 + a0 * tb * t2 - 0.5 * a0 * t2**2
    return acc, rate, angle


class ShapedSlew(OneLinkController):
    r"""Shaped rigid minimum-time reference, tracked by a PD loop with torque feedforward.

    .. math::

        T = J[\ddot\theta_r + k_p(\theta_r - \theta) + k_v(\dot\theta_r - \dot\theta)]

    with :math:`\theta_r` the rigid bang-bang slew at :math:`\pm T_{max}` convolved with the
    shaper of the arm's first mode (:func:`first_mode`, hub free) and :math:`J` the rigid
    arm's inertia about the joint [kg m^2].

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`~controllers.one_link.OneLinkController` (target [rad], initial angle [rad],
        ``max_torque`` [N m], ``params``, ``observation_spec``, ``control_dt`` [s], ``model``).
    shaper : {"ZVD", "ZV"}, optional
        The shaper (case-insensitive; default "ZVD").
    kp : float, optional
        Proportional gain of the tracking loop [1/s^2] (default: the rule of
        :func:`~controllers.gains.gains_from_first_mode`).
    kv : float, optional
        Rate gain [1/s] (default: the same rule).
    separation : float, optional
        :math:`\omega_1 / \omega_c` of the gain rule [-] (default 5), when kp or kv is not given.

    Attributes
    ----------
    shaper : Shaper
        The shaper, tuned to the first mode of the controller's model.
    inertia : float
        :math:`J` [kg m^2].

    Raises
    ------
    ValueError
        If ``shaper`` is neither ZV nor ZVD.
    """

    def __init__(self, *args, shaper: str = "ZVD", kp: float | None = None, kv: float | None = None,
                 separation: float = 5.0, **kwargs):
        super().__init__(*args, **kwargs)
        f1 = first_mode(self.model.params)
        if shaper.upper() not in ("ZV", "ZVD"):
            raise ValueError(f"shaper must be 'ZV' or 'ZVD', got {shaper!r}")
        self.shaper = zv(f1) if shaper.upper() == "ZV" else zvd(f1)
        self.name = f"{self.shaper.name}-shaped slew"
        self._joint_gains(kp, kv, separation)
        self.inertia = self.model.params.rigid_inertia

    def reference(self, t, step):
        """The shaped reference at time ``t`` of a slew by ``step``.

        Parameters
        ----------
        t : float
            Time since the slew started [s].
        step : float
            Angle of the slew, target minus initial angle [rad].

        Returns
        -------
        acc : float
            Reference acceleration [rad/s^2].
        rate : float
            Reference rate [rad/s].
        angle : float
            Reference angle relative to the initial angle [rad].
        """
        acc = rate = angle = 0.0
        for a, ti in zip(self.shaper.amplitudes, self.shaper.times):
            ac, r, an = _bang_bang(t - ti, step, self.max_torque, self.inertia)
            acc, rate, angle = acc + a * ac, rate + a * r, angle + a * an
        return float(acc), float(rate), float(angle)

    def slew_time(self, step: float) -> float:
        r"""Duration of the shaped slew by ``step`` [rad], in seconds.

        .. math::

            2\sqrt{|\Delta\theta|\, J / T_{max}} + \text{the shaper's duration}
        """
        return 2 * math.sqrt(abs(step) * self.inertia / self.max_torque) + self.shaper.duration

    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        """Joint torque [N m] before saturation: the feedforward plus the PD on the reference.

        The parameters are those of :meth:`OneLinkController.control`; ``t`` and ``initial_angle``
        place the reference.
        """
        step = target - initial_angle
        _, rate, offset = self.reference(t, step)
        # Feedforward held over the control period: the period's average of the shaped
        # torque, so every shaper impulse keeps its size and time although the switches
        # fall between samples (sampling it instead moved them by up to a period and
        # left the first mode ringing: ZVD settled at 1.31 s with 5 ms, 0.75 s with 1 ms).
        rate_next = self.reference(t + self.control_dt, step)[1]
        acc = (rate_next - rate) / self.control_dt
        theta_r = initial_angle + offset
        return self.inertia * (acc + self.kp * (theta_r - theta) + self.kv * (rate - theta_dot))


def time_optimal_slew(step: float = math.pi / 2, max_torque: float = DEFAULT_MAX_TORQUE,
                      params: ArmParameters = ArmParameters()):
    r"""Minimum time of a rest-to-rest bang-bang slew that leaves the first mode at rest.

    The rigid-plus-one-mode linear model (the arm linearized at rest, its first mode only,
    no stiffening), whose minimum-time slew is antisymmetric about :math:`t_f/2` with three
    switches :math:`(t_1, t_f/2, t_f - t_1)` (Singh, Kabamba and McClamroch 1989). With
    :math:`a = t_f/2 - t_1`, :math:`\omega` the mode's frequency (hub free) and :math:`J` the
    rigid inertia, the two conditions are closed-form:

    .. math::

        1 - 2\cos\omega a + \cosrac{\omega t_f}{2} = 0 \quad	ext{(the mode at rest)},
        \qquad rac{T_{max}}{J}\left(rac{t_f^2}{4} - 2 a^2
ight) = |\Delta	heta|
        \quad	ext{(the rigid body at the target)}.

    The first is the mode's forcing :math:`\int_0^{t_f/2} \sin(\omega	au)\,u(t_f/2+	au)\,d	au`
    set to zero, which zeroes both its deflection and its rate at :math:`t_f` (an earlier
    version solved only for the deflection, whose other root, 0.4905 s, leaves the mode
    swinging at 0.26 m/s). The second is the rigid body's displacement under the same
    torque, over its inertia about the joint.

    Parameters
    ----------
    step : float, optional
        Angle of the slew [rad] (default pi/2).
    max_torque : float, optional
        Torque of the bang-bang [N m] (default 20).
    params : ArmParameters, optional
        The arm (default: the paper's); only its first mode is kept.

    Returns
    -------
    t_final : float
        Duration of the slew [s] (0.4914 s for the paper's example).
    switches : tuple of float
        The three switch times [s], ``(t1, t_final / 2, t_final - t1)``.
    """
    J = params.rigid_inertia
    omega = 2 * math.pi * first_mode(dataclasses.replace(params, n_modes=1, geometric_stiffening=False))
    accel = max_torque / J

    def residual(z):
        a, tf = z
        return [1 - 2 * math.cos(omega * a) + math.cos(omega * tf / 2),
                (accel * (tf**2 / 4 - 2 * a**2) - abs(step)) / abs(step)]

    rigid = 2 * math.sqrt(abs(step) / accel)
    # the root with the least extra time: omega a near pi / 3 (cos = 1/2) for a stiff mode
    sol = optimize.least_squares(residual, [math.pi / (3 * omega), rigid],
                                 bounds=([0.0, rigid], [rigid / 2, 2 * rigid]), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    a, tf = sol.x
    t1 = tf / 2 - a
    return float(tf), (float(t1), float(tf / 2), float(tf - t1))
