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
target at rest.

**Payload identification.** A plan is only as good as its model: a minimum-time slew is
tuned to the arm's inertia and first mode, and tracked on an arm 0.2 kg heavier it
overshoots by 7 % and settles 0.8 s late (a fixed feedback cannot make up for a
feedforward that is wrong by a third). With ``payloads`` (default 0 to 0.3 kg by 0.05),
the controller applies the nominal plan's first ``identify_time`` (default 25 ms) open loop,
and plans the slew of each candidate payload, in the nominal model's mode coordinates (the
env's), as the minimum-time continuation of that common opening. The state the opening
leaves then tells the payload: the candidate whose plan passes nearest the measurement
(weighted as in Q) is kept for the rest of the episode (the policy state's third column),
its plan and gains tracked from there on. Nothing but observations is used; the estimate is
per episode.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg

from flexarm_env.tasks.observation import ObservationSpec
from flexarm_env.tasks.slew import DEFAULT_MAX_TORQUE
from flexarm_env.validation import duration, steps_in

from ..one_link import OneLinkController
from .casadi_import import casadi
from .model import OptimalControlModel
from .time_optimal import InfeasibleSlewError, SolveError, sampled_substeps, solve_time_optimal

__all__ = ["TimeOptimalTracking", "tracking_weights", "DEFAULT_PAYLOADS"]

#: Candidate payloads of the identification [kg]: FlexArm-v0's evaluation range.
DEFAULT_PAYLOADS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3)


def tracking_weights(model: OptimalControlModel, angle=0.05, tip=5e-3, rate=2.0, tip_rate=0.5,
                     torque=DEFAULT_MAX_TORQUE):
    """Bryson's rule: Q, R with the acceptable size of each state component and of the torque.

    The modal coordinates are weighted through the tip deflection they cause (each mode as
    if it alone deflected the tip by ``tip`` [m]); rates alike with ``tip_rate`` [m/s]. The
    torque's acceptable size is ``torque`` [N m], the torque limit (default FlexArm-v0's
    ``max_torque``; the controller passes its own).
    The defaults were chosen on FlexArm-v0's payload sweep and noise cases: the plan's
    feedforward does the slew, the feedback only corrects, and gains 5 to 10 times higher
    (angle 0.01 rad, rate 0.1 rad/s) settle no faster while turning observation noise into
    torque chatter (3.5 N m at noise 0.001 without the filter) and leaving the unloaded
    arm (its second mode stiffer than the model's) in a 0.14 N m limit cycle.
    """
    n = model.n_modes
    shape = np.maximum(np.abs(model.tip_shape), 0.05)
    q = np.concatenate([[1 / angle**2], (shape / tip) ** 2, [1 / rate**2], (shape / tip_rate) ** 2])
    return np.diag(q[: 2 * (n + 1)]), np.array([[1 / torque**2]])


@dataclasses.dataclass(frozen=True)
class Plan:
    """A sampled slew and its TV-LQR: states (N+1, nx), torques (N,), gains (N, nx), costs (N+1, nx, nx)."""

    slew: object
    states: np.ndarray
    torques: np.ndarray
    gains: np.ndarray
    costs: np.ndarray


class TimeOptimalTracking(OneLinkController):
    """Track the sampled minimum-time slew with a time-varying LQR (see the module docstring).

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`~controllers.one_link.OneLinkController` (target, initial angle, ``max_torque``,
        ``params``, ``observation_spec``, ``control_dt``, ``model``).
    tip_bound : float or None, optional
        Bound on the planned tip deflection [m] (default 0.05; None: unbounded, 97 mm for
        the paper's arm).
    torque_margin : float, optional
        Share of ``max_torque`` the plan may use, in (0, 1] (default 0.9).
    feedback : bool, optional
        False: the plan's torque alone, open loop (default True).
    payloads : sequence of float or None, optional
        Candidate payload masses [kg] to identify among (default :data:`DEFAULT_PAYLOADS`);
        None: the nominal model's plan only.
    identify_time : float, optional
        When the payload is identified [s] (default 0.025), a whole number of control
        periods within the plan's first, full-torque arc.
    measurement_noise : float or None, optional
        The observation noise the Kalman filter assumes, in observation units (as
        FlexArm-v0's ``observation_noise``; default 0.003); None: no filter, the measured
        state is used as it is.
    process_noise : float, optional
        The filter's process noise per period, relative to the measurement noise, of the
        joint and the first mode (default 0.1).
    higher_mode_process_noise : float, optional
        The same for the second and higher modes (default 10: their measurements are
        trusted over the model, whose higher frequencies are the least certain; a filter
        that trusts its model there turns a 10 % error in EI into a 14 N m limit cycle).
    weights : dict, optional
        Keyword arguments of :func:`tracking_weights`.
    solver_options : dict, optional
        Options of :func:`~.time_optimal.solve_time_optimal`.
    """

    name = "time-optimal + TV-LQR"
    #: ``last_info`` (and NMPC's warm start) is one environment's: ``flexarm evaluate`` runs
    #: this policy env by env, so that every fallback is counted.
    batched = False

    def __init__(self, *args, tip_bound: float | None = 0.05, torque_margin: float = 0.9, feedback: bool = True,
                 payloads=DEFAULT_PAYLOADS, identify_time: float = 0.025, measurement_noise: float | None = 0.003,
                 process_noise: float = 0.1, higher_mode_process_noise: float = 10.0, weights: dict | None = None,
                 solver_options=None, **kwargs):
        super().__init__(*args, **kwargs)
        for name, v in (("measurement_noise", measurement_noise), ("process_noise", process_noise),
                        ("higher_mode_process_noise", higher_mode_process_noise)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < 1e3):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        self.measurement_noise = None if measurement_noise is None else float(measurement_noise)
        self.process_noise = float(process_noise)
        self.higher_mode_process_noise = float(higher_mode_process_noise)
        if isinstance(torque_margin, bool) or not (isinstance(torque_margin, (int, float)) and 0 < torque_margin <= 1):
            raise ValueError(f"torque_margin must be in (0, 1], got {torque_margin!r}")
        if tip_bound is not None and (isinstance(tip_bound, bool) or not isinstance(tip_bound, (int, float))
                                      or not (math.isfinite(tip_bound) and tip_bound > 0)):
            raise ValueError(f"tip_bound must be None or a positive length [m], got {tip_bound!r}")
        self.tip_bound = tip_bound
        self.torque_margin = float(torque_margin)
        self.feedback = bool(feedback)
        if not self.feedback:
            self.name = "time-optimal (open loop)"
        self.solver_options = solver_options
        nominal = self.model.params
        spec = self.observation_spec
        if spec is not None and spec.n_modes != nominal.n_modes:
            raise ValueError(f"the controller's model has {nominal.n_modes} modes but the env observes {spec.n_modes}: "
                             f"pass params=ArmParameters(n_modes={spec.n_modes})")
        self.ocp = OptimalControlModel(nominal)
        self.Q, self.R = tracking_weights(self.ocp, **({"torque": self.max_torque} | (weights or {})))
        if payloads is None:
            self.payloads = ()
        else:
            self.payloads = tuple(float(m) for m in payloads)
            if (not self.payloads or list(self.payloads) != sorted(set(self.payloads))
                    or not all(math.isfinite(m) and 0 <= m <= 1e6 for m in self.payloads)):
                raise ValueError(f"payloads must be None or increasing masses in [0, 1e6] kg, got {payloads!r}")
        self.identify_index = steps_in(duration(identify_time, "identify_time"), self.control_dt, "identify_time",
                                       "control_dt")
        self._models = {None: self.ocp}
        for j, m in enumerate(self.payloads):
            self._models[j] = OptimalControlModel(dataclasses.replace(nominal, payload_mass=m), basis=nominal)
        self._plans = {}
        self._stationary = {}
        self._linearizations = {}
        self._kalman = {}
        self._predictors = {}
        self._blends = {}
        self.last_info = {}
        self._sigma = (self.measurement_noise or 1.0) * self._measurement_scales()
        # policy state: time, initial angle, candidate, last torque, estimate (nx), evidence (one per candidate)
        self.state_size = 4 + self.ocp.n_states + len(self.payloads)
        self.memory = np.full(self.state_size - 2, np.nan)

    @property
    def plan_torque(self) -> float:
        """The torque bound of the plan [N m]."""
        return self.torque_margin * self.max_torque

    def plan(self, step: float, candidate=None) -> Plan:
        """The plan of the slew by |step| [rad] for a candidate payload (index; None: nominal,
        from rest; a candidate: the continuation of the nominal plan's opening)."""
        key = (round(abs(step), 12), candidate)
        if key not in self._plans:
            model = self._models[candidate]
            opening = () if candidate is None else self.plan(step).torques[: self.identify_index]
            kw = dict(control_dt=self.control_dt, options=self.solver_options, basis=model.basis, opening=opening)
            try:
                slew = solve_time_optimal(abs(step), self.plan_torque, model.params, tip_bound=self.tip_bound, **kw)
            except (InfeasibleSlewError, SolveError):
                if candidate is None or self.tip_bound is None:
                    raise
                # a heavy payload may leave the bound behind within the opening: plan it unbounded
                slew = solve_time_optimal(abs(step), self.plan_torque, model.params, tip_bound=None, **kw)
            gains, costs = self._gains(candidate, slew.states, slew.torques)
            self._plans[key] = Plan(slew, slew.states, slew.torques, gains, costs)
        return self._plans[key]

    def _linearization(self, candidate=None):
        if candidate not in self._linearizations:
            ca = casadi()
            model = self._models[candidate]
            F = model.step(sampled_substeps(model, self.control_dt))
            x = ca.SX.sym("x", model.n_states)
            u = ca.SX.sym("u")
            xn = F(x, u, self.control_dt)[0]
            self._linearizations[candidate] = ca.Function("AB", [x, u], [ca.jacobian(xn, x), ca.jacobian(xn, u)])
        return self._linearizations[candidate]

    def stationary_gain(self, candidate=None):
        """The DARE gain and cost about rest (any angle: the model is invariant to it)."""
        if candidate not in self._stationary:
            AB = self._linearization(candidate)
            A, B = (np.asarray(m) for m in AB(np.zeros(self.ocp.n_states), 0.0))
            P = scipy.linalg.solve_discrete_are(A, B, self.Q, self.R)
            K = np.linalg.solve(self.R + B.T @ P @ B, B.T @ P @ A)
            self._stationary[candidate] = (K.ravel(), P)
        return self._stationary[candidate]

    def _gains(self, candidate, states, torques):
        AB = self._linearization(candidate)
        _, P = self.stationary_gain(candidate)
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

    # -- state estimation and identification ---------------------------------------------------------
    def _measurement_scales(self) -> np.ndarray:
        """Per state component, its observation scale (the size of one observation unit)."""
        spec = self.observation_spec or ObservationSpec.for_arm(self.model.params, self.max_torque)
        n = self.ocp.n_modes
        sc = spec.scales
        return np.concatenate([[sc[0]], sc[2 : 2 + n], [sc[1]], sc[2 + n : 2 + 2 * n]])

    def kalman_gain(self, candidate=None) -> np.ndarray:
        """The steady-state Kalman gain L (nx, nx) of the full-state measurement about rest:
        measurement noise ``measurement_noise`` observation units per component, process
        noise ``process_noise`` times that per period."""
        if candidate not in self._kalman:
            AB = self._linearization(candidate)
            A = np.asarray(AB(np.zeros(self.ocp.n_states), 0.0)[0])
            V = np.diag(self._sigma**2)
            n = self.ocp.n_modes
            relative = np.full(2 * (n + 1), self.process_noise)
            relative[2 : n + 1] = relative[n + 3 :] = self.higher_mode_process_noise  # modes 2..n, and their rates
            W = np.diag((relative * self._sigma) ** 2)
            P = scipy.linalg.solve_discrete_are(A.T, np.eye(A.shape[0]), W, V)  # predicted covariance
            self._kalman[candidate] = P @ np.linalg.inv(P + V)
        return self._kalman[candidate]

    def _step_model(self, candidate):
        if candidate not in self._predictors:
            model = self._models[candidate]
            self._predictors[candidate] = model.step(sampled_substeps(model, self.control_dt))
        return self._predictors[candidate]

    def estimate(self, step: float, x: np.ndarray, k: int):
        """(plan, candidate, state estimate) at period ``k`` from the measurement ``x``.

        Updates :attr:`memory`: the identification's evidence during the opening, the
        candidate at its end, and the Kalman filter's estimate (predicted with the
        candidate's model from the torque applied last period)."""
        mem = self.memory
        n_c, nx = len(self.payloads), self.ocp.n_states
        position = None if (not self.payloads or math.isnan(mem[0])) else float(mem[0])
        j = self._estimate_key(position)
        if self.payloads and j is None and k <= self.identify_index:
            # evidence for each candidate: its plan passes the measurement (noise-weighted least squares)
            ev = mem[2 + nx : 2 + nx + n_c]
            if k == 0 or np.isnan(ev).any():
                ev[:] = 0.0
            for c in range(n_c):
                states = self.plan(step, c).states
                e = (x - states[min(k, states.shape[0] - 1)]) / self._sigma
                ev[c] += float(e @ e)
            if k == self.identify_index:
                position = self._position(step, ev, x, k)
                j = self._estimate_key(position)
                mem[0] = position
        xhat = mem[2 : 2 + nx]
        if self.measurement_noise is None:
            xhat[:] = x
        elif k == 0 or np.isnan(xhat).any() or math.isnan(mem[1]):
            xhat[:] = x
        else:
            prior = np.asarray(self._step_model(j)(xhat, float(mem[1]), self.control_dt)[0]).ravel()
            xhat[:] = prior + self.kalman_gain(j) @ (x - prior)
        plan = self.plan(step, j) if position is None else self.blended_plan(step, position)
        return plan, self._estimate_key(position), xhat.copy()

    def _estimate_key(self, position):
        """The model of the identified payload itself (between grid points too), for the
        filter and the stationary gain: a key of :attr:`_models`, created on first use."""
        if position is None:
            return None
        lo = min(int(np.floor(position)), len(self.payloads) - 1)
        hi = min(lo + 1, len(self.payloads) - 1)
        mass = self.payloads[lo] + (position - lo) * (self.payloads[hi] - self.payloads[lo])
        key = ("payload", round(mass, 4))
        if key not in self._models:
            nominal = self.model.params
            self._models[key] = OptimalControlModel(dataclasses.replace(nominal, payload_mass=key[1]), basis=nominal)
        return key

    def _position(self, step, evidence, x, k) -> float:
        """The payload's place on the candidate grid (fractional index): the candidate of the
        least evidence, moved toward its better neighbour by projecting the measured state
        onto the segment between the two candidates' states (noise-weighted)."""
        c = int(np.argmin(evidence))
        neighbours = [n for n in (c - 1, c + 1) if 0 <= n < evidence.size]
        if not neighbours:
            return float(c)
        xc = self.plan(step, c).states[k]
        best = 0.0
        for n in neighbours:  # the side the measurement lies toward
            d = (self.plan(step, n).states[k] - xc) / self._sigma
            w = float(np.clip(((x - xc) / self._sigma) @ d / max(d @ d, 1e-300), 0.0, 1.0))
            if w > abs(best):
                best = w * (n - c)
        return c + best

    def blended_plan(self, step: float, position: float) -> Plan:
        """The plan at a fractional candidate ``position``: the two neighbouring candidates'
        plans interpolated (states, torques, gains, costs; the shorter one held at rest), a
        payload between the grid's taken for what it is rather than for the nearer one."""
        lo = int(np.floor(position))
        w = position - lo
        if w < 1e-3 or lo + 1 >= len(self.payloads):
            return self.plan(step, lo)
        key = (round(abs(step), 12), round(position, 3))
        if key not in self._blends:
            a, b = self.plan(step, lo), self.plan(step, lo + 1)
            N = max(a.torques.size, b.torques.size)

            def padded(p, j):
                K, P = self.stationary_gain(j)
                extra = N - p.torques.size
                return (np.vstack([p.states, np.repeat(p.states[-1:], extra, 0)]),
                        np.concatenate([p.torques, np.zeros(extra)]),
                        np.vstack([p.gains, np.repeat(K[None], extra, 0)]),
                        np.concatenate([p.costs, np.repeat(P[None], extra, 0)]))

            pa, pb = padded(a, lo), padded(b, lo + 1)
            mix = [(1 - w) * u + w * v for u, v in zip(pa, pb)]
            self._blends[key] = Plan(a.slew if w < 0.5 else b.slew, *mix)
        return self._blends[key]

    def record(self, u: float) -> None:
        """Remember the torque [N m, the slew's sign] applied this period, for the filter."""
        self.memory[1] = min(max(u, -self.max_torque), self.max_torque)

    @property
    def identified_payload(self):
        """The payload [kg] the current run (or env) was identified with, or None."""
        if not self.payloads or math.isnan(self.memory[0]):
            return None
        return self._estimate_key(float(self.memory[0]))[1]

    def tracking_torque(self, plan, k, j, xhat) -> float:
        """The TV-LQR law [N m, the slew's sign] at period ``k`` from the estimate ``xhat``."""
        if self.payloads and k < self.identify_index:
            return float(plan.torques[k])  # the opening, open loop: the identification knows what was applied
        if k < plan.torques.size:
            return float(plan.torques[k] - (plan.gains[k] @ (xhat - plan.states[k]) if self.feedback else 0.0))
        K, _ = self.stationary_gain(j)
        return float(-K @ (xhat - plan.states[-1])) if self.feedback else 0.0

    def period(self, t: float) -> int:
        """The control period ``t`` [s] starts; ValueError if ``t`` is not a whole number of
        periods (the plan, the filter and the identification are per period: run the law
        with ``simulate(..., control_dt=controller.control_dt)``)."""
        if t == 0.0:
            return 0
        try:
            return steps_in(t, self.control_dt, "t", "control_dt")
        except ValueError as e:
            raise ValueError(f"{self.name} is sampled every control_dt = {self.control_dt:g} s, called at t = {t!r} s "
                             f"({e}): run it with simulate(..., control_dt=controller.control_dt)") from None

    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        """Joint torque [N m] before saturation: the plan's torque plus the TV-LQR correction."""
        step = target - initial_angle
        if step == 0.0:
            K, _ = self.stationary_gain()
            x = np.concatenate([[theta - target], q, [theta_dot], q_dot])
            return float(-K @ x) if self.feedback else 0.0
        sign = math.copysign(1.0, step)
        x = sign * np.concatenate([[theta - initial_angle], q, [theta_dot], q_dot])
        k = self.period(t)
        try:
            plan, j, xhat = self.estimate(abs(step), x, k)
        except (SolveError, InfeasibleSlewError, RuntimeError) as e:
            return sign * self.without_plan(x, abs(step), e)
        u = self.tracking_torque(plan, k, j, xhat)
        self.last_info = {"plan_status": "ok", "plan_fallback": False}
        self.record(u)
        return sign * u

    def without_plan(self, x, step, error) -> float:
        """The documented safe torque [N m, the slew's sign] when no plan can be solved: the
        stationary LQR toward the target at rest (a saturated regulator, no feedforward);
        reported in :attr:`last_info` (``plan_status``, ``plan_fallback``), never raised."""
        K, _ = self.stationary_gain()
        self.last_info = {"plan_status": f"no plan: {type(error).__name__}: {error}", "plan_fallback": True}
        u = float(-K @ (x - self.ocp.rest_state(step)))
        self.record(u)
        return u
