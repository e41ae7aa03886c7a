"""``exclusive_lock``: an advisory, process-wide lock on a file (``fcntl.flock``).

The kernel drops the lock when its holder closes the file or dies, so a killed process never
leaves it held. The file holds the holder's pid and host (for the waiting side's message).
Used by the numba cache's compile lock and by the sweep's per-run lock.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import time

__all__ = ["exclusive_lock"]


@contextlib.contextmanager
def exclusive_lock(path, timeout: float = 600.0, on_wait=None, poll: float = 0.1):
    """Hold an exclusive lock on ``path`` (created if missing) for the ``with`` block.

    Yields the seconds spent waiting. ``on_wait(holder)`` is called once if the lock is taken,
    with what the holder wrote (``"<pid> <host>"``). Raises ``TimeoutError`` after ``timeout``
    seconds of waiting, and ``OSError`` where the file system refuses locks.
    """
    import fcntl

    path = pathlib.Path(path)
    fh = open(path, "a+")
    t0 = time.monotonic()
    try:
        said = False
        while True:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if not said and on_wait is not None:
                    fh.seek(0)
                    on_wait(fh.read().strip() or "unknown")
                said = True
                if time.monotonic() - t0 > timeout:
                    raise TimeoutError(f"waited {timeout:.0f} s for the lock {path} (held by another process)") \
                        from None
                time.sleep(poll)
        waited = time.monotonic() - t0
        fh.seek(0)
        fh.truncate()
        fh.write(f"{os.getpid()} {os.uname().nodename}\n")
        fh.flush()
        yield waited
    finally:
        fh.close()  # drops the lock
