"""Progress of a long command on stderr: done / total, elapsed time and an estimate of the rest.

On a terminal the line is rewritten in place; elsewhere (a log, CI) a line is written at most every
:data:`LOG_INTERVAL` seconds, and always for the last step, so a log shows the job is alive without
filling up. Work units may weigh differently (``advance(weight)``): the estimate is elapsed time
per unit of weight done, times the weight left.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress", "LOG_INTERVAL"]

#: Seconds between two progress lines when stderr is not a terminal.
LOG_INTERVAL = 5.0


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 90:
        return f"{seconds:.0f} s"
    minutes, s = divmod(round(seconds), 60)
    return f"{minutes} min {s:02d} s"


class Progress:
    """Report ``label``'s progress over ``total`` units of work (any positive weights) on ``stream``.

    Parameters
    ----------
    label : str
        What is running, e.g. ``"flexarm evaluate"``.
    total : float
        The work's total weight (at least the sum of the weights that will be advanced).
    stream : file, optional
        Where to write (default ``sys.stderr``).
    clock : callable, optional
        Seconds, monotonic (default ``time.monotonic``; tests give their own).
    """

    def __init__(self, label: str, total: float, stream=None, clock=time.monotonic):
        if not total > 0:
            raise ValueError(f"total must be positive, got {total!r}")
        self.label, self.total = label, float(total)
        self.stream = sys.stderr if stream is None else stream
        self.clock = clock
        self.start = self.clock()
        self.done = 0.0
        self._last_line = -float("inf")
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def eta(self) -> float | None:
        """Seconds left by the rate so far, None before any work is done."""
        if self.done <= 0:
            return None
        elapsed = self.clock() - self.start
        return elapsed / self.done * max(self.total - self.done, 0.0)

    def line(self, note: str = "") -> str:
        elapsed = self.clock() - self.start
        share = min(self.done / self.total, 1.0)
        eta = self.eta()
        rest = "" if eta is None or share >= 1.0 else f", about {_duration(eta)} left"
        what = f" ({note})" if note else ""
        return f"{self.label}: {100 * share:3.0f} %{what}, {_duration(elapsed)}{rest}"

    def advance(self, weight: float = 1.0, note: str = "") -> None:
        """Count ``weight`` more units done; ``note`` says what was just done."""
        self.done += float(weight)
        now = self.clock()
        last = self.done >= self.total
        if self._tty:
            self.stream.write("\r\x1b[K" + self.line(note) + ("\n" if last else ""))
        elif last or now - self._last_line >= LOG_INTERVAL:
            self.stream.write(self.line(note) + "\n")
            self._last_line = now
        self.stream.flush()
