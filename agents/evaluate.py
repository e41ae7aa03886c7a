"""flexarm evaluate: agents and classical controllers on the same cases and metrics.

    flexarm evaluate [--pretrained] [--agent [algo=]path.zip[@env_id] ...]
                     [--controllers fl composite pd zv zvd time_optimal nmpc]
                     [--cases nominal payload noise targets unmodelled]
                     [--out out/evaluate] [--address ADDRESS] [--trust-model-file]

An agent's algorithm and env (FlexArm-v0 or FlexArmResidual-v0) are read from the model file
(its flexarm.json), its run's config.yml or the shipped agents' manifest; an algo or env id
given on the command line that contradicts them is refused. Model files are loaded without
unpickling anything (agents.model_files); --trust-model-file uses SB3's full loader, which
runs code from the file.

The optimal-control baselines (``time_optimal``, ``nmpc``; CasADi, the ``optimal`` extra)
solve their plans on first use and cache them; NMPC runs env by env (its warm start is one
environment's), and a control step whose solve failed (NMPC then applies the TV-LQR torque;
without a plan either applies the stationary LQR) is counted in ``solver_fallbacks``.

With ``--address`` the (policy, case group) pairs run as Ray tasks, on an embedded Ray
(``local``) or a cluster (the ``sweep`` extra); every episode is deterministic, so the
numbers are those of the local run.

Cases (every policy, deterministic, the same seeds):

* ``nominal``: the step from 0 to 90 degrees with the nominal payload (0.1 kg);
* ``payload``: the same step with payloads 0, 0.05, .., 0.3 kg (reset option; the policies
  keep their nominal models and observation scales);
* ``noise``: Gaussian observation noise of standard deviation 0.001, 0.003, 0.01 (observation
  units), three seeds each, metrics averaged;
* ``targets``: steps from 0 to 15, 30, 60, 120, 180 and -90 degrees;
* ``unmodelled``: the nominal step on arms with 3 and 4 bending modes (the third at 85 Hz),
  the policy observing the first two (``observed_modes=2``): dynamics it was not given.

Every case pins the target, the start and the payload (reset options), and an agent keeps
the interface of its training env (``observation``, ``observed_modes``, ``max_torque``,
``control_dt``, a residual agent's ``base`` and ``residual_bound``; read from its model file),
so an agent trained on the task family is scored on exactly these episodes.

Writes ``metrics.csv`` (one row per policy, case, variant and seed, the metrics of
:mod:`controllers.metrics`), ``summary.md`` (the table printed) and one figure per case,
``<case>.png``: joint angle, tip deflection and torque of every policy, one column per
variant shown, plus ``payload_settling.png`` (settling time and peak tip deflection against
payload).

Each policy runs the cases of its arm (one link: nominal ... unmodelled; each chain arm its
nominal move from rest and six goals: two_link, two_link_goals on FlexArm2-v0, three_link,
three_link_goals on FlexArm3-v0); a policy with none of its cases in --cases is skipped with one
line, and if nothing is left to run the command exits with 2. Without matplotlib (the
``plot`` extra) the figures are skipped, and without CasADi (``optimal``) the time_optimal
and nmpc controllers, each with one line saying which extra to install.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import pathlib
import sys
import tempfile
import time

import numpy as np

import agents  # noqa: F401  (registers the envs, also in a fresh Ray worker that runs _remote_group)
import flexarm_env  # noqa: F401
from controllers.metrics import joint_step_metrics, step_metrics
from flexarm_env.envs.vector import FlexArmVectorEnv
from flexarm_env.tasks.reach import REACH_ARMS
from flexarm_env.tasks.slew import DEFAULT_MAX_TORQUE

from .config import ConfigError
from .env_ids import ARM_ENV_IDS, ONE_LINK, arm_of_id, arm_slug
from .extras import available, missing_extra, missing_module
from .policies import (
    CONTROLLER_NAMES,
    PolicySpec,
    case_env_kwargs,
    controller_spec,
    make_env,
    parse_agent,
    pretrained_specs,
)
from .progress import Progress
from .ray_cluster import check_address, connect
from .run_folder import check_writable
from .text import plain_text, plural

__all__ = ["CASES", "ARM_CASES", "CASE_ARMS", "ArmCases", "arm_of_spec", "reach_goals", "rollout", "run_metrics",
           "evaluate", "main"]

DEG = math.pi / 180
#: Every case pins the whole task through reset options, so that a policy whose training env
#: drew targets, starts or payloads (``step_range``, ...) is evaluated on exactly these.
NOMINAL = {"target": 90 * DEG, "initial_angle": 0.0, "payload_mass": 0.1, "payload_inertia": 0.001}
#: The slews of the targets case [deg] (from 0): both ends of the task family and a negative one.
TARGETS = (15, 30, 60, 120, 180, -90)
#: The unmodelled-modes case: 3 and 4 bending modes simulated, the two of the nominal model observed.
UNMODELLED = (3, 4)
#: The one-link arm's cases (FlexArm-v0 and its residual env), the nominal step first.
ONE_LINK_CASES = {
    "nominal": [({}, NOMINAL, [0])],
    "payload": [({}, {**NOMINAL, "payload_mass": m}, [0]) for m in (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3)],
    "noise": [({"observation_noise": s}, NOMINAL, [0, 1, 2]) for s in (0.001, 0.003, 0.01)],
    "targets": [({}, {**NOMINAL, "target": d * DEG}, [0]) for d in TARGETS],
    "unmodelled": [({"n_modes": n, "observed_modes": 2}, NOMINAL, [0]) for n in UNMODELLED],
}
#: The goals of a chain arm's goals case: six, drawn once (uniform in +-90 deg for every joint,
#: numpy seed 14, rounded to 4 decimals) from rest at zero.
GOALS_SEED, N_GOALS = 14, 6


def reach_goals(n_joints: int) -> tuple[tuple[float, ...], ...]:
    """The goals of an ``n_joints`` chain's goals case [rad] (:data:`GOALS_SEED`)."""
    draw = np.random.default_rng(GOALS_SEED).uniform(-math.pi / 2, math.pi / 2, (N_GOALS, n_joints))
    return tuple(tuple(round(float(v), 4) for v in g) for g in draw)


def _reach_cases(arm: str) -> dict:
    """A chain arm's cases: ``<arm>`` (its default target from rest at zero, e.g. FlexArm2-v0's
    (0, 0) -> (90, 45) deg) and ``<arm>_goals`` (:func:`reach_goals`)."""
    reach = REACH_ARMS[arm]
    rest = (0.0,) * reach.n_joints
    name = arm_slug(arm)
    return {name: [({}, {"target": tuple(reach.target), "initial": rest}, [0])],
            f"{name}_goals": [({}, {"target": g, "initial": rest}, [0]) for g in reach_goals(reach.n_joints)]}


@dataclasses.dataclass(frozen=True)
class ArmCases:
    """One arm's evaluation: its env, its cases (the nominal one first) and its joints (none named for one link)."""

    env_id: str
    cases: tuple[str, ...]
    joints: tuple[str, ...] = ()

    @property
    def nominal(self) -> str:
        """The case of the table's settling time, peak tip and return."""
        return self.cases[0]

    @property
    def title(self) -> str:
        """The figures' title: the env and, for a chain, which line style is which joint."""
        if not self.joints:
            return self.env_id
        return f"{self.env_id} ({', '.join(f'{j} {n}' for j, (_, n) in zip(self.joints, LINE_STYLES))})"


#: The line styles of a chain's joints in the figures, shoulder first.
LINE_STYLES = (("-", "solid"), ("--", "dashed"), (":", "dotted"), ("-.", "dash-dotted"))
_CHAIN_CASES = {arm: _reach_cases(arm) for arm in REACH_ARMS}
#: Every arm's evaluation (the one table of cases per arm): FlexArm-v0's cases, then per chain arm of
#: REACH_ARMS its nominal case and its goals case (``two_link``, ``two_link_goals``, ``three_link``, ...).
ARM_CASES = {ONE_LINK: ArmCases(ARM_ENV_IDS[ONE_LINK], tuple(ONE_LINK_CASES)),
             **{arm: ArmCases(ARM_ENV_IDS[arm], tuple(cases), REACH_ARMS[arm].params.joints)
                for arm, cases in _CHAIN_CASES.items()}}
#: Every case: (env kwargs, reset options, seeds) per variant.
CASES = {**ONE_LINK_CASES, **{c: v for cases in _CHAIN_CASES.values() for c, v in cases.items()}}
#: The arm of each case.
CASE_ARMS = {case: arm for arm, a in ARM_CASES.items() for case in a.cases}
#: The variants drawn in each case's figure.
SHOWN = {"nominal": [0], "payload": [0, 2, 4, 6], "noise": [0, 1, 2], "targets": [0, 1, 3, 4, 5], "unmodelled": [0, 1],
         **{c: [0] if c == a.nominal else [0, 1, 2, 3] for arm, a in ARM_CASES.items() if arm in REACH_ARMS
            for c in a.cases}}


def _joint_targets(env_kwargs, options):
    return "target ({}) deg".format(", ".join(f"{v / DEG:.0f}" for v in options["target"]))


#: Each case's variant label, from its env kwargs and reset options.
LABELS = {
    "nominal": lambda env_kwargs, options: "90 deg, 0.1 kg",
    "payload": lambda env_kwargs, options: f"payload {options['payload_mass']:.2f} kg",
    "noise": lambda env_kwargs, options: f"noise {env_kwargs['observation_noise']:g}",
    "targets": lambda env_kwargs, options: f"target {round(options['target'] / DEG)} deg",
    "unmodelled": lambda env_kwargs, options: f"{env_kwargs['n_modes']} modes, {env_kwargs['observed_modes']} observed",
    **{c: _joint_targets for cases in _CHAIN_CASES.values() for c in cases},
}


def variant_label(case, env_kwargs, options):
    return LABELS[case](env_kwargs, options)


def rollout(policy, env, seed=0, options=None) -> dict:
    """One deterministic episode: time series from the env's ``info`` and the rewards.

    FlexArm-v0 (and its residual env): ``theta``, ``tip_deflection``, ``torque`` (N + 1,);
    a chain (FlexArm2-v0, FlexArm3-v0, ...: ``joint_angles`` in ``info``): ``angles``, ``tips``,
    ``torques`` (N + 1, n joints), ``initial`` and ``joints`` (the joints' names, shoulder first).
    ``torque[k]`` is held over [t[k], t[k+1]) (the last repeats). :func:`run_metrics` reads either.
    """
    obs, info = env.reset(seed=seed, options=options)
    chain = "joint_angles" in info
    keys = ("joint_angles", "tip_deflections", "torques") if chain else ("theta", "tip_deflection", "torque")
    state, start = None, np.ones(1, dtype=bool)
    t, angle, tip, torque, rewards = [0.0], [info[keys[0]]], [info[keys[1]]], [], []
    initial = info[keys[0]]
    fallbacks = 0
    done = False
    while not done:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        info = getattr(policy, "last_info", {})
        fallbacks += bool(info.get("nmpc_fallback", False) or info.get("plan_fallback", False))
        start = np.zeros(1, dtype=bool)
        obs, r, terminated, truncated, info = env.step(action)
        t.append(info["time"])
        angle.append(info[keys[0]])
        tip.append(info[keys[1]])
        torque.append(info[keys[2]])
        rewards.append(r)
        done = terminated or truncated
    torque.append(torque[-1])
    run = {"t": np.array(t), "rewards": np.array(rewards), "terminated": bool(terminated), "target": info["target"],
           "solver_fallbacks": fallbacks}
    if chain:
        config = env.unwrapped.config
        run.update(angles=np.array(angle), tips=np.array(tip), torques=np.array(torque), initial=np.array(initial),
                   max_torque=np.asarray(config.task.max_torque), joints=tuple(config.params.joints))
    else:
        run.update(theta=np.array(angle), tip_deflection=np.array(tip), torque=np.array(torque))
    return run


def run_metrics(run: dict, max_torque=DEFAULT_MAX_TORQUE) -> dict:
    """The metrics of a :func:`rollout`: :func:`~controllers.metrics.step_metrics` for one link; for
    a chain (``angles`` in ``run``) the same names over the whole arm (the arm's settling time, the
    largest peak tip, overshoot, chatter ... of its joints, torques relative to each joint's
    limit), and per joint (``run["joints"]``: ``shoulder_*``, ``elbow_*``, ``wrist_*`` ...) its
    settling time and peak tip."""
    if "angles" not in run:
        return step_metrics(run["t"], run["theta"], run["tip_deflection"], run["torque"], run["target"], 0.0,
                            max_torque, run["rewards"])
    m = joint_step_metrics(run["t"], run["angles"], run["tips"], run["torques"], run["target"], run["initial"],
                           run["max_torque"], run["rewards"])
    joints = m["joints"]
    out = {}
    for key in joints[0]:
        values = [j[key] for j in joints]
        out[key] = any(values) if key == "saturated" else (sum(values) if key in ("control_energy", "itae")
                                                           else max(values))
    out["settling_time"] = m["settling_time"]
    out["episode_return"] = m["episode_return"]
    for name, j in zip(run["joints"], joints, strict=True):
        out[f"{name}_settling_time"] = j["settling_time"]
        out[f"{name}_peak_tip_deflection"] = j["peak_tip_deflection"]
    return out


def rollout_batch(policy, env_kwargs: dict, options: list[dict], seeds: list[int]) -> list[dict]:
    """The episodes ``(options[i], seeds[i])`` at once on the batched env (same numbers as
    :func:`rollout` on single envs); each sub-environment's first episode is recorded."""
    n = len(options)
    venv = FlexArmVectorEnv(n, **env_kwargs)
    keys = sorted({k for o in options for k in o})
    per_env = {k: np.array([o.get(k, np.nan) for o in options]) for k in keys}
    for k, v in per_env.items():
        if np.isnan(v).any():
            raise ValueError(f"batched rollouts need option {k!r} for every episode")
    obs, info = venv.reset(seed=list(seeds), options=per_env or None)
    state, start = None, np.ones(n, dtype=bool)
    rec = {k: [info[k].copy()] for k in ("theta", "tip_deflection")}
    rec["t"], rec["torque"], rec["rewards"] = [np.zeros(n)], [], []
    running = np.ones(n, dtype=bool)
    length = np.full(n, -1)
    terminated_any = np.zeros(n, dtype=bool)
    k = 0
    while running.any():
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(n, dtype=bool)
        obs, r, term, trunc, info = venv.step(action)
        k += 1
        rec["t"].append(info["time"].copy())
        rec["theta"].append(info["theta"].copy())
        rec["tip_deflection"].append(info["tip_deflection"].copy())
        rec["torque"].append(info["torque"].copy())
        rec["rewards"].append(r.copy())
        ended = running & (term | trunc)
        length[ended] = k
        terminated_any |= ended & term
        running &= ~ended
    venv.close()
    arr = {key: np.array(v) for key, v in rec.items()}
    runs = []
    for i in range(n):
        L = length[i]
        torque = np.append(arr["torque"][:L, i], arr["torque"][L - 1, i])
        runs.append({"t": arr["t"][: L + 1, i], "theta": arr["theta"][: L + 1, i],
                     "tip_deflection": arr["tip_deflection"][: L + 1, i], "torque": torque,
                     "rewards": arr["rewards"][:L, i], "terminated": bool(terminated_any[i]),
                     "target": float(options[i].get("target", math.pi / 2))})
    return runs


def _groups(cases) -> tuple[dict, list]:
    """({case: {variant label: {}}}, [(case, env_kwargs, [(label, options, seed), ...]), ...])."""
    series, tasks = {}, []
    for case in cases:
        series[case] = {}
        groups = {}
        for env_kwargs, options, seeds in CASES[case]:
            label = variant_label(case, env_kwargs, options)
            series[case][label] = {}
            for seed in seeds:
                groups.setdefault(tuple(sorted(env_kwargs.items())), []).append((label, options, seed))
        tasks += [(case, dict(kw), episodes) for kw, episodes in groups.items()]
    return series, tasks


def evaluate_group(spec: PolicySpec, case: str, env_kwargs: dict, episodes, max_torque=DEFAULT_MAX_TORQUE,
                   batched=True) -> tuple[list[dict], list[dict]]:
    """One policy on the episodes of one case that share env kwargs: (metric rows, runs)."""
    env = make_env(spec, env_kwargs)
    policy = spec.build(env)
    if batched and spec.env_id == ARM_ENV_IDS[ONE_LINK] and getattr(policy, "batched", True):
        runs = rollout_batch(policy, case_env_kwargs(spec.env_kwargs, env_kwargs), [o for _, o, _ in episodes],
                             [s for _, _, s in episodes])
    else:
        runs = [rollout(policy, env, seed, options) for _, options, seed in episodes]
    env.close()
    rows = []
    for (label, _, seed), run in zip(episodes, runs):
        m = run_metrics(run, max_torque)
        rows.append({"policy": spec.name, "case": case, "variant": label, "seed": seed,
                     "terminated": run["terminated"], **m, "solver_fallbacks": run.get("solver_fallbacks", 0)})
    return rows, runs


def _remote_group(spec: PolicySpec, model_bytes, case, env_kwargs, episodes, max_torque, batched):
    """:func:`evaluate_group` on a Ray worker: an agent's file travels with the task (its path
    need not exist on the worker's node)."""
    if model_bytes is None:
        return evaluate_group(spec, case, env_kwargs, episodes, max_torque, batched)
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / pathlib.Path(spec.path).name
        path.write_bytes(model_bytes)
        return evaluate_group(dataclasses.replace(spec, path=str(path)), case, env_kwargs, episodes, max_torque,
                              batched)


def arm_of_spec(spec: PolicySpec) -> str:
    """The arm ``spec``'s policy acts on (:func:`agents.env_ids.arm_of_id` of its env)."""
    return arm_of_id(spec.env_id)


def _of_arm(spec: PolicySpec, case: str) -> bool:
    """True if ``case`` is a case of the arm ``spec``'s policy acts on."""
    return CASE_ARMS[case] == arm_of_spec(spec)


#: The controllers that need CasADi (the ``optimal`` extra).
OPTIMAL_CONTROLLERS = ("time_optimal", "nmpc")


def _cases_of(arm: str) -> list[str]:
    return list(ARM_CASES[arm].cases)


def plan_cases(specs, cases, explicit: bool = True) -> tuple[list[str], list[str]]:
    """(the cases that run, one line per policy or case left out): each policy runs the cases of
    its arm (:func:`evaluate`); a policy none of whose cases is in ``cases`` is left out, and, if
    ``explicit`` (given on the command line), a case no policy runs. ConfigError (one line,
    naming the policies, their arm and its cases) if nothing at all would run."""
    cases = list(dict.fromkeys(cases))
    if not cases:
        raise ConfigError("nothing to evaluate: --cases is empty; choose from " + ", ".join(CASES))
    arms = {}
    for spec in specs:
        arms.setdefault(arm_of_spec(spec), []).append(spec.name)
    idle = {arm: names for arm, names in arms.items() if not set(_cases_of(arm)) & set(cases)}
    run = [c for c in cases if any(c in _cases_of(arm) for arm in arms)]

    def acts(arm):
        return "acts" if len(idle[arm]) == 1 else "act"

    if not run:
        raise ConfigError(f"--cases {' '.join(cases)}: no policy given runs these cases; " + "; ".join(
            f"{', '.join(idle[arm])} {acts(arm)} on the {arm} arm, whose cases are {', '.join(_cases_of(arm))}"
            for arm in idle))
    notes = [f"skipped {', '.join(idle[arm])}: {'it acts' if acts(arm) == 'acts' else 'they act'} on the {arm} "
             f"arm, and --cases has none of its cases ({', '.join(_cases_of(arm))})" for arm in idle]
    if explicit:
        notes += [f"skipped case {c}: no policy given acts on the {CASE_ARMS[c]} arm" for c in cases if c not in run]
    return run, notes


def without_missing_extras(specs) -> tuple[list, list[str]]:
    """(``specs`` less the optimal-control controllers when CasADi is not installed, one line
    saying so, or none). ConfigError if that leaves nothing."""
    optimal = [s for s in specs if s.kind == "controller" and s.name in OPTIMAL_CONTROLLERS]
    if not optimal or available("casadi"):
        return list(specs), []
    names = [s.name for s in optimal]
    kept = [s for s in specs if s not in optimal]
    if not kept:
        raise ConfigError(f"--controllers {' '.join(names)}: {missing_extra('casadi')}")
    return kept, [f"skipped {', '.join(names)}: {missing_extra('casadi')}"]


def evaluate(specs, cases, max_torque=DEFAULT_MAX_TORQUE, batched=True, address=None, progress=False):
    """Every policy on every case: (rows of metrics, {case: {variant: {policy: series}}}).

    Each policy runs the cases of its own arm (:data:`ARM_CASES`: FlexArm-v0's, or a chain arm's,
    e.g. ``two_link`` and ``two_link_goals``); a case no policy can run is left out.
    Policies on FlexArm-v0 run each group of variants sharing env kwargs as one batched
    rollout (``batched``); residual agents, whose env wraps a controller, run one by one.
    With ``address`` (``local`` for an embedded Ray, ``auto``, ``host:port``) each (policy,
    group) is a Ray task; the rows are the same, in the same order, as without. ``progress``:
    report the episodes done, the time and an estimate of the rest on stderr (:mod:`agents.progress`).
    """
    cases = [c for c in cases if any(_of_arm(spec, c) for spec in specs)]  # each policy on its arm's cases
    series, tasks = _groups(cases)
    jobs = [(spec, case, kw, episodes) for spec in specs for case, kw, episodes in tasks if _of_arm(spec, case)]
    report = Progress("flexarm evaluate", sum(len(j[3]) for j in jobs)) if progress and jobs else None
    if address is None:
        outputs = []
        for spec, case, kw, episodes in jobs:
            outputs.append(evaluate_group(spec, case, kw, episodes, max_torque, batched))
            if report is not None:
                report.advance(len(episodes), f"{spec.name} on {case}")
    else:
        outputs = _run_on_ray(jobs, address, max_torque, batched, report)
    rows = []
    for (spec, case, _, episodes), (group_rows, runs) in zip(jobs, outputs):
        rows += group_rows
        for (label, _, _), run in zip(episodes, runs):
            series[case][label].setdefault(spec.name, run)
    # the rows in the order of the case loop (case, then policy), as the table has always been
    order = {case: i for i, case in enumerate(cases)}
    rows.sort(key=lambda r: order[r["case"]])
    return rows, series


def _run_on_ray(jobs, address, max_torque, batched, report=None):
    import ray

    connect(check_address(address))
    task = ray.remote(num_cpus=1)(_remote_group)
    blobs = {}
    for spec, *_ in jobs:
        if spec.kind == "agent" and spec.path not in blobs:
            blobs[spec.path] = ray.put(pathlib.Path(spec.path).read_bytes())
    refs = [task.remote(spec, blobs.get(spec.path) if spec.kind == "agent" else None, case, kw, episodes, max_torque,
                        batched) for spec, case, kw, episodes in jobs]
    if report is not None:
        pending = {ref: (spec, case, len(episodes)) for ref, (spec, case, _, episodes) in zip(refs, jobs)}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            spec, case, n = pending.pop(ready[0])
            report.advance(n, f"{spec.name} on {case}")
    return ray.get(refs)


def summarize(rows) -> list[dict]:
    """Mean over seeds per (policy, case, variant)."""
    groups = {}
    for r in rows:
        groups.setdefault((r["policy"], r["case"], r["variant"]), []).append(r)
    out = []
    for (policy, case, variant), rs in groups.items():
        keys = [k for k in rs[0] if k not in ("policy", "case", "variant", "seed", "terminated", "solver_fallbacks")]
        mean = {k: float(np.mean([r[k] for r in rs])) for k in keys}
        out.append({"policy": policy, "case": case, "variant": variant, "episodes": len(rs),
                    "terminated": any(r["terminated"] for r in rs), **mean,
                    "solver_fallbacks": sum(r.get("solver_fallbacks", 0) for r in rs)})
    return out


def format_summary(summary) -> str:
    cols = [("policy", "policy"), ("case", "case"), ("variant", "variant"), ("settling_time", "settle [s]"),
            ("rise_time", "rise [s]"), ("overshoot", "overshoot [%]"), ("steady_state_error", "ss error [deg]"),
            ("peak_tip_deflection", "peak tip [mm]"), ("residual_vibration", "residual [mm]"),
            ("peak_torque", "peak T [N m]"), ("control_energy", "int T^2"), ("torque_chatter", "chatter [N m]"),
            ("torque_chatter_episode", "chatter (ep) [N m]"),
            ("itae", "ITAE"),
            ("episode_return", "return")]

    def cell(k, v):
        if isinstance(v, str):
            return v
        if isinstance(v, bool):
            return "yes" if v else "no"
        if not math.isfinite(v):
            return "inf"
        if k in ("peak_tip_deflection", "residual_vibration"):
            return f"{1e3 * v:.2f}"
        if k == "steady_state_error":
            return f"{math.degrees(v):.3f}"
        if k in ("settling_time", "rise_time"):
            return f"{v:.3f}"
        return f"{v:.2f}"

    table = [[h for _, h in cols]] + [[cell(k, r[k]) for k, _ in cols] for r in summary]
    widths = [max(len(row[i]) for row in table) for i in range(len(cols))]

    def line(row):
        cells = (c.ljust(w) if i < 3 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths)))
        return "| " + " | ".join(cells) + " |"

    rule = "|" + "|".join(("-" * (w + 2)) if i < 3 else ("-" * (w + 1) + ":") for i, w in enumerate(widths)) + "|"
    lines = [line(table[0]), rule] + [line(row) for row in table[1:]]
    return "\n".join(lines)


#: Above this many rows the printed summary is :func:`format_compact`'s (the full table goes to summary.md).
COMPACT_ABOVE = 30


def format_compact(summary) -> str:
    """One row per (policy, case): its variants, the median and worst settling time [s] and the worst peak tip
    [mm] over them (the full table, one row per variant, is :func:`format_summary`'s)."""
    groups = {}
    for r in summary:
        groups.setdefault((r["policy"], r["case"]), []).append(r)
    lines = ["| policy | case | variants | median settle [s] | worst settle [s] | worst peak tip [mm] |",
             "|---|---|---:|---:|---:|---:|"]
    for (policy, case), rs in groups.items():
        settle = np.array([r["settling_time"] for r in rs])
        worst = float(np.max(settle))
        median = float(np.median(settle))
        tip = 1e3 * max(r["peak_tip_deflection"] for r in rs)
        lines.append(f"| {policy} | {case} | {len(rs)} | {median:.3f} | {worst:.3f} | {tip:.1f} |")
    return "\n".join(lines)


#: (colour, line style) per policy: the ten colours of matplotlib's cycle solid, then dashed, then dotted.
POLICY_STYLES = tuple((f"C{c}", ls) for ls in ("-", "--", ":") for c in range(10))


def policy_styles(names) -> dict:
    """A distinct (colour, line style) for each of ``names`` (in order), the same in every figure of a run."""
    names = list(dict.fromkeys(names))
    return {name: POLICY_STYLES[k % len(POLICY_STYLES)] for k, name in enumerate(names)}


def legend_below(fig, ax) -> None:
    """``ax``'s legend under the figure's axes, as many columns as its width holds, so it covers no data or
    title; the axes are laid out above it."""
    handles, names = ax.get_legend_handles_labels()
    width, height = fig.get_size_inches()
    columns = max(1, min(len(names), int(width / 1.6)))
    rows = -(-len(names) // columns)
    fig.legend(handles, names, loc="lower center", ncol=columns, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0.0, min(0.5, (0.2 * rows + 0.1) / height), 1.0, 1.0))


def plot(out: pathlib.Path, series, summary) -> list[pathlib.Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    styles = policy_styles(r["policy"] for r in summary)
    for case, variants in series.items():
        labels = list(variants)
        shown = [labels[i] for i in SHOWN[case] if i < len(labels)]
        fig, axes = plt.subplots(3, len(shown), figsize=(4.2 * len(shown), 7.5), dpi=100, squeeze=False, sharex=True)
        for j, label in enumerate(shown):
            for name, run in variants[label].items():
                color, line = styles[name]
                if "angles" in run:  # a chain: the shoulder solid, the elbow (link 2) dashed, ... (LINE_STYLES)
                    for joint, (style, _) in zip(range(run["angles"].shape[1]), LINE_STYLES):
                        axes[0, j].plot(run["t"], np.degrees(run["angles"][:, joint]), color=color, ls=style, lw=1.2,
                                        label=name if joint == 0 else None)
                        axes[1, j].plot(run["t"], 1e3 * run["tips"][:, joint], color=color, ls=style, lw=1.2)
                        axes[2, j].step(run["t"], run["torques"][:, joint], where="post", color=color, ls=style,
                                        lw=1.0)
                    continue
                axes[0, j].plot(run["t"], np.degrees(run["theta"]), color=color, ls=line, lw=1.2, label=name)
                axes[1, j].plot(run["t"], 1e3 * run["tip_deflection"], color=color, ls=line, lw=1.2)
                axes[2, j].step(run["t"], run["torque"], where="post", color=color, ls=line, lw=1.0)
            axes[0, j].set_title(label)
            axes[2, j].set_xlabel("t [s]")
        axes[0, 0].set_ylabel("joint angle [deg]")
        axes[1, 0].set_ylabel("tip deflection [mm]")
        axes[2, 0].set_ylabel("torque [N m]")
        for ax in axes.ravel():
            ax.grid(alpha=0.3)
        fig.suptitle(f"{ARM_CASES[CASE_ARMS[case]].title}: {case}")
        legend_below(fig, axes[0, 0])
        path = out / f"{case}.png"
        fig.savefig(path)
        plt.close(fig)
        files.append(path)
    payload = [r for r in summary if r["case"] == "payload"]
    if payload:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.5), dpi=100)
        for name in dict.fromkeys(r["policy"] for r in payload):
            rs = [r for r in payload if r["policy"] == name]
            m = [float(r["variant"].split()[1]) for r in rs]
            ts = [min(r["settling_time"], 3.0) for r in rs]
            color, line = styles[name]
            a1.plot(m, ts, marker="o", color=color, ls=line, label=name)
            a2.plot(m, [1e3 * r["peak_tip_deflection"] for r in rs], marker="o", color=color, ls=line)
        a1.set_xlabel("payload [kg]")
        a1.set_ylabel("settling time [s] (3 = not settled)")
        a2.set_xlabel("payload [kg]")
        a2.set_ylabel("peak tip deflection [mm]")
        for ax in (a1, a2):
            ax.grid(alpha=0.3)
        legend_below(fig, a1)
        path = out / "payload_settling.png"
        fig.savefig(path)
        plt.close(fig)
        files.append(path)
    return files


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="flexarm evaluate", description=plain_text(__doc__.split("\n\n")[0]),
                                     epilog=plain_text("\n\n".join(__doc__.split("\n\n")[1:])),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pretrained", action="store_true",
                        help="add the agents shipped in agents/pretrained (default: off)")
    parser.add_argument("--agent", action="append", default=[], metavar="[ALGO=]PATH[@ENV_ID]",
                        help="an agent file, repeatable; ALGO and ENV_ID default to what the file says (default: none)")
    parser.add_argument("--controllers", nargs="*", default=["fl", "composite", "zvd"], choices=CONTROLLER_NAMES,
                        help="classical controllers (default: fl composite zvd)")
    parser.add_argument("--cases", nargs="*", default=None, choices=list(CASES),
                        help=f"cases; each policy runs those of its arm (default: {' '.join(CASES)})")
    parser.add_argument("--out", default="out/evaluate", help="output folder (default: out/evaluate)")
    parser.add_argument("--address", default=None,
                        help="run each (policy, case group) as a task on Ray: 'local' (an embedded Ray), 'auto', "
                             "host:port or ray://host:port (a cluster; agent files travel with the tasks); the "
                             "results are those of the local run (default: no Ray)")
    parser.add_argument("--trust-model-file", action="store_true",
                        help="load agent files with SB3's full loader, which runs code in them (default: safe load)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    out = pathlib.Path(args.out)
    try:
        specs = [controller_spec(c) for c in args.controllers]
        if args.pretrained:
            specs += pretrained_specs()
        specs += [parse_agent(a, args.trust_model_file) for a in args.agent]
        if not specs:
            raise ConfigError("nothing to evaluate: give --controllers, --agent or --pretrained")
        specs, notes = without_missing_extras(specs)
        cases, skipped = plan_cases(specs, list(CASES) if args.cases is None else args.cases,
                                    explicit=args.cases is not None)
        notes += skipped
        if args.address is not None and not available("ray"):
            raise ConfigError(f"--address {args.address!r}: {missing_extra('ray')}")
        check_writable(out)  # before the evaluation, not after it
        for note in notes:
            print(f"flexarm evaluate: {note}", file=sys.stderr)
        rows, series = evaluate(specs, cases, address=args.address, progress=True)
        if not rows:  # pragma: no cover - plan_cases leaves a case for some policy
            raise ConfigError("nothing was evaluated")
    except (ConfigError, ValueError, OSError) as e:
        print(f"flexarm evaluate: error: {e}", file=sys.stderr)
        return 2
    with open(out / "metrics.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = summarize(rows)
    text = format_summary(summary)
    (out / "summary.md").write_text(text + "\n")
    try:
        files = plot(out, series, summary)
    except ImportError as e:
        if missing_module(e) != "matplotlib":
            raise
        files = None
        print(f"flexarm evaluate: skipped the figures: {missing_extra('matplotlib')}", file=sys.stderr)
    if len(summary) > COMPACT_ABOVE:
        print(format_compact(summary))
        print(f"(one row per policy and case; every variant in {out / 'summary.md'})")
    else:
        print(text)
    fell_back = [r for r in summary if r["solver_fallbacks"]]
    for r in fell_back:
        print(f"{r['policy']} / {r['case']} / {r['variant']}: {r['solver_fallbacks']} control steps fell back to "
              "the safe torque after a failed solve")
    wrote = ("metrics.csv and summary.md" if files is None
             else f"metrics.csv, summary.md and {plural(len(files), 'figure')}")
    print(f"\n{plural(len(specs), 'policy', 'policies')}, {plural(len(rows), 'episode')}; wrote {wrote} to {out} in "
          f"{time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
