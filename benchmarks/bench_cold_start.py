"""Time to the first FlexArm-v0 step from an empty numba cache (cold) and from a full one (warm).

    python benchmarks/bench_cold_start.py [--runs 5] [--vector] [--flexarm-folder] [--target 5.0]

Every run is a fresh interpreter with its own ``NUMBA_CACHE_DIR``: an empty temporary folder
for a cold run, the folder a cold run filled for a warm run; with ``--flexarm-folder``, its own
``XDG_CACHE_HOME`` instead (``NUMBA_CACHE_DIR`` unset): flexarm's kernels then cache in flexarm's
folder there, ``flexarm/numba-<source hash>``, located (the sources hashed, stale folders pruned)
on the first compile or cache load, as for a user who sets nothing. A run times ``import
flexarm_env``, ``gym.make("FlexArm-v0")``, ``reset`` and the first ``step`` (wall clock, and the
process's CPU time, which a busy machine inflates less), and with ``--vector`` then the
batched env's make, reset and first step. The table gives medians over the runs; the
target applies to the cold median of the time to the first step (import to first step).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

CHILD = """
import json, sys, time
wall, cpu = time.perf_counter, time.process_time
marks = [("start", wall(), cpu())]
def mark(name):
    marks.append((name, wall(), cpu()))
import gymnasium as gym
import flexarm_env
mark("import")
env = gym.make("FlexArm-v0")
mark("make")
env.reset(seed=0)
mark("reset")
env.step(env.action_space.high)
mark("step")
if "--vector" in sys.argv:
    import numpy as np
    venv = gym.make_vec("FlexArm-v0", num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    venv.step(np.ones((2, 1), dtype=np.float32))
    mark("vector")
out = {}
for (_, w0, c0), (name, w1, c1) in zip(marks, marks[1:]):
    out[name] = w1 - w0
    out[name + " cpu"] = c1 - c0
out["first step"] = sum(out[k] for k in ("import", "make", "reset", "step"))
out["first step cpu"] = sum(out[k + " cpu"] for k in ("import", "make", "reset", "step"))
print(json.dumps(out))
"""

PHASES = ("import", "make", "reset", "step", "first step")


def run(cache_dir: str, vector: bool, flexarm_folder: bool = False) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME" if flexarm_folder else "NUMBA_CACHE_DIR"] = cache_dir
    args = [sys.executable, "-c", CHILD] + (["--vector"] if vector else [])
    out = subprocess.run(args, capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def medians(runs: list[dict]) -> dict:
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="cold runs, and as many warm runs")
    parser.add_argument("--vector", action="store_true", help="also time the batched env (a parallel kernel)")
    parser.add_argument("--flexarm-folder", action="store_true",
                        help="cache in flexarm's own folder under a private XDG_CACHE_HOME, not in NUMBA_CACHE_DIR")
    parser.add_argument("--target", type=float, default=5.0, help="cold time to the first step [s]")
    args = parser.parse_args(argv)
    root = tempfile.mkdtemp(prefix="flexarm-cold-")
    try:
        cold, warm = [], []
        for i in range(args.runs):
            cold.append(run(os.path.join(root, f"cache{i}"), args.vector, args.flexarm_folder))
            print(f"cold run {i + 1}/{args.runs}: first step {cold[-1]['first step']:.2f} s", file=sys.stderr)
        for _ in range(args.runs):
            warm.append(run(os.path.join(root, "cache0"), args.vector, args.flexarm_folder))
    finally:
        shutil.rmtree(root, ignore_errors=True)
    phases = PHASES + (("vector",) if args.vector else ())
    table = {"cold": medians(cold), "warm": medians(warm)}
    print(f"medians of {args.runs} runs [s], wall (cpu); 'first step' = import to the end of the first step")
    print(f"{'cache':6s}" + "".join(f"{p:>17s}" for p in phases))
    for name, m in table.items():
        print(f"{name:6s}" + "".join(f"{m[p]:8.2f} ({m[p + ' cpu']:5.2f})" for p in phases))
    met = table["cold"]["first step"] <= args.target
    print(f"target: first step from an empty cache <= {args.target:g} s: {table['cold']['first step']:.2f} s, "
          f"{'met' if met else 'missed'}")
    return table


if __name__ == "__main__":
    main()
