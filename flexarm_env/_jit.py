"""``cached_njit``: numba's ``njit(cache=True)`` with an on-disk cache that cannot crash a run.

Every flexarm kernel is compiled through :func:`cached_njit`. Its dispatcher keeps numba's
cache (same folder, same files) behind :class:`GuardedCache`, which

- treats an entry that does not load (random bytes over an ``.nbi`` index or an ``.nbc``
  data file, a zero-byte file, a payload numba cannot rebuild) as a cache miss: it deletes
  that function's index and data files, compiles again and saves a fresh entry. Plain
  numba raises (``UnpicklingError``, ``EOFError``, ...) from ``IndexDataCacheFile._load_index``
  or ``_load_data`` on every later run, and again when it saves (saving re-reads the index).
  The first such entry of a process emits one :class:`~flexarm_env.errors.CorruptCacheWarning`
  naming the folder; only flexarm's own entries are ever deleted, never a folder.
- prints one line to stderr when the first kernel of a process really compiles (a cache
  miss), so that the first run's pause is explained; a cache hit prints nothing.

Errors of the file system (``OSError``: a folder that turns read-only or disappears during the
run) are numba's as before; a folder that cannot be written at the start is replaced by
:func:`flexarm_env._numba_cache.configure` (a temporary folder, or no cache: :func:`cached_njit`
then compiles without one).

Compile time (an empty cache: about 26 s to the first env step before these choices, 14 s
after, 17 s since the kernel's evaluate is a sequence of named inlined parts; on two cores;
``benchmarks/bench_cold_start.py``). Numba compiles each kernel called
from compiled code into a library of its own, links that library into every caller and
optimizes and emits the whole linked module again, so a deep call chain pays for its
leaves many times. Hence: a middle layer (``advance_model``, ``constraint_residual`` and
its helpers) is ``inline="always"`` (numba IR: no library of its own, nothing linked twice);
a kernel never called from Python is ``no_cpython_wrapper=True`` (unboxing the 26-array
model for Python is a big function); and a flag passed to a kernel is ``bool(...)``, never
a literal, which numba would compile a separate copy for.
"""

from __future__ import annotations

import pathlib
import re
import sys
import warnings

from numba import njit
from numba.core import config
from numba.core.caching import FunctionCache

from ._numba_cache import in_memory
from .errors import CorruptCacheWarning

__all__ = ["cached_njit", "GuardedCache", "KERNELS", "compile_counts", "silence_compile_notice"]

#: Every dispatcher made by :func:`cached_njit`, in definition order.
KERNELS: list = []

COMPILE_NOTICE = (
    "flexarm: compiling the simulator kernels into {folder} (once per install or source change: "
    "about 17 s to the first env step; `flexarm warmup` does it ahead of time)..."
)


class _Notices:
    """What this process already said (each notice at most once)."""

    compiling = False
    corrupt = False


def silence_compile_notice() -> None:
    """Do not print the compile notice in this process (a caller that reports its own progress)."""
    _Notices.compiling = True


def _announce_compile(folder: str) -> None:
    if not _Notices.compiling:
        _Notices.compiling = True
        print(COMPILE_NOTICE.format(folder=folder), file=sys.stderr, flush=True)


class GuardedCache(FunctionCache):
    """numba's per-function cache; an entry that fails to load or save is discarded, not raised."""

    def load_overload(self, sig, target_context):
        try:
            cres = super().load_overload(sig, target_context)
        except OSError:
            raise
        except Exception as exc:  # corrupt index or data: UnpicklingError, EOFError, ValueError, ...
            self._discard(exc, "loading")
            cres = None
        if cres is None:
            _announce_compile(config.CACHE_DIR or self.cache_path)
        return cres

    def save_overload(self, sig, data):
        try:
            super().save_overload(sig, data)
        except OSError:
            raise
        except Exception as exc:  # the index turned corrupt since the load: the next run recompiles
            self._discard(exc, "saving")

    def entry_files(self) -> list[pathlib.Path]:
        """This function's index and data files in the cache folder."""
        base = self._impl.filename_base
        pattern = re.compile(re.escape(base) + r"(\.\d+\.nbc|\.nbi)")
        folder = pathlib.Path(self.cache_path)
        if not folder.is_dir():
            return []
        return sorted(p for p in folder.iterdir() if pattern.fullmatch(p.name))

    def _discard(self, exc: Exception, doing: str) -> None:
        for path in self.entry_files():
            try:
                path.unlink()
            except FileNotFoundError:  # another process discarded it first
                pass
        if not _Notices.corrupt:
            _Notices.corrupt = True
            warnings.warn(
                f"flexarm: corrupt numba cache entries in {self.cache_path} ({type(exc).__name__} {doing} "
                f"{self._impl.filename_base}): discarded flexarm's unreadable entries there and recompiling "
                "them (warned once per process)",
                CorruptCacheWarning,
                stacklevel=2,
            )


def cached_njit(func=None, **options):
    """``numba.njit(cache=True, **options)`` with a :class:`GuardedCache`; bare or with options.

    Examples
    --------
    >>> @cached_njit
    ... def twice(x):
    ...     return 2 * x
    >>> @cached_njit(inline="always")
    ... def thrice(x):
    ...     return 3 * x
    """

    def decorate(f):
        if in_memory():  # no writable cache folder (flexarm_env._numba_cache.configure warned): no cache
            dispatcher = njit(**options)(f)
            if hasattr(dispatcher, "_cache"):
                KERNELS.append(dispatcher)
            return dispatcher
        dispatcher = njit(cache=True, **options)(f)
        if hasattr(dispatcher, "_cache"):  # not a plain function (NUMBA_DISABLE_JIT=1)
            dispatcher._cache = GuardedCache(dispatcher.py_func)
            KERNELS.append(dispatcher)
        return dispatcher

    return decorate if func is None else decorate(func)


def compile_counts() -> tuple[int, int]:
    """(compiled, loaded from the cache): signatures of flexarm kernels so far in this process."""
    misses = sum(sum(d.stats.cache_misses.values()) for d in KERNELS)
    hits = sum(sum(d.stats.cache_hits.values()) for d in KERNELS)
    return misses, hits
