r"""The minimum-time slew as a closed-loop policy: time-varying LQR about the sampled optimum.

The reference is the minimum-time slew of the controller's own model held over the env's
control period (:func:`~.time_optimal.solve_time_optimal` with ``control_dt``), planned at
``plan_torque`` = ``torque_margin`` x ``max_torque`` (the rest of the torque range is the
feedback's) and, by default, with the tip deflection bounded by ``tip_bound``. About it,
the discrete linearization :math:`x_{k+1} \approx A_k x_k + B_k u_k` of the same RK4 map
(exact Jacobians from CasADi) and the finite-horizon Riccati recursion

.. math::

    P_k = Q + A_k^T P_{k+1} A_k - A_k^T P_{k+1} B_k (R + B_k^T P_{k+1} B_k)^{-1} B_k^T P_{k+1} A_k,
    \qquad K_k = (R + B_k^T P_{k+1} B_k)^{-1} B_k^T P_{k+1} A_k,

from :math:`P_N` the stationary (DARE) solution at the target, give the law
:math:`u_k = u^*_k - K_k (x_k - x^*_k)`; after the slew, the stationary gain about the
target at rest. A payload other than the model's makes the plan wrong; the feedback then
absorbs the difference within the torque margin, and the stationary LQR finishes the move.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from ..base import Controller
from .casadi_import import casadi
from .model import OptimalControlModel
from .time_optimal import sampled_substeps, solve_time_optimal

__all__ = ["TimeOptimalTracking", "tracking_weights"]


def tracking_weights(model: OptimalControlModel, angle=0.01, tip=3e-3, rate=0.2, tip_rate=0.3, torque=20.0):
    """Bryson's rule: Q, R with the acceptable size of each state component and of the torque.

    The defaults were chosen on FlexArm-v0's payload sweep: tighter rate weights (0.1 rad/s,
    0.1 m/s) settle a 0.3 kg payload 0.3 s sooner but leave the unloaded arm (its second
    mode stiffer than the model's) in a 0.14 N m limit cycle about the target.

    The modal coordinates are weighted through the tip deflection they cause (each mode as
    if it alone deflected the tip by ``tip`` [m]); rates alike with ``tip_rate`` [m/s].
    """
    n = model.n_modes
    shape = np.maximum(np.abs(model.tip_shape), 0.05)
    q = np.concatenate([[1 / angle**2], (shape / tip) ** 2, [1 / rate**2], (shape / tip_rate) ** 2])
    return np.diag(q[: 2 * (n + 1)]), np.array([[1 / torque**2]])


class TimeOptimalTracking(Controller):
    """Track the sampled minimum-time slew with a time-varying LQR (see the module docstring).

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`~controllers.base.Controller` (target, initial angle, ``max_torque``,
        ``params``, ``observation_spec``, ``control_dt``, ``model``).
    tip_bound : float or None, optional
        Bound on the planned tip deflection [m] (default 0.05; None: unbounded, 97 mm for
        the paper's arm).
    torque_margin : float, optional
        Share of ``max_torque`` the plan may use, in (0, 1] (default 0.9).
    feedback : bool, optional
        False: the plan's torque alone, open loop (default True).
    weights : dict, optional
        Keyword arguments of :func:`tracking_weights`.
    solver_options : dict, optional
        Options of :func:`~.time_optimal.solve_time_optimal`.
    """

    name = "time-optimal + TV-LQR"

    def __init__(self, *args, tip_bound: float | None = 0.05, torque_margin: float = 0.9, feedback: bool = True,
                 weights: dict | None = None, solver_options=None, **kwargs):
        super().__init__(*args, **kwargs)
        if not (isinstance(torque_margin, (int, float)) and 0 < torque_margin <= 1):
            raise ValueError(f"torque_margin must be in (0, 1], got {torque_margin!r}")
        self.tip_bound = tip_bound
        self.torque_margin = float(torque_margin)
        self.feedback = bool(feedback)
        if not self.feedback:
            self.name = "time-optimal (open loop)"
        self.solver_options = solver_options
        self.ocp = OptimalControlModel(self.model.params)
        self.Q, self.R = tracking_weights(self.ocp, **({"torque": self.max_torque} | (weights or {})))
        self._plans = {}
        self._stationary = None

    @property
    def plan_torque(self) -> float:
        """The torque bound of the plan [N m]."""
        return self.torque_margin * self.max_torque

    def plan(self, step: float):
        """(slew, states (N+1, nx), torques (N,), gains (N, nx), cost-to-go P (N+1, nx, nx)) of the
        slew by |step| [rad]."""
        key = round(abs(step), 12)
        if key not in self._plans:
            slew = solve_time_optimal(abs(step), self.plan_torque, self.model.params, tip_bound=self.tip_bound,
                                      control_dt=self.control_dt, options=self.solver_options)
            gains, costs = self._gains(slew.states, slew.torques)
            self._plans[key] = (slew, slew.states, slew.torques, gains, costs)
        return self._plans[key]

    def _linearization(self):
        ca = casadi()
        F = self.ocp.step(sampled_substeps(self.ocp, self.control_dt))
        x = ca.SX.sym("x", self.ocp.n_states)
        u = ca.SX.sym("u")
        xn = F(x, u, self.control_dt)[0]
        return ca.Function("AB", [x, u], [ca.jacobian(xn, x), ca.jacobian(xn, u)])

    def stationary_gain(self):
        """The DARE gain about rest (any angle: the model is invariant to it)."""
        if self._stationary is None:
            AB = self._linearization()
            A, B = (np.asarray(m) for m in AB(np.zeros(self.ocp.n_states), 0.0))
            P = scipy.linalg.solve_discrete_are(A, B, self.Q, self.R)
            K = np.linalg.solve(self.R + B.T @ P @ B, B.T @ P @ A)
            self._stationary = (K.ravel(), P)
        return self._stationary

    def _gains(self, states, torques):
        AB = self._linearization()
        _, P = self.stationary_gain()
        N = torques.size
        gains = np.empty((N, self.ocp.n_states))
        costs = np.empty((N + 1, self.ocp.n_states, self.ocp.n_states))
        costs[N] = P
        for k in range(N - 1, -1, -1):
            A, B = (np.asarray(m) for m in AB(states[k], float(torques[k])))
            S = self.R + B.T @ P @ B
            K = np.linalg.solve(S, B.T @ P @ A)
            P = self.Q + A.T @ P @ A - A.T @ P @ B @ K
            P = 0.5 * (P + P.T)
            gains[k] = K.ravel()
            costs[k] = P
        return gains, costs

    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        """Joint torque [N m] before saturation: the plan's torque plus the TV-LQR correction."""
        step = target - initial_angle
        if step == 0.0:
            K, _ = self.stationary_gain()
            x = np.concatenate([[theta - target], q, [theta_dot], q_dot])
            return float(-K @ x) if self.feedback else 0.0
        sign = math.copysign(1.0, step)
        slew, states, torques, gains, _ = self.plan(step)
        x = sign * np.concatenate([[theta - initial_angle], q, [theta_dot], q_dot])
        k = int(round(t / self.control_dt))
        if k < torques.size:
            u = torques[k] - (gains[k] @ (x - states[k]) if self.feedback else 0.0)
        else:
            K, _ = self.stationary_gain()
            u = -K @ (x - states[-1]) if self.feedback else 0.0
        return sign * float(u)
