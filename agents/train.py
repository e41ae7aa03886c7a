"""flexarm train: train an SB3 agent (SAC, TD3, PPO) on any arm's env (FlexArm-v0, FlexArm2-v0, FlexArm3-v0) or its
residual env (FlexArmResidual-v0, ...: --residual).

Each run writes into its own folder <out>/<name> (default name <algo>_<env>_<seed>), which
is never overwritten (a run that failed before its first resume point is moved to
<out>/.abandoned/ by its re-run): config.yml (the resolved hyperparameters, env kwargs,
seed, versions, status, total wall time and one entry per session), command.txt (every
command, with its time), evaluations.npz, best_model.zip, model.zip, and checkpoints/ (the policy at every
evaluation, and resume points: the model with its replay buffer). See agents.run_folder.
--resume RUN_FOLDER (or a resume checkpoint in it) continues that run in its folder, with the
settings of its last session (evaluation frequency, replay buffers kept, threads, tensorboard)
unless an option overrides one, and its algorithm, env, kwargs, seed and hyperparameters, which
cannot change. One process trains a run at a time (a lock file in the run folder).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import numbers
import pathlib
import shlex
import shutil
import signal
import sys
import time
import warnings

import gymnasium as gym
import numpy as np

import agents  # noqa: F401  (registers FlexArmResidual-v0)
import flexarm_env  # registers FlexArm-v0 (and its version goes into the run's config)

from .config import (
    ALGOS,
    ConfigError,
    algo_class,
    check_hyperparams,
    load_hyperparams,
    parse_env_kwargs,
    positive_int,
    sb3_arguments,
)
from .env_ids import ENV_IDS, ONE_LINK_ENV_ID, is_residual, residual_id_of
from .model_files import load_agent, model_summary
from .run_folder import (
    CHECKPOINT_RE,
    RunFolder,
    check_run_key,
    check_writable,
    new_run_id,
    utc_now,
    validate_run_name,
)

__all__ = ["main", "train", "TrainingInterrupted", "ENV_IDS_BY_FLAG", "env_id_of"]

ENV_ID = ONE_LINK_ENV_ID
RESIDUAL_ID = "FlexArmResidual-v0"
#: FlexArm-v0's env by --residual (:func:`env_id_of` for any arm).
ENV_IDS_BY_FLAG = {False: ENV_ID, True: RESIDUAL_ID}
RESUME_EVERY = 5          # a resume point every fifth evaluation, and at the end of every session
KEEP_BUFFERS = 2          # replay buffers kept on disk (each is buffer_size transitions: 16-24 MB for SAC here)
MAX_THREADS = 256
EVAL_FREQ = 10000
DEVICE = "cpu"
#: A session's settings (recorded in its entry of config.yml's ``sessions``), their options, and
#: their defaults for a new run; a resumed run takes those of its last session unless an option is given.
SESSION_SETTINGS = {"eval_freq": ("--eval-freq", EVAL_FREQ), "keep_buffers": ("--keep-buffers", KEEP_BUFFERS),
                    "threads": ("--threads", 1), "tensorboard": ("--tensorboard", False)}


class TrainingInterrupted(KeyboardInterrupt):
    """Training stopped by SIGINT/SIGTERM after saving a resume point (``checkpoint``, at ``steps``)."""

    def __init__(self, run: pathlib.Path, steps: int, checkpoint: pathlib.Path, signum: int):
        super().__init__(f"interrupted at {steps} steps; resume point {checkpoint}")
        self.run, self.steps, self.checkpoint, self.signum = run, steps, checkpoint, signum


def make_env_fn(env_id: str, env_kwargs: dict):
    """A module-qualified id for worker processes (Gymnasium's registry does not cross them): the
    module that registers it, ``flexarm_env`` or, for a residual env, ``agents.residual``."""
    if env_id not in ENV_IDS:
        return env_id, env_kwargs
    return f"{'agents.residual' if is_residual(env_id) else 'flexarm_env'}:{env_id}", env_kwargs


def env_id_of(env: str | None, residual: bool) -> str | None:
    """The env of ``flexarm train --env ENV [--residual]``: ``env`` (FlexArm-v0 if None), or with
    ``residual`` the residual env on its arm (FlexArm3-v0 -> FlexArm3Residual-v1). ConfigError if
    ``env`` is not one of :data:`~agents.env_ids.ENV_IDS` or has no residual env."""
    env = ENV_ID if env is None else env
    if env not in ENV_IDS:
        raise ConfigError(f"unknown env id {env!r}; choose from {', '.join(ENV_IDS)}")
    if not residual:
        return env
    try:
        return residual_id_of(env)
    except ValueError as e:
        raise ConfigError(str(e)) from None


@dataclasses.dataclass
class _Plan:
    """Everything a training session needs, resolved and validated before any file is written."""

    algo: str
    env_id: str
    env_kwargs: dict
    seed: int
    hyper: dict
    total: int
    run_path: pathlib.Path
    new_run: bool
    start: int = 0
    checkpoint: pathlib.Path | None = None
    buffer: pathlib.Path | None = None
    config: dict | None = None
    set_aside: bool = False  # files after ``start`` (a session killed past its resume point) to move aside
    replaces_failed: bool = False  # run_path holds a new run that failed before its first resume point


def _steps_of(path: pathlib.Path) -> int:
    m = CHECKPOINT_RE.match(path.name)
    if m:
        return int(m.group(2))
    return int(model_summary(path).get("num_timesteps", 0))


def _plan_resume(resume, algo, env_id, seed, env_kwargs, hyperparams_file, timesteps, off_policy_of, trust):
    run = RunFolder.of(resume)
    config = run.read_config()
    for name, given, saved in (("--algo", algo, config["algo"]), ("the env (--env, --residual)", env_id,
                                                                  config["env_id"]),
                               ("--seed", seed, config.get("seed")), ("--env-kwargs", env_kwargs or None,
                                                                     config.get("env_kwargs") or None)):
        if given is not None and given != saved:
            raise ConfigError(f"{name} is {given!r} but the run {str(run.path)!r} was trained with {saved!r}: "
                              "a resumed run keeps its settings (omit the option)")
    if hyperparams_file is not None:
        raise ConfigError("--hyperparams cannot change a resumed run: its hyperparameters are in its config.yml")
    algo = config["algo"]
    if algo not in ALGOS:
        raise ConfigError(f"run config {str(run.path / 'config.yml')!r}: unknown algo {algo!r}")
    off_policy = off_policy_of(algo)
    resume = pathlib.Path(resume)
    if resume.is_dir():
        points = [(s, p) for s, p in run.listed("resume") if not off_policy or run.buffer_path(s).is_file()]
        if not points:
            hint = ("; it failed before its first one: run its command again without --resume, which moves this "
                    "folder to .abandoned/ and starts the run anew") if _failed_without_resume_point(run.path) else ""
            raise ConfigError(f"run {str(run.path)!r} has no resume point (checkpoints/resume_<steps>_steps.zip"
                              + (" with its replay buffer" if off_policy else "") + ")" + hint)
        start, checkpoint = points[-1]
    else:
        checkpoint, start = resume, _steps_of(resume)
    model_summary(checkpoint)  # a readable SB3 zip, before anything else is checked or loaded
    newest = max([s for s, _ in run.listed("resume") if not off_policy or run.buffer_path(s).is_file()], default=0)
    if start < newest:
        raise ConfigError(f"{str(checkpoint)!r} is at step {start}, but the run has a newer resume point at step "
                          f"{newest}: resuming from an older one would rewrite the run's history. Resume the run "
                          "folder (its newest point), or start a new run")
    # A session killed hard (no clean stop) went on past its newest resume point: what it wrote after
    # that point is set aside (moved, not deleted) when the run resumes from it.
    set_aside = run.latest_step() > start
    buffer = None
    if off_policy:
        buffer = run.buffer_path(start)
        if not buffer.is_file():
            newest = [p.name for s, p in run.listed("resume") if run.buffer_path(s).is_file()]
            raise ConfigError(f"no replay buffer {str(buffer)!r} for the checkpoint; resume from a resume point "
                              f"with its buffer ({', '.join(newest) or 'none in this run'}) or the run folder")
        if not trust:
            run.verify(buffer)
    total = timesteps if timesteps is not None else int(config.get("total_timesteps") or 0)
    if total <= start:
        raise ConfigError(f"the run is at {start} steps: --timesteps (the total, counting earlier sessions) must be "
                          f"larger, got {total}")
    hyper = config.get("hyperparams")
    if not isinstance(hyper, dict):
        raise ConfigError(f"run config {str(run.path / 'config.yml')!r} has no hyperparams mapping")
    return _Plan(algo, config["env_id"], dict(config.get("env_kwargs") or {}), int(config.get("seed") or 0), hyper,
                 total, run.path, False, start, checkpoint, buffer, config, set_aside)


def _disk_cost(model, algo_off_policy: bool, start: int, total: int, eval_freq: int, keep_buffers: int) -> int:
    """Bytes this session will write at most: policy zips and the replay buffers kept."""
    params = sum(p.numel() for p in model.policy.parameters())
    zip_bytes = 12 * params + 100_000                 # float32 weights + Adam's two moments + data
    n_evals = (total - start) // eval_freq + 1
    n_points = (total - start) // (RESUME_EVERY * eval_freq) + 2
    buffer_bytes = 0
    if algo_off_policy:
        rb = model.replay_buffer
        buffer_bytes = sum(v.nbytes for v in vars(rb).values() if hasattr(v, "nbytes")) + 100_000
    kept = n_points if keep_buffers == 0 else min(keep_buffers + 1, n_points)
    return zip_bytes * (n_evals + n_points + 2) + buffer_bytes * kept


def _import_dependencies() -> None:
    """Import the training stack up front, before any argument is checked (the envs are registered when
    this module is imported)."""
    import stable_baselines3  # noqa: F401
    import torch  # noqa: F401

    from . import callbacks  # noqa: F401  # lazy: pulls in stable_baselines3 and torch (the rl extra)


def _off_policy(algo: str) -> bool:
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    return issubclass(algo_class(algo), OffPolicyAlgorithm)


def _check_keep_buffers(keep_buffers, name="--keep-buffers"):
    if isinstance(keep_buffers, bool) or not isinstance(keep_buffers, int) or keep_buffers < 0:
        raise ConfigError(f"{name} must be 0 (keep all) or a positive integer, got {keep_buffers!r}")
    return int(keep_buffers)


def _checked_arguments(eval_freq, threads, timesteps, keep_buffers, seed, env_kwargs):
    """The numeric arguments validated (None: not given): (eval_freq, threads, timesteps, keep_buffers, seed)."""
    eval_freq = positive_int("--eval-freq", eval_freq, allow_none=True)
    threads = positive_int("--threads", threads, upper=MAX_THREADS, allow_none=True)
    timesteps = positive_int("--timesteps", timesteps, allow_none=True)
    keep_buffers = None if keep_buffers is None else _check_keep_buffers(keep_buffers)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral)
                             or not 0 <= seed < 2**32):
        raise ConfigError(f"--seed must be an integer in [0, 2**32), got {seed!r}")
    seed = None if seed is None else int(seed)
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ConfigError(f"env_kwargs must be a mapping, got {env_kwargs!r}")
    return eval_freq, threads, timesteps, keep_buffers, seed


def _saved_settings(run_path: pathlib.Path, config: dict) -> dict:
    """The session settings of a run: those of its last session that recorded each one (runs written
    by older versions recorded eval_freq and threads only: the others are then the defaults)."""
    where = str(run_path / "config.yml")
    saved = {"eval_freq": EVAL_FREQ, "keep_buffers": KEEP_BUFFERS, "threads": 1,
             "tensorboard": (run_path / "tensorboard").is_dir()}
    for session in config.get("sessions") or []:
        if isinstance(session, dict):
            saved.update({k: session[k] for k in SESSION_SETTINGS if k in session})
    saved["eval_freq"] = positive_int(f"eval_freq in {where!r}", saved["eval_freq"])
    saved["threads"] = positive_int(f"threads in {where!r}", saved["threads"], upper=MAX_THREADS)
    saved["keep_buffers"] = _check_keep_buffers(saved["keep_buffers"], f"keep_buffers in {where!r}")
    if not isinstance(saved["tensorboard"], bool):
        raise ConfigError(f"tensorboard in {where!r} must be true or false, got {saved['tensorboard']!r}")
    return saved


def _session_settings(plan: _Plan, given: dict) -> tuple[dict, list[str]]:
    """(settings, notes): a new run's given settings or defaults; a resumed run's own, except those
    given, each of which differing from the run's is told in a note."""
    if plan.new_run:
        return {k: given[k] if given[k] is not None else default for k, (_, default) in SESSION_SETTINGS.items()}, []
    saved = _saved_settings(plan.run_path, plan.config)
    settings, notes = dict(saved), []
    for key, (option, _) in SESSION_SETTINGS.items():
        if given[key] is not None and given[key] != saved[key]:
            settings[key] = given[key]
            notes.append(f"flexarm train: {option} {given[key]} overrides the run's {saved[key]} from this session on")
    return settings, notes


def _plan_run(algo, env_id, timesteps, seed, env_kwargs, out, resume, hyperparams_file, run_name, trust,
              overrides=None) -> _Plan:
    """The run folder and settings: the resumed run's (see :func:`_plan_resume`) or a new one's."""
    if resume is not None:
        if run_name is not None:
            raise ConfigError("--name cannot be given with --resume: a resumed run continues in its own folder")
        if overrides:
            raise ConfigError("hyperparameter overrides cannot change a resumed run: its hyperparameters are in its "
                              "config.yml")
        return _plan_resume(resume, algo, env_id, seed, env_kwargs, hyperparams_file, timesteps, _off_policy, trust)
    if algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    env_kwargs = dict(env_kwargs or {})
    seed = 0 if seed is None else seed
    env_id = ENV_ID if env_id is None else env_id
    if env_id not in ENV_IDS:
        raise ConfigError(f"unknown env id {env_id!r}; choose from {', '.join(ENV_IDS)}")
    hyper = load_hyperparams(algo, env_id, hyperparams_file)
    if overrides is not None:
        if not isinstance(overrides, dict):
            raise ConfigError(f"hyperparameter overrides must be a mapping, got {overrides!r}")
        hyper.update(overrides)
    check_hyperparams(hyper)  # before any folder is made
    name = validate_run_name(run_name if run_name is not None else f"{algo}_{env_id}_{seed}")
    run_path = check_writable(out) / name
    replaces_failed = run_path.exists() and _failed_without_resume_point(run_path)
    if run_path.exists() and not replaces_failed:
        raise ConfigError(f"run folder {str(run_path)!r} exists: continue it with --resume {str(run_path)!r}, "
                          "or give another --name (a run folder is never overwritten)")
    return _Plan(algo, env_id, env_kwargs, seed, hyper, 0, run_path, True, replaces_failed=replaces_failed)


def _failed_without_resume_point(run_path: pathlib.Path) -> bool:
    """A run folder whose config says ``status: failed`` and that holds no resume point: a run
    that failed before it could be continued, which a re-run moves aside (see :func:`_move_aside`)."""
    run = RunFolder(run_path)
    try:
        status = run.read_config().get("status")
    except ConfigError:
        return False
    return status == "failed" and not run.listed("resume") and not run.buffers()


def _move_aside(run_path: pathlib.Path, stamp: str) -> pathlib.Path:
    """Move a failed run folder (:func:`_failed_without_resume_point`) to ``<out>/.abandoned/<name>-<time>``:
    its files are kept, not deleted, and the run's name is free for the re-run."""
    if not _failed_without_resume_point(run_path):  # checked again: another process may have taken it over
        raise ConfigError(f"run folder {str(run_path)!r} exists: continue it with --resume {str(run_path)!r}, "
                          "or give another --name (a run folder is never overwritten)")
    target = run_path.parent / ".abandoned" / f"{run_path.name}-{stamp.replace(':', '-')}"
    target.parent.mkdir(exist_ok=True)
    if target.exists():
        raise ConfigError(f"cannot move the failed run {str(run_path)!r} aside: {str(target)!r} exists")
    run_path.replace(target)
    return target


def _resolve_config(plan: _Plan, timesteps, eval_freq: int):
    """SB3's arguments of the plan's hyperparameters: (trainer, kwargs, off_policy); sets a new run's total."""
    trainer, kwargs = sb3_arguments(plan.algo, plan.hyper)
    if plan.new_run:
        plan.total = timesteps if timesteps is not None else positive_int("n_timesteps", trainer["n_timesteps"])
    off_policy = _off_policy(plan.algo)
    # stacklevel 3: the warnings point at train()'s caller
    if off_policy:
        starts = int(plan.hyper.get("learning_starts", 100))
        if plan.total <= starts:
            warnings.warn(f"the run ends at {plan.total} steps, before learning starts ({starts} steps: "
                          "learning_starts): the saved model is untrained", UserWarning, stacklevel=3)
    n_evals = (plan.total - plan.start) // eval_freq
    if n_evals > 2000:
        warnings.warn(f"--eval-freq {eval_freq} means {n_evals} evaluations and policy checkpoints in this session",
                      UserWarning, stacklevel=3)
    return trainer, kwargs, off_policy


def _make_envs(plan: _Plan, trainer: dict):
    """The evaluation env, the training vec env and its seed: (eval_env, venv, venv_seed)."""
    from stable_baselines3.common.env_util import make_vec_env

    gym_id, _ = make_env_fn(plan.env_id, plan.env_kwargs)
    try:
        eval_env = gym.make(gym_id, **plan.env_kwargs)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"the env rejects --env-kwargs {plan.env_kwargs}: {e}") from None
    venv_seed = (plan.seed + plan.start) % 2**32  # a resumed session draws new random numbers
    n_envs = int(trainer["n_envs"])
    if trainer["vec_env"] == "batched":
        if gym.spec(plan.env_id).vector_entry_point is None:
            raise ConfigError(f"vec_env: batched needs an env with a batched version, not {plan.env_id} (a residual "
                              "env wraps a Python controller)")
        from stable_baselines3.common.vec_env import VecMonitor

        from flexarm_env.envs.sb3 import FlexArmSB3VecEnv  # lazy: pulls in stable_baselines3 and torch (the rl extra)

        venv = VecMonitor(FlexArmSB3VecEnv(n_envs, env_id=plan.env_id, **plan.env_kwargs))
        venv.seed(venv_seed)
    else:
        venv = make_vec_env(gym_id, n_envs=n_envs, seed=venv_seed, env_kwargs=plan.env_kwargs)
    return eval_env, venv, venv_seed


def _check_tensorboard(tensorboard: bool) -> None:
    if tensorboard:
        try:
            import tensorboard as _tb  # noqa: F401
        except ImportError:
            raise ConfigError('--tensorboard needs the tensorboard package: '
                              'pip install "flexarm[tensorboard]"') from None


def _make_model(plan: _Plan, trainer, kwargs, venv, eval_env, venv_seed: int, off_policy: bool, trust: bool):
    """A new run's model, or the resumed one from its checkpoint and replay buffer, checked against the plan."""
    if plan.new_run:
        try:
            return algo_class(plan.algo)(trainer["policy"], venv, seed=plan.seed, device=DEVICE, verbose=0, **kwargs)
        except (TypeError, ValueError, AssertionError, KeyError) as e:
            venv.close()
            raise ConfigError(f"{plan.algo.upper()} does not accept these hyperparameters: {e}") from None
    model = load_agent(plan.checkpoint, eval_env, plan.algo, plan.env_id, trust, plan.hyper, venv=venv).model
    if off_policy:
        model.load_replay_buffer(plan.buffer)
        held = model.replay_buffer.size() * model.replay_buffer.n_envs
        expected = min(plan.start, model.replay_buffer.buffer_size * model.replay_buffer.n_envs)
        if held != expected:
            raise ConfigError(f"replay buffer {str(plan.buffer)!r} holds {held} transitions, the checkpoint is at "
                              f"{plan.start} steps (expected {expected})")
    model.set_random_seed(venv_seed)
    if model.num_timesteps != plan.start:
        raise ConfigError(f"{str(plan.checkpoint)!r} holds {model.num_timesteps} steps, its name says {plan.start}")
    return model


def _check_disk(model, off_policy: bool, plan: _Plan, eval_freq: int, keep_buffers: int) -> None:
    cost = _disk_cost(model, off_policy, plan.start, plan.total, eval_freq, keep_buffers)
    probe = plan.run_path if plan.run_path.exists() else plan.run_path.parent  # --out, made by check_writable
    free = shutil.disk_usage(probe).free
    if cost > 0.9 * free:
        raise ConfigError(f"this session may write {cost / 1e9:.2f} GB of checkpoints (every {eval_freq} steps, "
                          f"keeping {keep_buffers or 'all'} replay buffers) but {free / 1e9:.2f} GB are free on "
                          f"{str(probe)!r}: raise --eval-freq or lower --keep-buffers")


@dataclasses.dataclass
class _Session:
    """This session's run folder, the run's config and the session's entry in its ``sessions``."""

    run: RunFolder
    config: dict
    entry: dict
    t0: float = 0.0  # time.perf_counter() when learning started

    def finish(self, status: str, steps) -> None:
        self.entry.update({"status": status, "to_step": int(steps), "ended": utc_now(),
                           "wall_time_s": round(time.perf_counter() - self.t0, 1)})
        self.config.update({"status": status, "timesteps": int(steps),
                            "train_wall_time_s": _total_wall_time(self.config)})
        self.run.write_config(self.config)


def _total_wall_time(config: dict) -> float:
    return round(sum(s["wall_time_s"] or 0 for s in config["sessions"]), 1)


def _open_session(plan: _Plan, command, settings: dict, printer, locks: contextlib.ExitStack) -> _Session:
    """Create (or reopen) the run folder, set aside a killed session's leftovers, write config and command.

    A new run's folder is locked (in ``locks``) as soon as it is made; a resumed one already is."""
    import stable_baselines3
    import torch

    started = utc_now()
    if plan.replaces_failed:
        moved = _move_aside(plan.run_path, started)
        printer(f"flexarm train: the run in {plan.run_path} failed before its first resume point (nothing to "
                f"resume): moved it to {moved} and starting the run again")
    if plan.new_run:
        run = RunFolder.create(plan.run_path.parent, plan.run_path.name)
        locks.enter_context(run.lock())
    else:
        run = RunFolder(plan.run_path)
    versions = {"stable_baselines3": str(stable_baselines3.__version__), "torch": str(torch.__version__),
                "gymnasium": str(gym.__version__), "numpy": str(np.__version__), "flexarm": flexarm_env.__version__}
    config = plan.config or {"algo": plan.algo, "env_id": plan.env_id, "env_kwargs": plan.env_kwargs,
                             "seed": plan.seed, "hyperparams": plan.hyper, "run_id": new_run_id(), "sessions": []}
    config.setdefault("run_id", new_run_id())  # a run of an older version: its buffers from now on are tied to it
    config.setdefault("sessions", [])
    session = {"command": command or "", "started": started, "from_step": plan.start, "to_step": None,
               "wall_time_s": None, "status": "running", **{k: settings[k] for k in SESSION_SETTINGS},
               "device": DEVICE, "versions": versions}
    if plan.set_aside:
        moved = run.set_aside(plan.start, started)
        session["set_aside"] = {"after_step": plan.start, "files": [str(p.relative_to(run.path)) for p in moved]}
        printer(f"flexarm train: the last session went on past its resume point at {plan.start} steps (killed?): "
                f"moved what it wrote after it to {run.abandoned.relative_to(run.path)}/")
    config["sessions"].append(session)
    config.update({"status": "running", "total_timesteps": plan.total, "timesteps": plan.start})
    config["train_wall_time_s"] = _total_wall_time(config)
    run.write_config(config)
    run.append_command(command or "(Python API)", started)
    return _Session(run, config, session)


def _set_logger(model, session: _Session, tensorboard: bool) -> None:
    # SB3's default logger makes a folder in /tmp for every run; ours writes only what was asked for
    from stable_baselines3.common.logger import Logger, configure

    if tensorboard:
        model.set_logger(configure(str(session.run.path / "tensorboard" / f"session_{len(session.config['sessions'])}"),
                                   ["tensorboard"]))
    else:
        model.set_logger(Logger(folder=None, output_formats=[]))


def _callbacks(plan: _Plan, run: RunFolder, eval_env, eval_freq: int, keep_buffers: int, off_policy: bool, printer):
    """(meta, evaluation, interrupts, resume points): the model files' metadata and the session's callbacks."""
    from .callbacks import Interrupts, ResumePoints, RunEvaluation  # lazy: pulls in stable_baselines3 and torch

    meta = {"algo": plan.algo, "env_id": plan.env_id, "env_kwargs": plan.env_kwargs, "seed": plan.seed}
    evaluation = RunEvaluation(run, eval_env, eval_freq, meta, printer)
    interrupts = Interrupts()
    points = ResumePoints(run, RESUME_EVERY * eval_freq, keep_buffers, off_policy, meta, interrupts)
    return meta, evaluation, interrupts, points


def _learn(model, plan: _Plan, session: _Session, evaluation, interrupts, points, progress, venv) -> None:
    """Run model.learn to the plan's total; a failure or SIGINT/SIGTERM ends the session in the config."""
    from stable_baselines3.common.callbacks import CallbackList

    session.t0 = time.perf_counter()
    try:
        with interrupts:
            model.learn(plan.total - plan.start, callback=CallbackList([evaluation, points]), progress_bar=progress,
                        reset_num_timesteps=plan.new_run)
    except BaseException:
        session.finish("failed", points.saved_at if points.saved_at is not None else plan.start)
        venv.close()
        raise
    if points.interrupted is not None:
        signum, steps = points.interrupted
        session.finish("interrupted", steps)
        venv.close()
        raise TrainingInterrupted(session.run.path, steps, session.run.checkpoint_path("resume", steps), signum)


def _save_final(model, session: _Session, points, meta: dict, venv, eval_env) -> None:
    """The final resume point and model.zip, the session finished in the config, the envs closed."""
    from .callbacks import save_model  # lazy: pulls in stable_baselines3 and torch (the rl extra)

    steps = int(model.num_timesteps)
    points.save()  # the final state is resumable
    # model.zip is the latest finished session's model (the earlier one stays as its resume point)
    save_model(model, session.run.path / "model.zip", {**meta, "timesteps": steps}, replace=True)
    session.finish("finished", steps)
    venv.close()
    eval_env.close()


def train(algo=None, env_id=None, timesteps=None, seed=None, env_kwargs=None, out="runs", eval_freq=None,
          tensorboard=None, resume=None, threads=None, progress=True, hyperparams_file=None, command=None,
          run_name=None, keep_buffers=None, trust_model_file=False, printer=print, hyperparams=None):
    """Train (or, with ``resume``, continue) a run; returns (run folder, config).

    With ``resume`` (a run folder or a resume checkpoint in it) the algorithm, env, seed,
    kwargs and hyperparameters come from the run's config.yml (``algo``, ``env_id``,
    ``seed``, ``env_kwargs`` given as None mean "the run's"; a different value is refused),
    ``timesteps`` is the total over all sessions, and ``eval_freq``, ``keep_buffers``,
    ``threads`` and ``tensorboard`` given as None are those of the run's last session (a
    value given overrides it, which ``printer`` is told); for a new run None means 10000,
    2, 1 and False. One process trains a run at a time: a second one is refused. Raises
    :class:`ConfigError` for anything that cannot be used, before any file is written, and
    :class:`TrainingInterrupted` after SIGINT/SIGTERM, once a resume point is saved.
    ``hyperparams`` (a new run only) overrides entries of the hyperparameter file; the run's
    config.yml records the merged set.
    """
    import torch

    _import_dependencies()
    eval_freq, threads, timesteps, keep_buffers, seed = _checked_arguments(eval_freq, threads, timesteps,
                                                                           keep_buffers, seed, env_kwargs)
    if tensorboard is not None and not isinstance(tensorboard, bool):
        raise ConfigError(f"--tensorboard must be true or false, got {tensorboard!r}")
    given = {"eval_freq": eval_freq, "keep_buffers": keep_buffers, "threads": threads, "tensorboard": tensorboard}
    with contextlib.ExitStack() as locks:  # the run's lock, held to the end of the session
        if resume is not None:
            locks.enter_context(RunFolder.of(resume).lock())  # before its config is read
        plan = _plan_run(algo, env_id, timesteps, seed, env_kwargs, out, resume, hyperparams_file, run_name,
                         trust_model_file, hyperparams)
        settings, notes = _session_settings(plan, given)
        eval_freq, keep_buffers = settings["eval_freq"], settings["keep_buffers"]
        trainer, kwargs, off_policy = _resolve_config(plan, timesteps, eval_freq)
        if off_policy:
            check_run_key()  # the key that signs the replay buffers, before any file is written
        torch.set_num_threads(settings["threads"])
        eval_env, venv, venv_seed = _make_envs(plan, trainer)
        _check_tensorboard(settings["tensorboard"])
        model = _make_model(plan, trainer, kwargs, venv, eval_env, venv_seed, off_policy, trust_model_file)
        _check_disk(model, off_policy, plan, eval_freq, keep_buffers)

        # -- from here on, files are written ------------------------------------------------------
        session = _open_session(plan, command, settings, printer, locks)
        if not plan.new_run:
            buffer = f" and {plan.buffer.name}" if plan.buffer is not None else ""
            printer(f"flexarm train: resuming the run {plan.run_path} at step {plan.start} from {plan.checkpoint}"
                    f"{buffer}, to {plan.total} steps (an evaluation every {eval_freq} steps)")
            for note in notes:
                printer(note)
        _set_logger(model, session, settings["tensorboard"])
        meta, evaluation, interrupts, points = _callbacks(plan, session.run, eval_env, eval_freq, keep_buffers,
                                                          off_policy, printer)
        _learn(model, plan, session, evaluation, interrupts, points, progress, venv)
        _save_final(model, session, points, meta, venv, eval_env)
        return session.run.path, session.config


HELP_EPILOG = """\
files:
  A run folder holds config.yml, command.txt, evaluations.npz, best_model.zip, model.zip and
  checkpoints/ (see 'python -c "import agents.run_folder; help(agents.run_folder)"').
  A run folder is never overwritten: re-running a command whose folder exists is refused,
  unless that run failed before its first resume point (nothing to resume): its folder is
  then moved to <out>/.abandoned/<name>-<time> and the run starts again.

resume and interruption:
  Ctrl-C (SIGINT) or SIGTERM saves a resume point (model and replay buffer) and the config,
  prints where, and exits with 130 / 143; a second Ctrl-C aborts at once. The end of every
  run is a resume point too. 'flexarm train --resume RUN_FOLDER [--timesteps TOTAL]'
  continues the run in its own folder: evaluation history extended, best model replaced only
  by a better one, the command appended, wall time summed. It keeps every setting of the run:
  the algorithm, env, --env-kwargs, seed and hyperparameters cannot change; --eval-freq (and
  with it the resume-point frequency), --keep-buffers, --threads and --tensorboard are those
  of its last session unless given (an override is said, and recorded). One process trains a
  run at a time: a second session of the same run is refused while the first runs (the lock
  file <run>/.train.lock is let go by the system when its process ends, even if killed).

security:
  Model (.zip) and replay-buffer (.pkl) files can hold code. Models are loaded without
  unpickling anything (spaces, classes and schedules are supplied by flexarm; a file with any
  other pickled entry is refused); replay buffers are loaded only when this user's flexarm
  signed them when writing them, in that run, under that name (a buffer copied from another
  run or renamed is refused). The signing key, ~/.config/flexarm/run-key (under
  $XDG_CONFIG_HOME if set), is made on the first run; it must stay a plain file of yours that
  no one else can read or write, or it is refused. --trust-model-file lifts both guards: use
  it only for files you trust as you would a program.
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="flexarm train", description=__doc__.splitlines()[0],
                                     epilog=HELP_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", choices=ALGOS, default=None,
                        help="the algorithm (required for a new run; a resumed run keeps its own)")
    parser.add_argument("--env", default=None, choices=ENV_IDS, metavar="ENV_ID",
                        help=f"the env to train on, one of {', '.join(ENV_IDS)} (default: FlexArm-v0; when "
                             "resuming, the run's)")
    parser.add_argument("--residual", action="store_true",
                        help="train on the residual env of --env's arm (a bounded correction added to composite "
                             "control: FlexArmResidual-v0 on FlexArm-v0, FlexArm3Residual-v1 on FlexArm3-v0, ...) "
                             "instead of the env itself (default: off)")
    parser.add_argument("--timesteps", type=int, default=None,
                        help="total env steps of the run, counting earlier sessions when resuming "
                             "(default: n_timesteps of the hyperparameters; when resuming, the run's total)")
    parser.add_argument("--seed", type=int, default=None, help="seed of torch, numpy and the envs (default: 0)")
    parser.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE",
                        help="FlexArm-v0 arguments, YAML values, e.g. tip_weight=1.5 payload_mass_range=[0,0.3] "
                             "(default: none)")
    parser.add_argument("--hyperparams", default=None, metavar="FILE",
                        help="zoo-style YAML keyed by env id (default: agents/hyperparams/<algo>.yml)")
    parser.add_argument("--out", default="runs", help="folder that holds the run folders (default: runs)")
    parser.add_argument("--name", default=None,
                        help="run folder name, one plain name inside --out (default: <algo>_<env id>_<seed>)")
    parser.add_argument("--eval-freq", type=int, default=None,
                        help="env steps between evaluations and policy checkpoints; a resume point every "
                             f"{RESUME_EVERY}th (default: {EVAL_FREQ}; when resuming, the run's)")
    parser.add_argument("--keep-buffers", type=int, default=None,
                        help=f"replay buffers kept on disk, newest first; 0 keeps all (default: {KEEP_BUFFERS}; "
                             "when resuming, the run's)")
    parser.add_argument("--tensorboard", action=argparse.BooleanOptionalAction, default=None,
                        help="log to <run>/tensorboard, or not (default: off; when resuming, the run's)")
    parser.add_argument("--resume", default=None, metavar="RUN",
                        help="continue this run folder from its newest resume point, or from the given "
                             "resume_<steps>_steps.zip or model.zip in it (default: start a new run)")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch threads, 1 per run lets 2 runs share 2 cores (default: 1; when resuming, "
                             "the run's)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (default: shown)")
    parser.add_argument("--trust-model-file", action="store_true",
                        help="load the resumed model and replay buffer with SB3's full loader, which runs code "
                             "in them (default: safe load, signed buffers only)")
    args = parser.parse_args(argv)
    warnings.formatwarning = lambda message, category, *rest: f"flexarm train: warning: {message}\n"
    argv_list = sys.argv[1:] if argv is None else list(argv)
    command = "flexarm train " + " ".join(shlex.quote(a) for a in argv_list)

    def fail(message):
        print(f"flexarm train: error: {message}", file=sys.stderr)
        return 2

    if args.algo is None and args.resume is None:
        return fail("--algo is required (or --resume RUN to continue a run)")
    # resuming: the run's own env, unless --env or --residual says otherwise (and is then checked against it)
    try:
        given = args.resume is None or args.residual or args.env is not None
        env_id = env_id_of(args.env, args.residual) if given else None
        env_kwargs = parse_env_kwargs(args.env_kwargs)
        run, config = train(args.algo, env_id, args.timesteps, args.seed, env_kwargs or None, args.out,
                            args.eval_freq, args.tensorboard, args.resume, args.threads, not args.no_progress,
                            args.hyperparams, command, args.name, args.keep_buffers, args.trust_model_file,
                            printer=lambda line: print(line, flush=True))
    except ConfigError as e:
        return fail(e)
    except TrainingInterrupted as e:
        name = signal.Signals(e.signum).name
        print(f"flexarm train: {name}: stopped at {e.steps} steps; saved the resume point {e.checkpoint} and "
              f"{e.run / 'config.yml'}; continue with: flexarm train --resume {shlex.quote(str(e.run))}",
              file=sys.stderr)
        return 128 + int(e.signum)
    except KeyboardInterrupt:
        print("flexarm train: interrupted (nothing more saved)", file=sys.stderr)
        return 130
    print(json.dumps({"run": str(run), "timesteps": config["timesteps"], "wall_s": config["train_wall_time_s"]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
