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
    signatures.json   HMAC-SHA256 of every replay buffer this tool wrote, under a key of this user; each
                      covers the run's id (``run_id`` in config.yml, random, made with the run), the
                      buffer's file name and its bytes
    .train.lock       held (``fcntl.flock``) by the process training the run: a second session of the
                      same run is refused; the system lets go of it when that process ends or is killed
    abandoned/<time>/ what a session killed past its newest resume point wrote after it (moved
                      there when the run resumes from that point; never deleted)

A replay buffer is a pickle: loading one runs whatever code it holds. ``--resume`` loads a
buffer only when its signature, made with this user's key (``~/.config/flexarm/run-key``)
when the tool wrote it, matches: a buffer handed over from elsewhere, copied from another run
or renamed is refused unless the user says it is trusted. The key is made once, atomically
(concurrent first runs agree on one key), and used only while it is a plain file of this
user that no one else may read or write: a key file that is a symlink, another user's, or
open to the group or others is refused, never replaced.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import hashlib
import hmac
import json
import os
import pathlib
import re
import secrets
import stat
import tempfile
import time
import unicodedata
import warnings

import numpy as np
import yaml

from .config import ConfigError

__all__ = ["RunFolder", "validate_run_name", "check_writable", "utc_now", "atomic_write", "CHECKPOINT_RE",
           "MAX_RUN_NAME_BYTES", "LOCK_FILE", "key_path", "check_run_key", "new_run_id"]

CHECKPOINT_RE = re.compile(r"^(rl_model|resume)_(\d+)_steps\.zip$")
#: The longest run name, in bytes of its UTF-8 file name: a file name has at most 255, and the folder
#: of a failed run is moved to ``.abandoned/<name>-<time>`` (26 more).
MAX_RUN_NAME_BYTES = 200
#: Characters a run name cannot hold: controls (newline, tab, escape, DEL, C1), invisible format
#: marks (zero-width, bidirectional overrides), lone surrogates, line and paragraph separators.
_NAME_BAD_CATEGORIES = ("Cc", "Cf", "Cs", "Zl", "Zp")
LOCK_FILE = ".train.lock"
KEY_BYTES = 32
SIGNATURE_VERSION = "v2"  # HMAC over (run id, file name, bytes); v1 (older runs): over the bytes only


def utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def validate_run_name(name: str) -> str:
    """A run name is one plain path component: it cannot leave ``--out``, holds no control or
    invisible character, and is at most :data:`MAX_RUN_NAME_BYTES` bytes long."""
    if not isinstance(name, str) or not name or name in (".", "..") or name != name.strip():
        raise ConfigError(f"--name must be a plain folder name, got {name!r}")
    if "/" in name or "\\" in name or "\0" in name or os.path.isabs(name) or pathlib.PurePath(name).name != name:
        raise ConfigError(f"--name must be a plain folder name inside --out (no '/', '..' or absolute path), "
                          f"got {name!r}")
    for i, c in enumerate(name):
        if unicodedata.category(c) in _NAME_BAD_CATEGORIES:
            raise ConfigError(f"--name must not hold a control character (newline, tab, escape, invisible or "
                              f"bidirectional mark), got {name!r} (U+{ord(c):04X} at position {i})")
    try:
        size = len(os.fsencode(name))
    except UnicodeEncodeError:
        raise ConfigError(f"--name {name!r} cannot be a file name with this system's file name encoding") from None
    if size > MAX_RUN_NAME_BYTES:
        shown = f"{name[:40]!r}..."
        if size == len(name):
            raise ConfigError(f"--name is {len(name)} characters long, a run name is at most {MAX_RUN_NAME_BYTES}: "
                              f"got {shown}")
        raise ConfigError(f"--name is {size} bytes long in UTF-8 ({len(name)} characters), a run name is at most "
                          f"{MAX_RUN_NAME_BYTES} bytes: got {shown}")
    return name


def check_writable(directory) -> pathlib.Path:
    """Create ``directory`` if needed and write a file in it: a folder we cannot write is found
    before any work, not after it."""
    directory = pathlib.Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as e:
        raise ConfigError(f"--out {str(directory)!r} is not a writable folder: {e.strerror or e}") from None
    return directory


def key_path() -> pathlib.Path:
    """This user's run key: ``$XDG_CONFIG_HOME/flexarm/run-key`` (default ``~/.config/flexarm/run-key``)."""
    base = pathlib.Path(os.environ.get("XDG_CONFIG_HOME") or pathlib.Path.home() / ".config") / "flexarm"
    return base / "run-key"


_KEY_REMEDY = ("delete it to have a new key made (the replay buffers signed with the old key can then be resumed "
               "only with --trust-model-file)")


def _read_key(path: pathlib.Path):
    """(bytes, stat) of the key file, checked (see :func:`_key`); None when there is none."""
    flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        return None
    except OSError as e:
        if e.errno == errno.ELOOP or os.path.islink(path):
            raise ConfigError(f"run key {str(path)!r} is a symlink: the key that signs replay buffers must be a "
                              f"plain file of this user; {_KEY_REMEDY}") from None
        raise ConfigError(f"run key {str(path)!r} cannot be read: {e.strerror or e}") from None
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())  # of the file opened: no swap between the check and the read
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(f"run key {str(path)!r} is not a regular file; {_KEY_REMEDY}")
        me = os.geteuid()
        if st.st_uid != me:
            raise ConfigError(f"run key {str(path)!r} is owned by user {st.st_uid}, not by this user ({me}): "
                              f"another user could sign a replay buffer that --resume would load; {_KEY_REMEDY}")
        mode = stat.S_IMODE(st.st_mode)
        if mode & 0o077:
            raise ConfigError(f"run key {str(path)!r} has mode {mode:04o}: it is readable or writable by group or "
                              "other users, who could then sign a replay buffer that --resume would load (and so "
                              f"run their code as you); {_KEY_REMEDY}")
        return fh.read(1 << 16), st


def _fsync_dir(directory: pathlib.Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _create_key(path: pathlib.Path) -> bool:
    """Make a key at ``path`` unless a file is there; True if this call made it.

    The key is written and synced to a private temporary file (O_EXCL) in the same folder,
    then hard-linked to its name, which fails if the name exists: of concurrent first runs
    one key wins, whole, and the others read it. Nothing is ever overwritten.
    """
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    key = secrets.token_bytes(KEY_BYTES)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)  # O_EXCL, mode 0600
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(key)
            fh.flush()
            os.fsync(fh.fileno())
        try:
            os.link(tmp, path)
        except FileExistsError:
            return False
        except OSError:  # no hard links on this file system: O_EXCL on the name itself
            flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)
            try:
                fd = os.open(path, flags, 0o600)
            except FileExistsError:
                return False
            with os.fdopen(fd, "wb") as fh:
                fh.write(key)
                fh.flush()
                os.fsync(fh.fileno())
        _fsync_dir(path.parent)
        return True
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _key() -> bytes:
    """This user's run key (:func:`key_path`), made on first use.

    Refused (:class:`ConfigError`, naming the file and what is wrong) unless it is a regular
    file, not a symlink, owned by this user, with no permission for the group or others, and
    at least 32 bytes long: a key someone else can read or replace lets them sign a pickle.
    """
    path = key_path()
    deadline = time.monotonic() + 0.5
    for _ in range(1000):
        found = _read_key(path)
        if found is None:
            _create_key(path)
            continue  # read what is there now: this call's key or the one of a process that came first
        data, st = found
        if len(data) >= KEY_BYTES:
            return data
        if time.time() - st.st_mtime < 2 and time.monotonic() < deadline:
            time.sleep(0.02)  # being written by a first run on a file system without hard links
            continue
        raise ConfigError(f"run key {str(path)!r} holds {len(data)} bytes, not a key flexarm wrote ({KEY_BYTES} "
                          f"bytes or more); {_KEY_REMEDY}")
    raise ConfigError(f"run key {str(path)!r} keeps appearing and disappearing: another process is deleting it")


def check_run_key() -> None:
    """Raise :class:`ConfigError` now, before training, if the run key cannot be used (see :func:`_key`)."""
    _key()


def new_run_id() -> str:
    """A run's id: random, stored in its config.yml when it is created; buffer signatures cover it."""
    return secrets.token_hex(16)


def _digest(path: pathlib.Path, run_id: str) -> str:
    """The signature of the buffer ``path`` in the run ``run_id``: an HMAC of the run id, the file
    name and the bytes, so that a buffer copied from another run, or renamed, does not match."""
    mac = hmac.new(_key(), digestmod=hashlib.sha256)
    header = json.dumps({"purpose": "flexarm replay buffer", "run_id": run_id, "file": path.name},
                        sort_keys=True).encode()
    mac.update(len(header).to_bytes(8, "big") + header)
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            mac.update(block)
    return f"{SIGNATURE_VERSION}:{mac.hexdigest()}"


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

    @property
    def run_id(self) -> str | None:
        """The run's id (``run_id`` in config.yml); None for a run written by an older flexarm."""
        run_id = self.read_config().get("run_id")
        return run_id if isinstance(run_id, str) and run_id else None

    @contextlib.contextmanager
    def lock(self):
        """Hold the run's lock (``fcntl.flock`` on ``.train.lock``) for the ``with`` block.

        Raises :class:`ConfigError` at once if another process holds it (the file names that
        process's pid and host). The system drops the lock when its holder ends, even killed.
        On a file system that refuses locks, warns and goes on unlocked.
        """
        import fcntl

        path = self.path / LOCK_FILE
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0), 0o644)
        except OSError as e:
            raise ConfigError(f"cannot open the lock file {str(path)!r} of the run: {e.strerror or e}") from None
        with os.fdopen(fd, "r+") as fh:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                locked = True
            except BlockingIOError:
                fh.seek(0)
                holder = fh.read(200).strip() or "unknown"
                raise ConfigError(f"run {str(self.path)!r} is being trained by another process (pid and host: "
                                  f"{holder}): one session of a run at a time; wait for it to end") from None
            except OSError as e:
                warnings.warn(f"cannot lock the run {str(self.path)!r} ({e.strerror or e}): make sure no other "
                              "process trains it at the same time", UserWarning, stacklevel=3)
                locked = False
            if locked:
                fh.seek(0)
                fh.truncate()
                fh.write(f"{os.getpid()} {os.uname().nodename}\n")
                fh.flush()
            yield
        # closing the file dropped the lock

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
        run_id = self.run_id
        if run_id is None:
            raise ConfigError(f"run config {str(self.path / 'config.yml')!r} has no run_id: cannot sign {str(file)!r}")
        table = self._signatures()
        table[file.name] = _digest(file, run_id)
        atomic_write(self.path / "signatures.json", json.dumps(table, indent=1, sort_keys=True))

    def verify(self, file: pathlib.Path) -> None:
        """Raise unless ``file`` carries this user's signature, made when this tool wrote it in this
        run under this name."""
        file = pathlib.Path(file)
        pickle_warning = ("a buffer is a pickle, loading it runs the code in it. If you trust it, pass "
                          "--trust-model-file")
        expected = self._signatures().get(file.name)
        run_id = self.run_id
        if isinstance(expected, str) and (run_id is None or not expected.startswith(f"{SIGNATURE_VERSION}:")):
            raise ConfigError(f"replay buffer {str(file)!r} was signed by an older flexarm train, whose signatures "
                              f"do not tie a buffer to its run: {pickle_warning}, or train the run again")
        if not isinstance(expected, str) or not hmac.compare_digest(expected.encode("utf-8", "replace"),
                                                                    _digest(file, run_id).encode()):
            raise ConfigError(f"replay buffer {str(file)!r} was not written by flexarm train in this run for this "
                              "user (or was changed, renamed or copied from another run since): " + pickle_warning)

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
