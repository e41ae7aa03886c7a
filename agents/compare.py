"""``flexarm compare``: the paper's numerical example, both controllers on both formulations.

The step from 0 to 90 degrees under feedback linearization and composite control, on the
multibody model (Newmark and HHT) and the Lagrange model (RK45), at the environment's
control period; the other baselines (PD, ZV- and ZVD-shaped slews) on MBD-HHT for scale
(the runs and metrics: :mod:`controllers.compare`). Writes into the output folder:

* ``metrics.csv``: one row per run (controller, model, integrator, the metrics of
  :mod:`controllers.metrics`, and the gap to Lagrange-RK45);
* ``timeseries.csv``: every run's samples;
* ``fig2.png`` .. ``fig9.png``: the paper's figures 2-9, first and second modal variable,
  control torque and joint angle under feedback linearization (2-5) and composite control
  (6-9), the MBD and Lagrange curves on one plot.

It needs no extra beyond the package's own dependencies: without matplotlib (the ``plot``
extra) the figures are skipped, and without CasADi (the ``optimal`` extra) the tracked
minimum-time slew and NMPC, each with one line saying which extra to install.
"""

from __future__ import annotations

import argparse
import csv
import inspect
import math
import pathlib
import sys
import tempfile
import time

import numpy as np

from controllers import TimeOptimalTracking, time_optimal_slew
from controllers.compare import metrics_rows, run_comparison
from flexarm_env.model import ArmParameters
from flexarm_env.simulation.run import MAX_SAMPLES
from flexarm_env.tasks.limits import TORQUE_RANGE
from flexarm_env.tasks.slew import DEFAULT_CONTROL_DT, DEFAULT_MAX_TORQUE
from flexarm_env.validation import MAX_SUBSTEPS, duration, real, steps_in, time_step

from .compare_chain import main_chain
from .env_ids import ARM_ENV_IDS, ONE_LINK
from .extras import available, missing_extra
from .progress import Progress
from .text import plain_text, plural

__all__ = ["check_arguments", "write_outputs", "format_rows", "main"]

PAPER_FIGURES = {  # figure: (controller, quantity)
    2: ("fl", "q1"), 3: ("fl", "q2"), 4: ("fl", "torque"), 5: ("fl", "theta"),
    6: ("composite", "q1"), 7: ("composite", "q2"), 8: ("composite", "torque"), 9: ("composite", "theta"),
}
LABELS = {
    "q1": ("first modal variable", "q1 [mm]", 1e3),
    "q2": ("second modal variable", "q2 [mm]", 1e3),
    "torque": ("control torque", "T [N m]", 1.0),
    "theta": ("joint angle", "theta [deg]", 180 / math.pi),
}
TITLES = {"fl": "feedback linearization", "composite": "composite control"}
#: The arms ``--arm`` takes: the one-link arm (the paper's example) and every chain arm.
ARMS = tuple(ARM_ENV_IDS)
#: When the time-optimal baseline (and NMPC) identify the payload [s]: a whole number of control periods.
IDENTIFY_TIME = inspect.signature(TimeOptimalTracking).parameters["identify_time"].default


def check_arguments(t_final: float, dt: float, control_dt: float, max_torque: float) -> None:
    """The command's numbers checked before any work, within FlexArm-v0's bounds (the time steps
    and spans of :mod:`flexarm_env.validation`, :func:`~flexarm_env.simulation.simulate`'s
    samples, the env's torque range) and what the baselines need: ValueError naming the
    option and the value given."""
    duration(t_final, "--t-final")
    time_step(dt, "--dt")
    time_step(control_dt, "--control-dt")
    steps_in(control_dt, dt, "--control-dt", "--dt", max_steps=MAX_SUBSTEPS)
    steps_in(t_final, dt, "--t-final", "--dt", max_steps=MAX_SAMPLES - 1)
    try:
        steps_in(IDENTIFY_TIME, control_dt, "identify_time", "control_dt")
    except ValueError:
        raise ValueError(f"--control-dt must divide {IDENTIFY_TIME:g} s (the time-optimal and NMPC baselines identify "
                         f"the payload after a whole number of control periods), got {control_dt!r}") from None
    real("--max-torque", max_torque, *TORQUE_RANGE, unit="N m")
    try:  # printed with the results: found before the work, not after it
        time_optimal_slew(math.pi / 2, max_torque)
    except ValueError as e:
        raise ValueError(f"--max-torque {max_torque:g} N m: the reference time-optimal slew (with the first mode at "
                         f"rest) cannot be computed for it ({e}); give a smaller torque") from None


#: The baselines that need CasADi (the ``optimal`` extra).
OPTIMAL_CONTROLLERS = ("time_optimal", "nmpc")


def write_outputs(out: pathlib.Path, runs, rows, figures: bool = True):
    """Write metrics.csv, timeseries.csv and (``figures``, with matplotlib) fig2.png .. fig9.png
    into ``out``; returns the figures' paths."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "metrics.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(out / "timeseries.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        n = next(iter(runs.values())).q.shape[1]
        w.writerow(["controller", "model", "integrator", "t", "theta", "theta_dot", "tip_deflection", "torque"]
                   + [f"q{i + 1}" for i in range(n)])
        for (name, model, integrator), r in runs.items():
            for k in range(len(r.t)):
                w.writerow([name, model, integrator, f"{r.t[k]:.4f}", f"{r.theta[k]:.9g}", f"{r.theta_dot[k]:.9g}",
                            f"{r.tip_deflection[k]:.9g}", f"{r.torque[k]:.9g}"] + [f"{v:.9g}" for v in r.q[k]])
    if not figures:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {("mbd", "newmark"): ("C0", "-", "MBD, Newmark"), ("mbd", "hht"): ("C2", "--", "MBD, HHT"),
              ("lagrange", "RK45"): ("C3", ":", "Lagrange, RK45")}
    files = []
    for fig_no, (name, quantity) in PAPER_FIGURES.items():
        title, ylabel, scale = LABELS[quantity]
        fig, ax = plt.subplots(figsize=(6, 3.6), dpi=110)
        for (model, integrator), (color, ls, label) in styles.items():
            r = runs[(name, model, integrator)]
            y = {"q1": r.q[:, 0], "q2": r.q[:, 1] if r.q.shape[1] > 1 else 0 * r.t, "torque": r.torque,
                 "theta": r.theta}[quantity]
            ax.plot(r.t, scale * y, color=color, ls=ls, lw=1.4, label=label)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(f"Figure {fig_no}: {title} ({TITLES[name]})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out / f"fig{fig_no}.png"
        fig.savefig(path)
        plt.close(fig)
        files.append(path)
    return files


def format_rows(rows) -> str:
    """The metric rows as a Markdown table (angles in degrees, deflections in mm)."""
    cols = [("controller", "controller", "{}"), ("model", "model", "{}"), ("integrator", "integrator", "{}"),
            ("settling_time", "settle [s]", "{:.3f}"), ("rise_time", "rise [s]", "{:.3f}"),
            ("overshoot", "overshoot [%]", "{:.2f}"), ("steady_state_error", "ss error [deg]", "deg"),
            ("peak_tip_deflection", "peak tip [mm]", "mm"), ("residual_vibration", "residual [mm]", "mm"),
            ("peak_torque", "peak T [N m]", "{:.2f}"), ("saturation_time", "saturated [s]", "{:.3f}"),
            ("control_energy", "int T^2", "{:.1f}"), ("itae", "ITAE", "{:.4f}"),
            ("max_dtheta_vs_lagrange", "dtheta vs Lag [rad]", "{:.1e}"),
            ("max_dq1_vs_lagrange_pct", "dq1 vs Lag [%]", "{:.2f}")]

    def cell(v, fmt):
        if fmt == "deg":
            return f"{math.degrees(v):.4f}"
        if fmt == "mm":
            return f"{1e3 * v:.3f}"
        if isinstance(v, float) and not math.isfinite(v):
            return "-" if math.isnan(v) else "inf"
        return fmt.format(v)

    table = [[h for _, h, _ in cols]] + [[cell(r[k], f) for k, _, f in cols] for r in rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(cols))]
    lines = ["| " + " | ".join(c.rjust(w) for c, w in zip(table[0], widths)) + " |",
             "|" + "|".join("-" * (w + 1) + ":" for w in widths) + "|"]
    lines += ["| " + " | ".join(c.rjust(w) for c, w in zip(row, widths)) + " |" for row in table[1:]]
    return "\n".join(lines)


def main(argv=None) -> int:
    """``flexarm compare [--out DIR] ...``: run the comparison, write its files, print the table."""
    parser = argparse.ArgumentParser(prog="flexarm compare", description=plain_text(__doc__.splitlines()[0]))
    parser.add_argument("--arm", choices=ARMS, default="one-link",
                        help="one-link: the paper's example (the options below); a chain arm (" +
                             ", ".join(f"{a}: {e}" for a, e in ARM_ENV_IDS.items() if a != ONE_LINK) +
                             "): joint PD, feedback linearization and composite control on the arm's env and "
                             "default move, with the env's settings (default: one-link)")
    parser.add_argument("--out", default="out/compare", help="output folder (default: out/compare)")
    parser.add_argument("--t-final", type=float, default=3.0, help="simulated time [s] (default: 3.0)")
    parser.add_argument("--control-dt", type=float, default=DEFAULT_CONTROL_DT,
                        help=f"control period [s], a whole multiple of --dt that divides {IDENTIFY_TIME:g} s "
                             f"(default: {DEFAULT_CONTROL_DT:g}, the env's)")
    parser.add_argument("--dt", type=float, default=1e-3, help="simulator step [s] (default: 0.001)")
    parser.add_argument("--max-torque", type=float, default=DEFAULT_MAX_TORQUE,
                        help=f"torque limit [N m], in [{TORQUE_RANGE[0]:g}, {TORQUE_RANGE[1]:g}] as the env's "
                             f"(default: {DEFAULT_MAX_TORQUE:g})")
    args = parser.parse_args(argv)
    one_link_only = [f"--{name.replace('_', '-')}" for name in ("t_final", "dt", "control_dt", "max_torque")
                     if getattr(args, name) != parser.get_default(name)]
    if args.arm != ONE_LINK and one_link_only:
        parser.exit(2, f"flexarm compare: error: {', '.join(one_link_only)} set the one-link comparison; the "
                       f"{args.arm} one runs {ARM_ENV_IDS[args.arm]}'s own settings\n")
    try:
        check_arguments(args.t_final, args.dt, args.control_dt, args.max_torque)
    except ValueError as e:
        parser.exit(2, f"flexarm compare: error: {e}\n")
    t0 = time.perf_counter()
    out = pathlib.Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):  # a folder we cannot write is found before the work
            pass
    except OSError as e:
        parser.exit(2, f"flexarm compare: error: --out {str(out)!r} is not a writable folder: {e.strerror or e}\n")
    if args.arm != ONE_LINK:
        return main_chain(out, args.arm)
    skip = () if available("casadi") else OPTIMAL_CONTROLLERS
    figures = available("matplotlib")
    if skip:
        print(f"flexarm compare: skipped {', '.join(skip)}: {missing_extra('casadi')}", file=sys.stderr)
    if not figures:
        print(f"flexarm compare: skipped the figures: {missing_extra('matplotlib')}", file=sys.stderr)
    try:
        report = []  # the Progress, made on the first run (which says how many there are)

        def on_run(label, done, total):
            if not report:
                report.append(Progress("flexarm compare", total))
            report[0].advance(1, label)

        runs, walls, controllers = run_comparison(args.t_final, args.dt, args.control_dt, args.max_torque, skip=skip,
                                                  on_run=on_run)
    except ValueError as e:
        parser.exit(2, f"flexarm compare: error: {e}\n")
    rows = metrics_rows(runs, args.max_torque)
    files = write_outputs(out, runs, rows, figures)
    fl, cc = controllers["fl"], controllers["composite"]
    K, _, E = cc.fast_gain(0.0)
    t_opt, _ = time_optimal_slew(math.pi / 2, args.max_torque)
    print("Step from 0 to 90 degrees, paper's arm, 2 modes, control period "
          f"{1e3 * args.control_dt:g} ms, |T| <= {args.max_torque:g} N m\n")
    print(f"gains (omega_1 / 5, critically damped): kp = {fl.kp:.2f} 1/s^2, kv = {fl.kv:.2f} 1/s; "
          f"fast LQR (Q = 35 I, R = 8): K = {np.array2string(K.ravel(), precision=3)}")
    zv, zvd = controllers["zv"], controllers["zvd"]
    rigid_time = 2 * math.sqrt(math.pi / 2 * ArmParameters().rigid_inertia / args.max_torque)
    print(f"reference slews: rigid minimum time {rigid_time:.3f} s, "
          f"time-optimal with mode 1 at rest {t_opt:.4f} s, ZV {zv.slew_time(math.pi / 2):.3f} s, "
          f"ZVD {zvd.slew_time(math.pi / 2):.3f} s\n")
    print(format_rows(rows))
    wrote = f"{plural(len(files), 'figure')}, metrics.csv and timeseries.csv" if figures else \
        "metrics.csv and timeseries.csv"
    print(f"\nwrote {wrote} to {args.out} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
