"""Training callbacks that keep a run's data: evaluations, resume points, clean interruption.

* :class:`RunEvaluation`: every ``eval_freq`` env steps (on the absolute step count, so a
  resumed run keeps the same grid), one deterministic episode on the evaluation env; the
  metrics of :mod:`controllers.metrics` are printed and appended to ``evaluations.npz``
  (history from earlier sessions kept), the policy is saved as
  ``checkpoints/rl_model_<steps>_steps.zip``, and ``best_model.zip`` is replaced only by a
  strictly better return than any in the history.
* :class:`ResumePoints`: every ``resume_freq`` steps, and when a SIGINT/SIGTERM arrives, a
  resume point: the model and, for off-policy algorithms, its replay buffer, saved after the
  step's transition is stored (SB3 calls ``on_step`` before it stores the transition, so a
  buffer saved there would miss the last one); old buffers pruned to the newest few.
* :class:`Interrupts`: while training, SIGINT/SIGTERM only set a flag that ResumePoints acts
  on; a second signal aborts at once.

No file is ever overwritten: a checkpoint whose name exists is kept and the new one skipped.
"""

from __future__ import annotations

import math
import os
import pathlib
import signal
import threading

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from flexarm_env.tasks.slew import DEFAULT_MAX_TORQUE

from .evaluate import rollout, run_metrics
from .model_files import write_metadata
from .run_folder import RunFolder

__all__ = ["HISTORY_KEYS", "Interrupts", "ResumePoints", "RunEvaluation", "load_history", "save_model"]

HISTORY_KEYS = ("timesteps", "results", "ep_lengths", "settling_time", "peak_tip_deflection", "torque_chatter",
                "torque_chatter_episode")


def load_history(run: RunFolder) -> dict[str, list]:
    """The run's evaluation history (``evaluations.npz``), as lists; empty for a new run."""
    path = run.path / "evaluations.npz"
    history = {k: [] for k in HISTORY_KEYS}
    if not path.is_file():
        return history
    with np.load(path, allow_pickle=False) as data:
        n = len(data["timesteps"])
        for k in HISTORY_KEYS:
            if k in data:
                values = data[k]
                history[k] = [float(v) for v in (values[:, 0] if values.ndim == 2 else values)]
            else:  # written by SB3's EvalCallback (older runs): no metrics
                history[k] = [math.nan] * n
    history["timesteps"] = [int(v) for v in history["timesteps"]]
    return history


def save_model(model, path: pathlib.Path, meta: dict, replace: bool = False) -> bool:
    """Save ``model`` to ``path`` atomically, with its ``flexarm.json``; unless ``replace``, an
    existing file is kept and False returned (nothing written)."""
    if path.exists() and not replace:
        return False
    tmp = path.with_name(f".{path.name}.tmp")
    model.save(tmp)
    write_metadata(tmp, **meta)
    os.replace(tmp, path)
    return True


class RunEvaluation(BaseCallback):
    def __init__(self, run: RunFolder, eval_env, eval_freq: int, meta: dict, printer=print):
        super().__init__(verbose=0)
        self.run, self.eval_env, self.eval_freq, self.meta, self.printer = run, eval_env, int(eval_freq), meta, printer
        self.history = load_history(run)
        results = [r for r in self.history["results"] if math.isfinite(r)]
        for aside in run.abandoned.glob("*/evaluations.npz"):  # set-aside evaluations made best_model.zip too
            with np.load(aside, allow_pickle=False) as data:
                results += [float(r) for r in np.ravel(data["results"]) if math.isfinite(r)]
        self.best = max(results) if results else -math.inf
        self.next_eval = None

    def _init_callback(self) -> None:
        self.next_eval = (self.model.num_timesteps // self.eval_freq + 1) * self.eval_freq

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_eval:
            self.evaluate()
            self.next_eval = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
        return True

    def evaluate(self) -> dict:
        steps = int(self.num_timesteps)
        run = rollout(self.model, self.eval_env, seed=0)
        max_torque = getattr(self.eval_env.unwrapped, "max_torque", DEFAULT_MAX_TORQUE)
        m = run_metrics(run, max_torque)
        ret = float(np.sum(run["rewards"]))
        row = {"timesteps": steps, "results": ret, "ep_lengths": float(len(run["rewards"])),
               "settling_time": m["settling_time"], "peak_tip_deflection": m["peak_tip_deflection"],
               "torque_chatter": m["torque_chatter"],
               "torque_chatter_episode": m.get("torque_chatter_episode", math.nan)}
        for k in HISTORY_KEYS:
            self.history[k].append(row[k])
        self._write_history()
        save_model(self.model, self.run.checkpoint_path("rl_model", steps), self.meta)
        better = ret > self.best
        if better:
            self.best = ret
            save_model(self.model, self.run.path / "best_model.zip", {**self.meta, "timesteps": steps}, replace=True)
        settle = f"settles in {m['settling_time']:.3f} s" if math.isfinite(m["settling_time"]) else "does not settle"
        self.printer(f"eval at {steps:>9,d} steps: return {ret:9.2f}, {settle:>19s}, "
                     f"peak tip {1e3 * m['peak_tip_deflection']:6.1f} mm{'  (new best)' if better else ''}")
        return row

    def _write_history(self) -> None:
        arrays = {k: np.asarray(v, dtype=np.int64 if k == "timesteps" else np.float64) for k, v in self.history.items()}
        for k in ("results", "ep_lengths"):  # SB3's EvalCallback layout: (evaluations, episodes)
            arrays[k] = arrays[k].reshape(-1, 1)
        tmp = self.run.path / ".evaluations.npz.tmp"
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, self.run.path / "evaluations.npz")


class Interrupts:
    """Context manager: SIGINT/SIGTERM set ``requested`` (the signal number); a second one aborts."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.requested = None
        self._previous = {}

    def _handler(self, signum, frame):
        if self.requested is not None:  # second signal: give up on the clean stop
            self.__exit__()
            raise KeyboardInterrupt
        self.requested = signum

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc):
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous = {}
        return False


class ResumePoints(BaseCallback):
    def __init__(self, run: RunFolder, resume_freq: int, keep_buffers: int, off_policy: bool, meta: dict,
                 interrupts: Interrupts | None = None):
        super().__init__(verbose=0)
        self.run, self.resume_freq, self.keep_buffers = run, int(resume_freq), int(keep_buffers)
        self.off_policy, self.meta, self.interrupts = off_policy, meta, interrupts
        self.saved_at = None      # steps of the newest resume point saved in this session
        self.interrupted = None   # (signal number, steps saved) once stopped by a signal
        self.next_point = None

    def _init_callback(self) -> None:
        self.next_point = (self.model.num_timesteps // self.resume_freq + 1) * self.resume_freq

    def _requested(self):
        return self.interrupts.requested if self.interrupts is not None else None

    def _on_step(self) -> bool:
        if self.interrupted is not None:
            return False
        if self._requested() is not None and not self.off_policy:  # on-policy: the weights are the whole state
            self.save()
            self.interrupted = (self._requested(), self.saved_at)
            return False
        return True

    def _on_rollout_end(self) -> None:
        # after the rollout's transitions are stored: the buffer holds every step counted
        if self.interrupted is not None:
            return
        if self._requested() is not None:
            self.save()
            self.interrupted = (self._requested(), self.saved_at)
        elif self.num_timesteps >= self.next_point:
            self.save()
            self.next_point = (self.num_timesteps // self.resume_freq + 1) * self.resume_freq

    def save(self) -> pathlib.Path:
        """A resume point at the current step (model, and buffer for SAC/TD3); returns its path."""
        steps = int(self.model.num_timesteps)
        path = self.run.checkpoint_path("resume", steps)
        if self.saved_at == steps:
            return path
        # the buffer (written and signed) first, the model last: a resume point's zip is its commit
        # mark, so a process killed between the two leaves no zip without its buffer
        if self.off_policy:
            buffer = self.run.buffer_path(steps)
            if not buffer.exists():
                tmp = buffer.with_name(f".{buffer.name}.tmp")
                self.model.save_replay_buffer(tmp)
                os.replace(tmp, buffer)
                self.run.sign(buffer)
        save_model(self.model, path, self.meta)
        if self.off_policy:
            self.run.prune_buffers(self.keep_buffers)
        self.saved_at = steps
        return path
