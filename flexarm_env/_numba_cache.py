"""Keep numba's on-disk cache consistent with the package's sources.

Numba invalidates a cached function only when its own file changes, not when a function it
calls in another module does: after editing (or upgrading) one module, a cached caller can
go on running the old callee, silently (we caught a step computed by an out-of-date Newton
iteration this way). So every flexarm kernel caches into a directory named after a hash of
all the package's sources: any change to any of them recompiles everything, once. A cache
directory set by the user (``NUMBA_CACHE_DIR``) is left alone. Entries that do not load
(a corrupt or empty file) are discarded and recompiled by :mod:`flexarm_env._jit`.
"""

from __future__ import annotations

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
