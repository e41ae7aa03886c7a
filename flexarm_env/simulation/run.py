"""One function for a whole run: the one-link arm in either formulation, or any assembled system.

:func:`simulate` records every step. The input is a constant, a function of time
``torque(t)`` (sampled at every integration step, held over it or, with
``interpolation="linear"``, seen by each step's equation at its end; or sampled every
``control_dt`` and held), or a feedback law ``torque(t, state)`` (sampled every
``control_dt`` and held in between). On the multibody
model the steps between samples run in one compiled call that also records them
(:meth:`~flexarm_env.simulation.MBDSimulator.advance_recorded`), so a run costs little more
than its compiled steps (``benchmarks/bench_simulator.py`` measures it side by side).
"""

from __future__ import annotations

import collections
import dataclasses
import inspect
import math
from typing import NamedTuple

import numpy as np

from ..model.arms import ArmParameters
from ..model.system import MultibodySystem
from ..validation import MAX_SUBSTEPS, duration, real, steps_in, time_step
from .arm import ArmState, make_arm
from .simulator import MBDSimulator, Recording

__all__ = ["simulate", "SimulationResult", "SystemResult", "SystemState", "MAX_SAMPLES"]

#: Most steps one call records: every array holds a sample per step, 10 million samples
#: are about 1 GB of results with 8 modes (run an arm object directly for longer runs).
MAX_SAMPLES = 10_000_000
INITIAL_STATE_KEYS = ("theta", "theta_dot", "q", "q_dot")
INTERPOLATIONS = ("hold", "linear")


@dataclasses.dataclass
class SimulationResult:
    """Time series sampled every ``dt``; ``torque[k]`` is held over [t[k], t[k+1])."""

    t: np.ndarray  # [s]
    theta: np.ndarray  # [rad]
    theta_dot: np.ndarray  # [rad/s]
    q: np.ndarray  # (N, n_modes) [m]
    q_dot: np.ndarray  # (N, n_modes) [m/s]
    tip_deflection: np.ndarray  # [m]
    torque: np.ndarray  # [N m]
    lam: np.ndarray | None  # (N, n_constraints) [N], MBD only
    constraint_residual: np.ndarray | None  # MBD only
    model: str
    integrator: str
    dt: float
    params: ArmParameters


class SystemState(NamedTuple):
    """What a feedback law on an assembled system sees: time [s], q and qd (views: copy to keep)."""

    t: float
    q: np.ndarray
    qd: np.ndarray


@dataclasses.dataclass
class SystemResult:
    """A run of an assembled system, every ``dt``; ``input[k]`` is held over [t[k], t[k+1]).

    ``result["beam.theta"]`` is a coordinate's series by name (``system.coordinate_names``),
    ``readouts`` the named read-outs asked for, ``point(body, point)`` a point's (x, y).
    """

    t: np.ndarray  # (N,) [s]
    q: np.ndarray  # (N, n)
    qd: np.ndarray  # (N, n)
    qdd: np.ndarray  # (N, n)
    lam: np.ndarray  # (N, m) Lagrange multipliers
    input: np.ndarray  # (N, n_inputs) [N m]
    constraint_residual: np.ndarray  # (N,)
    readouts: dict
    system: MultibodySystem
    integrator: str
    dt: float

    def __getitem__(self, name: str) -> np.ndarray:
        return self.q[:, self.system.coordinate_index(name)]

    def point(self, body: str, point) -> np.ndarray:
        """(N, 2) inertial position of a body's point [m] (a beam: its axial coordinate)."""
        return np.array([self.system.point_position(body, point, q) for q in self.q])


def _input_kind(torque) -> str:
    """'constant', 'time' (torque(t)) or 'feedback' (torque(t, state))."""
    if not callable(torque):
        return "constant"
    try:
        inspect.signature(torque).bind(0.0, None)
    except TypeError:
        return "time"
    except ValueError:  # no signature (a builtin): a feedback law, as before
        return "feedback"
    return "feedback"


def _input_value(value, t: float, n_inputs: int, source: str) -> np.ndarray:
    """An input value from ``source`` (for the message), checked: ``n_inputs`` finite numbers [N m]."""
    if type(value) is float and n_inputs == 1 and math.isfinite(value):  # the common case, fast
        return np.full(1, value)
    if not isinstance(value, (str, bytes, bool)):
        try:
            u = np.asarray(value, dtype=float).reshape(n_inputs)
        except (TypeError, ValueError):
            pass
        else:
            if not np.all(np.isfinite(u)):
                raise ValueError(f"{source} gave {value!r} at t = {t:.6g} s; it must be finite")
            return u
    raise ValueError(f"{source} gave {value!r} at t = {t:.6g} s; it must be {n_inputs} number(s) [N m]")


def _run_recorded(sim: MBDSimulator, torque, kind: str, n_steps: int, hold: int, state_of, recording: Recording,
                  linear: bool = False):
    """Drive ``sim`` ``n_steps`` steps, recording rows 0..n_steps; returns the (n_steps + 1, na) inputs."""
    na = sim.system.n_inputs
    dt = sim.dt
    inputs = np.empty((n_steps + 1, na))
    if kind == "constant":
        inputs[:] = _input_value(torque, 0.0, na, "the constant torque")
        sim.advance_recorded_checked(inputs[:n_steps], recording, 0)
    elif kind == "time" and hold == 1:
        for k in range(n_steps + 1):
            t = k * dt
            inputs[k] = _input_value(torque(t), t, na, "the torque function")
        if linear:
            sim.advance_recorded_checked(inputs, recording, 0, linear=True)
        else:
            sim.advance_recorded_checked(inputs[:n_steps], recording, 0)
    elif kind == "time":  # sampled every control period, held
        for k0 in range(0, n_steps, hold):
            t = k0 * dt
            inputs[k0:k0 + hold] = _input_value(torque(t), t, na, "the torque function")
        sim.advance_recorded_checked(inputs[:n_steps], recording, 0)
        inputs[n_steps] = _input_value(torque(n_steps * dt), n_steps * dt, na, "the torque function")  # the last row
    else:
        for k0 in range(0, n_steps, hold):
            t = k0 * dt
            k1 = min(k0 + hold, n_steps)
            inputs[k0:k1] = _input_value(torque(t, state_of()), t, na, "the torque callable")
            sim.advance_recorded_checked(inputs[k0:k1], recording, k0)
        t = n_steps * dt
        inputs[n_steps] = _input_value(torque(t, state_of()), t, na, "the torque callable")
    _record_last(sim, recording, n_steps)
    return inputs


def _record_last(sim: MBDSimulator, recording: Recording, row: int) -> None:
    recording.q[row] = sim.q
    recording.qd[row] = sim.qd
    recording.qdd[row] = sim.qdd
    recording.lam[row] = sim.lam
    recording.residual[row] = sim.constraint_residual()


#: Arms kept between calls: assembling one (modes, bodies, joints) costs about 25 ms, the
#: compiled steps of a 2 s run about 4 ms. A run takes its arm out of the cache (a run in
#: another thread builds its own) and puts it back when it ends; it resets the arm first.
ARM_CACHE_SIZE = 8
_ARMS: collections.OrderedDict = collections.OrderedDict()


def _arm_key(model, integrator, dt, params, arm_options):
    try:
        key = (model, integrator, dt, params, tuple(sorted(arm_options.items())))
        hash(key)
    except TypeError:  # an unhashable option: not cached
        return None
    return key


def _take_arm(key, model, integrator, dt, params, arm_options):
    arm = _ARMS.pop(key, None) if key is not None else None
    return make_arm(model, integrator, dt, params, **arm_options) if arm is None else arm


def _return_arm(key, arm) -> None:
    if key is not None:
        _ARMS[key] = arm
        while len(_ARMS) > ARM_CACHE_SIZE:
            _ARMS.popitem(last=False)


def _check_run(t_final, dt, control_dt, kind, interpolation):
    t_final = duration(t_final, "t_final")
    dt = time_step(dt)
    n_steps = steps_in(t_final, dt, max_steps=MAX_SAMPLES - 1)
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation must be one of {INTERPOLATIONS}, got {interpolation!r}")
    if interpolation == "linear" and (kind != "time" or control_dt is not None):
        raise ValueError("interpolation='linear' is for a torque(t) function sampled at every integration step "
                         "(no control_dt); a feedback law and a control period hold their samples")
    control_dt = dt if control_dt is None else time_step(control_dt, "control_dt")
    hold = steps_in(control_dt, dt, "control_dt", max_steps=MAX_SUBSTEPS)
    return t_final, dt, n_steps, hold


def simulate(
    torque,
    t_final: float,
    model: str = "mbd",
    integrator: str | None = None,
    dt: float = 1e-3,
    params: ArmParameters = ArmParameters(),
    control_dt: float | None = None,
    initial_state: dict | None = None,
    system: MultibodySystem | None = None,
    readouts: dict | None = None,
    interpolation: str = "hold",
    **arm_options,
):
    """Simulate the one-link arm (or an assembled ``system``) from rest to ``t_final``.

    Parameters
    ----------
    torque : the input [N m]: a number (or, for a ``system``, ``n_inputs`` numbers);
        a function of time ``torque(t)``, sampled at every integration step (or every
        ``control_dt``, then held); or a feedback law ``torque(t, state)``, ``state`` an
        :class:`~flexarm_env.simulation.ArmState`
        (a :class:`SystemState` for a ``system``), sampled every ``control_dt`` (default
        ``dt``) and held in between (zero-order hold). A callable that accepts two
        arguments is a feedback law.
    model : ``"mbd"`` (multibody DAE) or ``"lagrange"`` (reduced ODE; the arm only).
    integrator : MBD: ``"hht"`` (default), ``"newmark"``, ``"generalized-alpha"``;
        Lagrange: a :func:`scipy.integrate.solve_ivp` method, ``"RK45"`` (default) or
        ``"DOP853"``; ``rtol``, ``atol`` go in ``arm_options``.
    dt : integration step (MBD) and sampling period [s]; must divide ``t_final``.
    initial_state : the arm: a dict with keys theta, theta_dot, q, q_dot; a ``system``:
        a dict with keys q, qd (``n_coordinates`` numbers each, assembled to the constraints).
    system : an assembled :class:`~flexarm_env.model.MultibodySystem` to run instead of
        the arm of ``params`` (``arm_options``: those of :class:`MBDSimulator`).
    readouts : for a ``system``: ``{name: f(t, q, qd)}``, evaluated at every recorded
        step into ``result.readouts[name]``
        (:func:`~flexarm_env.model.chain.chain_readouts` are a chain's).
    interpolation : for ``torque(t)`` sampled at every step (MBD): ``"hold"`` (default)
        holds each sample over its step (zero-order hold, as the env does: exact for a
        torque that is piecewise constant on the steps, first order in ``dt`` for a smooth
        one); ``"linear"`` has each step's equation at its end see the torque sampled there,
        the torque in effect linear over the step (second order for a smooth torque).

    Returns
    -------
    :class:`SimulationResult` for the arm, :class:`SystemResult` for a ``system``.

    ``t_final`` is at most :data:`~flexarm_env.validation.MAX_DURATION` and
    :data:`MAX_SAMPLES` steps, ``dt`` and ``control_dt`` are in
    [:data:`~flexarm_env.validation.MIN_STEP`, :data:`~flexarm_env.validation.MAX_STEP`]
    with at most :data:`~flexarm_env.validation.MAX_SUBSTEPS` steps per control period.
    Raises ``ValueError`` for a bad input and
    :class:`~flexarm_env.errors.SimulationError` if the integrator fails.
    """
    kind = _input_kind(torque)
    t_final, dt, n_steps, hold = _check_run(t_final, dt, control_dt, kind, interpolation)
    linear = interpolation == "linear"
    if system is not None:
        return _simulate_system(system, torque, kind, n_steps, hold, dt, model, integrator, initial_state, readouts,
                                linear, arm_options)
    if linear and model != "mbd":
        raise ValueError("interpolation='linear' is for the multibody model; the Lagrange model integrates the "
                         "torque(t) it is given")
    if readouts is not None:
        raise ValueError("readouts are for a system; the arm's result has its read-outs by name")
    if kind == "constant":
        torque = real("torque", torque, unit="N m")
    if initial_state is not None and not isinstance(initial_state, dict):
        raise ValueError(f"initial_state must be None or a dict with keys {INITIAL_STATE_KEYS}, got {initial_state!r}")
    unknown = set(initial_state or {}) - set(INITIAL_STATE_KEYS)
    if unknown:
        raise ValueError(f"unknown initial_state key(s) {sorted(unknown)}; use {INITIAL_STATE_KEYS}")
    key = _arm_key(model, integrator, dt, params, arm_options)
    arm = _take_arm(key, model, integrator, dt, params, arm_options)
    try:
        arm.reset(**(initial_state or {}))
        if arm.formulation == "mbd":
            return _simulate_mbd_arm(arm, torque, kind, n_steps, hold, dt, model, params, linear)
        return _simulate_lagrange_arm(arm, torque, kind, n_steps, hold, dt, model, params)
    finally:
        _return_arm(key, arm)


def _tip_deflection(q_modes: np.ndarray, tip_shape: np.ndarray) -> np.ndarray:
    """sum_i tip_shape[i] q_i per row, summed in mode order as the env's task code does, so
    that simulate() and FlexArm-v0's info["tip_deflection"] agree to the last bit."""
    tip = np.zeros(q_modes.shape[0])
    for i in range(q_modes.shape[1]):
        tip += tip_shape[i] * q_modes[:, i]
    return tip


def _simulate_mbd_arm(arm, torque, kind, n_steps, hold, dt, model, params, linear) -> SimulationResult:
    sim = arm.sim
    N = n_steps + 1
    rec = Recording.allocate(N, sim.system.n_coordinates, sim.system.n_constraints)
    inputs = _run_recorded(sim, torque, kind, n_steps, hold, arm.state, rec, linear)
    c = arm.coordinates
    modes = slice(c.modes, c.modes + c.n_modes)
    q_modes = rec.q[:, modes]
    return SimulationResult(
        t=np.arange(N) * dt,
        theta=rec.q[:, c.theta].copy(),
        theta_dot=rec.qd[:, c.theta].copy(),
        q=q_modes.copy(),
        q_dot=rec.qd[:, modes].copy(),
        tip_deflection=_tip_deflection(q_modes, c.tip_shape),
        torque=inputs[:, 0].copy(),
        lam=rec.lam,
        constraint_residual=rec.residual,
        model=model,
        integrator=arm.integrator_name,
        dt=dt,
        params=params,
    )


def _simulate_lagrange_arm(arm, torque, kind, n_steps, hold, dt, model, params) -> SimulationResult:
    n = params.n_modes
    N = n_steps + 1
    out = {
        "theta": np.empty(N), "theta_dot": np.empty(N), "q": np.empty((N, n)), "q_dot": np.empty((N, n)),
        "tip": np.empty(N), "torque": np.empty(N),
    }
    if kind == "constant":
        value = torque

        def law(t, state):
            return value
    elif kind == "time":  # held per step, or per control period

        def law(t, state):
            return torque(t)
    else:
        law = torque
    source = {"constant": "the constant torque", "time": "the torque function", "feedback": "the torque callable"}[kind]

    def torque_at(t: float) -> float:
        return float(_input_value(law(t, arm.state()), t, 1, source)[0])

    def record(k: int, tau: float) -> None:
        out["theta"][k] = arm.joint_angle()
        out["theta_dot"][k] = arm.joint_rate()
        out["q"][k] = arm.modal_coordinates()
        out["q_dot"][k] = arm.modal_rates()
        out["tip"][k] = arm.tip_deflection()
        out["torque"][k] = tau

    tau = 0.0
    for k in range(n_steps):
        if k % hold == 0:
            tau = torque_at(k * dt)
            arm.step(tau, 0)
        record(k, tau)
        arm.step(tau, 1)
    record(n_steps, torque_at(n_steps * dt))
    return SimulationResult(
        t=np.arange(N) * dt, theta=out["theta"], theta_dot=out["theta_dot"], q=out["q"], q_dot=out["q_dot"],
        tip_deflection=out["tip"], torque=out["torque"], lam=None, constraint_residual=None, model=model,
        integrator=arm.integrator_name, dt=dt, params=params,
    )


def _simulate_system(system, torque, kind, n_steps, hold, dt, model, integrator, initial_state, readouts,
                     linear, options) -> SystemResult:
    if not isinstance(system, MultibodySystem):
        raise ValueError(f"system must be an assembled MultibodySystem, got {system!r}")
    if model != "mbd":
        raise ValueError("an assembled system runs on the multibody model: model must be 'mbd'")
    if readouts is not None and not (isinstance(readouts, dict) and all(callable(f) for f in readouts.values())):
        raise ValueError("readouts must be a dict {name: f(t, q, qd)}")
    if initial_state is not None and (not isinstance(initial_state, dict) or set(initial_state) - {"q", "qd"}):
        raise ValueError(f"initial_state of a system must be None or a dict with keys q, qd, got {initial_state!r}")
    sim = MBDSimulator(system, "hht" if integrator is None else integrator, dt, **options)
    sim.reset(**(initial_state or {}))
    N = n_steps + 1
    rec = Recording.allocate(N, system.n_coordinates, system.n_constraints)
    inputs = _run_recorded(sim, torque, kind, n_steps, hold, lambda: SystemState(sim.t, sim.q, sim.qd), rec, linear)
    t = np.arange(N) * dt
    values = {}
    for name, f in (readouts or {}).items():
        values[name] = np.array([f(t[k], rec.q[k], rec.qd[k]) for k in range(N)])
    return SystemResult(t, rec.q, rec.qd, rec.qdd, rec.lam, inputs, rec.residual, values, system,
                        sim.integrator.name, dt)


__all__ += ["ArmState"]
