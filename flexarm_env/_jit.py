"""``cached_njit``: numba's ``njit(cache=True)`` with an on-disk cache that cannot crash a run.

Every flexarm kernel is compiled through :func:`cached_njit`. Its dispatcher gets a
:class:`GuardedCache`: numba's per-function cache (numba's index and data files, in numba's
layout: a subfolder per source folder), located by :class:`FlexarmCacheLocator` in flexarm's
folder (:func:`flexarm_env._numba_cache.cache_folder`: ``<cache>/flexarm/numba-<source hash>``, or
``NUMBA_CACHE_DIR``), for flexarm's kernels only: numba's configuration and the environment are
never changed, so a user's own ``njit(cache=True)`` functions cache where numba puts them.
Nothing is decided, hashed or made on import: the cache of a kernel is set up on its first load
or compile (the folder once per process, on the first of all). The cache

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
:func:`flexarm_env._numba_cache.locate` (a temporary folder, or no cache: the kernels then
compile without one).

numba internals relied on (``numba.core.caching``; the same in numba 0.59 to 0.68, where
numba's own locators lost their leading underscore): ``FunctionCache`` and its
``_impl_class`` (``CompileResultCacheImpl``), whose ``_locator_classes`` list is searched with
``from_function``; the locator bases ``_CacheLocator`` and ``_SourceFileBackedLocatorMixin``
(numba's source stamp and disambiguator, so the entries are exactly numba's); ``Cache.__init__``
run late (it only sets attributes); the dispatcher's ``_cache`` attribute. Numba's
``NUMBA_CACHE_LOCATOR_CLASSES`` (in recent versions), which replaces the locators of every cached
function, replaces flexarm's too.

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

import os
import pathlib
import re
import sys
import threading
import warnings

from numba import njit
from numba.core.caching import CompileResultCacheImpl, FunctionCache, _CacheLocator, _SourceFileBackedLocatorMixin

from . import _numba_cache
from .errors import CorruptCacheWarning

__all__ = ["cached_njit", "GuardedCache", "FlexarmCacheLocator", "KERNELS", "compile_counts",
           "silence_compile_notice"]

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


class FlexarmCacheLocator(_SourceFileBackedLocatorMixin, _CacheLocator):
    """numba's cache locator for flexarm's kernels: the subfolder numba would use for the kernel's
    source folder (as under ``NUMBA_CACHE_DIR``), in :func:`flexarm_env._numba_cache.cache_folder`.
    None (no locator) if there is no folder (in memory), no source file or no writable subfolder."""

    def __init__(self, py_func, py_file, folder):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = os.path.join(folder, self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self):
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file):
        folder = _numba_cache.cache_folder()
        if folder is None or not os.path.exists(py_file):
            return None
        self = cls(py_func, py_file, str(folder))
        try:
            self.ensure_cache_path()
        except OSError:  # numba's locators too: no cache for this function
            return None
        return self


class _FlexarmCacheImpl(CompileResultCacheImpl):
    _locator_classes = [FlexarmCacheLocator]


_SETUP = threading.Lock()


class GuardedCache(FunctionCache):
    """numba's per-function cache in flexarm's folder, set up on first use; an entry that fails to
    load or save is discarded, not raised."""

    _impl_class = _FlexarmCacheImpl

    def __init__(self, py_func):
        # numba's Cache.__init__ locates the folder, makes it and stamps the source file: deferred
        # to the first load, save or question about the folder (see _ready)
        self._name = repr(py_func)
        self._py_func = py_func
        self._impl = self._cache_file = self._cache_path = None
        self._set_up = False
        self.enable()

    def _ready(self) -> bool:
        """Set the cache up (once); False if this kernel has no cache (no folder: in memory)."""
        if not self._set_up:
            with _SETUP:
                if not self._set_up:
                    enabled = self._enabled
                    try:
                        super().__init__(self._py_func)
                    except (RuntimeError, OSError):  # no locator (no folder), a source file gone
                        self._impl = self._cache_file = self._cache_path = None
                    self._enabled = enabled  # as enable() / disable() left it
                    self._set_up = True
        return self._cache_file is not None

    @property
    def cache_path(self):
        self._ready()
        return self._cache_path

    def flush(self):
        if self._ready():
            super().flush()

    def load_overload(self, sig, target_context):
        if not self._ready():
            return None  # compiled in memory (flexarm_env._numba_cache.locate warned)
        try:
            cres = super().load_overload(sig, target_context)
        except OSError:
            raise
        except Exception as exc:  # corrupt index or data: UnpicklingError, EOFError, ValueError, ...
            self._discard(exc, "loading")
            cres = None
        if cres is None:
            _announce_compile(str(_numba_cache.cache_folder() or self.cache_path))
        return cres

    def save_overload(self, sig, data):
        if not self._ready():
            return
        try:
            super().save_overload(sig, data)
        except OSError:
            raise
        except Exception as exc:  # the index turned corrupt since the load: the next run recompiles
            self._discard(exc, "saving")

    def entry_files(self) -> list[pathlib.Path]:
        """This function's index and data files in the cache folder."""
        if not self._ready():
            return []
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
        # not njit(cache=True): numba's own cache would locate (and make) its folder right away
        dispatcher = njit(**options)(f)
        if hasattr(dispatcher, "_cache"):  # not a plain function (NUMBA_DISABLE_JIT=1)
            if not _numba_cache.in_memory():  # in memory (no writable folder, warned): numba's NullCache
                dispatcher._cache = GuardedCache(dispatcher.py_func)
            KERNELS.append(dispatcher)
        return dispatcher

    return decorate if func is None else decorate(func)


def compile_counts() -> tuple[int, int]:
    """(compiled, loaded from the cache): signatures of flexarm kernels so far in this process."""
    misses = sum(sum(d.stats.cache_misses.values()) for d in KERNELS)
    hits = sum(sum(d.stats.cache_hits.values()) for d in KERNELS)
    return misses, hits
