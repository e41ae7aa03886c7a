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

from .base import Controller

__all__ = ["Shaper", "zv", "zvd", "ShapedSlew", "first_mode", "time_optimal_slew"]


@dataclasses.dataclass(frozen=True)
class Shaper:
    name: str
    amplitudes: np.ndarray
    times: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.times[-1])


def zv(frequency_hz: float, zeta: float = 0.0) -> Shaper:
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    Td = 1.0 / (frequency_hz * math.sqrt(1 - zeta**2))
    return Shaper("ZV", np.array([1, K]) / (1 + K), np.array([0.0, Td / 2]))


def zvd(frequency_hz: float, zeta: float = 0.0) -> Shaper:
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    Td = 1.0 / (frequency_hz * math.sqrt(1 - zeta**2))
    a = np.array([1, 2 * K, K**2]) / (1 + K) ** 2
    return Shaper("ZVD", a, np.array([0.0, Td / 2, Td]))


def first_mode(params: ArmParameters = ArmParameters()) -> float:
    """First flexible frequency of the arm with the hub free [Hz] (5.097 for the paper's)."""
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


class ShapedSlew(Controller):
    """Shaped rigid minimum-time reference, tracked by a PD loop with torque feedforward."""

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
        acc = rate = angle = 0.0
        for a, ti in zip(self.shaper.amplitudes, self.shaper.times):
            ac, r, an = _bang_bang(t - ti, step, self.max_torque, self.inertia)
            acc, rate, angle = acc + a * ac, rate + a * r, angle + a * an
        return float(acc), float(rate), float(angle)

    def slew_time(self, step: float) -> float:
        return 2 * math.sqrt(abs(step) * self.inertia / self.max_torque) + self.shaper.duration

    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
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


def time_optimal_slew(step: float = math.pi / 2, max_torque: float = 20.0, params: ArmParameters = ArmParameters()):
    """Minimum time of a rest-to-rest bang-bang slew that leaves the first mode at rest.

    Three switches, antisymmetric about the midpoint (Singh, Kabamba and McClamroch 1989),
    on the linear model at rest with one flexible mode. Returns (final time, switch times).
    """
    lag = LagrangeModel(dataclasses.replace(params, n_modes=1, geometric_stiffening=False))
    A, B = lag.linearize(np.zeros(4), 0.0)
    expm = scipy.linalg.expm

    def final_state(t1, tf):
        x = np.zeros(4)
        edges = [0.0, t1, tf / 2, tf - t1, tf]
        signs = [1, -1, 1, -1]
        for a, b, s in zip(edges[:-1], edges[1:], signs):
            h = b - a
            F = expm(np.block([[A, B * s * max_torque], [np.zeros((1, 5))]]) * h)
            x = F[:4, :4] @ x + F[:4, 4]
        return x

    def residual(z):
        t1, tf = z
        x = final_state(t1, tf)
        return [x[0] - step, x[1] * 10]  # angle reached; mode-1 deflection at rest (rates vanish by symmetry)

    rigid = 2 * math.sqrt(abs(step) * params.rigid_inertia / max_torque)
    sol = optimize.least_squares(residual, [0.2 * rigid, 1.02 * rigid], bounds=([0.0, rigid], [rigid, 2 * rigid]),
                                 xtol=1e-14, ftol=1e-14)
    t1, tf = sol.x
    return float(tf), (float(t1), float(tf / 2), float(tf - t1))
