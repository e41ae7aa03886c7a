"""The paper's numerical example as a library: run both controllers on both formulations.

The step from 0 to 90 degrees under feedback linearization and composite control, on the
multibody model (Newmark and HHT) and the Lagrange model (RK45), at the environment's
control period; the other baselines (PD, ZV- and ZVD-shaped slews, the tracked minimum-time
slew and NMPC) on MBD-HHT for scale.
:func:`run_comparison` simulates the runs, :func:`metrics_rows` gives one row of
:mod:`controllers.metrics` per run with the gap to Lagrange-RK45. The ``flexarm compare``
command (:mod:`agents.compare`) writes them out with the paper's figures.
"""

from __future__ import annotations

import math
import time

import numpy as np

from flexarm_env.model import ArmParameters
from flexarm_env.simulation import simulate
from flexarm_env.tasks.slew import DEFAULT_CONTROL_DT, DEFAULT_HORIZON, DEFAULT_MAX_TORQUE

from . import CONTROLLERS, make_controller
from .metrics import step_metrics

__all__ = ["run_comparison", "metrics_rows"]

FORMULATIONS = [("mbd", "newmark"), ("mbd", "hht"), ("lagrange", "RK45")]  # (model, integrator)


#: The controllers run on every formulation; the others of :data:`controllers.CONTROLLERS` run on MBD-HHT only.
ON_EVERY_FORMULATION = ("fl", "composite")


def _controllers(control_dt, max_torque, params, skip=()):
    """The controllers of :data:`controllers.CONTROLLERS` but ``skip``, by short name, for the step to 90 degrees."""
    kw = dict(target=math.pi / 2, max_torque=max_torque, params=params, control_dt=control_dt)
    return {name: make_controller(name, **kw) for name in CONTROLLERS if name not in skip}


def run_comparison(t_final=DEFAULT_HORIZON, dt=1e-3, control_dt=DEFAULT_CONTROL_DT, max_torque=DEFAULT_MAX_TORQUE,
                   params=ArmParameters(), skip=(), on_run=None):
    """Simulate every run of the comparison.

    Feedback linearization (``"fl"``) and composite control (``"composite"``) on each of
    :data:`FORMULATIONS` (MBD with Newmark and HHT, Lagrange with RK45), then PD, ZV, ZVD,
    the tracked minimum-time slew and NMPC (``"pd"``, ``"zv"``, ``"zvd"``, ``"time_optimal"``,
    ``"nmpc"``) on MBD-HHT; every slew from 0 to 90 degrees.

    Parameters
    ----------
    t_final : float, optional
        Simulated time [s] (default 3).
    dt : float, optional
        Simulator step [s] (default 0.001).
    control_dt : float, optional
        Control period [s]: the torque is held over it (default 0.005, the env's).
    max_torque : float, optional
        Torque limit of the controllers [N m] (default 20).
    params : ArmParameters, optional
        The arm, simulated and modelled by the controllers (default: the paper's).
    skip : collection of str, optional
        Short names of controllers left out (the optimal ones where CasADi is missing);
        the other runs are the same, in the same order.
    on_run : callable, optional
        Called after each simulation with ``(label, runs done, runs in all)``, e.g. to show progress.

    Returns
    -------
    runs : dict
        ``{(controller, model, integrator): SimulationResult}``, in the order above.
    walls : dict
        The same keys: wall-clock time of each simulation [s].
    controllers : dict
        ``{name: Controller}`` for the seven short names (less ``skip``).

    Raises
    ------
    ValueError
        For an input :func:`~flexarm_env.simulation.simulate` or a controller rejects.
    """
    unknown = sorted(set(skip) - set(CONTROLLERS))
    if unknown:
        raise ValueError(f"skip names unknown controllers {unknown}; the controllers are {list(CONTROLLERS)}")
    controllers = _controllers(control_dt, max_torque, params, skip)
    runs, walls = {}, {}
    plan = [(c, m, i) for c in ON_EVERY_FORMULATION if c in controllers for m, i in FORMULATIONS]
    plan += [(c, "mbd", "hht") for c in controllers if c not in ON_EVERY_FORMULATION]
    for k, (name, model, integrator) in enumerate(plan):
        t0 = time.perf_counter()
        runs[(name, model, integrator)] = simulate(
            controllers[name], t_final, model, integrator, dt, params, control_dt=control_dt
        )
        walls[(name, model, integrator)] = time.perf_counter() - t0
        if on_run is not None:
            on_run(f"{name} on {model}-{integrator}", k + 1, len(plan))
    return runs, walls, controllers


def metrics_rows(runs, max_torque):
    """One row of step metrics per run, with the gap to the Lagrange-RK45 run.

    Parameters
    ----------
    runs : dict
        ``{(controller, model, integrator): SimulationResult}``, as :func:`run_comparison`
        returns; each a slew from 0 to 90 degrees.
    max_torque : float
        Torque limit [N m], for the saturation metrics.

    Returns
    -------
    list of dict
        Per run, in the order of ``runs``: ``controller``, ``model``, ``integrator``, the
        metrics of :func:`~controllers.metrics.step_metrics` (units in
        :data:`~controllers.metrics.METRIC_UNITS`), ``max_dtheta_vs_lagrange`` [rad] (the
        largest joint-angle difference) and ``max_dq1_vs_lagrange_pct`` [%] (the largest
        first-modal-coordinate difference, in percent of the Lagrange run's peak); both NaN
        for a run without a Lagrange-RK45 run of its controller, or that run itself.
    """
    rows = []
    for (name, model, integrator), r in runs.items():
        m = step_metrics(r.t, r.theta, r.tip_deflection, r.torque, math.pi / 2, 0.0, max_torque)
        ref = runs.get((name, "lagrange", "RK45"))
        if ref is not None and ref is not r:
            m["max_dtheta_vs_lagrange"] = float(np.max(np.abs(r.theta - ref.theta)))
            m["max_dq1_vs_lagrange_pct"] = float(
                100 * np.max(np.abs(r.q[:, 0] - ref.q[:, 0])) / np.max(np.abs(ref.q[:, 0]))
            )
        else:
            m["max_dtheta_vs_lagrange"] = m["max_dq1_vs_lagrange_pct"] = float("nan")
        rows.append({"controller": name, "model": model, "integrator": integrator, **m})
    return rows
