"""One function to run the arm in either formulation under open- or closed-loop torque."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..model.parameters import ArmParameters
from ..validation import MAX_SUBSTEPS, duration, real, steps_in, time_step
from .arm import ArmState, make_arm

__all__ = ["simulate", "SimulationResult", "MAX_SAMPLES"]

#: Most steps one call records: every array holds a sample per step, 10 million samples
#: are about 1 GB of results with 8 modes (run an arm object directly for longer runs).
MAX_SAMPLES = 10_000_000
INITIAL_STATE_KEYS = ("theta", "theta_dot", "q", "q_dot")


def _torque_value(value, t: float) -> float:
    """The torque law's value at ``t``, checked: a finite number [N m]."""
    if not isinstance(value, (str, bytes, bool)):
        try:
            tau = float(value)
        except (TypeError, ValueError):
            pass
        else:
            if not math.isfinite(tau):
                raise ValueError(f"the torque callable returned {tau!r} at t = {t:.6g} s; it must be finite")
            return tau
    raise ValueError(f"the torque callable returned {value!r} at t = {t:.6g} s; it must be a number [N m]")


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


def simulate(
    torque,
    t_final: float,
    model: str = "mbd",
    integrator: str | None = None,
    dt: float = 1e-3,
    params: ArmParameters = ArmParameters(),
    control_dt: float | None = None,
    initial_state: dict | None = None,
    **arm_options,
) -> SimulationResult:
    """Simulate the one-link arm from rest (or ``initial_state``) to ``t_final``.

    Parameters
    ----------
    torque : float or callable ``torque(t, state) -> float`` [N m], ``state`` an
        :class:`~flexarm_env.simulation.arm.ArmState`; sampled every ``control_dt`` (default
        ``dt``) and held in between (zero-order hold).
    model : ``"mbd"`` (multibody DAE) or ``"lagrange"`` (reduced ODE).
    integrator : MBD: ``"hht"`` (default), ``"newmark"``, ``"generalized-alpha"``;
        Lagrange: a :func:`scipy.integrate.solve_ivp` method, ``"RK45"`` (default) or
        ``"DOP853"``; ``rtol``, ``atol`` go in ``arm_options``.
    dt : integration step (MBD) and sampling period [s]; must divide ``t_final``.
    initial_state : optional dict with keys theta, theta_dot, q, q_dot.

    ``t_final`` is at most :data:`~flexarm_env.validation.MAX_DURATION` and
    :data:`MAX_SAMPLES` steps, ``dt`` and ``control_dt`` are in
    [:data:`~flexarm_env.validation.MIN_STEP`, :data:`~flexarm_env.validation.MAX_STEP`]
    with at most :data:`~flexarm_env.validation.MAX_SUBSTEPS` steps per control period.
    Raises ``ValueError`` for a bad input and
    :class:`~flexarm_env.errors.SimulationError` if the integrator fails.
    """
    t_final = duration(t_final, "t_final")
    dt = time_step(dt)
    n_steps = steps_in(t_final, dt, max_steps=MAX_SAMPLES - 1)
    control_dt = dt if control_dt is None else time_step(control_dt, "control_dt")
    hold = steps_in(control_dt, dt, "control_dt", max_steps=MAX_SUBSTEPS)
    law = torque if callable(torque) else (lambda t, s, _v=real("torque", torque, unit="N m"): _v)
    if initial_state is not None and not isinstance(initial_state, dict):
        raise ValueError(f"initial_state must be None or a dict with keys {INITIAL_STATE_KEYS}, got {initial_state!r}")
    unknown = set(initial_state or {}) - set(INITIAL_STATE_KEYS)
    if unknown:
        raise ValueError(f"unknown initial_state key(s) {sorted(unknown)}; use {INITIAL_STATE_KEYS}")
    arm = make_arm(model, integrator, dt, params, **arm_options)
    arm.reset(**(initial_state or {}))

    n = params.n_modes
    N = n_steps + 1
    out = {
        "theta": np.empty(N), "theta_dot": np.empty(N), "q": np.empty((N, n)), "q_dot": np.empty((N, n)),
        "tip": np.empty(N), "torque": np.empty(N),
    }
    mbd = arm.formulation == "mbd"
    m = arm.system.n_constraints if mbd else 0
    lam = np.empty((N, m)) if mbd else None
    residual = np.empty(N) if mbd else None

    def record(k: int, tau: float) -> None:
        out["theta"][k] = arm.joint_angle()
        out["theta_dot"][k] = arm.joint_rate()
        out["q"][k] = arm.modal_coordinates()
        out["q_dot"][k] = arm.modal_rates()
        out["tip"][k] = arm.tip_deflection()
        out["torque"][k] = tau
        if mbd:
            lam[k] = arm.multipliers()
            residual[k] = arm.constraint_residual()

    tau = 0.0
    for k in range(n_steps):
        if k % hold == 0:
            t = k * dt
            tau = _torque_value(law(t, arm.state()), t)
            arm.step(tau, 0)  # MBD: accelerations and multipliers consistent with the new torque
        record(k, tau)
        arm.step(tau, 1)
    record(n_steps, _torque_value(law(n_steps * dt, arm.state()), n_steps * dt))
    return SimulationResult(
        t=np.arange(N) * dt,
        theta=out["theta"],
        theta_dot=out["theta_dot"],
        q=out["q"],
        q_dot=out["q_dot"],
        tip_deflection=out["tip"],
        torque=out["torque"],
        lam=lam,
        constraint_residual=residual,
        model=model,
        integrator=arm.integrator_name,
        dt=dt,
        params=params,
    )


__all__ += ["ArmState"]
