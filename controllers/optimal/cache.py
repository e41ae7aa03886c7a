"""The on-disk cache of optimal-control solutions, keyed on everything that determines them.

An entry is ``<sha256 of the key>.npz`` in ``$XDG_CACHE_HOME/flexarm/optimal`` (default
``~/.cache``), holding the solution's arrays and the key itself as JSON. A cache file is
untrusted input (anyone who can write the folder, or a copied folder, may have changed it):

- only the arrays the caller names are read, each checked before its data is: a plain
  numeric or text dtype (never an object array, so nothing is unpickled), at most
  :data:`MAX_ELEMENTS` elements and :data:`MAX_ENTRY_BYTES` in the file;
- its stored key must equal the requested one;
- the caller's ``build`` checks the solution itself (for a time-optimal slew: its fields
  against the key, shapes, bounds, and that its states follow from its torques,
  :mod:`.reproduce`) and raises ``ValueError`` otherwise.

An entry that fails any of this is ignored with one warning naming it and why, and solved
again (the new solution replaces it). Entries are written to a temporary file and renamed
into place, so concurrent processes (a sweep's workers) never see half a file and the last
writer wins with an identical entry.

The package ships the plans its demo and its standard evaluation cases need
(:data:`SHIPPED_DIR`, written by ``python benchmarks/ship_plans.py``): the default cache
falls back on them, read and checked exactly like the user's own entries, so a fresh install
solves no NLP for them. A user's entry of the same key takes precedence.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import pathlib
import tempfile
import warnings
import zipfile

import numpy as np

__all__ = ["cache_dir", "load", "store", "entry_path", "read_arrays", "MAX_ELEMENTS", "MAX_ENTRY_BYTES", "SHIPPED_DIR",
           "PLAN_CACHE_VARIABLE"]

#: Most elements of one array of an entry (a plan of 100 000 periods of an 8-mode arm holds
#: 1.8 million states).
MAX_ELEMENTS = 2_000_000
#: Largest entry file [bytes], and largest array in it once uncompressed.
MAX_ENTRY_BYTES = 64 * 2**20
#: The plans shipped with the package (read-only), which the default cache falls back on.
SHIPPED_DIR = pathlib.Path(__file__).resolve().parent / "plans"
#: An environment variable naming the cache's folder; the cache it names is used alone (no shipped plans), as
#: ``benchmarks/ship_plans.py`` needs to solve the plans it ships.
PLAN_CACHE_VARIABLE = "FLEXARM_PLAN_CACHE"


def cache_dir(directory=None) -> pathlib.Path:
    """``directory``, else ``$FLEXARM_PLAN_CACHE``, else ``$XDG_CACHE_HOME/flexarm/optimal`` (default ``~/.cache``)."""
    if directory is not None:
        return pathlib.Path(directory)
    if os.environ.get(PLAN_CACHE_VARIABLE):
        return pathlib.Path(os.environ[PLAN_CACHE_VARIABLE])
    base = pathlib.Path(os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache")
    return base / "flexarm" / "optimal"


def _key_text(key: dict) -> str:
    return json.dumps(key, sort_keys=True, allow_nan=True)


def entry_path(key: dict, directory=None) -> pathlib.Path:
    digest = hashlib.sha256(_key_text(key).encode()).hexdigest()[:32]
    return cache_dir(directory) / f"{digest}.npz"


def read_arrays(path, names) -> dict:
    """The arrays ``names`` of the ``.npz`` file ``path``, each checked before it is read
    (see the module docstring); ``ValueError`` naming what is wrong otherwise."""
    path = pathlib.Path(path)
    if path.stat().st_size > MAX_ENTRY_BYTES:
        raise ValueError(f"the file has {path.stat().st_size} bytes, more than {MAX_ENTRY_BYTES}")
    arrays = {}
    with zipfile.ZipFile(path) as archive:
        for name in names:
            try:
                info = archive.getinfo(f"{name}.npy")
            except KeyError:
                raise ValueError(f"it has no array {name!r}") from None
            if info.file_size > MAX_ENTRY_BYTES:
                raise ValueError(f"its array {name!r} has {info.file_size} bytes, more than {MAX_ENTRY_BYTES}")
            with archive.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, _, dtype = np.lib.format.read_array_header_2_0(f)
                else:
                    raise ValueError(f"its array {name!r} has an unknown format version {version}")
                if dtype.hasobject or dtype.kind not in "biufU":
                    raise ValueError(f"its array {name!r} has dtype {dtype}, not a number or text")
                if math.prod(shape) > MAX_ELEMENTS:
                    raise ValueError(f"its array {name!r} has shape {shape}, more than {MAX_ELEMENTS} elements")
            with archive.open(info) as f:
                arrays[name] = np.lib.format.read_array(f, allow_pickle=False)
    return arrays


def load(key: dict, build, names, directory=None):
    """The cached solution of ``key`` (``build(arrays)`` of the entry's arrays ``names``), or
    None when there is no entry or it is not to be trusted (one warning saying why). The default
    cache (``directory`` None) falls back on the shipped plans (:data:`SHIPPED_DIR`)."""
    path = entry_path(key, directory)
    solution = _load_entry(path, key, build, names) if path.is_file() else None
    shipped = SHIPPED_DIR / path.name
    if solution is None and directory is None and not os.environ.get(PLAN_CACHE_VARIABLE) and shipped.is_file():
        solution = _load_entry(shipped, key, build, names)
    return solution


def _load_entry(path: pathlib.Path, key: dict, build, names):
    try:
        arrays = read_arrays(path, ["__key__", *names])
        stored = arrays.pop("__key__")
        if stored.shape != () or stored.dtype.kind != "U" or str(stored) != _key_text(key):
            raise ValueError("its stored key is not the requested one")
        return build(arrays)
    except Exception as e:  # any unreadable, inconsistent or tampered entry is solved again
        warnings.warn(f"ignoring the optimal-control cache entry {str(path)!r} (solving again): {e}", RuntimeWarning,
                      stacklevel=4)
        return None


def store(key: dict, arrays: dict, directory=None) -> pathlib.Path | None:
    """Write an entry atomically; a read-only cache is skipped with a warning."""
    path = entry_path(key, directory)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, __key__=np.array(_key_text(key)), **arrays)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    except OSError as e:
        warnings.warn(f"could not write the optimal-control cache entry {str(path)!r}: {e}", RuntimeWarning,
                      stacklevel=3)
        return None
    return path
