r"""Does a plan reproduce its own states? The check that lets a cached slew be trusted.

A time-optimal slew is stored as a piecewise-constant torque and the states it passes through
(:class:`~.time_optimal.TimeOptimalSlew`). The tracker follows the states and applies the
torques, so an entry whose states do not follow from its torques (zeroed, scaled, from another
payload) would make the arm do something else than the plan says, silently. This module
re-integrates every piece from its stored start state, under its torque, on the numpy Lagrange
model of the cache key's arm (:class:`~flexarm_env.model.lagrange.LagrangeModel`, no CasADi),
and compares the end with the next stored state:

.. math::

    e = \max_{k, i} \frac{|\Phi_{h_k}(x_k, \tau_k)_i - x_{k+1, i}|}{\sigma_i},

:math:`\Phi_h` classical Runge-Kutta (RK4) with at least :data:`SUBSTEPS_PER_PERIOD` substeps
per period of the fastest mode, all pieces integrated at once (vectorised over the pieces),
:math:`\sigma` the solver's state scales (the step; each mode's quasi-static deflection under
the full torque; rates alike). The slew must also start from rest at zero and end at rest on
the step. The integration costs milliseconds (one pass over the pieces), against the minute a
solve takes.
"""

from __future__ import annotations

import math

import numpy as np

from flexarm_env.model import ArmParameters
from flexarm_env.model.lagrange import LagrangeModel

__all__ = ["free_hub_frequencies", "SUBSTEPS_PER_PERIOD", "REPRODUCTION_TOLERANCE", "END_TOLERANCE",
           "reproduction_error", "state_scales", "check_reproduces"]

#: RK4 substeps per period of the fastest mode in the re-integration (RK4's error per period
#: about (2 pi / 48)^5 / 120 = 3e-7 of the amplitude).
SUBSTEPS_PER_PERIOD = 48
#: Largest scaled difference between a stored state and the re-integrated one that is
#: accepted. Measured on the solvers' own states: the direct transcription (12 RK4 substeps
#: per period of the fastest mode) 4.4e-4 on the 2-mode arm and 1.3e-3 on the 4-mode arm
#: with a tip bound, refined bang-bang slews 1e-4 (2 modes) and 4.9e-4 (4 modes), sampled
#: slews 1e-8; a tampered entry (zeroed, scaled or another payload's states) is off by order
#: one. A fresh solution that misses the bound is used but not cached, so a valid entry is
#: never refused on every read.
REPRODUCTION_TOLERANCE = 1e-2
#: Largest scaled distance of the last stored state from rest on the step (the solvers reach
#: it to 1e-13 or better).
END_TOLERANCE = 1e-6
#: Most RK4 substeps of one piece; a piece that would need more is not a plan of this arm.
MAX_SUBSTEPS = 200_000


def free_hub_frequencies(lagrange: LagrangeModel) -> np.ndarray:
    """Natural frequencies [Hz] of the free-hub arm linearized at rest, ascending (the rigid
    mode's zero left out)."""
    n = lagrange.n_modes
    A, _ = lagrange.linearize(np.zeros(2 * (n + 1)), 0.0)
    rates = np.sort(np.sqrt(np.abs(np.linalg.eigvals(A[n + 1 :, : n + 1]))))
    return rates[1:] / (2 * math.pi)


class _BatchModel:
    """The Lagrange accelerations of many states at once (the Schur complement of M_ff)."""

    def __init__(self, params: ArmParameters, basis: ArmParameters, linear: bool):
        lag = LagrangeModel(params, basis)
        self.n = lag.n_modes
        self.linear = bool(linear)
        self.MG, self.K, self.C, self.s = lag.MG, lag.K, lag.C, lag.s
        self.Minv = np.linalg.inv(lag.M_ff)
        self.sMinv = self.s @ self.Minv
        self.inertia0 = lag.J0 - float(self.s @ self.Minv @ self.s)
        self.highest_frequency = float(free_hub_frequencies(lag)[-1])

    def xdot(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        n = self.n
        q, w, v = x[:, 1 : n + 1], x[:, n + 1], x[:, n + 2 :]
        r_f = -q @ self.K.T - v @ self.C.T
        r_0 = u.copy()
        inertia = np.full(x.shape[0], self.inertia0)
        if not self.linear:
            qMG = q @ self.MG.T
            r_f = r_f + (w * w)[:, None] * qMG
            r_0 = r_0 - 2.0 * w * np.einsum("ki,ki->k", qMG, v)
            inertia = inertia + np.einsum("ki,ki->k", qMG, q)
        theta_dd = (r_0 - r_f @ self.sMinv) / inertia
        q_dd = (r_f - theta_dd[:, None] * self.s[None, :]) @ self.Minv.T
        return np.concatenate([x[:, n + 1 :], theta_dd[:, None], q_dd], axis=1)


def state_scales(lagrange: LagrangeModel, rigid_inertia: float, step: float, max_torque: float) -> np.ndarray:
    """A typical size of each state component, the solvers' scaling: the step [rad], the
    quasi-static deflection of each mode under full acceleration, and the matching rates."""
    n = lagrange.n_modes
    acc = max_torque / rigid_inertia
    q_static = np.abs(np.linalg.solve(lagrange.K, lagrange.s)) * acc
    omega = np.sqrt(np.diag(lagrange.K) / np.diag(lagrange.M_ff))
    q_scale = np.maximum(q_static, 1e-6)
    rate = 2 * step / (2.0 * math.sqrt(abs(step) * rigid_inertia / max_torque))  # over the rigid bound
    return np.concatenate([[step], q_scale, [rate], q_scale * omega])[: 2 * (1 + n)]


def reproduction_error(edges, torques, states, params: ArmParameters, basis: ArmParameters, linear: bool,
                       scales: np.ndarray) -> float:
    """The largest scaled difference between each stored state and the one integrated from
    the state before it under its torque (see the module docstring)."""
    edges, torques, states = (np.asarray(a, dtype=float) for a in (edges, torques, states))
    model = _BatchModel(params, basis, linear)
    h = np.diff(edges)
    substeps = max(1, math.ceil(float(h.max(initial=0.0)) * model.highest_frequency * SUBSTEPS_PER_PERIOD))
    if substeps > MAX_SUBSTEPS:
        raise ValueError(f"a piece of {float(h.max()):.6g} s needs {substeps} RK4 substeps, more than {MAX_SUBSTEPS}")
    dt = (h / substeps)[:, None]
    x = states[:-1].copy()
    for _ in range(substeps):
        k1 = model.xdot(x, torques)
        k2 = model.xdot(x + dt / 2 * k1, torques)
        k3 = model.xdot(x + dt / 2 * k2, torques)
        k4 = model.xdot(x + dt * k3, torques)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return float(np.max(np.abs(x - states[1:]) / scales))


def check_reproduces(slew, params: ArmParameters, basis: ArmParameters, linear: bool, scales) -> float:
    """``ValueError`` unless ``slew`` starts at rest at zero, ends at rest on its step (within
    :data:`END_TOLERANCE`) and reproduces its states from its torques within
    :data:`REPRODUCTION_TOLERANCE`; returns the reproduction error."""
    start = np.abs(slew.states[0]) / scales
    end = slew.states[-1].copy()
    end[0] -= slew.step
    end = np.abs(end) / scales
    if start.max() > 1e-12:
        raise ValueError(f"the plan does not start at rest at zero (scaled state {start.max():.3g})")
    if end.max() > END_TOLERANCE:
        raise ValueError(f"the plan does not end at rest on its step (scaled error {end.max():.3g})")
    error = reproduction_error(slew.edges, slew.torques, slew.states, params, basis, linear, scales)
    if not error <= REPRODUCTION_TOLERANCE:
        raise ValueError(f"its states do not follow from its torques (scaled error {error:.3g} > "
                         f"{REPRODUCTION_TOLERANCE:g})")
    return error
