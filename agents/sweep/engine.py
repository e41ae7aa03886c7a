"""Ray: connecting (an embedded local instance, or a cluster by address) and running a sweep on Tune.

The sweep folder ``<out>/<name>/``::

    sweep.yml         the config as given, the flexarm version, when it started (--resume checks it)
    runs/<run>/       one flexarm train run folder per (configuration, seed), plus sweep_result.json
    ray/tune/         Ray Tune's experiment state (what --resume restores)
    controllers.json  the classical controllers' evaluation (computed once)
    runs.csv, results.csv, results.md, learning_curves.png, rliable.png, rliable.csv: the report

Grid sweeps hand Tune the list of runs (``tune.grid_search``), one run per trial; a search gives
Tune the distributions and ``OptunaSearch``, and each sampled trial trains every seed. Trials
are idempotent (:mod:`agents.sweep.trial`), so a restored experiment, a retried trial
(``max_failures``, for a worker that died) or a re-launched sweep never trains a finished run
again and continues an unfinished one from its resume point.

Interrupted (SIGINT or SIGTERM), the driver asks every running trial to save a resume point and
stop (:class:`StopTrials`), waits for them, then ends Tune's run as its own Ctrl-C does (its
experiment state saved): ``--resume`` skips the finished runs and continues the interrupted
ones from those points. Each trial runs in the main thread of its Ray worker (a class
trainable; a function trainable runs in a thread, where ``flexarm train`` cannot take the
signal). Ray is joined before the sweep folder is created: a failed join leaves no folder.

On a cluster, the sweep folder must be on storage every node sees (NFS, like Ray Tune's own
``storage_path`` on multi-node clusters); the tables are built from what the trials report to
Tune, so they need only the driver's disk.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import signal
import threading
import time

import yaml

import flexarm_env

from ..config import ConfigError
from ..evaluate import evaluate
from ..policies import controller_spec
from ..ray_cluster import check_address, connect, default_runtime_env
from ..run_folder import atomic_write, check_writable, utc_now
from ..text import plural
from ..yaml_files import MAX_DEPTH, read_yaml_file
from . import preflight
from .config import (
    SEARCH_METRICS,
    SweepConfig,
    _is_spec,
    load_sweep_config,
    parse_sweep_config,
)
from .report import write_report
from .trial import STOP_FILE, plain_rows, run_trial

__all__ = ["run_sweep", "check_address", "connect", "default_runtime_env", "evaluate_controllers", "SWEEP_FILE",
           "StopTrials", "STOP_TIMEOUT"]

SWEEP_FILE = "sweep.yml"


# -- the sweep folder -----------------------------------------------------------------------
def _check_folder(config: SweepConfig, out, resume: bool) -> dict | None:
    """Refuse a folder that exists (a new sweep) or holds another sweep (--resume); nothing is
    written. Returns the stored sweep.yml of a resumed sweep."""
    sweep_dir = check_writable(out) / config.name
    stored = sweep_dir / SWEEP_FILE
    if not resume:
        if sweep_dir.exists():
            raise ConfigError(f"sweep folder {str(sweep_dir)!r} exists: continue it with --resume, or give the "
                              "config another name (a sweep folder is never overwritten)")
        return None
    if not stored.is_file():
        raise ConfigError(f"--resume: {str(sweep_dir)!r} holds no sweep ({SWEEP_FILE} missing); start it "
                          "without --resume")
    saved = read_yaml_file(stored, "sweep record", max_bytes=16 * 2**20, max_depth=MAX_DEPTH + 2)
    if not isinstance(saved, dict) or saved.get("config") != config.raw:
        raise ConfigError(f"--resume: the sweep in {str(sweep_dir)!r} was started with another config "
                          f"(see its {SWEEP_FILE}); resume it with that config, or give the new one another name")
    return saved


def _open_folder(config: SweepConfig, out, saved: dict | None) -> pathlib.Path:
    """Create the sweep folder (``saved`` None) or add a session to a resumed one's sweep.yml."""
    resume = saved is not None
    sweep_dir = pathlib.Path(out) / config.name
    stored = sweep_dir / SWEEP_FILE
    try:
        if resume:
            if not isinstance(saved.get("sessions", []), list):
                saved["sessions"] = []
            saved.setdefault("sessions", []).append({"started": _now(), "kind": "resume"})
            (sweep_dir / STOP_FILE).unlink(missing_ok=True)  # the stop request of the interrupted session
        else:
            sweep_dir.mkdir()
            saved = {"config": config.raw, "flexarm": flexarm_env.__version__,
                     "sessions": [{"started": _now(), "kind": "start"}]}
        atomic_write(stored, yaml.safe_dump(saved, sort_keys=False))
        (sweep_dir / "runs").mkdir(exist_ok=True)
    except FileExistsError:
        raise ConfigError(f"sweep folder {str(sweep_dir)!r} was just created by another process") from None
    except OSError as e:
        raise ConfigError(f"cannot write the sweep folder {str(sweep_dir)!r}: {e.strerror or e}") from None
    return sweep_dir


def _remove_new_folder(sweep_dir: pathlib.Path) -> None:
    """Remove the folder a new sweep just created, while no trial has written into it."""
    runs = sweep_dir / "runs"
    if not runs.is_dir() or not any(runs.iterdir()):
        shutil.rmtree(sweep_dir, ignore_errors=True)


def _now() -> str:
    return utc_now()


# -- trials ---------------------------------------------------------------------------------
def _trial_payload(config: SweepConfig, sweep_dir: pathlib.Path, runs) -> dict:
    return {"runs": [r.to_dict() for r in runs], "sweep_dir": str(sweep_dir), "cases": list(config.cases),
            "evaluate_model": config.evaluate_model, "keep_buffers": config.keep_buffers}


def _search_runs(config: SweepConfig, sampled: dict):
    algo, env_id = config.algos[0], config.env_ids[0]
    hyper = dict(config.hyperparams.get(algo, {}))
    env_kwargs = dict(config.env_kwargs)
    for key, value in sampled.items():
        table, name = key.split("__", 1)
        (hyper if table == "hp" else env_kwargs)[name] = value
    hyper = {k: (v.item() if hasattr(v, "item") else v) for k, v in hyper.items()}
    env_kwargs = {k: (v.item() if hasattr(v, "item") else v) for k, v in env_kwargs.items()}
    return [config.run_spec(algo, env_id, seed, hyper, env_kwargs) for seed in config.seeds]


def _make_trainable(trial_fn, raw: dict, sweep_dir: str, payloads: dict):
    """The Tune trainable (a class made here: Ray ships it, with the grid's ``payloads`` keyed by
    run name, to the workers by value; Tune's own config holds only the run name). Its one step
    runs the whole trial, in the worker's main thread: there a stop request reaches ``flexarm
    train`` as a SIGINT (:func:`agents.sweep.trial.interruptible`)."""
    from ray import tune

    class SweepTrial(tune.Trainable):
        def setup(self, config: dict):
            self._tune_config = dict(config)

        def reset_config(self, new_config: dict) -> bool:
            self._tune_config = dict(new_config)
            return True

        def step(self) -> dict:
            tune_config = self._tune_config
            if "run" in tune_config:
                payload = payloads[tune_config["run"]]
            else:
                cfg = parse_sweep_config(raw)
                payload = _trial_payload(cfg, pathlib.Path(sweep_dir), _search_runs(cfg, tune_config))
            out = trial_fn(payload)
            # Tune sees the finite metrics (a search's objective; its loggers warn on inf), the table
            # is built from the runs' own results
            finite = {k: float(out["metrics"][k]) for k in (*SEARCH_METRICS, "settled_fraction")}
            return {**finite, "runs_json": json.dumps(out["runs"]), "done": True}

        def save_checkpoint(self, checkpoint_dir: str):
            return None  # the runs' folders are the state (a trial is idempotent)

        def load_checkpoint(self, checkpoint) -> None:
            pass

    return SweepTrial


def _payloads(config: SweepConfig, sweep_dir: pathlib.Path) -> dict:
    """A grid sweep's trials: run name -> what the trial body gets (empty for a search)."""
    if config.search is not None:
        return {}
    return {r.name: _trial_payload(config, sweep_dir, [r]) for r in config.runs()}


def _param_space(config: SweepConfig, sweep_dir: pathlib.Path):
    from ray import tune

    if config.search is None:
        return {"run": tune.grid_search([r.name for r in config.runs()])}
    space = {}
    dists = {"loguniform": tune.loguniform, "uniform": tune.uniform, "randint": tune.randint, "choice": tune.choice}
    for prefix, table in (("hp", config.hyperparams.get(config.algos[0], {})), ("env", config.env_kwargs)):
        for k, v in table.items():
            if _is_spec(v):  # a search has no grid specs (refused by the config): each is a distribution
                kind, arg = next(iter(v.items()))
                space[f"{prefix}__{k}"] = dists[kind](arg) if kind == "choice" else dists[kind](*arg)
    if not space:
        raise ConfigError("search: no hyperparameter or env kwarg has a distribution to sample")
    return space


def _tune_config(config: SweepConfig):
    from ray import tune

    def name(trial):
        return trial.config.get("run") or f"sample_{trial.trial_id}"

    kwargs = {"trial_name_creator": name, "trial_dirname_creator": name, "reuse_actors": True,
              "max_concurrent_trials": config.max_concurrent}
    if config.search is not None:
        from ray.tune.search.optuna import OptunaSearch

        s = config.search
        kwargs.update(search_alg=OptunaSearch(metric=s.metric, mode=s.mode, seed=s.seed), num_samples=s.num_samples)
    return tune.TuneConfig(**kwargs)


def _tuner(config: SweepConfig, sweep_dir: pathlib.Path, trainable, resume: bool, verbose: int):
    from ray import tune

    resources = tune.with_resources(trainable, {"cpu": config.cpus_per_trial})
    experiment = sweep_dir / "ray" / "tune"
    if resume and tune.Tuner.can_restore(str(experiment)):
        return tune.Tuner.restore(str(experiment), trainable=resources, resume_unfinished=True, resume_errored=True,
                                  restart_errored=False)
    run_config = tune.RunConfig(name="tune", storage_path=str(sweep_dir / "ray"), verbose=verbose,
                                failure_config=tune.FailureConfig(max_failures=config.max_failures))
    return tune.Tuner(resources, param_space=_param_space(config, sweep_dir), tune_config=_tune_config(config),
                      run_config=run_config)


#: Seconds the driver waits, once interrupted, for the running trials to save their resume points.
STOP_TIMEOUT = 300.0


class StopTrials:
    """While Tune runs (in the driver's main thread): SIGINT or SIGTERM asks every running trial to
    save a resume point and stop (:data:`agents.sweep.trial.STOP_FILE` in the sweep folder), waits
    until they have let go of their runs (the runs' locks, :func:`agents.sweep.trial.run_lock`; at
    most :data:`STOP_TIMEOUT` s), then ends Tune's run the way its own Ctrl-C does (Tune's handler,
    which saves its experiment state; the trials left are unfinished). Tune's SIGINT handler,
    which would end the trials without a resume point, is kept out. A second signal stops at once
    (KeyboardInterrupt)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, sweep_dir, printer=print, timeout: float = STOP_TIMEOUT, poll: float = 0.1):
        self.sweep_dir, self.printer, self.timeout, self.poll = pathlib.Path(sweep_dir), printer, timeout, poll
        self.requested = None
        self._previous: dict = {}
        self._tune_env = None

    def __enter__(self) -> StopTrials:
        self.requested = None
        self._tune_env = os.environ.get("TUNE_DISABLE_SIGINT_HANDLER")
        os.environ["TUNE_DISABLE_SIGINT_HANDLER"] = "1"
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc) -> bool:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous = {}
        if self._tune_env is None:
            os.environ.pop("TUNE_DISABLE_SIGINT_HANDLER", None)
        else:
            os.environ["TUNE_DISABLE_SIGINT_HANDLER"] = self._tune_env
        return False

    def _handler(self, signum, frame) -> None:
        if self.requested is not None:  # a second signal: no more waiting
            self.__exit__()
            raise KeyboardInterrupt
        self.requested = signum
        name = signal.Signals(signum).name
        self._say(f"flexarm sweep: {name}: asking every running trial to save a resume point and stop (send it "
                  "again to stop at once)")
        try:
            (self.sweep_dir / STOP_FILE).write_text(f"{name} {_now()}\n")
        except OSError as e:
            self._say(f"flexarm sweep: cannot write the stop request {str(self.sweep_dir / STOP_FILE)!r}: "
                      f"{e.strerror or e}; the running trials are ended without a resume point")
        else:
            self._wait()
        tune_handler = signal.getsignal(signal.SIGUSR1) if hasattr(signal, "SIGUSR1") else None
        if not callable(tune_handler):
            raise KeyboardInterrupt
        tune_handler(signal.SIGUSR1, frame)  # Tune's own stop: its loop ends, its state is saved

    def _say(self, line: str) -> None:
        try:
            self.printer(line)
        except RuntimeError:  # the signal came while the main thread was writing to the same stream
            os.write(2, (line + "\n").encode())

    def running(self) -> list[str]:
        """The runs a process works on (their lock is held)."""
        import fcntl

        held = []
        for lock in sorted((self.sweep_dir / "runs").glob(".*.lock")):
            try:
                with open(lock, "rb") as fh:
                    try:
                        fcntl.flock(fh.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
                    except BlockingIOError:
                        held.append(lock.name[1:-len(".lock")])
            except OSError:
                continue
        return held

    def _wait(self) -> None:
        deadline = time.monotonic() + self.timeout
        held = self.running()
        while held and time.monotonic() < deadline:
            time.sleep(self.poll)
            held = self.running()
        if held:
            self._say(f"flexarm sweep: {plural(len(held), 'run')} did not stop within {self.timeout:.0f} s "
                      f"({', '.join(held)}): they keep their newest resume points")
        else:
            self._say("flexarm sweep: the running trials saved their resume points")


def _error_line(error) -> str:
    text = str(error).strip().splitlines()
    lines = [ln for ln in text if ln.strip() and not ln.startswith(" ")]
    return (lines[-1] if lines else (text[-1] if text else repr(error)))[:500]


def _collect(grid, config: SweepConfig, payloads: dict):
    """(finished run results, failed runs, unfinished trial count) from Tune's result grid.

    Trials Tune never started (pending when the sweep was interrupted) are not in the grid:
    they count as unfinished too."""
    results, failed, done = [], [], 0
    for res in grid:
        metrics = res.metrics or {}
        if res.error is None and "runs_json" in metrics:
            results += json.loads(metrics["runs_json"])
            done += 1
            continue
        if res.error is not None and "SweepInterrupted" in str(res.error):
            continue  # stopped by the sweep's interruption, resume point saved: unfinished
        if res.error is not None:
            cfg = res.config or {}
            specs = payloads[cfg["run"]]["runs"] if "run" in cfg else [r.to_dict() for r in _search_runs(config, cfg)]
            failed += [{"spec": s, "error": _error_line(res.error)} for s in specs]
            done += 1
    return results, failed, config.n_trials() - done


def evaluate_controllers(config: SweepConfig, sweep_dir: pathlib.Path) -> dict:
    """The classical rows: each controller on the sweep's cases, once (kept in controllers.json)."""
    path = sweep_dir / "controllers.json"
    cached = {}
    if path.is_file():
        try:
            cached = json.loads(path.read_text())
        except ValueError:
            cached = {}
    key = list(config.cases)
    out = {}
    for name in config.controllers:
        entry = cached.get(name)
        if entry is None or entry.get("cases") != key:
            rows, _ = evaluate([controller_spec(name)], key)
            entry = {"cases": key, "rows": plain_rows(rows)}
            cached[name] = entry
            atomic_write(path, json.dumps(cached, allow_nan=True))
        out[name] = entry["rows"]
    return out


def run_sweep(config, out="runs/sweeps", resume: bool = False, address: str | None = None,
              num_cpus: int | None = None, runtime_env: dict | None = None, trial_fn=None, verbose: int = 1,
              printer=print) -> dict:
    """Run (or, with ``resume``, continue) a sweep; returns a summary dict.

    ``config``: a path to a sweep YAML, a mapping, or a :class:`SweepConfig`. Everything is
    validated, and ``address`` checked, before Ray starts. ``trial_fn`` replaces the trial
    body (:func:`agents.sweep.trial.run_trial`; tests inject failures with it). Returns
    ``{"sweep_dir", "finished", "failed", "unfinished", "files", "wall_s"}``: ``unfinished``
    trials (an interrupted sweep) are continued by the same call with ``resume=True``.
    """
    t0 = time.perf_counter()
    if isinstance(config, (str, pathlib.Path)):
        config = load_sweep_config(config)
    elif isinstance(config, dict):
        config = parse_sweep_config(config)
    if address is None and os.environ.get("RAY_ADDRESS"):
        address = os.environ["RAY_ADDRESS"]
    address = check_address(address)
    saved = _check_folder(config, out, resume)  # the cheap refusals first, then the checks that build models
    preflight.preflight(config)  # the module's, at the call: tests replace it
    if trial_fn is None:
        trial_fn = run_trial
    resources = connect(address, num_cpus, runtime_env)  # before the folder: a failed join leaves none
    sweep_dir = _open_folder(config, out, saved).resolve()
    try:
        printer(f"flexarm sweep: {plural(config.n_trials(), 'trial')} in {sweep_dir} on Ray "
                f"({resources.get('CPU', 0):g} CPUs, {'local' if address is None else address})")
        payloads = _payloads(config, sweep_dir)
        tuner = _tuner(config, sweep_dir, _make_trainable(trial_fn, config.raw, str(sweep_dir), payloads), resume,
                       verbose)
    except BaseException:
        if saved is None:
            _remove_new_folder(sweep_dir)
        raise
    with StopTrials(sweep_dir, printer):
        grid = tuner.fit()
    results, failed, unfinished = _collect(grid, config, payloads)
    files = []
    if results or failed:
        controllers = evaluate_controllers(config, sweep_dir) if results else {}
        files = write_report(sweep_dir, results, failed, controllers, config.cases, f"Sweep {config.name}",
                             config.bootstrap_samples)
    return {"sweep_dir": sweep_dir, "finished": len(results), "failed": failed, "unfinished": unfinished,
            "files": files, "wall_s": time.perf_counter() - t0}
