"""A training run's folder: created once, never overwritten, appended to by every session.

Layout of ``<out>/<name>/``::

    config.yml        algo, env id and kwargs, seed, hyperparameters, status, steps, total wall time,
                      and one entry per session (command, start, end, steps from/to, wall time)
    command.txt       every command that trained in this folder, each after a "# <UTC time>" line
    evaluations.npz   the evaluation history (timesteps, results, ep_lengths, settling_time, ...)
    best_model.zip    the best evaluation so far (replaced only by a strictly better one)
    model.zip         the model at the end of the last finished session
    checkpoints/      rl_model_<steps>_steps.zip (the policy at every evaluation), and resume points
                      resume_<steps>_steps.zip with, for SAC/TD3, resume_replay_buffer_<steps>_steps.pkl
    signatures.json   HMAC-SHA256 of every replay buffer this tool wrote, under a key of this user
    abandoned/<time>/ what a session killed past its newest resume point wrote after it (moved
                      there when the run resumes from that point; never deleted)

A replay buffer is a pickle: loading one runs whatever code it holds. ``--resume`` loads a
buffer only when its signature, made with this user's key (``~/.config/flexarm/run-key``)
when the tool wrote it, matches: a buffer handed over from elsewhere is refused unless the
user says it is trusted.
"""

from __future__ import annotations

import datetime
import hashlib
import hmac
import json
import os
import pathlib
import re
import secrets

import yaml

from .config import ConfigError

__all__ = ["RunFolder", "validate_run_name", "check_writable", "utc_now", "atomic_write", "CHECKPOINT_RE"]

CHECKPOINT_RE = re.compile(r"^(rl_model|resume)_(\d+)_steps\.zip$")


def utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def validate_run_name(name: str) -> str:
    """A run name is one plain path component: it cannot leave ``--out``."""
    if not isinstance(name, str) or not name or name in (".", "..") or name != name.strip():
        raise ConfigError(f"--name must be a plain folder name, got {name!r}")
    if "/" in name or "\\" in name or "\0" in name or os.path.isabs(name) or pathlib.PurePath(name).name != name:
        raise ConfigError(f"--name must be a plain folder name inside --out (no '/', '..' or absolute path), "
                          f"got {name!r}")
    return name


def check_writable(directory) -> pathlib.Path:
    """Create ``directory`` if needed and write a file in it: a folder we cannot write is found
    before any work, not after it."""
    import tempfile

    directory = pathlib.Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as e:
        raise ConfigError(f"--out {str(directory)!r} is not a writable folder: {e.strerror or e}") from None
    return directory


def _key() -> bytes:
    base = pathlib.Path(os.environ.get("XDG_CONFIG_HOME") or pathlib.Path.home() / ".config") / "flexarm"
    path = base / "run-key"
    if path.is_file():
        key = path.read_bytes()
        if len(key) >= 32:
            return key
    base.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as fh:
        key = secrets.token_bytes(32)
        fh.write(key)
    return key


def _digest(path: pathlib.Path) -> str:
    mac = hmac.new(_key(), digestmod=hashlib.sha256)
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            mac.update(block)
    return mac.hexdigest()


def atomic_write(path: pathlib.Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename: a reader sees the old
    file or the new one, never half of one."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    tmp.replace(path)


class RunFolder:
    """One run folder (see the module docstring)."""

    def __init__(self, path):
        self.path = pathlib.Path(path)

    # -- creation ---------------------------------------------------------------------------
    @classmethod
    def create(cls, out, name: str) -> RunFolder:
        """A new, empty run folder ``out/name``; refuses one that exists (it is never overwritten)."""
        validate_run_name(name)
        out = pathlib.Path(out)
        path = out / name
        if path.exists():
            raise ConfigError(f"run folder {str(path)!r} exists: continue it with --resume {str(path)!r}, or give "
                              "another --name (a run folder is never overwritten)")
        out.mkdir(parents=True, exist_ok=True)
        try:
            path.mkdir()
        except FileExistsError:
            raise ConfigError(f"run folder {str(path)!r} was just created by another process") from None
        (path / "checkpoints").mkdir()
        return cls(path)

    @classmethod
    def of(cls, path) -> RunFolder:
        """The run folder of a run folder path or of a checkpoint inside one."""
        path = pathlib.Path(path)
        if not path.exists():
            raise ConfigError(f"--resume {str(path)!r}: not found")
        candidates = [path] if path.is_dir() else [path.parent, path.parent.parent]
        for folder in candidates:
            if (folder / "config.yml").is_file():
                return cls(folder)
        raise ConfigError(f"{str(path)!r} is not a run folder or a checkpoint in one (no config.yml found): "
                          "--resume continues a run that flexarm train wrote")

    # -- files ------------------------------------------------------------------------------
    @property
    def checkpoints(self) -> pathlib.Path:
        return self.path / "checkpoints"

    def read_config(self) -> dict:
        path = self.path / "config.yml"
        try:
            config = yaml.safe_load(path.read_text())
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
            raise ConfigError(f"malformed run config {str(path)!r}: {e}") from None
        if not isinstance(config, dict):
            raise ConfigError(f"malformed run config {str(path)!r}: not a mapping")
        for key in ("algo", "env_id"):
            if key not in config:
                raise ConfigError(f"run config {str(path)!r} has no {key!r}")
        return config

    def write_config(self, config: dict) -> None:
        atomic_write(self.path / "config.yml", yaml.safe_dump(config, sort_keys=False))

    def append_command(self, command: str, when: str) -> None:
        with open(self.path / "command.txt", "a") as fh:
            fh.write(f"# {when}\n{command}\n")

    # -- checkpoints ------------------------------------------------------------------------
    def checkpoint_path(self, kind: str, steps: int) -> pathlib.Path:
        return self.checkpoints / f"{kind}_{int(steps)}_steps.zip"

    def buffer_path(self, steps: int) -> pathlib.Path:
        return self.checkpoints / f"resume_replay_buffer_{int(steps)}_steps.pkl"

    def listed(self, kind: str) -> list[tuple[int, pathlib.Path]]:
        """(steps, path) of the ``kind`` checkpoints ("rl_model" or "resume"), by steps."""
        out = []
        for p in self.checkpoints.glob(f"{kind}_*_steps.zip"):
            m = CHECKPOINT_RE.match(p.name)
            if m and m.group(1) == kind:
                out.append((int(m.group(2)), p))
        return sorted(out)

    def buffers(self) -> list[tuple[int, pathlib.Path]]:
        """(steps, path) of the replay buffers saved with resume points, by steps."""
        out = []
        for p in self.checkpoints.glob("resume_replay_buffer_*_steps.pkl"):
            m = re.match(r"^resume_replay_buffer_(\d+)_steps\.pkl$", p.name)
            if m:
                out.append((int(m.group(1)), p))
        return sorted(out)

    def latest_step(self) -> int:
        """The furthest step this run has recorded (config, checkpoints, evaluations)."""
        steps = [int(self.read_config().get("timesteps") or 0)]
        steps += [s for kind in ("rl_model", "resume") for s, _ in self.listed(kind)]
        return max(steps)

    # -- a session that went on past its newest resume point ---------------------------------------
    @property
    def abandoned(self) -> pathlib.Path:
        return self.path / "abandoned"

    def set_aside(self, after_step: int, stamp: str) -> list[pathlib.Path]:
        """Move what the run wrote after ``after_step`` (checkpoints, evaluations) into ``abandoned/``.

        For a resume from the newest resume point of a session that was killed without a clean
        stop: nothing is deleted; ``abandoned/evaluations.npz`` keeps the set-aside evaluations
        (they still count for the best model, which is kept).
        """
        import numpy as np

        target = self.abandoned / stamp.replace(":", "-")
        target.mkdir(parents=True, exist_ok=True)
        moved = []
        for kind in ("rl_model", "resume"):
            for steps, path in self.listed(kind):
                if steps > after_step:
                    path.replace(target / path.name)
                    moved.append(target / path.name)
        for steps, path in self.buffers():
            if steps > after_step:
                path.replace(target / path.name)
                self.forget(path)
                moved.append(target / path.name)
        history = self.path / "evaluations.npz"
        if history.is_file():
            with np.load(history, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data}
            later = arrays["timesteps"] > after_step
            if later.any():
                for name, keep in ((target / "evaluations.npz", later), (history, ~later)):
                    tmp = name.with_name(f".{name.name}.tmp")
                    with open(tmp, "wb") as fh:
                        np.savez(fh, **{k: v[keep] for k, v in arrays.items()})
                    tmp.replace(name)
                moved.append(target / "evaluations.npz")
        config = self.read_config()
        config["timesteps"] = int(after_step)
        self.write_config(config)
        return moved

    # -- replay buffer signatures -------------------------------------------------------------
    def _signatures(self) -> dict:
        path = self.path / "signatures.json"
        if not path.is_file():
            return {}
        try:
            table = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return {}
        return table if isinstance(table, dict) else {}

    def sign(self, file: pathlib.Path) -> None:
        table = self._signatures()
        table[file.name] = _digest(file)
        atomic_write(self.path / "signatures.json", json.dumps(table, indent=1, sort_keys=True))

    def verify(self, file: pathlib.Path) -> None:
        """Raise unless ``file`` carries this user's signature, made when this tool wrote it."""
        expected = self._signatures().get(file.name)
        if expected is None or not hmac.compare_digest(expected, _digest(file)):
            raise ConfigError(f"replay buffer {str(file)!r} was not written by flexarm train for this user (or was "
                              "changed since): a buffer is a pickle, loading it runs the code in it. If you trust "
                              "it, pass --trust-model-file")

    def forget(self, file: pathlib.Path) -> None:
        table = self._signatures()
        if table.pop(file.name, None) is not None:
            atomic_write(self.path / "signatures.json", json.dumps(table, indent=1, sort_keys=True))

    def prune_buffers(self, keep: int) -> list[pathlib.Path]:
        """Delete all but the newest ``keep`` replay buffers (0: keep all); the policy zips stay."""
        if keep <= 0:
            return []
        removed = [p for _, p in self.buffers()[:-keep]]
        for p in removed:
            p.unlink()
            self.forget(p)
        return removed
