"""Solve the time-optimal plans that ``make demo`` and ``flexarm evaluate``'s standard cases need, and ship them.

The time-optimal tracker (``time_optimal``) and NMPC solve one minimum-time plan per slew and payload
candidate (CasADi and IPOPT, seconds to a minute each). The package ships those of the paper's comparison
(``flexarm compare``) and of every standard case of ``flexarm evaluate --controllers time_optimal``
in ``controllers/optimal/plans/``, which the default plan cache falls back on (verified on load like any
entry: its key, shapes, bounds, and that its states follow from its torques). This script solves them
afresh, into an empty cache of its own (``FLEXARM_PLAN_CACHE``, which turns the fallback off), and
replaces the shipped set with what was solved::

    python benchmarks/ship_plans.py            # several minutes on one core

Run it after a change that changes the plans (``controllers.optimal.time_optimal.ALGORITHM_VERSION``, the
arm's defaults, the cases); the tests check that the standard cases solve nothing on a fresh install.
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

from controllers.optimal.cache import PLAN_CACHE_VARIABLE, SHIPPED_DIR

#: The commands whose plans are shipped (``flexarm`` arguments; ``{out}`` a scratch folder).
COMMANDS = (
    ("compare", "--out", "{out}/compare"),
    ("evaluate", "--controllers", "time_optimal", "--out", "{out}/evaluate"),
)


def compress(source: pathlib.Path, target: pathlib.Path) -> None:
    """The cache entry ``source`` rewritten deflated at ``target`` (the same arrays; about a third of the size)."""
    with np.load(source, allow_pickle=False) as entry:
        arrays = {name: entry[name] for name in entry.files}
    np.savez_compressed(target, **arrays)


def main() -> int:
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        cache = pathlib.Path(tmp) / "plans"
        env = {**os.environ, PLAN_CACHE_VARIABLE: str(cache)}
        for command in COMMANDS:
            args = [a.format(out=tmp) for a in command]
            print(f"ship_plans: flexarm {' '.join(command)}", flush=True)
            subprocess.run([sys.executable, "-m", "agents.cli", *args], env=env, check=True,
                           stdout=subprocess.DEVNULL)
        solved = sorted(cache.glob("*.npz"))
        if not solved:
            print("ship_plans: nothing was solved", file=sys.stderr)
            return 1
        SHIPPED_DIR.mkdir(exist_ok=True)
        for old in SHIPPED_DIR.glob("*.npz"):
            old.unlink()
        for path in solved:
            compress(path, SHIPPED_DIR / path.name)
    size = sum(p.stat().st_size for p in SHIPPED_DIR.glob("*.npz"))
    print(f"ship_plans: {len(solved)} plans, {size / 1024:.0f} kB, in {SHIPPED_DIR} "
          f"({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
