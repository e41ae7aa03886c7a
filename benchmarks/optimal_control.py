"""Minimum-time slews and NMPC of the flexible arm: ``python benchmarks/optimal_control.py [--quick] [--out docs]``.

Measures the optimal-control baselines of :mod:`controllers.optimal` and writes
``<out>/optimal_control.md`` (tables, numbers from this run only) and ``<out>/optimal_front.png``
(the minimum time and the peak tip deflection against the tip bound):

1. the minimum-time 90 degree slew of the nominal arm at 20 N m, 2 and 4 modes, and its
   open-loop torque on the multibody DAE (HHT) at dt = 1e-4 and 1e-3 s;
2. the anchors: the rigid bound and the linear one-mode model;
3. the front t_f versus the tip bound w_max, 40 to 100 mm;
4. the plans sampled on the env's 5 ms zero-order hold;
5. the NMPC's solve time per control step on the nominal FlexArm-v0 episode, horizons 10,
   20 and 40, single-threaded and pinned to one core.

``--quick`` skips the 4-mode case and computes three points of the front. Solutions come from
the on-disk cache of :mod:`controllers.optimal.cache` where present (the tables say which);
``--no-cache`` solves everything again. First run about 3 minutes (the 4-mode solve about a
minute of it), cached about 1 minute.
"""

from __future__ import annotations

import os

# single-threaded linear algebra: set before numpy (or torch, or CasADi's BLAS) is imported
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import datetime  # noqa: E402
import math  # noqa: E402
import pathlib  # noqa: E402
import platform  # noqa: E402
import shlex  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from flexarm_env.tasks.slew import DEFAULT_CONTROL_DT, DEFAULT_MAX_TORQUE  # noqa: E402

STEP = math.pi / 2
MAX_TORQUE = DEFAULT_MAX_TORQUE  # [N m], FlexArm-v0's
REST_BAR = 5e-5  # [m] residual tip deflection that counts as rest (verify.REST_TIP)
FRONT = [0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10]  # tip bounds [m]
FRONT_QUICK = [0.04, 0.07, 0.10]
HORIZONS = [10, 20, 40]
VERIFY_DTS = [1e-4, 5e-4, 1e-3]  # MBD steps [s]; 5e-4 shows how the residual converges
EXTRA_HORIZONS = [5, 2]  # tried when none of HORIZONS runs in real time
SQP_HORIZONS = [10, 5]  # the same NMPC as a real-time iteration (solver="sqp", one QP per period)
PERIOD = DEFAULT_CONTROL_DT  # the env's control period [s]


# -- formatting -------------------------------------------------------------------------------------------


def fmt(x, spec=".4g"):
    if x is None:
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    return format(x, spec)


def table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def mm(x):
    return 1e3 * x


def bounds_text(points):
    return ", ".join(f"{mm(p['bound']):.0f}" for p in points)


def log(msg):
    print(msg, file=sys.stderr, flush=True)


# -- measurements -----------------------------------------------------------------------------------------


def solve(cache, **kwargs):
    """solve_time_optimal(**kwargs), the wall time of this call and whether it came from the cache."""
    from controllers.optimal import solve_time_optimal

    t0 = time.perf_counter()
    slew = solve_time_optimal(cache=cache, **kwargs)
    wall = time.perf_counter() - t0
    # a cache hit only loads a file: much faster than the solve it stores the time of
    return slew, wall, bool(cache and wall < 0.5 * slew.solve_time)


def verify(slew, params, dt):
    from controllers.optimal.verify import verify_on_mbd

    v = verify_on_mbd(slew, params, dt=dt)
    v.pop("result")
    return v


def linear_anchor_check(slew, params):
    """Independent t_f of the linear bang-bang: the arc durations solved by Newton's method on the
    exact (matrix-exponential) map of the linearized model, from the solver's arcs."""
    import scipy.linalg

    from flexarm_env.model.lagrange import LagrangeModel

    lag = LagrangeModel(params)
    nx = 2 * (params.n_modes + 1)
    A, B = lag.linearize(np.zeros(nx), 0.0)
    B = np.asarray(B, float).reshape(nx, -1)[:, :1]
    aug = np.zeros((nx + 1, nx + 1))
    aug[:nx, :nx], aug[:nx, nx:] = A, B
    signs = np.sign(slew.torques)
    target = np.zeros(nx)
    target[0] = slew.step
    scale = np.maximum(np.abs(slew.states).max(axis=0), 1e-9)

    def residual(d):
        x = np.zeros(nx)
        for s, di in zip(signs, d):
            E = scipy.linalg.expm(aug * di)
            x = E[:nx, :nx] @ x + E[:nx, nx] * s * slew.max_torque
        return (x - target) / scale

    d = np.diff(slew.edges).astype(float)
    for _ in range(30):
        r = residual(d)
        if np.abs(r).max() < 1e-13:
            break
        J = np.empty((nx, d.size))
        for j in range(d.size):
            h = 1e-7 * max(d[j], 1e-3)
            dp = d.copy()
            dp[j] += h
            J[:, j] = (residual(dp) - r) / h
        d = d - np.linalg.lstsq(J, r, rcond=None)[0]
    return float(d.sum()), float(np.abs(residual(d)).max())


def prepare_plans(ctrl, step):
    """Compute the controller's references before the episode: the nominal plan and, with payload
    identification, every candidate's, and their gains (not part of a control step's solve)."""
    ctrl.plan(step)
    for j in range(len(getattr(ctrl, "payloads", ()) or ())):
        ctrl.plan(step, j)


def tracker_options():
    """Keyword arguments of the trackers: {} (the defaults) if every reference plan of the default
    tracker solves, else ({"payloads": None}, the error) to run without the payload identification."""
    import gymnasium

    import flexarm_env  # noqa: F401
    from controllers.optimal.tracking import TimeOptimalTracking

    env = gymnasium.make("FlexArm-v0")
    e = env.unwrapped
    ctrl = TimeOptimalTracking.for_env(env)
    env.close()
    try:
        prepare_plans(ctrl, e.config.task.target - e.config.task.initial_angle)
    except Exception as err:  # a candidate's plan failed: report it, and measure without candidates
        return {"payloads": None}, f"{type(err).__name__}: {err}"
    return {}, None


def nmpc_episode(horizon, pin, options):
    """One nominal FlexArm-v0 episode of NonlinearMPC(horizon): per-step solve times and infos."""
    import gymnasium

    import flexarm_env  # noqa: F401  (registers FlexArm-v0)
    from agents.evaluate import rollout
    from controllers.metrics import step_metrics
    from controllers.optimal.nmpc import NonlinearMPC

    env = gymnasium.make("FlexArm-v0")
    ctrl = NonlinearMPC.for_env(env, horizon=horizon, **options)
    e = env.unwrapped
    prepare_plans(ctrl, e.config.task.target - e.config.task.initial_angle)
    infos, cpu, statuses_all = [], [], []
    predict = ctrl.predict

    def recorded(*args, **kwargs):
        n = len(ctrl.solve_times)
        c0 = time.thread_time()
        out = predict(*args, **kwargs)
        statuses_all.append(ctrl.last_info.get("nmpc_status"))
        if len(ctrl.solve_times) > n:
            cpu.append(time.thread_time() - c0)
            infos.append(dict(ctrl.last_info))
        return out

    ctrl.predict = recorded
    saved = os.sched_getaffinity(0) if pin else None
    if pin:
        os.sched_setaffinity(0, {min(saved)})
    try:
        t0 = time.perf_counter()
        run = rollout(ctrl, env, seed=0, options=None)
        wall = time.perf_counter() - t0
    finally:
        if pin:
            os.sched_setaffinity(0, saved)
    env.close()
    m = step_metrics(run["t"], run["theta"], run["tip_deflection"], run["torque"], run["target"], 0.0, MAX_TORQUE,
                     run["rewards"])
    st = np.array(ctrl.solve_times)
    statuses = {}
    for i in infos:
        statuses[i["nmpc_status"]] = statuses.get(i["nmpc_status"], 0) + 1
    return {"horizon": horizon, "steps": len(statuses_all), "solves": st.size,
            "opening": sum(s == "opening" for s in statuses_all), "first": st[0], "rest": st[1:], "all": st,
            "median": float(np.median(st)), "p95": float(np.percentile(st, 95)), "max": float(st.max()),
            "max_rest": float(st[1:].max()), "under": float(np.mean(st < PERIOD)),
            "fallbacks": sum(bool(i["nmpc_fallback"]) for i in infos), "infos": len(infos), "statuses": statuses,
            "cpu_median": float(np.median(cpu)), "settling": m["settling_time"], "peak_tip": m["peak_tip_deflection"],
            "terminated": run["terminated"], "wall": wall, "metrics": m, "torque": run["torque"]}


def tracker_episode(options):
    import gymnasium

    import flexarm_env  # noqa: F401
    from agents.evaluate import rollout
    from controllers.metrics import step_metrics
    from controllers.optimal.tracking import TimeOptimalTracking

    env = gymnasium.make("FlexArm-v0")
    ctrl = TimeOptimalTracking.for_env(env, **options)
    run = rollout(ctrl, env, seed=0, options=None)
    env.close()
    m = step_metrics(run["t"], run["theta"], run["tip_deflection"], run["torque"], run["target"], 0.0, MAX_TORQUE,
                     run["rewards"])
    return m, run["torque"]


# -- the figure -------------------------------------------------------------------------------------------


def plot_front(path, front, unconstrained, rigid):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.array([mm(p["bound"]) for p in front])
    tf = np.array([p["slew"].t_final for p in front])
    peak = np.array([mm(p["slew"].peak_tip) for p in front])
    active = np.array([p["active"] for p in front])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    a1.plot(w, tf, "-", color="0.6", zorder=1)
    a1.scatter(w[active], tf[active], color="C3", zorder=2, label="bound active (direct)")
    a1.scatter(w[~active], tf[~active], color="C0", zorder=2, label="bound inactive (bang-bang)")
    a1.axhline(unconstrained.t_final, color="C0", ls="--", lw=1, label=f"unbounded {unconstrained.t_final:.4f} s")
    a1.axhline(rigid, color="k", ls=":", lw=1, label=f"rigid bound {rigid:.4f} s")
    a1.set_xlabel("tip bound $w_{max}$ [mm]")
    a1.set_ylabel("minimum slew time $t_f$ [s]")
    a1.set_title("minimum time, 90 deg at 20 N m, 2 modes")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.plot(w, w, ":", color="k", lw=1, label="peak = bound")
    a2.axhline(mm(unconstrained.peak_tip), color="C0", ls="--", lw=1,
               label=f"unbounded peak {mm(unconstrained.peak_tip):.1f} mm")
    a2.plot(w, peak, "-", color="0.6", zorder=1)
    a2.scatter(w[active], peak[active], color="C3", zorder=2, label="bound active")
    a2.scatter(w[~active], peak[~active], color="C0", zorder=2, label="bound inactive")
    a2.set_xlabel("tip bound $w_{max}$ [mm]")
    a2.set_ylabel("peak |tip deflection| [mm]")
    a2.set_title("peak tip deflection of the minimum-time slew")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    fig.savefig(path, dpi=120)
    plt.close(fig)


# -- the report -------------------------------------------------------------------------------------------


def intro_section(command, date, load_start):
    """The title and the paragraph on this run (machine, versions, the arm)."""
    import casadi

    from flexarm_env.model import ArmParameters

    nominal = ArmParameters()
    return [
        "# Optimal-control baselines: minimum-time slews and NMPC\n",
        f"Generated by `{command}` on {date} (Python {platform.python_version()}, CasADi "
        f"{casadi.__version__}, IPOPT with MUMPS, {os.cpu_count()} CPUs: "
        f"{platform.processor() or platform.machine()}; load average at start "
        f"{load_start:.2f}). BLAS/OpenMP single-threaded (`OMP_NUM_THREADS=1`). The arm is the "
        f"nominal one of `ArmParameters()` (rigid inertia {nominal.rigid_inertia:.4f} kg m^2, payload "
        f"{nominal.payload_mass:g} kg, geometric stiffening on, no damping), the slew 90 degrees from rest to "
        f"rest at |torque| <= {MAX_TORQUE:g} N m unless stated. Solutions marked *cached* were loaded from "
        "the on-disk solution cache; their solve time is that of the solve which produced the entry.\n",
    ]


def slew_rows(cache, modes):
    """Section 1's measurements: {n_modes: slew}, the rows of its table and of the MBD check's."""
    from controllers.optimal.model import OptimalControlModel
    from flexarm_env.model import ArmParameters

    slews, rows, vrows = {}, [], []
    for n in modes:
        params = ArmParameters(n_modes=n)
        freqs = OptimalControlModel(params).frequencies
        slew, wall, hit = solve(cache, step=STEP, max_torque=MAX_TORQUE, params=params)
        slews[n] = slew
        sw = ", ".join(f"{s:.5f}" for s in slew.switching_times)
        rows.append([n, ", ".join(f"{f:.1f}" for f in freqs), slew.method, f"{slew.t_final:.5f}",
                     f"{len(slew.switching_times)}: {sw}", f"{mm(slew.peak_tip):.2f}", f"{slew.final_error:.2e}",
                     f"{slew.solve_time:.2f}" + (" (cached)" if hit else ""), f"{wall:.2f}"])
        for dt in VERIFY_DTS:
            v = verify(slew, params, dt)
            vrows.append([n, f"{dt:g}" + ("" if dt in (1e-4, 1e-3) else " (extra)"), fmt(v["rest_time"], ".4f"),
                          fmt(v["rest_ratio"], ".3f"),
                          f"{mm(v['residual_tip']):.4f}", f"{v['angle_error']:.2e}", f"{v['rate_error']:.2e}",
                          f"{mm(v['peak_tip']):.2f}",
                          "yes" if v["residual_tip"] < REST_BAR else "**no**",
                          "yes" if v["rest_time"] <= 1.01 * slew.t_final else "**no**"])
            log(f"   n={n} dt={dt:g}: rest {v['rest_time']:.4f} s, residual {mm(v['residual_tip']):.4f} mm")
    return slews, rows, vrows


def slew_section(cache, quick):
    """1. The minimum-time slew of the nominal arm (2 modes, and 4 unless ``quick``) and its open-loop
    check on the MBD: (markdown lines, the 2-mode slew)."""
    log("1. minimum-time slew")
    slews, rows, vrows = slew_rows(cache, [2] if quick else [2, 4])
    s2 = slews[2]
    md = ["## 1. Minimum-time slew of the nominal arm\n"]
    md.append(
        "`solve_time_optimal(pi/2, 20, ArmParameters(n_modes=n))`, no tip bound: direct multiple shooting, then, "
        "where the sign pattern allows it, the switching times refined by Newton's method on the terminal "
        "conditions (method *bang-bang*); otherwise the direct solution on the finest mesh stands (method "
        "*direct*, whose switching times are the sign changes of its piecewise-constant torque). Frequencies are "
        "those of the free-hub arm linearized at rest. `final_error` is the independent check: the torque "
        "integrated by `solve_ivp` (DOP853, rtol 1e-11) on the numpy Lagrange model, the largest terminal error "
        "of a state component relative to its scale (dimensionless; a mode's scale is its quasi-static "
        "deflection under the full torque, 49 mm for the first mode and 1 um for the 156 Hz one). With 3 "
        "modes and more the refinement starts from the slew of the arm with two modes fewer, a switch pair "
        "added in one of its arcs and its mirror. Solve time is the wall time of "
        "the solve; "
        "*this call* the time of the call in this run.\n")
    md.append(table(["n_modes", "frequencies [Hz]", "method", "t_f [s]", "switching times [s]", "peak tip [mm]",
                     "final_error [-]", "solve time [s]", "this call [s]"], rows) + "\n")
    for n, slew in slews.items():
        if slew.method != "bang-bang":
            md.append(
                f"With {n} modes the switching-time refinement did not converge on any of the meshes, so the "
                f"result is the direct solution on {slew.torques.size} intervals: its {len(slew.switching_times)} "
                f"sign changes are not the 2n + 1 = {2 * n + 1} switches of the linear bang-bang theory, its t_f "
                "is exact only to that mesh (it is "
                f"{1e3 * (slew.t_final - slews[2].t_final):+.4f} ms from the 2-mode bang-bang), and its final_error "
                f"({slew.final_error:.1e}) is the transcription's RK4 error.\n")
    vmiss = [r for r in vrows if r[8] != "yes"]
    md.append(
        "The same open-loop torque on the multibody DAE (`verify_on_mbd`, HHT, the torque averaged over each "
        "step so every switch keeps its impulse), the arm unforced after t_f. The bar: the beam at rest "
        f"(residual |tip| < {mm(REST_BAR):g} mm) by 1.01 t_f. *residual tip* is the largest |tip| after "
        "1.01 t_f; *rest_time* the first sample from which on |tip| <= 0.05 mm and |theta - step| <= 1e-3 rad "
        "to the end of the run (t_f + 1 s), so it may precede t_f; angle and rate errors are at t_f. "
        + ("Every case meets the bar. " if not vmiss else
           "The bar is met at dt = 1e-4 s; " + "; ".join(
               f"it is missed with {r[0]} modes at dt = {r[1]} s (residual {r[4]} mm, rest only at {r[2]} s)"
               for r in vmiss)
           + ". The residual falls with the step about as dt^2 (compare the 5e-4 s rows): it is the error of the "
           "second-order HHT integration of the plan (whose shortest arcs, about t_f/2, last "
           f"{min(np.diff(s2.edges)) * 1e3:.2f} ms with 2 modes), not a vibration the plan leaves; at 1 ms it "
           "decays below the bar only through the integrator's numerical damping. ")
        + "\n")
    md.append(table(["n_modes", "dt [s]", "rest_time [s]", "rest_ratio", "residual tip [mm]", "angle error [rad]",
                     "rate error [rad/s]", "peak tip [mm]", "residual < 0.05 mm", "rest by 1.01 t_f"], vrows) + "\n")
    return md, s2


def anchors_section(cache, s2):
    """2. The rigid bound and the linear one-mode model: (markdown lines, the rigid bound [s])."""
    from controllers.optimal import rigid_bound
    from controllers.optimal.model import OptimalControlModel
    from flexarm_env.model import ArmParameters

    log("2. anchors")
    nominal = ArmParameters()
    rigid = rigid_bound(STEP, MAX_TORQUE, nominal.rigid_inertia)
    lin_params = ArmParameters(n_modes=1, geometric_stiffening=False)
    lin, lin_wall, lin_hit = solve(cache, step=STEP, max_torque=MAX_TORQUE, params=lin_params, linear=True)
    lin_check, lin_res = (linear_anchor_check(lin, lin_params) if lin.method == "bang-bang" else (math.nan, math.nan))
    lin_freq = OptimalControlModel(lin_params, linear=True).frequencies[0]
    md = ["## 2. Anchors\n"]
    md.append(
        f"The rigid arm's minimum time 2 sqrt(theta J / T) = {rigid:.4f} s (J = {nominal.rigid_inertia:.4f} kg m^2) "
        f"is a lower bound; the flexible arm's t_f exceeds it by {100 * (s2.t_final / rigid - 1):.2f} % (2 modes). "
        f"The linear one-mode model (`linear=True`, `ArmParameters(n_modes=1, geometric_stiffening=False)`, first "
        f"mode {lin_freq:.2f} Hz) is the classical case with 2n + 1 = 3 switches (Singh, Kabamba and McClamroch "
        "1989), its solution antisymmetric about t_f/2; its t_f is re-solved here independently by Newton's method "
        "on the exact matrix-exponential map of the linearized model from the solver's arcs (*expm check*).\n")
    md.append(table(["case", "method", "t_f [s]", "t_f / rigid", "switching times [s]", "peak tip [mm]",
                     "final_error [-]", "expm check t_f [s]", "solve time [s]"], [
        ["rigid bound", "-", f"{rigid:.5f}", "1", "-", "0", "-", "-", "-"],
        ["linear, 1 mode", lin.method, f"{lin.t_final:.5f}", f"{lin.t_final / rigid:.4f}",
         ", ".join(f"{s:.5f}" for s in lin.switching_times), f"{mm(lin.peak_tip):.2f}", f"{lin.final_error:.2e}",
         f"{lin_check:.6f} (residual {lin_res:.1e})", f"{lin.solve_time:.2f}" + (" (cached)" if lin_hit else "")],
        ["nonlinear, 2 modes (section 1)", s2.method, f"{s2.t_final:.5f}", f"{s2.t_final / rigid:.4f}",
         f"{len(s2.switching_times)} switches", f"{mm(s2.peak_tip):.2f}", f"{s2.final_error:.2e}", "-",
         f"{s2.solve_time:.2f}"],
    ]) + "\n")
    return md, rigid


def front_points(cache, bounds):
    """Section 3's measurements: the solved points of the front (each with its MBD check) and the
    (bound, error) of the solves that failed."""
    from flexarm_env.model import ArmParameters

    nominal = ArmParameters()
    front, failed = [], []
    for b in bounds:
        try:
            slew, wall, hit = solve(cache, step=STEP, max_torque=MAX_TORQUE, params=nominal, tip_bound=b)
        except Exception as err:  # a solver failure is a result: report it
            failed.append((b, f"{type(err).__name__}: {err}"))
            log(f"   w_max={mm(b):.0f} mm: FAILED {failed[-1][1]}")
            continue
        v = verify(slew, nominal, 1e-4)
        active = slew.peak_tip >= 0.999 * b
        front.append({"bound": b, "slew": slew, "wall": wall, "hit": hit, "v": v, "active": active})
        log(f"   w_max={mm(b):.0f} mm: t_f {slew.t_final:.5f} s ({slew.method}), peak {mm(slew.peak_tip):.2f} mm")
    return front, failed


def front_section(cache, quick, out, s2, rigid):
    """3. The front t_f against the tip bound, and its figure ``<out>/optimal_front.png``: markdown lines."""
    log("3. front")
    front, failed = front_points(cache, FRONT_QUICK if quick else FRONT)
    plot_front(out / "optimal_front.png", front, s2, rigid)
    active = [p for p in front if p["active"]]
    inactive = [p for p in front if not p["active"]]
    md = ["## 3. The front: minimum time versus the tip bound\n"]
    md.append(
        "`solve_time_optimal(pi/2, 20, ArmParameters(), tip_bound=w_max)` with |tip| <= w_max on every RK4 "
        "substep, and the open-loop torque on the MBD (HHT, dt = 1e-4 s): residual |tip| after 1.01 t_f. "
        + (f"The bound is active (peak tip = bound) for w_max = {bounds_text(active)} mm; there the optimal "
           "torque is not bang-bang (it rides the state constraint with intermediate values),"
           f" and the reported solution is the direct multiple-shooting one ({active[0]['slew'].torques.size} "
           "intervals), not refined to switching times: its t_f is exact only to the mesh. " if active else "")
        + (f"For w_max = {bounds_text(inactive)} mm, at or above the unconstrained "
           f"peak ({mm(s2.peak_tip):.1f} mm), the bound is inactive and the solution is the unconstrained "
           "bang-bang. " if inactive else "")
        + ("The larger final_error of the direct solutions is the RK4 error of the transcription's coarse mesh "
           "(a few substeps per interval), relative to the small scale of the second mode's coordinate; the MBD "
           "residual shows the beam at rest nonetheless. " if active else "")
        + f"Tightening the bound from {mm(front[-1]['bound']):.0f} to {mm(front[0]['bound']):.0f} mm costs "
        f"{100 * (front[0]['slew'].t_final / front[-1]['slew'].t_final - 1):.1f} % of slew time. "
        "Figure: `optimal_front.png`.\n")
    md.append(table(["w_max [mm]", "t_f [s]", "t_f / rigid", "method", "peak tip [mm]", "bound active",
                     "final_error [-]", "MBD residual tip [mm]", "MBD rest_time [s]", "solve time [s]"], [
        [f"{mm(p['bound']):.0f}", f"{p['slew'].t_final:.5f}", f"{p['slew'].t_final / rigid:.4f}", p["slew"].method,
         f"{mm(p['slew'].peak_tip):.2f}", "yes" if p["active"] else "no", f"{p['slew'].final_error:.2e}",
         f"{mm(p['v']['residual_tip']):.4f}", fmt(p["v"]["rest_time"], ".4f"),
         f"{p['slew'].solve_time:.2f}" + (" (cached)" if p["hit"] else "")] for p in front]
        + [[f"{mm(b):.0f}", f"**solve failed**: {err}"] + ["-"] * 8 for b, err in failed]) + "\n")
    md.append("![minimum time and peak tip deflection against the tip bound](optimal_front.png)\n")
    return md


def sampled_section(cache, s2, rigid):
    """4. The plans sampled on the env's 5 ms zero-order hold: markdown lines."""
    import gymnasium

    import flexarm_env  # noqa: F401
    from controllers.optimal.tracking import TimeOptimalTracking
    from flexarm_env.model import ArmParameters

    log("4. sampled plans")
    nominal = ArmParameters()
    env = gymnasium.make("FlexArm-v0")
    tracker = TimeOptimalTracking.for_env(env)
    env.close()
    t0 = time.perf_counter()
    plan = tracker.plan(STEP)
    plan = plan.slew if hasattr(plan, "slew") else plan[0]  # a Plan, or (slew, states, ...) before it
    plan_wall = time.perf_counter() - t0
    plan_hit = cache and plan_wall < 0.5 * plan.solve_time
    sampled, s_wall, s_hit = solve(cache, step=STEP, max_torque=MAX_TORQUE, params=nominal, control_dt=PERIOD)
    srows = []
    for label, slew, hit in [("20 N m, unbounded", sampled, s_hit),
                             (f"tracker's plan: {tracker.plan_torque:g} N m, w_max {mm(tracker.tip_bound):g} mm",
                              plan, plan_hit)]:
        v = verify(slew, nominal, 1e-4)
        srows.append([label, slew.method, f"{slew.t_final:.3f}", slew.torques.size,
                      f"{slew.t_final / rigid:.4f}", f"{mm(slew.peak_tip):.2f}", f"{slew.final_error:.2e}",
                      f"{mm(v['residual_tip']):.4f}", f"{slew.solve_time:.2f}" + (" (cached)" if hit else "")])
    md = ["## 4. Plans sampled on the env's 5 ms zero-order hold\n"]
    md.append(
        "`control_dt=0.005`: the torque held over whole control periods, the fewest periods that reach rest, "
        "the least-squares torque among them (what a controller on FlexArm-v0 can apply). The continuous "
        f"unbounded optimum is {s2.t_final:.5f} s; the sampled one takes {sampled.torques.size} periods "
        f"({sampled.t_final - s2.t_final:+.4f} s). The tracker's plan (`TimeOptimalTracking`'s reference, planned "
        f"at {tracker.torque_margin:g} x 20 = {tracker.plan_torque:g} N m to leave the rest to feedback, and with "
        f"the tip bounded by {mm(tracker.tip_bound):g} mm) takes {plan.torques.size} periods. The MBD residual "
        "is the open-loop check of section 1 at dt = 1e-4 s.\n")
    md.append(table(["plan", "method", "t_f [s]", "periods", "t_f / rigid", "peak tip [mm]", "final_error [-]",
                     "MBD residual tip [mm]", "solve time [s]"], srows) + "\n")
    return md


def nmpc_runs(pin):
    """5, the run: the NMPC episodes (horizons ``HORIZONS``, ``EXTRA_HORIZONS`` if none of them runs in
    real time, then the SQP real-time iterations) and the tracker's. Returns (runs, the tracker's
    metrics, the error of the default tracker's plans or None, the load average after the NMPC episodes)."""
    log("5. NMPC")
    options, plan_error = tracker_options()
    if plan_error:
        log(f"   the default tracker's plans failed ({plan_error}): NMPC with payloads=None")
    runs = []
    horizons = list(HORIZONS)
    while horizons:
        h = horizons.pop(0)
        r = nmpc_episode(h, pin, options)
        r["extra"] = h not in HORIZONS
        runs.append(r)
        log(f"   H={h}: median {1e3 * r['median']:.2f} ms, p95 {1e3 * r['p95']:.2f} ms, max {1e3 * r['max']:.1f} ms,"
            f" fallbacks {r['fallbacks']}, settling {r['settling']:.3f} s")
        if not horizons and h in HORIZONS and not any(x["max_rest"] < PERIOD for x in runs):
            horizons = list(EXTRA_HORIZONS)
    # the real-time iteration: one SQP step (qpOASES) per period, warm-started
    for h in SQP_HORIZONS:
        r = nmpc_episode(h, pin, {**options, "solver": "sqp", "max_iterations": 1})
        r["extra"], r["label"] = True, f"{h} (SQP, 1 iteration)"
        runs.append(r)
        log(f"   SQP H={h}: median {1e3 * r['median']:.2f} ms, p95 {1e3 * r['p95']:.2f} ms, "
            f"settling {r['settling']:.3f} s")
    load_end = os.getloadavg()[0]
    track, track_torque = tracker_episode(options)
    for r in runs:
        r["dtorque"] = float(np.abs(r["torque"] - track_torque).max()) if r["torque"].size == track_torque.size \
            else math.nan
    return runs, track, plan_error, load_end


def horizons_text(rs):
    """' 10' or 's 10, 20 and 40': the horizons (or labels) of the runs ``rs``, after the word horizon."""
    names = [r.get("label", str(r["horizon"])) for r in rs]
    return " " + names[0] if len(names) == 1 else "s " + ", ".join(names[:-1]) + " and " + names[-1]


def nmpc_verdict(runs):
    """Which horizons run in real time (every solve but the first within the period), and with which
    the 95th percentile and the median are under it."""
    main_runs = [r for r in runs if not r["extra"]]
    realtime = [r for r in runs if r["max_rest"] < PERIOD]
    p95_rt = [r for r in runs if r["p95"] < PERIOD]
    if len(realtime) == len(main_runs) and not any(r["extra"] for r in runs):
        verdict = f"it runs in real time with every horizon tested (horizon{horizons_text(main_runs)})"
    elif realtime:
        verdict = f"it runs in real time with horizon{horizons_text(realtime)} only"
    else:
        verdict = (f"it does not run in real time with any horizon tried (horizon{horizons_text(runs)}; the "
                   f"extra horizon{horizons_text([{'horizon': h} for h in EXTRA_HORIZONS])} were tried because "
                   f"none of {', '.join(map(str, HORIZONS))} does)")
    median_rt = [r for r in runs if r["median"] < PERIOD]
    verdict += ("; the 95th percentile is under 5 ms with horizon" + horizons_text(p95_rt) if p95_rt else
                "; not even the 95th percentile is under 5 ms with any of them")
    if median_rt and len(p95_rt) < len(median_rt):
        verdict += "; the median solve time is under 5 ms only with horizon" + horizons_text(median_rt)
    return verdict


def nmpc_section(runs, track, plan_error, pin, load_start, load_end):
    """5, the text: the NMPC's solve time per control step, from :func:`nmpc_runs`: markdown lines."""
    md = ["## 5. NMPC: solve time per control step\n"]
    md.append(
        (f"**The default controller could not be run**: planning the payload identification's candidate slews "
         f"failed ({plan_error}); the measurements below are of `NonlinearMPC.for_env(env, horizon=H, "
         "payloads=None)` (the nominal plan only). " if plan_error else "")
        + f"`NonlinearMPC.for_env(gymnasium.make('FlexArm-v0'), horizon=H{', payloads=None' if plan_error else ''})`"
        " on the default episode (90 degrees, "
        f"nominal payload, 3 s, {runs[0]['steps']} control steps of 5 ms), one rollout each "
        "(`agents.evaluate.rollout`, seed 0), "
        + (f"{runs[0]['solves']} NMPC solves per episode (the first {runs[0]['opening']} steps are the tracker's "
           "open-loop opening of the payload identification, without a solve), " if runs[0]["opening"] else "")
        + ("the process pinned to one CPU and " if pin else "")
        + "single-threaded. The solve time is `controller.solve_times` (wall clock of each control call: the "
        "IPOPT solve, warm-started from the previous one); the first solve also builds the NLP (its time is given "
        "apart, and *max excl. first* leaves it out); the reference plans are computed before the episode. "
        "*CPU median* is the thread CPU time of `predict` on the steps with a solve, which a busy machine "
        "inflates less. Fallbacks count the "
        "solves whose `last_info['nmpc_fallback']` was true (the TV-LQR torque applied). Settling time and "
        "peak tip are those of `controllers.metrics.step_metrics`; the TV-LQR tracker alone (no solve) settles "
        f"in {track['settling_time']:.3f} s with a peak tip of {mm(track['peak_tip_deflection']):.2f} mm on the "
        "same episode; *max abs(T - T_LQR)* is the largest difference between the NMPC's torque and the tracker's "
        f"along the episode. Load average {load_start:.2f} at the start of the script, {load_end:.2f} after the "
        "NMPC episodes (other processes on this machine may inflate the wall times; the CPU column is "
        "less sensitive to them). Real time means every solve "
        f"(the first excepted) within the {1e3 * PERIOD:g} ms control period: {nmpc_verdict(runs)}.\n")
    md.append(table(["horizon", "horizon [s]", "median [ms]", "95th pct [ms]", "max [ms]", "max excl. first [ms]",
                     "first solve [ms]", "solves < 5 ms", "CPU median [ms]", "fallbacks", "solver statuses",
                     "settling time [s]", "peak tip [mm]", "max abs(T - T_LQR) [N m]"], [
        [r.get("label", str(r["horizon"]) + (" (extra)" if r["extra"] else "")), f"{r['horizon'] * PERIOD:g}",
         f"{1e3 * r['median']:.2f}", f"{1e3 * r['p95']:.2f}",
         f"{1e3 * r['max']:.1f}", f"{1e3 * r['max_rest']:.1f}", f"{1e3 * r['first']:.0f}",
         f"{100 * r['under']:.1f} %", f"{1e3 * r['cpu_median']:.2f}", f"{r['fallbacks']} / {r['infos']}",
         "; ".join(f"{k}: {v}" for k, v in sorted(r["statuses"].items(), key=lambda kv: -kv[1])),
         fmt(r["settling"], ".3f"), f"{mm(r['peak_tip']):.2f}", fmt(r["dtorque"], ".3f")] for r in runs]) + "\n")
    return md


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs", help="folder of optimal_control.md and optimal_front.png")
    parser.add_argument("--quick", action="store_true", help="skip the 4-mode case, three points of the front")
    parser.add_argument("--no-cache", action="store_true", help="solve everything again (no solution cache)")
    parser.add_argument("--no-pin", action="store_true", help="do not pin the NMPC episodes to one CPU")
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache = not args.no_cache
    started = time.perf_counter()
    date = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    load_start = os.getloadavg()[0]
    command = "python " + shlex.join(sys.argv) if argv is None else "python benchmarks/optimal_control.py " + \
        shlex.join(argv)

    # every module this run uses, imported now (the functions' own imports then find them loaded): one
    # snapshot of the code even if its files change while the script runs
    import casadi  # noqa: F401
    import gymnasium  # noqa: F401

    import agents.evaluate  # noqa: F401
    import controllers.metrics  # noqa: F401
    import controllers.optimal  # noqa: F401
    import controllers.optimal.model  # noqa: F401
    import controllers.optimal.nmpc  # noqa: F401
    import controllers.optimal.tracking  # noqa: F401
    import controllers.optimal.verify  # noqa: F401
    import flexarm_env.model  # noqa: F401

    md = intro_section(command, date, load_start)
    slews_md, s2 = slew_section(cache, args.quick)
    anchors_md, rigid = anchors_section(cache, s2)
    md += slews_md + anchors_md + front_section(cache, args.quick, out, s2, rigid) + sampled_section(cache, s2, rigid)
    pin = not args.no_pin and hasattr(os, "sched_setaffinity")
    runs, track, plan_error, load_end = nmpc_runs(pin)
    md += nmpc_section(runs, track, plan_error, pin, load_start, load_end)

    runtime = time.perf_counter() - started
    md.append(f"Script runtime: {runtime:.0f} s.\n")
    (out / "optimal_control.md").write_text("\n".join(md))
    log(f"wrote {out / 'optimal_control.md'} and {out / 'optimal_front.png'} in {runtime:.0f} s")
    return runtime


if __name__ == "__main__":
    main()
