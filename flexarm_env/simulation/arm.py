"""The one-link arm as a physics object with named read-outs, in either formulation.

:class:`MBDArm` integrates the multibody DAE (hub, beam, payload assembled from bodies and
joints) with Newmark, HHT or generalized-alpha; :class:`LagrangeArm` integrates the
reduced Lagrange ODE with :func:`scipy.integrate.solve_ivp`. Both hold the joint torque
constant over each :meth:`step` (zero-order hold) and expose the same read-outs, so a
controller, the environment or a comparison never needs to know which one it drives.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import SimulationError
from ..model.arms import ArmParameters
from ..model.chain import chain_arm
from ..model.lagrange import LagrangeModel
from ..validation import flag, integer, real, time_step
from .simulator import MBDSimulator

__all__ = ["ArmCoordinates", "ArmState", "MBDArm", "LagrangeArm", "make_arm", "ODE_METHODS"]

ODE_METHODS = ("RK45", "DOP853", "RK23", "Radau", "BDF", "LSODA")
#: solve_ivp's tolerances: rtol from 100 machine epsilons (below, solve_ivp raises it with
#: a warning) to 0.1 (a 10 % error is no solution); atol [rad, m] at most 0.1 as well.
RTOL_RANGE = (100 * np.finfo(float).eps, 0.1)
ATOL_MAX = 0.1
#: Right-hand-side evaluations solve_ivp may spend per step of dt (two seconds of
#: computation; the paper's arm needs about ten): a solution that needs more is too stiff
#: for the method (use Radau, BDF or the MBD model) and fails with a SimulationError
#: instead of running for hours.
MAX_RHS_CALLS = 100_000
#: Largest magnitudes of an initial state: joint angle [rad] (1.6e5 turns; float64 still
#: resolves it to 1e-10 rad), joint rate [rad/s] (1e5 rpm, beyond any joint), modal
#: coordinate [m] (100 m, the longest beam; q_i is the peak deflection of mode i) and modal
#: rate [m/s] (twice the speed of sound in steel).
INITIAL_STATE_BOUNDS = {"theta": 1e6, "theta_dot": 1e4, "q": 100.0, "q_dot": 1e4}


def check_initial_state(n_modes: int, theta, theta_dot, q, q_dot):
    """Checked (theta, theta_dot, q, q_dot) of a reset; q, q_dot None or ``n_modes`` numbers."""
    b = INITIAL_STATE_BOUNDS
    theta = real("theta", theta, -b["theta"], b["theta"], unit="rad")
    theta_dot = real("theta_dot", theta_dot, -b["theta_dot"], b["theta_dot"], unit="rad/s")
    out = []
    for name, v in (("q", q), ("q_dot", q_dot)):
        if v is not None:
            try:
                v = np.array(v, dtype=float).reshape(n_modes)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be None or {n_modes} numbers, got {v!r}") from None
            if not np.all(np.abs(v) <= b[name]):  # also catches NaN
                raise ValueError(f"{name} must be finite and within +-{b[name]:g}, got {v.tolist()}")
        out.append(v)
    return theta, theta_dot, out[0], out[1]


class ArmState(NamedTuple):
    """What a controller sees: time [s], joint angle [rad] and rate [rad/s], modal
    coordinates [m] and rates [m/s]."""

    t: float
    theta: float
    theta_dot: float
    q: np.ndarray
    q_dot: np.ndarray


class ArmCoordinates(NamedTuple):
    """Where the arm's read-outs sit in its (q, qd) arrays (:meth:`MBDArm.state_arrays`), for
    compiled code (the task's observation and reward, the sensors)."""

    theta: int  # index of the joint angle [rad]
    modes: int  # index of the first of the n_modes modal coordinates [m]
    n_modes: int
    tip_shape: np.ndarray  # (n_modes,) mode shapes at the tip: tip deflection = tip_shape . q_f [m]
    tip_H: np.ndarray  # (n_modes, n_modes) foreshortening H(L) of the tip (zero without stiffening)


class _OverBudget(Exception):
    """solve_ivp spent its evaluations (see MAX_RHS_CALLS)."""


class MBDArm:
    """The multibody (DAE) one-link arm; ``integrator`` as in :class:`MBDSimulator`."""

    formulation = "mbd"

    def __init__(
        self,
        params: ArmParameters = ArmParameters(),
        integrator="hht",
        dt: float = 1e-3,
        newton_tol: float = 1e-10,
        merge_welds: bool = True,
        basis: ArmParameters | None = None,
    ):
        self.params = params
        self.system = chain_arm(params, merge_welds=flag("merge_welds", merge_welds), basis=basis)
        self.sim = MBDSimulator(self.system, integrator, dt, newton_tol)
        self.dt = self.sim.dt
        (self._link,) = params.chain().links
        self._theta = self.system.rotation_index(self._link)
        self._modes = self.system.modal_slice(self._link)
        self._tip = self.system.point_data(self._link, params.length)
        self._independent = [self._theta] + list(range(self._modes.start, self._modes.stop))
        self._u = np.zeros(1)
        self.coordinates = ArmCoordinates(self._theta, self._modes.start, params.n_modes, self._tip.S, self._tip.H)

    @property
    def integrator_name(self) -> str:
        return self.sim.integrator.name

    @property
    def modes(self):
        return self.system.beams[self._link].modes

    def state_arrays(self):
        return self.sim.q, self.sim.qd

    def accelerations(self) -> tuple[float, np.ndarray]:
        """(theta'', q_f'') of the last step (the integrator's accelerations)."""
        return float(self.sim.qdd[self._theta]), self.sim.qdd[self._modes].copy()

    def acceleration_array(self) -> np.ndarray:
        """Accelerations laid out like :meth:`state_arrays`."""
        return self.sim.qdd

    def reset(self, theta: float = 0.0, theta_dot: float = 0.0, q=None, q_dot=None) -> None:
        theta, theta_dot, q, q_dot = check_initial_state(self.params.n_modes, theta, theta_dot, q, q_dot)
        n = self.system.n_coordinates
        x = np.zeros(n)
        v = np.zeros(n)
        x[self._theta] = theta
        v[self._theta] = theta_dot
        if q is not None:
            x[self._modes] = q
        if q_dot is not None:
            v[self._modes] = q_dot
        self.sim.reset(x, v, independent=self._independent)

    def step(self, torque: float, n_steps: int = 1) -> None:
        """Hold ``torque`` [N m] over ``n_steps`` steps of ``dt``; on a SimulationError the
        state and ``t`` stay at the last good step (see :meth:`MBDSimulator.step`)."""
        if type(torque) is not float:
            torque = real("joint torque", torque, unit="N m")
        self._u[0] = torque
        self.sim.step(self._u, n_steps)

    @property
    def t(self) -> float:
        return self.sim.t

    def joint_angle(self) -> float:
        return float(self.sim.q[self._theta])

    def joint_rate(self) -> float:
        return float(self.sim.qd[self._theta])

    def modal_coordinates(self) -> np.ndarray:
        return self.sim.q[self._modes].copy()

    def modal_rates(self) -> np.ndarray:
        return self.sim.qd[self._modes].copy()

    def tip_deflection(self) -> float:
        """Transverse tip displacement in the hub frame, positive counter-clockwise [m]."""
        return float(self._tip.S @ self.sim.q[self._modes])

    def tip_position(self) -> np.ndarray:
        return self.system.point_position(self._link, self.params.length, self.sim.q)

    def multipliers(self) -> np.ndarray:
        """lambda: force of the ground on the hub at the joint, inertial frame [N]."""
        return self.sim.lam.copy()

    def constraint_residual(self) -> float:
        return self.sim.constraint_residual()

    def state(self) -> ArmState:
        q = self.sim.q
        v = self.sim.qd
        return ArmState(self.t, float(q[self._theta]), float(v[self._theta]), q[self._modes].copy(),
                        v[self._modes].copy())


class LagrangeArm:
    """The Lagrange (ODE) one-link arm, integrated by ``solve_ivp`` between torque holds."""

    formulation = "lagrange"

    def __init__(
        self,
        params: ArmParameters = ArmParameters(),
        method: str = "RK45",
        dt: float = 1e-3,
        rtol: float = 1e-8,
        atol: float = 1e-10,
        basis: ArmParameters | None = None,
    ):
        if method not in ODE_METHODS:
            raise ValueError(f"unknown ODE method {method!r}; use one of {ODE_METHODS}")
        self.params = params
        self.model = LagrangeModel(params, basis)
        self.method = method
        self.dt = time_step(dt)
        self.rtol = real("rtol", rtol, *RTOL_RANGE)
        self.atol = real("atol", atol, 0.0, ATOL_MAX, unit="rad or m")
        n = params.n_modes
        self._n = n
        self._tip_H = self.model.beam.slope_integral(params.length) if params.geometric_stiffening else np.zeros((n, n))
        self.coordinates = ArmCoordinates(0, 1, n, self.model.tip_shape, self._tip_H)
        self.reset()

    @property
    def integrator_name(self) -> str:
        return self.method

    @property
    def modes(self):
        return self.model.beam.modes

    def state_arrays(self):
        n = self._n
        return self._x[: n + 1], self._x[n + 1 :]

    def accelerations(self) -> tuple[float, np.ndarray]:
        zdd = self.model.accelerations(self._x, self._torque)
        return float(zdd[0]), zdd[1:]

    def acceleration_array(self) -> np.ndarray:
        return self.model.accelerations(self._x, self._torque)

    def reset(self, theta: float = 0.0, theta_dot: float = 0.0, q=None, q_dot=None) -> None:
        theta, theta_dot, q, q_dot = check_initial_state(self._n, theta, theta_dot, q, q_dot)
        n = self._n
        self._x = np.zeros(2 * (n + 1))
        self._x[0] = theta
        self._x[n + 1] = theta_dot
        if q is not None:
            self._x[1 : n + 1] = q
        if q_dot is not None:
            self._x[n + 2 :] = q_dot
        self._steps = 0
        self._torque = 0.0

    def step(self, torque: float, n_steps: int = 1) -> None:
        """Hold ``torque`` [N m] over ``n_steps`` steps of ``dt``; on a SimulationError the
        state, ``t`` and the torque behind :meth:`accelerations` stay at the last good step."""
        if type(torque) is not float:
            torque = real("joint torque", torque, unit="N m")
        if not math.isfinite(torque):
            raise ValueError(f"joint torque must be finite, got {torque!r}")
        if type(n_steps) is not int or n_steps < 0:
            n_steps = integer("n_steps", n_steps, 0)
        if n_steps == 0:
            self._torque = torque
            return
        t0 = self.t
        t1 = t0 + n_steps * self.dt
        budget = MAX_RHS_CALLS * n_steps
        calls = 0

        def rhs(t, x, tau):
            nonlocal calls
            calls += 1
            if calls > budget:
                raise _OverBudget
            return self.model.rhs(t, x, tau)

        try:
            with np.errstate(over="ignore", invalid="ignore"):  # a diverging solution fails below
                sol = solve_ivp(rhs, (t0, t1), self._x, method=self.method, args=(torque,), rtol=self.rtol,
                                atol=self.atol)
        except _OverBudget:
            raise SimulationError(f"solve_ivp ({self.method}) needed more than {budget} evaluations", t1) from None
        if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            raise SimulationError(f"solve_ivp ({self.method}) failed: {sol.message}", t1)
        self._torque = torque
        self._x = sol.y[:, -1]
        self._steps += n_steps

    @property
    def t(self) -> float:
        return self._steps * self.dt

    def joint_angle(self) -> float:
        return float(self._x[0])

    def joint_rate(self) -> float:
        return float(self._x[self._n + 1])

    def modal_coordinates(self) -> np.ndarray:
        return self._x[1 : self._n + 1].copy()

    def modal_rates(self) -> np.ndarray:
        return self._x[self._n + 2 :].copy()

    def tip_deflection(self) -> float:
        return self.model.tip_deflection(self._x[1 : self._n + 1])

    def tip_position(self) -> np.ndarray:
        q = self._x[1 : self._n + 1]
        u = np.array([self.params.length - 0.5 * q @ self._tip_H @ q, self.model.tip_shape @ q])
        c, s = math.cos(self._x[0]), math.sin(self._x[0])
        return np.array([c * u[0] - s * u[1], s * u[0] + c * u[1]])

    def multipliers(self) -> np.ndarray:
        return np.zeros(0)

    def constraint_residual(self) -> float:
        return 0.0

    def state(self) -> ArmState:
        n = self._n
        return ArmState(self.t, float(self._x[0]), float(self._x[n + 1]), self._x[1 : n + 1].copy(),
                        self._x[n + 2 :].copy())


def make_arm(model: str = "mbd", integrator=None, dt: float = 1e-3, params: ArmParameters = ArmParameters(), **kwargs):
    """An :class:`MBDArm` (``integrator`` 'hht', 'newmark', 'generalized-alpha') or a
    :class:`LagrangeArm` (``integrator`` a solve_ivp method, 'RK45' by default)."""
    if not isinstance(params, ArmParameters):
        raise ValueError(f"params must be an ArmParameters, got {params!r}")
    basis = kwargs.get("basis")
    if basis is not None and not isinstance(basis, ArmParameters):
        raise ValueError(f"basis must be None or an ArmParameters, got {basis!r}")
    if model == "mbd":
        return MBDArm(params, "hht" if integrator is None else integrator, dt, **kwargs)
    if model == "lagrange":
        return LagrangeArm(params, "RK45" if integrator is None else integrator, dt, **kwargs)
    raise ValueError(f"unknown model {model!r}; use 'mbd' or 'lagrange'")
