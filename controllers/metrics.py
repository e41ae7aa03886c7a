"""Step-response metrics of a slew, one definition for every comparison in the project.

All take time series sampled at times ``t`` (the torque at ``t[k]`` held until ``t[k+1]``):

* ``rise_time`` [s]: from 10 % to 90 % of the step (first crossings);
* ``settling_time`` [s]: from the start to the first sample after which the angle stays
  within +-2 % of the step of the target **and** the tip deflection within +-1 mm, to the
  end (``inf`` if the run ends outside the band);
* ``overshoot`` [%] of the step; ``steady_state_error`` [rad]: |mean angle over the last
  0.2 s - target|;
* ``peak_tip_deflection`` [m]; ``residual_vibration`` [m]: RMS tip deflection after
  settling, or over the last second if the run does not settle (or settles in its last
  second);
* ``peak_torque`` [N m], ``saturated`` (the torque reached ``max_torque``) and
  ``saturation_time`` [s] spent there; ``control_energy`` [N^2 m^2 s] = int T^2 dt;
  ``itae`` [rad s^2] = int t |theta - target| dt;
* ``torque_chatter`` [N m]: mean |T[k+1] - T[k]| over the last second, which the other
  metrics miss: a policy can settle the arm while its torque alternates between large
  values every step, a limit cycle the arm's inertia filters but no actuator should run;
* ``torque_chatter_episode`` [N m]: the same mean over the whole run, which also sees
  chatter that has died out before the last second (a policy chattering during the slew
  only has ``torque_chatter`` 0 but not this);
* ``episode_return``: the sum of the rewards, when given.

:func:`torque_variation_floor` is the least total torque variation sum |T[k+1] - T[k]| with
which an arm of rigid-body inertia J can settle a step by its settling time: the floor under
``torque_chatter_episode`` times the number of steps, for any policy.
"""

from __future__ import annotations

import math

import numpy as np

# The settling band is the task's, defined once: the env's reward charges the time outside it.
from flexarm_env.tasks.slew import ANGLE_BAND_FRACTION as ANGLE_BAND  # fraction of the step
from flexarm_env.tasks.slew import TIP_BAND, angle_band  # [m]; band [rad] of a step

__all__ = ["ANGLE_BAND", "METRIC_UNITS", "TIP_BAND", "joint_step_metrics", "step_metrics", "torque_variation_floor"]

METRIC_UNITS = {
    "rise_time": "s",
    "settling_time": "s",
    "overshoot": "%",
    "steady_state_error": "rad",
    "peak_tip_deflection": "m",
    "residual_vibration": "m",
    "peak_torque": "N m",
    "saturated": "-",
    "saturation_time": "s",
    "control_energy": "N^2 m^2 s",
    "torque_chatter": "N m",
    "torque_chatter_episode": "N m",
    "itae": "rad s^2",
    "episode_return": "-",
}


def torque_variation_floor(inertia: float, step: float, settling_time: float, band: float = ANGLE_BAND) -> float:
    r"""The least total variation of the torque [N m] that settles a rest-to-rest step of
    ``step`` [rad] by ``settling_time`` [s] on an arm of rigid-body inertia ``inertia`` [kg m^2].

    .. math::  V = \sum_k |T_{k+1} - T_k| \ge 16 J (1 - b) |\Delta\theta| / t_s^2

    The angular momentum about the hub obeys :math:`J \ddot\Phi = T` for the mean rotation
    :math:`\Phi` (the joint angle plus the modal terms), whatever the modes. A torque that
    starts at 0, peaks at a > 0 and at -c < 0 and ends at 0 varies by at least 2(a + c), and
    moves :math:`\Phi` rest to rest in time t by at most :math:`a c t^2 / (2 J (a + c))`; by
    the mean inequality :math:`ac/(a+c) \le (a+c)/4`, so :math:`V \ge 16 J \Delta\Phi / t^2`,
    with equality for the rigid bang-bang slew. Settling needs :math:`\Delta\Phi` at least the
    step less the band ``b`` (2 % of it) when the tip is at rest; the modes and a rate left at
    the settling time make the bound an estimate there, not a theorem (every controller of
    the project stays above it: ``tests/controllers/test_metrics.py``).
    """
    for name, v in (("inertia", inertia), ("settling_time", settling_time)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number, got {v!r}")
    if not (isinstance(band, (int, float)) and 0 <= band < 1):
        raise ValueError(f"band must be in [0, 1), got {band!r}")
    return 16.0 * inertia * (1.0 - band) * abs(float(step)) / settling_time**2


def _first_crossing(t, progress, level):
    idx = np.flatnonzero(progress >= level)
    return float(t[idx[0]]) if idx.size else math.inf


def step_metrics(t, theta, tip_deflection, torque, target, initial_angle=0.0, max_torque=None, rewards=None) -> dict:
    """Metrics of one slew from ``initial_angle`` to ``target`` (see the module docstring).

    Torque chatter is measured on the held torques ``torque[:-1]`` (the last sample only
    closes the series): ``torque_chatter`` is the mean of |T[k+1] - T[k]| [N m] over the
    steps in the last second, the one ``flexarm select`` gates on; ``torque_chatter_episode``
    the mean over every step of the run.

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], N >= 2.
    theta : (N,) array_like
        Joint angle [rad] at ``t``.
    tip_deflection : (N,) array_like
        Tip deflection [m] at ``t``.
    torque : (N,) array_like
        Joint torque [N m], ``torque[k]`` held from ``t[k]`` to ``t[k+1]``.
    target : float
        Joint angle to reach [rad].
    initial_angle : float, optional
        Joint angle the slew starts from [rad] (default 0).
    max_torque : float, optional
        Torque limit [N m]; without it ``saturated`` is False and ``saturation_time`` 0.
    rewards : array_like, optional
        The env's rewards; with them the result has ``episode_return``.

    Returns
    -------
    dict
        Metric name to value, the names and units of :data:`METRIC_UNITS` (floats, and
        the bool ``saturated``; ``episode_return`` only with ``rewards``).

    Raises
    ------
    ValueError
        If ``t``, ``theta``, ``tip_deflection`` and ``torque`` are not 1-D arrays of one
        length of at least 2.
    """
    t = np.asarray(t, dtype=float)
    theta = np.asarray(theta, dtype=float)
    tip = np.asarray(tip_deflection, dtype=float)
    torque = np.asarray(torque, dtype=float)
    if not (t.shape == theta.shape == tip.shape == torque.shape) or t.ndim != 1 or t.size < 2:
        raise ValueError("t, theta, tip_deflection and torque must be 1-D arrays of one length (>= 2)")
    step = float(target) - float(initial_angle)
    error = theta - target
    band = angle_band(float(target), float(initial_angle))
    inside = (np.abs(error) <= band) & (np.abs(tip) <= TIP_BAND)
    if inside[-1]:
        outside = np.flatnonzero(~inside)
        k = outside[-1] + 1 if outside.size else 0
        settling = float(t[k] - t[0])
    else:
        k, settling = None, math.inf
    if step != 0:
        progress = (theta - initial_angle) / step
        rise = _first_crossing(t, progress, 0.9) - _first_crossing(t, progress, 0.1)
        overshoot = 100.0 * max(0.0, float(np.max((theta - target) * math.copysign(1.0, step)))) / abs(step)
    else:
        rise, overshoot = 0.0, 0.0
    last = t >= t[-1] - 0.2
    steady = abs(float(np.mean(theta[last])) - target)
    if k is not None and t[-1] - t[k] >= 1.0:
        residual = float(np.sqrt(np.mean(tip[k:] ** 2)))
    else:
        residual = float(np.sqrt(np.mean(tip[t >= t[-1] - 1.0] ** 2)))
    dt = np.diff(t)
    held = torque[:-1]
    out = {
        "rise_time": rise,
        "settling_time": settling,
        "overshoot": overshoot,
        "steady_state_error": steady,
        "peak_tip_deflection": float(np.max(np.abs(tip))),
        "residual_vibration": residual,
        "peak_torque": float(np.max(np.abs(torque))),
        "saturated": False,
        "saturation_time": 0.0,
        "control_energy": float(np.sum(held**2 * dt)),
        "itae": float(np.trapezoid((t - t[0]) * np.abs(error), t)),
        "torque_chatter": float(np.mean(np.abs(np.diff(held[t[:-1] >= t[-1] - 1.0])))) if held.size > 2 else 0.0,
        "torque_chatter_episode": float(np.mean(np.abs(np.diff(held)))) if held.size > 2 else 0.0,
    }
    if max_torque is not None:
        at_limit = np.abs(held) >= max_torque * (1 - 1e-9)
        out["saturated"] = bool(at_limit.any())
        out["saturation_time"] = float(np.sum(dt[at_limit]))
    if rewards is not None:
        out["episode_return"] = float(np.sum(rewards))
    return out


def joint_step_metrics(t, angles, tip_deflections, torques, target, initial, max_torque=None, rewards=None) -> dict:
    """Metrics of a multi-joint move (the two-link arm): :func:`step_metrics` per joint, and the
    whole arm's settling time.

    Joint j's metrics use its angle, its link's tip deflection and its torque; the arm's
    ``settling_time`` [s] is the first sample after which every joint is within 2 % of its
    step of its target and every tip within 1 mm, to the end (``inf`` if the run ends outside).

    Parameters
    ----------
    t : (N,) sample times [s].
    angles, tip_deflections, torques : (N, J) joint angles [rad], tip deflections [m] of link j,
        joint torques [N m] (``torques[k]`` held over [t[k], t[k+1])).
    target, initial : (J,) joint angles [rad].
    max_torque : (J,) torque limits [N m], optional.
    rewards : (N,) the env's rewards, optional (``episode_return``).

    Returns
    -------
    dict
        ``{"joints": [metrics of joint 0, ...], "settling_time": s, "episode_return": ...}``.
    """
    t = np.asarray(t, dtype=float)
    angles, tips, torques = (np.asarray(a, dtype=float) for a in (angles, tip_deflections, torques))
    target, initial = np.asarray(target, dtype=float), np.asarray(initial, dtype=float)
    J = angles.shape[1] if angles.ndim == 2 else 0
    if J == 0 or tips.shape != angles.shape or torques.shape != angles.shape or target.shape != (J,) \
            or initial.shape != (J,) or t.shape != (angles.shape[0],):
        raise ValueError("angles, tip_deflections and torques must be (N, J) arrays, t (N,), target and initial (J,)")
    limits = [None] * J if max_torque is None else list(np.asarray(max_torque, dtype=float))
    joints = [step_metrics(t, angles[:, j], tips[:, j], torques[:, j], target[j], initial[j], limits[j])
              for j in range(J)]
    bands = np.array([angle_band(float(target[j]), float(initial[j])) for j in range(J)])
    inside = np.all(np.abs(angles - target) <= bands, axis=1) & np.all(np.abs(tips) <= TIP_BAND, axis=1)
    if inside[-1]:
        outside = np.flatnonzero(~inside)
        settle = float(t[outside[-1] + 1]) if outside.size else float(t[0])
    else:
        settle = math.inf
    out = {"joints": joints, "settling_time": settle}
    if rewards is not None:
        out["episode_return"] = float(np.sum(rewards))
    return out
