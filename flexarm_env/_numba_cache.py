"""Where numba caches flexarm's kernels, decided on the first compile, for flexarm's kernels only.

Numba invalidates a cached function only when its own file changes, not when a function it
calls in another module does: after editing (or upgrading) one module, a cached caller can
go on running the old callee, silently (we caught a step computed by an out-of-date Newton
iteration this way). So every flexarm kernel caches into a directory named after a hash of
all the package's sources (``<cache>/flexarm/numba-<source hash>``): any change to any of them
recompiles everything, once. A cache directory set by the user (``NUMBA_CACHE_DIR``) is used
instead if it can be written. Entries that do not load (a corrupt or empty file) are discarded
and recompiled by :mod:`flexarm_env._jit`.

Nothing here runs on ``import flexarm_env``, and nothing here changes the process: numba's
configuration (``numba.core.config.CACHE_DIR``) and the environment (``NUMBA_CACHE_DIR``) are
only read. :func:`cache_folder` decides the folder the first time a flexarm kernel loads from or
saves to the cache (:class:`flexarm_env._jit.GuardedCache`, whose cache locator puts the entries
there) and remembers it for the process; a user's own ``numba.njit(cache=True)`` functions cache
wherever numba puts them by default.

Concurrent processes (the workers of a sweep on one node) share the folder. Numba writes each
entry through a temporary file and a rename, so a reader never sees half an entry, but two
processes that miss at once both compile (about 17 s each, on cores a sweep wants for
training). :func:`compile_lock` serialises the warm-up (``flexarm_env.warmup.warm``): the
first process compiles and saves, the others wait on the lock and then load.

Every source change keys a new folder, so old ones pile up (tens of them, hundreds of MB).
When :func:`locate` creates a new folder it removes stale siblings (:func:`prune_stale`):
only folders named ``numba-<16 hex digits>``, never the current one, never one of the
:data:`KEEP_FOLDERS` most recently used (other checkouts or versions), never one used within
:data:`MIN_AGE` (``locate`` marks a folder used by touching it: a process may still be
running on it), never one whose compile lock is held; errors are ignored.

A folder that cannot be written (a read-only home or cache, ``HOME`` under a file, an
unwritable ``NUMBA_CACHE_DIR``) never stops a run: :func:`locate` caches into a private
temporary folder instead (``<tmp>/flexarm-<uid>/numba-<hash>``, mode 0700 and owned by the
user, so that no other user can plant an entry; else a fresh ``mkdtemp`` folder, removed at
exit), or, with no writable temporary folder either, the kernels compile in memory (no cache:
every process compiles again). One :class:`~flexarm_env.errors.CacheNotWritableWarning` per
process says which folder is not writable and where the kernels go instead.
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import os
import pathlib
import re
import shutil
import stat
import tempfile
import threading
import time
import warnings
from collections.abc import Mapping

from .errors import CacheNotWritableWarning

#: Cache folders kept besides the current one: the most recently used (one per checkout or version in use).
KEEP_FOLDERS = 4
#: A cache folder used within this many seconds [s] is never removed (a process may still run on it).
MIN_AGE = 24 * 3600.0
_FOLDER = re.compile(r"numba-[0-9a-f]{16}")
_REMOVING = re.compile(r"\.numba-[0-9a-f]{16}\.removing-\d+")  # a removal that was interrupted


def source_hash(package_dir: pathlib.Path) -> str:
    h = hashlib.sha1()
    for path in sorted(package_dir.rglob("*.py")):
        h.update(str(path.relative_to(package_dir)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


class _State:
    """What :func:`cache_folder` decided for this process (on the first compile or cache load)."""

    #: :func:`locate` ran (once per process; its result is :attr:`folder`).
    resolved = False
    #: The folder flexarm's kernels cache in (None: in memory).
    folder: pathlib.Path | None = None
    #: No folder could be written: the kernels compile without a cache (see :func:`in_memory`).
    in_memory = False
    lock = threading.Lock()


def in_memory() -> bool:
    """True if no cache folder could be written in this process (known once :func:`cache_folder`
    has decided): flexarm's kernels then compile without numba's on-disk cache (every process
    compiles again). False before any kernel was loaded or compiled."""
    return _State.in_memory


def _not_writable(folder: pathlib.Path) -> str | None:
    """None if ``folder`` exists (made if need be) and a file can be written in it, else why not
    (numba's own test of a cache folder: a temporary file)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as e:
        return e.strerror or type(e).__name__
    return None


def _private_temporary_folder(name: str) -> pathlib.Path | None:
    """A writable folder for the cache that only this user can write: ``<tmp>/flexarm-<uid>/<name>``
    (kept across processes) if ``flexarm-<uid>`` is this user's own folder of mode 0700 (not a link),
    else a new ``mkdtemp`` folder removed at exit; None if neither can be made."""
    try:
        uid = os.getuid()
    except AttributeError:  # pragma: no cover - not POSIX: no owner to check, a folder of this process only
        uid = None
    if uid is not None:
        try:
            base = pathlib.Path(tempfile.gettempdir()) / f"flexarm-{uid}"
            with contextlib.suppress(FileExistsError):
                base.mkdir(mode=0o700)
            st = os.lstat(base)
            if stat.S_ISDIR(st.st_mode) and st.st_uid == uid and not st.st_mode & 0o077:
                folder = base / name
                created = not folder.is_dir()
                if _not_writable(folder) is None:
                    with contextlib.suppress(OSError):
                        os.utime(folder)  # its last use (see prune_stale)
                    if created:  # the folders of older sources go as in the user's cache folder
                        with contextlib.suppress(OSError):
                            prune_stale(base, folder)
                    return folder
        except OSError:
            pass
    try:
        folder = pathlib.Path(tempfile.mkdtemp(prefix=f"flexarm-{name}-"))
    except OSError:
        return None
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


def _default_base(environ) -> pathlib.Path | None:
    """The user's cache folder: ``$XDG_CACHE_HOME``, else ``$HOME/.cache`` (None: no home known)."""
    if environ.get("XDG_CACHE_HOME"):
        return pathlib.Path(environ["XDG_CACHE_HOME"])
    if environ.get("HOME"):
        return pathlib.Path(environ["HOME"]) / ".cache"
    try:
        return pathlib.Path.home() / ".cache"
    except (RuntimeError, KeyError, OSError):  # no HOME and no password entry
        return None


def locate(environ: Mapping[str, str] | None = None) -> pathlib.Path | None:
    """Decide the folder for flexarm's kernels and return it: ``NUMBA_CACHE_DIR`` if set and
    writable, else ``<cache>/flexarm/numba-<source hash>`` (``<cache>``: ``XDG_CACHE_HOME`` or
    ``~/.cache``; made if need be, marked used, and its stale siblings pruned when new); a folder
    that cannot be written is replaced (one :class:`~flexarm_env.errors.CacheNotWritableWarning`)
    by a private temporary one, or None: no folder at all, the kernels compile in memory.

    ``environ`` (by default the process's environment) is only read; nothing in the process
    changes. :func:`cache_folder` calls this once per process.
    """
    env = os.environ if environ is None else environ
    name = f"numba-{source_hash(pathlib.Path(__file__).parent)}"
    given = env.get("NUMBA_CACHE_DIR")
    if given:
        wanted = pathlib.Path(given)
        why = _not_writable(wanted)
        if why is None:
            return wanted  # the user's folder, left alone
        what = f"NUMBA_CACHE_DIR {given!r}"
    else:
        base = _default_base(env)
        wanted = None if base is None else base / "flexarm" / name
        created = wanted is not None and not wanted.is_dir()
        why = "no home folder" if wanted is None else _not_writable(wanted)
        if why is None:
            with contextlib.suppress(OSError):
                os.utime(wanted)  # its last use (see prune_stale)
            if created:
                with contextlib.suppress(OSError):  # cleaning up never stands in the way of a run
                    prune_stale(wanted.parent, wanted)
            return wanted
        what = f"the cache folder {str(wanted)!r}" if wanted is not None else "the cache folder"
    folder = _private_temporary_folder(name)
    if folder is None:
        instead = ("no temporary folder can be written either: compiling in memory, without a cache (every "
                   "process compiles again; set NUMBA_CACHE_DIR to a writable folder)")
    else:
        instead = f"caching the compiled kernels in {str(folder)!r} instead"
    warnings.warn(f"flexarm: {what} is not writable ({why}); {instead}", CacheNotWritableWarning, stacklevel=2)
    return folder


def _last_use(folder: pathlib.Path) -> float:
    """The newest modification time of ``folder``, of the folders in it (numba writes its
    entries into a subfolder per source folder; ``locate`` touches the folder itself) and of
    its compile lock (written by every holder)."""
    newest = folder.stat().st_mtime
    with contextlib.suppress(OSError):
        newest = max(newest, (folder / ".compile.lock").stat().st_mtime)
    for root, dirs, _ in os.walk(folder):
        for d in dirs:
            with contextlib.suppress(OSError):
                newest = max(newest, os.stat(os.path.join(root, d)).st_mtime)
    return newest


def _remove(folder: pathlib.Path) -> bool:
    """Remove ``folder`` unless a process holds its compile lock: renamed first (atomic, so
    that a concurrent pruner skips it), then deleted. False if it was left in place."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: a held lock cannot be seen, so nothing is removed
        return False

    doomed = folder.with_name(f".{folder.name}.removing-{os.getpid()}")
    lock = folder / ".compile.lock"
    try:
        with contextlib.ExitStack() as stack:
            if lock.exists():
                fh = stack.enter_context(open(lock))
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)  # BlockingIOError: compiling
            os.rename(folder, doomed)
    except OSError:
        return False
    shutil.rmtree(doomed, ignore_errors=True)
    return True


def prune_stale(base: pathlib.Path, current: pathlib.Path, keep: int = KEEP_FOLDERS, min_age: float = MIN_AGE,
                now: float | None = None) -> list[pathlib.Path]:
    """Remove the cache folders in ``base`` beyond the ``keep`` most recently used ones (the
    current folder aside, always kept), if unused for ``min_age`` seconds and not locked by a
    compile; returns those removed. Anything not named ``numba-<16 hex digits>`` is left alone,
    and an error (a folder removed or locked by another process) skips that folder."""
    now = time.time() if now is None else now
    found = []
    try:
        entries = list(base.iterdir())
    except OSError:
        return []
    for entry in entries:
        try:
            if _REMOVING.fullmatch(entry.name) and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            elif (_FOLDER.fullmatch(entry.name) and entry.name != current.name and entry.is_dir()
                  and not entry.is_symlink()):
                found.append((_last_use(entry), entry))
        except OSError:
            continue
    found.sort(reverse=True)
    return [folder for used, folder in found[keep:] if now - used >= min_age and _remove(folder)]


def cache_folder() -> pathlib.Path | None:
    """The folder flexarm's kernels cache in (:func:`locate`, decided on the first call in the
    process and remembered), or None: no writable folder, the kernels compile in memory."""
    if _State.in_memory:
        return None
    if not _State.resolved:
        with _State.lock:
            if not _State.resolved:
                _State.folder = locate()
                _State.in_memory = _State.folder is None
                _State.resolved = True
    return _State.folder


@contextlib.contextmanager
def compile_lock(timeout: float = 600.0):
    """Hold an exclusive lock on the cache folder (:func:`cache_folder`; ``.compile.lock``, see
    :func:`flexarm_env.file_lock.exclusive_lock`); yields the seconds spent waiting.

    A killed holder never leaves it held (the kernel drops it). Raises ``TimeoutError``
    after ``timeout`` seconds of waiting. Without a cache folder, on a file system that
    refuses locks or where the folder cannot be written, the block runs unlocked (numba's
    writes stay atomic: the worst case is a second compile, not a corrupt entry).
    """
    from .file_lock import exclusive_lock

    folder = cache_folder()
    with contextlib.ExitStack() as stack:
        waited = 0.0
        if folder is not None:
            try:
                folder.mkdir(parents=True, exist_ok=True)
                waited = stack.enter_context(exclusive_lock(folder / ".compile.lock", timeout))
            except TimeoutError:
                raise
            except (OSError, ImportError):  # pragma: no cover - read-only folder, NFS without locks, not POSIX
                waited = 0.0
        yield waited
