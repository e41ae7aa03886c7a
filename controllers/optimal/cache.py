"""The on-disk cache of optimal-control solutions, keyed on everything that determines them.

An entry is ``<sha256 of the key>.npz`` in ``$XDG_CACHE_HOME/flexarm/optimal`` (default
``~/.cache``), holding the solution's arrays and the key itself as JSON. A cache file is
untrusted input: it is read with ``allow_pickle=False``, its stored key must equal the
requested one, and the solution is checked (shapes, finite values, bounds) before it is
used; an entry that fails any of this is ignored and solved again. Entries are written to a
temporary file and renamed into place, so concurrent processes (a sweep's workers) never
see half a file and the last writer wins with an identical entry.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import tempfile
import warnings

import numpy as np

__all__ = ["cache_dir", "load", "store", "entry_path"]


def cache_dir(directory=None) -> pathlib.Path:
    if directory is not None:
        return pathlib.Path(directory)
    base = pathlib.Path(os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache")
    return base / "flexarm" / "optimal"


def _key_text(key: dict) -> str:
    return json.dumps(key, sort_keys=True, allow_nan=True)


def entry_path(key: dict, directory=None) -> pathlib.Path:
    digest = hashlib.sha256(_key_text(key).encode()).hexdigest()[:32]
    return cache_dir(directory) / f"{digest}.npz"


def load(key: dict, build, directory=None):
    """The cached solution of ``key`` (``build(arrays)`` of the entry), or None."""
    path = entry_path(key, directory)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["__key__"]) != _key_text(key):
                return None
            return build({k: data[k] for k in data.files if k != "__key__"})
    except Exception as e:  # any unreadable or inconsistent entry is solved again
        warnings.warn(f"ignoring the unreadable optimal-control cache entry {str(path)!r}: {e}", RuntimeWarning,
                      stacklevel=3)
        return None


def store(key: dict, arrays: dict, directory=None) -> pathlib.Path | None:
    """Write an entry atomically; a read-only cache is skipped with a warning."""
    path = entry_path(key, directory)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, __key__=np.array(_key_text(key)), **arrays)
        os.replace(tmp, path)
    except OSError as e:
        warnings.warn(f"could not write the optimal-control cache entry {str(path)!r}: {e}", RuntimeWarning,
                      stacklevel=3)
        return None
    return path
