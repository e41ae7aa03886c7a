"""A sweep's report: tables over seeds (CSV + Markdown), learning curves, rliable's aggregates.

Written into the sweep folder:

``runs.csv``
    One row per run (configuration, seed): status, the metrics of
    :func:`agents.sweep.trial.score`, steps, wall times, host; a failed run with its error.
``results.csv``, ``results.md``
    One row per configuration, over its seeds: median and IQM of the nominal step's settling
    time, peak tip deflection and return, each with its 95 % bootstrap interval
    (:mod:`agents.sweep.stats`), the fraction of seeds that settle, and (with cases beyond the
    nominal step) the worst settling time over them. Classical controllers are one row each
    (deterministic: one "seed", no interval).
``learning_curves.png``
    The runs' evaluation episodes during training (return, settling time) against env steps:
    IQM over seeds with a 95 % bootstrap band, per configuration. The episode is the training
    env's seed-0 one (the nominal step unless the env draws its task); the classical lines are
    the nominal step's.
``rliable.png``, ``rliable.csv``
    With rliable installed, two or more seeds and a classical row: the normalised score
    ``best classical return / agent return`` per evaluation variant (a task; returns are
    negative costs, so 1 is as good as the best classical controller on that task, more is
    better), its IQM with stratified-bootstrap intervals, the performance profile, and the
    probability of improvement between configurations.
"""

from __future__ import annotations

import csv
import io
import math
import pathlib
import warnings

import numpy as np

from ..env_ids import arm_of_id
from ..evaluate import ARM_CASES, CASE_ARMS, CASES
from ..run_folder import atomic_write
from ..text import plural
from .stats import N_BOOTSTRAP, aggregate, bootstrap_ci, iqm
from .trial import score, unsettled_score

__all__ = ["write_report", "table_rows", "format_markdown", "format_number"]

STATS = (("settling_time", "settle [s]", 1.0), ("peak_tip_deflection", "peak tip [mm]", 1e3),
         ("return", "return", 1.0))
#: Shown (median over seeds [95 % CI]) where the sweep's cases give them (NaN otherwise).
CASE_STATS = (("worst_task_settling_time", "worst settle, nominal + payloads + targets [s]", 1.0),
              ("torque_chatter_episode", "chatter, episode [N m]", 1.0),
              ("unmodelled_chatter", "chatter, unmodelled plant [N m]", 1.0))


def format_number(v, digits=3) -> str:
    """``v`` with ``digits`` decimals; "" for None or NaN, "inf" for infinity."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:.{digits}f}"


_num = format_number


def table_rows(results: list[dict], controllers: dict, failed: list[dict] = (), reps: int = N_BOOTSTRAP) -> list[dict]:
    """One row per configuration (agents over their seeds, then the classical controllers)."""
    groups: dict[str, list[dict]] = {}
    for r in results:
        groups.setdefault(r["spec"]["configuration"], []).append(r)
    failures: dict[str, int] = {}
    for f in failed:
        failures[f["spec"]["configuration"]] = failures.get(f["spec"]["configuration"], 0) + 1
    for name in failures:
        groups.setdefault(name, [])
    rows = []
    for name, runs in groups.items():
        runs = sorted(runs, key=lambda r: r["spec"]["seed"])
        row = {"configuration": name, "kind": "agent", "seeds": len(runs), "failed": failures.get(name, 0)}
        if runs:
            for key, _, _ in STATS:
                agg = aggregate([float(r["metrics"][key]) for r in runs], n_bootstrap=reps)
                row.update({f"{key}_{k}": v for k, v in agg.items() if k != "n"})
            settled = [float(r["metrics"]["settled"]) for r in runs]
            row["settled_fraction"] = float(np.mean(settled))
            row["settled_fraction_lo"], row["settled_fraction_hi"] = bootstrap_ci(settled, np.mean, reps)
            row["worst_settling_time_median"] = float(np.median([r["metrics"]["worst_settling_time"] for r in runs]))
            for key, _, _ in CASE_STATS:
                values = [float(r["metrics"].get(key, math.nan)) for r in runs]
                if not any(math.isnan(v) for v in values):
                    row[f"{key}_median"] = float(np.median(values))
                    row[f"{key}_median_lo"], row[f"{key}_median_hi"] = bootstrap_ci(values, np.median, reps)
            row["steps"] = int(np.median([r["timesteps"] for r in runs]))
            row["train_wall_time_s"] = float(np.median([r["train_wall_time_s"] or math.nan for r in runs]))
        rows.append(row)
    for name, metrics in controllers.items():
        row = {"configuration": name, "kind": "controller", "seeds": 1, "failed": 0}
        for key, _, _ in STATS:
            v = float(metrics[key])
            row.update({f"{key}_{k}": v for k in ("median", "median_lo", "median_hi", "iqm", "iqm_lo", "iqm_hi")})
        row["settled_fraction"] = row["settled_fraction_lo"] = row["settled_fraction_hi"] = float(metrics["settled"])
        row["worst_settling_time_median"] = float(metrics["worst_settling_time"])
        for key, _, _ in CASE_STATS:
            v = float(metrics.get(key, math.nan))
            if not math.isnan(v):
                row[f"{key}_median"] = row[f"{key}_median_lo"] = row[f"{key}_median_hi"] = v
        rows.append(row)
    return rows


def nominal_text(cases) -> str:
    """What the nominal case of ``cases``'s arm is, in words: FlexArm-v0's step (0 to 90 deg, 0.1 kg),
    or a chain's move from rest, e.g. ((0, 0) to (90, 45) deg)."""
    arm = next((CASE_ARMS[c] for c in cases if c in CASE_ARMS), None)
    if arm is None or not ARM_CASES[arm].joints:
        return "the nominal step (0 to 90 deg, 0.1 kg)"
    options = CASES[ARM_CASES[arm].nominal][0][1]

    def degrees(values):
        return "(" + ", ".join(f"{math.degrees(v):.0f}" for v in values) + ")"

    return f"the nominal move ({degrees(options['initial'])} to {degrees(options['target'])} deg)"


def format_markdown(rows: list[dict], cases, title: str) -> str:
    head = ["configuration", "seeds"]
    for _, label, _ in STATS:
        head += [f"{label} median [95% CI]", f"{label} IQM [95% CI]"]
    head += ["settled", "worst settle [s]" if len(cases) > 1 else None]
    shown = [(key, label) for key, label, _ in CASE_STATS if any(f"{key}_median" in r for r in rows)]
    head += [f"{label} median [95% CI]" for _, label in shown] + ["steps", "train [s]"]
    head = [h for h in head if h is not None]
    lines = [f"# {title}", "",
             "Over seeds: median and interquartile mean (IQM) with 95 % percentile-bootstrap intervals; "
             + nominal_text(cases)
             + (f"; worst settle: the median over seeds of the worst settling time over {', '.join(cases)}"
                if len(cases) > 1 else "") + ". Classical controllers are deterministic (one row each).", "",
             "| " + " | ".join(head) + " |",
             "|" + "|".join("---" if i == 0 else "---:" for i in range(len(head))) + "|"]
    for r in rows:
        if r["seeds"] == 0:
            cells = [r["configuration"], f"0 ({r['failed']} failed)"] + [""] * (len(head) - 2)
            lines.append("| " + " | ".join(cells) + " |")
            continue
        seeds = str(r["seeds"]) + (f" ({r['failed']} failed)" if r["failed"] else "")
        cells = [r["configuration"], "-" if r["kind"] == "controller" else seeds]
        for key, _, scale in STATS:
            digits = 1 if key != "settling_time" else 3
            for stat in ("median", "iqm"):
                v, lo, hi = (scale * r[f"{key}_{stat}{s}"] for s in ("", "_lo", "_hi"))
                cells.append(_num(v, digits) if r["kind"] == "controller"
                             else f"{_num(v, digits)} [{_num(lo, digits)}, {_num(hi, digits)}]")
        frac = r["settled_fraction"]
        cells.append(("yes" if frac else "no") if r["kind"] == "controller"
                     else f"{frac:.2f} [{r['settled_fraction_lo']:.2f}, {r['settled_fraction_hi']:.2f}]")
        if len(cases) > 1:
            cells.append(_num(r["worst_settling_time_median"]))
        for key, _ in shown:
            if f"{key}_median" not in r:
                cells.append("")
            elif r["kind"] == "controller":
                cells.append(_num(r[f"{key}_median"]))
            else:
                cells.append(f"{_num(r[f'{key}_median'])} [{_num(r[f'{key}_median_lo'])}, "
                             f"{_num(r[f'{key}_median_hi'])}]")
        cells += [str(r.get("steps", "")), _num(r.get("train_wall_time_s"), 0) if r.get("train_wall_time_s") else ""]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _write_csv(path: pathlib.Path, rows: list[dict]) -> None:
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
    w.writeheader()
    w.writerows(rows)
    atomic_write(path, text.getvalue())


def run_rows(results: list[dict], failed: list[dict]) -> list[dict]:
    rows = []
    for r in results:
        s = r["spec"]
        rows.append({"run": s["name"], "configuration": s["configuration"], "algo": s["algo"], "env_id": s["env_id"],
                     "seed": s["seed"], "status": "finished", **r["metrics"], "timesteps": r["timesteps"],
                     "train_wall_time_s": r["train_wall_time_s"], "sessions": r["sessions"], "host": r["host"],
                     "error": ""})
    for f in failed:
        s = f["spec"]
        rows.append({"run": s["name"], "configuration": s["configuration"], "algo": s["algo"], "env_id": s["env_id"],
                     "seed": s["seed"], "status": "failed", "error": f["error"]})
    return sorted(rows, key=lambda r: (r["configuration"], r["seed"]))


def _curves(results: list[dict]) -> dict:
    """configuration -> (timesteps, returns (seeds x points), settling (seeds x points)) on the common grid."""
    groups: dict[str, list[dict]] = {}
    for r in results:
        if r["history"]["timesteps"]:
            groups.setdefault(r["spec"]["configuration"], []).append(r["history"])
    out = {}
    for name, hs in groups.items():
        common = sorted(set.intersection(*(set(h["timesteps"]) for h in hs)))
        if not common:
            continue
        ret = np.array([[h["results"][h["timesteps"].index(t)] for t in common] for h in hs])
        st = np.array([[h["settling_time"][h["timesteps"].index(t)] for t in common] for h in hs])
        out[name] = (np.array(common), ret, st)
    return out


def plot_learning_curves(path: pathlib.Path, results: list[dict], controllers: dict, reps: int = N_BOOTSTRAP) -> bool:
    curves = _curves(results)
    if not curves:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4), dpi=100)
    cap = max(unsettled_score(arm_of_id(r["spec"]["env_id"])) for r in results)
    for k, (name, (t, ret, st)) in enumerate(curves.items()):
        color = f"C{k % 10}"
        for ax, data in ((a1, ret), (a2, np.minimum(st, cap))):
            mid = np.array([iqm(data[:, j]) for j in range(data.shape[1])])
            band = np.array([bootstrap_ci(data[:, j], iqm, reps) for j in range(data.shape[1])])
            ax.plot(t, mid, color=color, lw=1.5, label=f"{name} ({plural(data.shape[0], 'seed')})")
            ax.fill_between(t, band[:, 0], band[:, 1], color=color, alpha=0.2, lw=0)
    for k, (name, m) in enumerate(controllers.items()):
        a1.axhline(m["return"], color="0.4", ls=(0, (4, 2 + k)), lw=0.8, label=f"{name} (nominal step)")
        if math.isfinite(m["settling_time"]):
            a2.axhline(m["settling_time"], color="0.4", ls=(0, (4, 2 + k)), lw=0.8)
    a1.set_ylabel("evaluation return (the training env's seed-0 episode)")
    a2.set_ylabel(f"settling time [s] ({cap:g} = not settled)")
    for ax in (a1, a2):
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
    a1.legend(fontsize=7)
    fig.suptitle("Learning curves: IQM over seeds, 95 % bootstrap band")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def _tasks(rows: list[dict]) -> dict:
    return {(r["case"], r["variant"]): float(r["episode_return"]) for r in rows}


def rliable_scores(results: list[dict], controller_rows: dict) -> dict:
    """configuration -> (seeds x tasks) normalised scores (see the module docstring), or {}."""
    if not controller_rows:
        return {}
    refs: dict = {}
    for rows in controller_rows.values():
        for task, ret in _tasks(rows).items():
            refs[task] = max(refs.get(task, -math.inf), ret)
    tasks = sorted(t for t, v in refs.items() if v < 0)
    groups: dict[str, list] = {}
    for r in results:
        own = _tasks(r["rows"])
        if all(t in own for t in tasks):
            groups.setdefault(r["spec"]["configuration"], []).append(
                [refs[t] / own[t] if own[t] < 0 else math.inf for t in tasks])
    return {k: np.array(v) for k, v in groups.items() if len(v) >= 2} if tasks else {}


def write_rliable(out: pathlib.Path, results: list[dict], controller_rows: dict, reps: int = N_BOOTSTRAP) -> bool:
    scores = rliable_scores(results, controller_rows)
    if not scores:
        return False
    try:
        from rliable import library as rly
        from rliable import metrics
    except ImportError:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    finite = {k: np.minimum(v, 10.0) for k, v in scores.items()}  # a return near 0 would dominate the mean
    taus = np.linspace(0, 2, 81)
    names = list(finite)
    pairs = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            pairs[f"{a} > {b}"] = (finite[a], finite[b])
    p_point, p_interval = ({}, {})
    # rliable's stratified bootstrap draws from numpy's global generator (its random_state
    # argument does not reach StratifiedBootstrap.update_indices): seed it, then restore it
    saved = np.random.get_state()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)  # arch 7
        try:
            np.random.seed(0)
            point, interval = rly.get_interval_estimates(finite, lambda x: np.array([metrics.aggregate_iqm(x)]),
                                                         reps=reps, random_state=np.random.RandomState(0))
            np.random.seed(1)
            profiles, profile_cis = rly.create_performance_profile(finite, taus, reps=reps)
            if pairs:
                np.random.seed(2)
                p_point, p_interval = rly.get_interval_estimates(pairs, metrics.probability_of_improvement,
                                                                 reps=reps, random_state=np.random.RandomState(2))
        finally:
            np.random.set_state(saved)
    rows = [{"what": "IQM score", "configuration": k, "value": float(point[k][0]),
             "lo": float(interval[k][0, 0]), "hi": float(interval[k][1, 0])} for k in names]
    rows += [{"what": "P(improvement)", "configuration": k, "value": float(p_point[k]),
              "lo": float(np.ravel(p_interval[k])[0]), "hi": float(np.ravel(p_interval[k])[1])} for k in pairs]
    _write_csv(out / "rliable.csv", rows)
    ncols = 3 if pairs else 2
    fig, axes = plt.subplots(1, ncols, figsize=(5 * ncols, 3.8), dpi=100)
    ax = axes[0]
    for k, name in enumerate(names):
        lo, hi = interval[name][:, 0]
        ax.barh(k, hi - lo, left=lo, color=f"C{k % 10}", alpha=0.6)
        ax.plot([point[name][0]] * 2, [k - 0.4, k + 0.4], color="k")
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.axvline(1.0, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("IQM of score (1 = best classical)")
    ax = axes[1]
    for k, name in enumerate(names):
        ax.plot(taus, profiles[name], color=f"C{k % 10}", label=name)
        ax.fill_between(taus, profile_cis[name][0], profile_cis[name][1], color=f"C{k % 10}", alpha=0.2, lw=0)
    ax.set_xlabel(r"score $\tau$")
    ax.set_ylabel(r"fraction of runs with score > $\tau$")
    ax.legend(fontsize=7)
    if pairs:
        ax = axes[2]
        for k, name in enumerate(pairs):
            lo, hi = np.ravel(p_interval[name])[:2]
            ax.barh(k, hi - lo, left=lo, color="C0", alpha=0.5)
            ax.plot([p_point[name]] * 2, [k - 0.4, k + 0.4], color="k")
        ax.set_yticks(range(len(pairs)), list(pairs), fontsize=7)
        ax.axvline(0.5, color="0.5", ls="--", lw=0.8)
        ax.set_xlim(0, 1)
        ax.set_xlabel("P(X > Y)")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "rliable.png")
    plt.close(fig)
    return True


def write_report(out, results: list[dict], failed: list[dict], controller_rows: dict, cases, title: str,
                 reps: int = N_BOOTSTRAP) -> list:
    """Write every file of the module docstring into ``out``; returns the paths written.
    ``reps``: bootstrap resamples of every interval (ours and rliable's)."""
    out = pathlib.Path(out)
    controllers = {name: score(rows) for name, rows in controller_rows.items()}
    rows = table_rows(results, controllers, failed, reps)
    written = []
    _write_csv(out / "runs.csv", run_rows(results, failed))
    written.append(out / "runs.csv")
    _write_csv(out / "results.csv", rows)
    atomic_write(out / "results.md", format_markdown(rows, cases, title))
    written += [out / "results.csv", out / "results.md"]
    if plot_learning_curves(out / "learning_curves.png", results, controllers, reps):
        written.append(out / "learning_curves.png")
    if write_rliable(out, results, controller_rows, reps):
        written += [out / "rliable.png", out / "rliable.csv"]
    return written
