"""``exclusive_lock``: one holder at a time, the waiter told who holds it, released when the holder dies."""

import os
import subprocess
import sys
import time

import pytest

from flexarm_env.file_lock import exclusive_lock


def test_a_held_lock_makes_the_next_wait_and_a_dead_holder_releases_it(tmp_path):
    path = tmp_path / "x.lock"
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from flexarm_env.file_lock import exclusive_lock\n"
        f"with exclusive_lock({str(path)!r}):\n    print('held', flush=True); time.sleep(60)")],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        seen = []
        with pytest.raises(TimeoutError, match="held by another process"):
            with exclusive_lock(path, timeout=0.3, on_wait=seen.append):
                pass
        assert seen and seen[0].split()[0] == str(holder.pid)  # the waiter is told who holds it
        holder.kill()  # a killed holder never leaves the lock held
        holder.wait()
        t0 = time.monotonic()
        with exclusive_lock(path, timeout=10) as waited:
            assert waited < 5 and time.monotonic() - t0 < 5
            assert path.read_text().split()[0] == str(os.getpid())
    finally:
        if holder.poll() is None:
            holder.kill()
