"""Keep numba's on-disk cache consistent with the package's sources.

Numba invalidates a cached function only when its own file changes, not when a function it
calls in another module does: after editing (or upgrading) one module, a cached caller can
go on running the old callee, silently (we caught a step computed by an out-of-date Newton
iteration this way). So every flexarm kernel caches into a directory named after a hash of
all the package's sources: any change to any of them recompiles everything, once. A cache
directory set by the user (``NUMBA_CACHE_DIR``) is left alone. Entries that do not load
(a corrupt or empty file) are discarded and recompiled by :mod:`flexarm_env._jit`.

Concurrent processes (the workers of a sweep on one node) share the folder. Numba writes each
entry through a temporary file and a rename, so a reader never sees half an entry, but two
processes that miss at once both compile (about 17 s each, on cores a sweep wants for
training). :func:`compile_lock` serialises the warm-up (``flexarm_env.warmup.warm``): the
first process compiles and saves, the others wait on the lock and then load.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import pathlib


def source_hash(package_dir: pathlib.Path) -> str:
    h = hashlib.sha1()
    for path in sorted(package_dir.rglob("*.py")):
        h.update(str(path.relative_to(package_dir)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def configure() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    package = pathlib.Path(__file__).parent
    base = pathlib.Path(os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache")
    target = base / "flexarm" / f"numba-{source_hash(package)}"
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:  # pragma: no cover - read-only home: numba's default locations
        return
    os.environ["NUMBA_CACHE_DIR"] = str(target)
    try:  # numba already imported by the user: set its config before our kernels compile
        from numba.core import config

        config.CACHE_DIR = str(target)
    except ImportError:  # pragma: no cover
        pass


def cache_folder() -> pathlib.Path | None:
    """The folder numba caches flexarm's kernels in (``NUMBA_CACHE_DIR``), or None (numba's default)."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    return pathlib.Path(folder) if folder else None


@contextlib.contextmanager
def compile_lock(timeout: float = 600.0):
    """Hold an exclusive lock on the cache folder (``.compile.lock``, see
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
