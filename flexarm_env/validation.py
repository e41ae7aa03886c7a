"""Checks of user inputs, shared by the parameters, the simulators and the environments.

Every check raises ``ValueError`` naming the input and its value, at the call that
received it, so that a bad input never surfaces later as a numpy warning, an
``OverflowError`` or a NaN. Numbers may be Python or numpy scalars (``np.float32(0.1)``,
``np.int64(3)``); booleans are not numbers here, and an integer input takes no float,
not even an integral one. Arrays of numbers (the envs' actions, :func:`real_array`) hold
integers or floats: numpy would cast a complex array to its real part and parse a string,
so both are refused, with booleans, bytes, objects and dates.

The time limits below are physical, not numerical: any step is solved to tolerance.
"""

from __future__ import annotations

import math
import numbers
import reprlib

import numpy as np

__all__ = [
    "real",
    "real_array",
    "integer",
    "flag",
    "time_step",
    "duration",
    "steps_in",
    "MIN_STEP",
    "MAX_STEP",
    "MAX_DURATION",
    "MAX_SUBSTEPS",
]

#: Shortest simulator or control step [s]: 1 us resolves vibration up to about 100 kHz,
#: far above any structural mode a controller acts on; shorter steps only add round-off.
MIN_STEP = 1e-6
#: Longest simulator or control step [s]: a whole slew of the paper's arm takes 0.5 s, its
#: first mode has a 0.2 s period; a step of more than a second samples no motion at all.
MAX_STEP = 1.0
#: Longest simulated time span (episode horizon, ``t_final``) [s]: one week. At the
#: shortest step that is 6e11 steps, well inside int64 and float64's exact integers.
MAX_DURATION = 7 * 24 * 3600.0
#: Most simulator steps in one control step: 10,000 steps, tens of milliseconds of
#: computation for one action (a 1 us step under a 10 ms control period).
MAX_SUBSTEPS = 10_000


def _interval(low, high, low_open: bool, unit: str) -> str:
    if high is None:
        text = f"> {low:g}" if low_open else f">= {low:g}"
    elif low is None:
        text = f"<= {high:g}"
    else:
        text = f"in {'(' if low_open else '['}{low:g}, {high:g}]"
    return text + (f" {unit}" if unit else "")


def real(name: str, value, low=None, high=None, *, low_open: bool = False, unit: str = "") -> float:
    """``value`` as a float, checked finite and in [low, high] (or (low, high] with ``low_open``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if low is not None and (x < low or (low_open and x == low)) or high is not None and x > high:
        raise ValueError(f"{name} must be {_interval(low, high, low_open, unit)}, got {value!r}")
    return x


#: The kinds of numpy dtype :func:`real_array` takes: signed and unsigned integers, floats.
REAL_KINDS = "iuf"
_SHORT = reprlib.Repr()  # (keyword arguments: Python 3.12)
_SHORT.maxstring = _SHORT.maxother = 60
_SHORT.maxlist = _SHORT.maxtuple = 8


def _shown(value) -> str:
    """A short one-line repr of ``value`` for a message (a long array or list is cut)."""
    text = np.array2string(value, threshold=8, edgeitems=2) if isinstance(value, np.ndarray) else _SHORT.repr(value)
    return " ".join(text.split())


def real_array(name: str, value, expected: str) -> np.ndarray:
    """``value`` (a number, a sequence or an array) as a float64 array of any shape (the
    caller checks it, and the values), or ValueError naming ``name``, the value and its
    dtype unless it holds integers or floats (Python or numpy, of any precision; one beyond
    float64 becomes infinite). ``expected`` says what ``name`` should be, for the message.

    Refused: complex numbers (numpy would drop the imaginary part, with a ComplexWarning),
    strings and bytes (numpy would parse ``"0.5"``), booleans, objects and dates.
    """
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be {expected}, got the {type(value).__name__} {_shown(value)}")
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):  # a ragged sequence
        raise ValueError(f"{name} must be {expected}, got {_shown(value)}") from None
    if a.dtype.kind not in REAL_KINDS:
        raise ValueError(f"{name} must hold real numbers (integers or floats), got {_shown(value)} of dtype {a.dtype}")
    if a.dtype != np.float64:
        if a.dtype.itemsize > 8:  # a long double beyond float64: infinite, for the caller's finite check
            with np.errstate(over="ignore"):
                return a.astype(np.float64)
        a = a.astype(np.float64)  # exact, or rounded (int64): never beyond float64 (the hot path: no errstate)
    return a


def integer(name: str, value, low=None, high=None) -> int:
    """``value`` as an int (Python or numpy integer; no bool, no float), in [low, high]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    k = int(value)
    if low is not None and k < low or high is not None and k > high:
        raise ValueError(f"{name} must be an integer {_interval(low, high, False, '')}, got {value!r}")
    return k


def flag(name: str, value) -> bool:
    """``value`` as a bool (Python or numpy bool; no 0/1)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def time_step(value, name: str = "dt") -> float:
    """A simulator or control step [s], in [MIN_STEP, MAX_STEP]."""
    return real(name, value, MIN_STEP, MAX_STEP, unit="s")


def duration(value, name: str = "t_final") -> float:
    """A simulated time span [s], in (0, MAX_DURATION]."""
    return real(name, value, 0.0, MAX_DURATION, low_open=True, unit="s")


def steps_in(
    duration: float, dt: float, what: str = "t_final", step_name: str = "dt", max_steps: int | None = None
) -> int:
    """Number of whole steps of ``dt`` in ``duration`` (both already checked); ValueError
    if it does not divide or, with ``max_steps``, is more than that."""
    ratio = duration / dt
    k = round(ratio)
    if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
        raise ValueError(f"{what} = {duration!r} s is not a whole multiple of {step_name} = {dt!r} s")
    if max_steps is not None and k > max_steps:
        raise ValueError(
            f"{what} = {duration!r} s is {k} steps of {step_name} = {dt!r} s; at most {max_steps} are allowed"
        )
    return int(k)
