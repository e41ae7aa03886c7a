r"""The optimal-control model: the arm's Lagrange equations (the same modes) in CasADi.

State :math:`x = [\theta, q_1..q_n, \dot\theta, \dot q_1..\dot q_n]`, input the joint torque
:math:`\tau` [N m]. With the modal integrals of :class:`~flexarm_env.model.lagrange.LagrangeModel`
(:math:`J_0, s, M_{ff}, M_{tt} - G, K, C`),

.. math::

    \begin{bmatrix} J_0 + q^T (M_{tt}-G) q & s^T \\ s & M_{ff} \end{bmatrix}
    \begin{bmatrix} \ddot\theta \\ \ddot q \end{bmatrix} =
    \begin{bmatrix} \tau - 2\dot\theta\, q^T (M_{tt}-G)\dot q \\
        \dot\theta^2 (M_{tt}-G) q - K q - C \dot q \end{bmatrix},

solved by the Schur complement of the constant :math:`M_{ff}`:
:math:`\ddot\theta = (r_0 - s^T M_{ff}^{-1} r_f) / (J_0 + q^T (M_{tt}-G) q - s^T M_{ff}^{-1} s)`,
:math:`\ddot q = M_{ff}^{-1}(r_f - s\,\ddot\theta)`. ``linear=True`` drops the terms of second
order in the state (the model linearized at rest, :meth:`LagrangeModel.linearize`'s A, B).
Tested against the numpy model it transcribes (``tests/controllers/test_optimal_model.py``).

The discrete map :meth:`OptimalControlModel.step` is classical Runge-Kutta (RK4) with a fixed
number of substeps, the torque held: what the solvers integrate between their nodes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from flexarm_env.model import ArmParameters
from flexarm_env.model.lagrange import LagrangeModel

from .casadi_import import casadi
from .reproduce import free_hub_frequencies

__all__ = ["OptimalControlModel", "substeps_for"]

#: RK4 substeps per period of the fastest mode in the direct transcription and the sampled
#: problem: RK4's relative error per period is about (omega h)^4 (omega h) / 120, 3e-4 at
#: 12 substeps (omega h = 2 pi / 12).
SUBSTEPS_PER_PERIOD = 12
#: ... and in the switching-time refinement, whose t_f and switches are the reported ones:
#: 48 substeps, 1e-6 per period.
REFINE_SUBSTEPS_PER_PERIOD = 48


class OptimalControlModel:
    """The Lagrange ODE of ``params`` (its modes, stiffening and damping) as CasADi functions.

    Parameters
    ----------
    params : ArmParameters
        The arm (the controller's own model): ``n_modes`` clamped-mass modes.
    linear : bool, optional
        The model linearized at rest (default False: the full nonlinear model).
    basis : ArmParameters, optional
        The arm whose payload defines the clamped-mass modes (default: ``params``), as
        FlexArm-v0 keeps its nominal arm's modes while the payload varies: a model of
        another payload in the env's coordinates.

    Attributes
    ----------
    n_modes : int
    n_states : int
        ``2 (1 + n_modes)``.
    tip_shape : (n_modes,) ndarray
        Tip deflection per modal coordinate [-]: ``w_tip = tip_shape @ q``.
    frequencies : (n_modes,) ndarray
        Natural frequencies of the free-hub arm linearized at rest [Hz].
    rigid_inertia : float
        Inertia of the rigid arm about the joint [kg m^2].
    """

    def __init__(self, params: ArmParameters, linear: bool = False, basis: ArmParameters | None = None):
        ca = casadi()
        self.params = params
        self.basis = params if basis is None else basis
        self.linear = bool(linear)
        lag = LagrangeModel(params, self.basis)
        self.lagrange = lag
        n = self.n_modes = params.n_modes
        self.n_states = 2 * (1 + n)
        self.tip_shape = np.asarray(lag.tip_shape, dtype=float)
        self.rigid_inertia = params.rigid_inertia
        self.frequencies = free_hub_frequencies(lag)

        Minv = np.linalg.inv(lag.M_ff)
        s = lag.s
        x = ca.SX.sym("x", self.n_states)
        u = ca.SX.sym("u")
        q, w_, v = x[1 : n + 1], x[n + 1], x[n + 2 :]
        MG, K, C = ca.DM(lag.MG), ca.DM(lag.K), ca.DM(lag.C)
        r_f = -ca.mtimes(K, q) - ca.mtimes(C, v)
        r_0 = u
        inertia = lag.J0 - float(s @ Minv @ s)
        if not self.linear:
            r_f = r_f + w_**2 * ca.mtimes(MG, q)
            r_0 = r_0 - 2 * w_ * ca.dot(q, ca.mtimes(MG, v))
            inertia = inertia + ca.dot(q, ca.mtimes(MG, q))
        sMinv = ca.DM(s @ Minv)
        theta_dd = (r_0 - ca.dot(sMinv, r_f)) / inertia
        q_dd = ca.mtimes(ca.DM(Minv), r_f - ca.DM(s) * theta_dd)
        xdot = ca.vertcat(x[n + 1 :], theta_dd, q_dd)
        self.ode = ca.Function("ode", [x, u], [xdot], ["x", "u"], ["xdot"])
        self.tip = ca.Function("tip", [x], [ca.dot(ca.DM(self.tip_shape), q)], ["x"], ["w_tip"])
        self._steps = {}

    def substeps(self, h: float, per_period: int = None) -> int:
        """RK4 substeps for an interval of ``h`` seconds: ``per_period`` (default
        :data:`SUBSTEPS_PER_PERIOD`) per period of the fastest mode."""
        return substeps_for(h, float(self.frequencies[-1]), per_period or SUBSTEPS_PER_PERIOD)

    def step(self, substeps: int, free_duration: bool = True):
        """The RK4 map over one interval, the torque held.

        Returns the CasADi function ``F(x, u, h) -> (x_next, tips)``: the state after ``h`` [s]
        in ``substeps`` equal substeps, and the tip deflection [m] at the end of every
        substep (``(substeps,)``), where a tip bound is enforced.
        """
        key = int(substeps)
        if key in self._steps:
            return self._steps[key]
        ca = casadi()
        # SX: the substeps inline into one expression graph, whose derivatives (the solvers'
        # Jacobians and Hessians) cost a fraction of a graph of calls (MX)
        x = ca.SX.sym("x", self.n_states)
        u = ca.SX.sym("u")
        h = ca.SX.sym("h")
        dt = h / key
        xs = x
        tips = []
        for _ in range(key):
            k1 = self.ode(xs, u)
            k2 = self.ode(xs + dt / 2 * k1, u)
            k3 = self.ode(xs + dt / 2 * k2, u)
            k4 = self.ode(xs + dt * k3, u)
            xs = xs + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            tips.append(self.tip(xs))
        F = ca.Function(f"rk4_{key}", [x, u, h], [xs, ca.vertcat(*tips)], ["x", "u", "h"], ["x_next", "tips"])
        self._steps[key] = F
        return F

    def rest_state(self, theta: float) -> np.ndarray:
        """The state at rest, undeformed, at joint angle ``theta`` [rad]."""
        x = np.zeros(self.n_states)
        x[0] = theta
        return x

    def xdot(self, x, u) -> np.ndarray:
        """dx/dt at a numeric state and torque (for tests and simulation)."""
        return np.asarray(self.ode(np.asarray(x, float), float(u))).ravel()


def substeps_for(h: float, highest_frequency: float, per_period: int = SUBSTEPS_PER_PERIOD) -> int:
    """Substeps of an interval ``h`` [s], each at most 1/``per_period`` of the fastest period."""
    return max(1, math.ceil(h * highest_frequency * per_period))


def model_key(params: ArmParameters, linear: bool) -> dict:
    """Everything about the model that determines a solution (for the solution cache)."""
    return {**dataclasses.asdict(params), "linear": bool(linear)}
