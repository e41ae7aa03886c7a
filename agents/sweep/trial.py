"""One sweep trial: train its run(s) with ``flexarm train``'s code, evaluate, record, on any worker.

A run's results live in its run folder ``<sweep>/runs/<name>/`` (the ``flexarm train``
layout, see :mod:`agents.run_folder`) plus ``sweep_result.json``, written last and atomically.
A run is therefore *idempotent*: started again (a resumed sweep, a retried trial after a worker
died) it

* returns the recorded result when ``sweep_result.json`` exists (never trains again);
* evaluates a finished run that has no result yet;
* continues an unfinished run from its newest resume point (``flexarm train --resume``:
  history extended, what a killed session wrote past that point set aside, not deleted);
* moves a run folder with no resume point (killed in its first minutes) to
  ``<sweep>/runs/.abandoned/`` and starts the run again.

One process at a time works on a run (:func:`run_lock`): the worker of an interrupted sweep
may outlive its driver by a few seconds, and a resumed sweep waits for it.

An interrupted sweep (SIGINT or SIGTERM to ``flexarm sweep``) asks its running trials to stop
by a file in the sweep folder (:data:`STOP_FILE`, on storage every node sees). A trial runs in
the main thread of its Ray worker; :func:`interruptible` watches for the file and hands the
request to ``flexarm train`` as the SIGINT of a Ctrl-C, so the run saves a resume point and
ends its session "interrupted"; the trial then raises :class:`SweepInterrupted` and
``--resume`` continues the run from that point.

Everything a worker needs is set up here, not inherited from the driver: the envs are
registered by importing :mod:`flexarm_env` and :mod:`agents`, torch uses one thread, and the
numba kernels are compiled once per node under the cache's compile lock
(:func:`flexarm_env.warmup.warm`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pathlib
import signal
import threading
import time

import numpy as np

import agents  # noqa: F401  (registers FlexArmResidual-v0 in the worker)
import flexarm_env  # noqa: F401  (registers FlexArm-v0 in the worker)
from flexarm_env.file_lock import exclusive_lock
from flexarm_env.warmup import silence_compile_notice, warm

from ..config import ConfigError
from ..env_ids import ONE_LINK, ONE_LINK_ENV_ID, horizon_of
from ..evaluate import ARM_CASES, CASE_ARMS, evaluate
from ..policies import agent_spec
from ..run_folder import RunFolder, atomic_write
from ..train import train
from .config import RunSpec

__all__ = ["prepare_worker", "run_one", "run_trial", "run_lock", "RESULT_FILE", "UNSETTLED_SCORE", "unsettled_score",
           "summarize_runs", "score", "plain_rows", "STOP_FILE", "SweepInterrupted", "interruptible"]

RESULT_FILE = "sweep_result.json"
#: In the sweep folder: the sweep was interrupted, its running trials save a resume point and stop
#: (written by the driver, removed when the sweep resumes).
STOP_FILE = ".stop"


def unsettled_score(arm: str = ONE_LINK) -> float:
    """The finite stand-in for a settling time of inf, where it must be finite: twice the arm's
    episode length [s] (:func:`agents.env_ids.horizon_of`: 6 s for FlexArm-v0, 16 s for FlexArm2-v0)."""
    return 2 * horizon_of(arm)


#: The one-link arm's :func:`unsettled_score` (twice FlexArm-v0's 3 s horizon).
UNSETTLED_SCORE = unsettled_score(ONE_LINK)
#: The arms' nominal cases (each the first of its arm's cases).
NOMINAL_CASES = tuple(a.nominal for a in ARM_CASES.values())


def prepare_worker(env_ids=(ONE_LINK_ENV_ID,), threads: int = 1) -> dict:
    """Register the envs, pin torch to ``threads`` and compile or load the kernels (locked)."""
    os.environ.setdefault("OMP_NUM_THREADS", str(threads))
    import torch

    torch.set_num_threads(threads)
    silence_compile_notice()
    targets = ["env", "vector"] + (["model"] if "FlexArmResidual-v0" in env_ids else [])  # vector: evaluation
    return warm(targets)


def run_lock(runs_dir: pathlib.Path, name: str, log=print, timeout: float = 900.0):
    """Hold ``<runs>/.<name>.lock`` (it holds the owner's pid and host) while a process works on
    the run: a resumed sweep waits for the worker of an interrupted one, which may still be
    finishing (or dying), instead of writing into the same run folder with it."""
    def waiting(holder):
        log(f"{name}: waiting for the process working on it ({holder}) to end")

    return exclusive_lock(runs_dir / f".{name}.lock", timeout, on_wait=waiting, poll=0.2)


class SweepInterrupted(RuntimeError):
    """A trial stopped by its sweep's interruption; its runs kept their resume points (the driver
    counts the trial unfinished, and --resume continues it)."""


@contextlib.contextmanager
def interruptible(sweep_dir, poll: float = 0.25):
    """While the block runs, a stop request (:data:`STOP_FILE` in ``sweep_dir``) reaches
    ``flexarm train``'s own interrupt handling: a SIGINT to this (the main) thread, sent once,
    while training has its handler installed. A SIGINT outside training (setting up, evaluating)
    only sets the yielded event: the trial stops before its next run instead of dying halfway.

    Yields a :class:`threading.Event`, set once a stop is requested. Ray starts its workers with
    SIGINT blocked: it is unblocked in this thread for the block. In another thread than the main
    one, no signal can be handled: the event is set, and the trial stops between runs."""
    path = pathlib.Path(sweep_dir) / STOP_FILE
    stop, done = threading.Event(), threading.Event()
    if path.exists():
        stop.set()
    main = threading.current_thread() is threading.main_thread()

    def deferred(signum, frame):  # a SIGINT outside training: the trial stops before its next run
        stop.set()

    if main:
        previous = signal.signal(signal.SIGINT, deferred)
        mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        ident = threading.main_thread().ident

    def watch():
        delivered = False
        while not done.wait(poll):
            if not stop.is_set() and path.exists():
                stop.set()
            if stop.is_set() and main and not delivered:
                handler = signal.getsignal(signal.SIGINT)
                if callable(handler) and handler is not deferred:  # flexarm train's, while it trains
                    delivered = True  # once: a second SIGINT would give up train's clean stop
                    signal.pthread_kill(ident, signal.SIGINT)

    watcher = threading.Thread(target=watch, name="flexarm-sweep-stop", daemon=True)
    watcher.start()
    try:
        yield stop
    finally:
        done.set()
        watcher.join()
        if main:
            signal.signal(signal.SIGINT, previous)  # (a SIGINT still pending is handled by `deferred` first)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def _read_result(path: pathlib.Path, spec: RunSpec) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None  # unreadable (a torn write cannot happen: replaced atomically), recomputed
    if not isinstance(data, dict) or data.get("spec") != spec.to_dict():
        raise ConfigError(f"{str(path)!r} records another run than {spec.name!r} (the sweep's config changed?)")
    return data


def _set_aside(run_path: pathlib.Path) -> pathlib.Path:
    stamp = time.strftime("%Y%m%dT%H%M%S")
    dest = run_path.parent / ".abandoned" / f"{run_path.name}-{stamp}"
    dest.parent.mkdir(exist_ok=True)
    os.replace(run_path, dest)
    return dest


def _train(spec: RunSpec, runs_dir: pathlib.Path, keep_buffers: int, log) -> dict:
    """Train (new, or continued) to the run's total; returns the run's config.yml."""
    run_path = runs_dir / spec.name
    if (run_path / "config.yml").is_file() and not RunFolder(run_path).listed("resume"):
        moved = _set_aside(run_path)
        log(f"{spec.name}: no resume point (killed early); moved the folder to {moved} and starting again")
    if (run_path / "config.yml").is_file():
        config = RunFolder(run_path).read_config()
        if config.get("status") == "finished" and (run_path / "model.zip").is_file() and (
                spec.timesteps is None or int(config.get("timesteps", 0)) >= spec.timesteps):
            return config
        try:
            log(f"{spec.name}: continuing from its newest resume point")
            _, config = train(resume=run_path, timesteps=spec.timesteps, eval_freq=spec.eval_freq, progress=False,
                              keep_buffers=keep_buffers, command=f"flexarm sweep (run {spec.name}, resumed)",
                              printer=log)
            return config
        except ConfigError as e:
            if "no resume point" not in str(e):  # a resume point without its replay buffer
                raise
            moved = _set_aside(run_path)
            log(f"{spec.name}: no usable resume point ({e}); moved the folder to {moved} and starting again")
    elif run_path.exists():
        moved = _set_aside(run_path)
        log(f"{spec.name}: {run_path} had no config.yml; moved it to {moved}")
    _, config = train(spec.algo, spec.env_id, spec.timesteps, spec.seed, spec.env_kwargs or None, runs_dir,
                      spec.eval_freq, progress=False, keep_buffers=keep_buffers, run_name=spec.name,
                      command=f"flexarm sweep (run {spec.name})", printer=log, hyperparams=spec.hyperparams or None)
    return config


#: The cases of the task (not of the sensor or the plant): what ``worst_task_settling_time`` covers.
TASK_CASES = ("nominal", "payload", "targets")


def score(rows: list[dict]) -> dict:
    """The run's metrics from ``agents.evaluate.evaluate`` rows: the nominal step's settling time,
    peak tip, return, ``settled`` and chatter (last second; ``torque_chatter_episode``: the
    whole episode); the worst settling time and the fraction settled over every case's
    variants; ``worst_task_settling_time`` over the task's cases (:data:`TASK_CASES`);
    ``unmodelled_chatter`` / ``unmodelled_settling_time``: the worst episode chatter and
    settling time of the unmodelled-modes case (NaN without it); ``*_score``: the settling
    times with :func:`unsettled_score` for inf (what Tune and Optuna see)."""
    nominal = next(r for r in rows if r["case"] in NOMINAL_CASES)
    settling = [r["settling_time"] for r in rows]
    out = {"settling_time": nominal["settling_time"], "peak_tip_deflection": nominal["peak_tip_deflection"],
           "return": nominal["episode_return"], "settled": bool(math.isfinite(nominal["settling_time"])),
           "torque_chatter": nominal["torque_chatter"], "worst_settling_time": max(settling),
           "settled_fraction": float(np.mean([math.isfinite(s) for s in settling]))}
    task = [r["settling_time"] for r in rows if r["case"] in TASK_CASES]
    out["worst_task_settling_time"] = max(task) if task else math.nan
    out["torque_chatter_episode"] = nominal.get("torque_chatter_episode", math.nan)
    unmodelled = [r for r in rows if r["case"] == "unmodelled"]
    out["unmodelled_chatter"] = max(r["torque_chatter_episode"] for r in unmodelled) if unmodelled else math.nan
    out["unmodelled_settling_time"] = max(r["settling_time"] for r in unmodelled) if unmodelled else math.nan
    cap = unsettled_score(CASE_ARMS[nominal["case"]])
    out["settling_score"] = out["settling_time"] if out["settled"] else cap
    out["worst_settling_score"] = out["worst_settling_time"] if math.isfinite(out["worst_settling_time"]) else cap
    return out


def _evaluate(spec: RunSpec, run_path: pathlib.Path, cases, evaluate_model: str) -> tuple[dict, list]:
    file = run_path / ("model.zip" if evaluate_model == "final" else "best_model.zip")
    if not file.is_file():
        raise ConfigError(f"{str(file)!r} is missing: the run has no {evaluate_model} model to evaluate")
    policy = agent_spec(file, spec.algo, spec.env_id, name=spec.configuration)
    rows, _ = evaluate([policy], list(cases))
    return score(rows), rows


def run_one(spec: RunSpec, sweep_dir, cases=("nominal",), evaluate_model="final", keep_buffers=1,
            log=print) -> dict:
    """Train and evaluate one run (idempotent, see the module docstring); returns its result."""
    runs_dir = pathlib.Path(sweep_dir) / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    with run_lock(runs_dir, spec.name, log):
        return _run_locked(spec, runs_dir, cases, evaluate_model, keep_buffers, log)


def _run_locked(spec: RunSpec, runs_dir: pathlib.Path, cases, evaluate_model, keep_buffers, log) -> dict:
    from ..callbacks import load_history  # lazy: pulls in stable_baselines3 and torch (the rl extra)

    run_path = runs_dir / spec.name
    result_path = run_path / RESULT_FILE
    if result_path.is_file():
        recorded = _read_result(result_path, spec)
        if recorded is not None:
            log(f"{spec.name}: finished in an earlier session, result kept")
            return recorded
    t0, started = time.perf_counter(), time.time()
    config = _train(spec, runs_dir, keep_buffers, log)
    t1 = time.perf_counter()
    metrics, rows = _evaluate(spec, run_path, cases, evaluate_model)
    history = load_history(RunFolder(run_path))
    result = {"spec": spec.to_dict(), "metrics": metrics, "rows": plain_rows(rows),
              "history": {k: history[k] for k in ("timesteps", "results", "settling_time", "peak_tip_deflection")},
              "timesteps": int(config.get("timesteps", 0)), "train_wall_time_s": config.get("train_wall_time_s"),
              "session_wall_time_s": round(t1 - t0, 1), "eval_wall_time_s": round(time.perf_counter() - t1, 1),
              "sessions": len(config.get("sessions", [])), "evaluated": evaluate_model, "host": os.uname().nodename,
              "started_at": started, "ended_at": time.time()}
    atomic_write(result_path, json.dumps(result, indent=1, sort_keys=True, allow_nan=True))
    log(f"{spec.name}: nominal step settles in {metrics['settling_time']:.3f} s, peak tip "
        f"{1e3 * metrics['peak_tip_deflection']:.1f} mm, return {metrics['return']:.1f}")
    return result


def plain_rows(rows: list[dict]) -> list[dict]:
    """``evaluate`` rows with numpy scalars as Python numbers (for JSON)."""
    return [{k: (v.item() if isinstance(v, np.generic) else v) for k, v in r.items()} for r in rows]


def summarize_runs(results: list[dict]) -> dict:
    """A trial's metrics: the run's own, or the median over a search trial's seeds."""
    if len(results) == 1:
        return dict(results[0]["metrics"])
    keys = results[0]["metrics"]
    return {k: float(np.median([float(r["metrics"][k]) for r in results])) for k in keys}


def run_trial(trial: dict) -> dict:
    """The trial body: ``trial`` holds ``runs`` (RunSpec dicts), ``sweep_dir``, ``cases``,
    ``evaluate_model``, ``keep_buffers``. Returns ``{"metrics", "runs"}``."""
    specs = [RunSpec.from_dict(r) for r in trial["runs"]]

    def log(line):
        print(line, flush=True)

    results = []
    with interruptible(trial["sweep_dir"]) as stop:
        if threading.current_thread() is not threading.main_thread():
            log("flexarm sweep: this trial runs outside the main thread: an interruption stops it between runs, "
                "without a fresh resume point")
        prepare_worker(tuple({s.env_id for s in specs}))
        for s in specs:
            if stop.is_set():
                raise SweepInterrupted(f"{s.name}: the sweep was interrupted before the run started")
            try:
                results.append(run_one(s, trial["sweep_dir"], trial["cases"], trial["evaluate_model"],
                                       trial["keep_buffers"], log))
            except KeyboardInterrupt as e:  # flexarm train's TrainingInterrupted: its resume point is saved
                if not stop.is_set():
                    raise  # a Ctrl-C of whoever called this (not a sweep's stop request)
                steps = getattr(e, "steps", None)
                saved = f"stopped at {steps} steps, resume point saved" if steps is not None else "stopped"
                raise SweepInterrupted(f"{s.name}: the sweep was interrupted; {saved}") from None
    return {"metrics": summarize_runs(results), "runs": results}
