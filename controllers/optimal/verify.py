"""A time-optimal slew checked on the other formulation: its torque on the multibody DAE (HHT).

The solvers work on the Lagrange model; the simulator's multibody formulation (floating
frame, constraints and multipliers) shares only the modal integrals with it. The torque is
applied as its mean over each integration step (every switch keeps its impulse between
samples), the arm left unforced after ``t_final``.
"""

from __future__ import annotations

import math

import numpy as np

from flexarm_env.simulation import simulate

__all__ = ["REST_TIP", "verify_on_mbd"]

#: Tip deflection [m] below which the beam counts as at rest (the issue's 0.05 mm).
REST_TIP = 5e-5


def verify_on_mbd(slew, params, dt: float = 1e-4, after: float = 1.0, angle_tolerance: float = 1e-3,
                  integrator: str = "hht") -> dict:
    """Simulate ``slew`` open loop on MBD and measure how it ends.

    Parameters
    ----------
    slew : TimeOptimalSlew
    params : ArmParameters
        The plant (the slew's model, or another to see the sensitivity).
    dt : float
        Integration step [s] (default 0.1 ms).
    after : float
        Time simulated beyond ``t_final`` [s].
    angle_tolerance : float
        |theta - step| [rad] that counts as on target for ``rest_time``.

    Returns
    -------
    dict
        ``t_final`` [s]; ``rest_time`` [s], the first sample from which on |tip| <=
        :data:`REST_TIP` and |theta - step| <= ``angle_tolerance`` to the end (inf if never);
        ``rest_ratio`` = rest_time / t_final; ``residual_tip`` [m], the largest |tip| after
        1.01 t_final; ``angle_error`` [rad] and ``rate_error`` [rad/s] at t_final;
        ``peak_tip`` [m]; and the run's ``result``.
    """
    n = math.ceil((slew.t_final + after) / dt)
    result = simulate(lambda t: slew.average_torque(t, t + dt), n * dt, model="mbd", integrator=integrator, dt=dt,
                      params=params)
    t, theta, tip = result.t, result.theta, result.tip_deflection
    ok = (np.abs(tip) <= REST_TIP) & (np.abs(theta - slew.step) <= angle_tolerance)
    bad = np.flatnonzero(~ok)
    rest = 0.0 if bad.size == 0 else (math.inf if bad[-1] == t.size - 1 else float(t[bad[-1] + 1]))
    k = int(np.searchsorted(t, slew.t_final - 1e-12))
    late = t >= 1.01 * slew.t_final
    return {"t_final": slew.t_final, "rest_time": rest, "rest_ratio": rest / slew.t_final,
            "residual_tip": float(np.abs(tip[late]).max()), "angle_error": float(theta[k] - slew.step),
            "rate_error": float(result.theta_dot[k]), "peak_tip": float(np.abs(tip).max()), "result": result}
