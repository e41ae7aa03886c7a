"""Long commands report their progress: done, elapsed, an estimate of the rest; a log is not flooded."""

import io

import pytest

from agents.evaluate import COMPACT_ABOVE, format_compact
from agents.progress import LOG_INTERVAL, Progress


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_the_estimate_is_the_rate_so_far_times_the_work_left():
    clock, out = Clock(), io.StringIO()
    p = Progress("job", total=10, stream=out, clock=clock)
    assert p.eta() is None
    clock.now += 4.0
    p.advance(2, "first")  # 2 units in 4 s: 8 left take 16 s
    assert p.eta() == pytest.approx(16.0)
    assert out.getvalue() == "job:  20 % (first), 4 s, about 16 s left\n"


def test_a_log_gets_a_line_at_most_every_interval_and_always_the_last():
    clock, out = Clock(), io.StringIO()
    p = Progress("job", total=100, stream=out, clock=clock)
    for _ in range(99):
        clock.now += 0.1
        p.advance()
    clock.now += 200.0
    p.advance(note="done")
    lines = out.getvalue().splitlines()
    assert len(lines) == 1 + int(9.9 // LOG_INTERVAL) + 1  # the first, one per interval, the last
    assert lines[-1] == "job: 100 % (done), 3 min 30 s"


def test_a_terminal_line_is_rewritten_in_place():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    out = Terminal()
    p = Progress("job", total=2, stream=out, clock=Clock())
    p.advance()
    p.advance()
    assert out.getvalue().count("\r\x1b[K") == 2 and out.getvalue().endswith("100 %, 0 s\n")


@pytest.mark.parametrize("total", [0, -1, float("nan")])
def test_a_job_of_no_work_is_refused(total):
    with pytest.raises(ValueError, match="total must be positive"):
        Progress("job", total)


def test_the_compact_table_has_one_row_per_policy_and_case():
    rows = [{"policy": p, "case": c, "variant": f"v{k}", "settling_time": s, "peak_tip_deflection": 0.01 * k}
            for p in ("a", "b") for c in ("nominal", "payload") for k, s in enumerate((0.5, 0.7, float("inf")))]
    lines = format_compact(rows).splitlines()
    assert len(lines) == 2 + 4 and COMPACT_ABOVE < 100
    assert lines[2] == "| a | nominal | 3 | 0.700 | inf | 20.0 |"
