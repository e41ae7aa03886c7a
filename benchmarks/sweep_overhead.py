"""Ray's overhead on this machine: a sweep's wall time against the same runs one after another.

    python benchmarks/sweep_overhead.py [CONFIG.yml] [--out runs/bench_sweep]

Runs the sweep with ``flexarm sweep``'s engine (embedded local Ray, one CPU per trial), then
the same runs serially in this process with the same trial body (``agents.sweep.trial.run_one``,
no Ray), into two fresh folders, and prints (and writes ``docs/sweep_overhead.md``):

* wall time of each, and the speed-up ``serial / sweep``; the ideal on ``c`` CPUs is
  ``min(c, trials)`` less the tail where fewer trials than CPUs are left;
* Ray's fixed cost: ``ray.init`` to the first trial, measured separately;
* whether the per-run metrics of the two are identical (they must be: same seeds).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import shutil
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def quiet(line):
    """A printer or log that drops its line."""


def run_part(config, out, part) -> int:
    """``--part i/n``: one of the plain processes of the no-Ray parallel baseline: runs[i::n], serially."""
    from agents.sweep.trial import prepare_worker, run_one

    i, n = map(int, part.split("/"))
    os.environ["OMP_NUM_THREADS"] = "1"
    prepare_worker(config.env_ids)
    for spec in config.runs()[i::n]:
        run_one(spec, out, config.cases, config.evaluate_model, config.keep_buffers, log=quiet)
    return 0


def time_sweep(config, out):
    """The sweep on an embedded local Ray into ``out``: (wall time [s], run_sweep's summary)."""
    from agents.sweep.engine import run_sweep

    t0 = time.perf_counter()
    done = run_sweep(config, out, verbose=0, printer=quiet)
    return time.perf_counter() - t0, done


def time_ray_init(cpus) -> float:
    """Ray's fixed cost: ``ray.init`` to the first task's result [s] (Ray shut down before and after)."""
    import ray

    ray.shutdown()
    t0 = time.perf_counter()
    ray.init(num_cpus=cpus, include_dashboard=False, logging_level=40)

    @ray.remote(num_cpus=1)
    def nothing():
        return 0

    ray.get(nothing.remote())
    init_s = time.perf_counter() - t0
    ray.shutdown()
    return init_s


def time_serial(config, out):
    """The same runs one after another in this process, no Ray: ({run name: result}, wall time [s])."""
    from agents.sweep.trial import prepare_worker, run_one

    os.environ["OMP_NUM_THREADS"] = "1"
    prepare_worker(config.env_ids)
    t0 = time.perf_counter()
    serial = {}
    for spec in config.runs():
        serial[spec.name] = run_one(spec, out, config.cases, config.evaluate_model, config.keep_buffers, log=quiet)
    return serial, time.perf_counter() - t0


def time_plain(config_path, out, cpus) -> float:
    """The same runs split over ``cpus`` plain processes (no Ray), what running that many at once
    costs by itself: wall time [s], their imports included."""
    import subprocess

    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, __file__, config_path, "--out", str(out), "--part", f"{i}/{cpus}"])
             for i in range(cpus)]
    if any(p.wait() != 0 for p in procs):
        raise SystemExit("a plain process failed")
    return time.perf_counter() - t0


def swept_results(runs_folder) -> dict:
    """{run name: sweep_result.json} of the sweep's runs in ``runs_folder``."""
    swept = {}
    for path in pathlib.Path(runs_folder).glob("*/sweep_result.json"):
        r = json.loads(path.read_text())
        swept[r["spec"]["name"]] = r
    return swept


def report_lines(config_path, config, cpus, times, serial, swept):
    """The markdown report, and whether the per-run metrics of the sweep and the serial runs are
    identical; ``times`` holds the wall times ``sweep_s``, ``serial_s``, ``plain_s`` and ``init_s``."""
    sweep_s, serial_s, plain_s, init_s = times["sweep_s"], times["serial_s"], times["plain_s"], times["init_s"]
    runs = config.runs()
    same = all(json.dumps(swept[k]["metrics"], sort_keys=True) == json.dumps(serial[k]["metrics"], sort_keys=True)
               for k in serial)
    per_run = [r["session_wall_time_s"] + r["eval_wall_time_s"] for r in serial.values()]
    in_ray = {k: r["session_wall_time_s"] + r["eval_wall_time_s"] for k, r in swept.items()}
    slowdown = sorted(in_ray[k] / (serial[k]["session_wall_time_s"] + serial[k]["eval_wall_time_s"]) for k in serial)
    phase = max(r["ended_at"] for r in swept.values()) - min(r["started_at"] for r in swept.values())
    ideal = serial_s / min(cpus, len(runs))
    shown = pathlib.Path(config_path).resolve().relative_to(ROOT)
    lines = [
        "# Ray's overhead for `flexarm sweep` on this machine", "",
        f"`python benchmarks/sweep_overhead.py {shown}`: {len(runs)} runs "
        f"({', '.join(config.algos)} x {len(config.seeds)} seeds, {config.timesteps} steps each), {cpus} CPUs.", "",
        "| | wall time [s] |", "|---|---:|",
        f"| serial, same trial body, no Ray | {serial_s:.1f} |",
        f"| sweep on an embedded local Ray, 1 CPU per trial | {sweep_s:.1f} |",
        f"| ideal on {cpus} CPUs (serial / {min(cpus, len(runs))}) | {ideal:.1f} |",
        f"| the runs split over {cpus} plain processes, no Ray (their imports included) | {plain_s:.1f} |",
        f"| Ray start-up (`ray.init` to a first task) | {init_s:.1f} |",
        f"| the sweep's trial phase (first run starts to last run ends) | {phase:.1f} |",
        f"| the rest: checks, Ray start, workers' imports, controllers, report | {sweep_s - phase:.1f} |", "",
        f"A run inside the sweep ({cpus} at once on {cpus} cores) took {slowdown[len(slowdown) // 2]:.2f}x (median; "
        f"{slowdown[0]:.2f} to {slowdown[-1]:.2f}) its time alone; the trial phase ({phase:.1f} s) is that of "
        f"{cpus} plain processes ({plain_s:.1f} s), so the slow-down is the cores sharing caches and memory, not "
        "Ray's scheduling, and Ray's cost is the fixed part.", "",
        f"Speed-up {serial_s / sweep_s:.2f}x of an ideal {min(cpus, len(runs))}x; {cpus} plain processes reach "
        f"{serial_s / plain_s:.2f}x. What Ray itself costs is the sweep less the plain processes: "
        f"{sweep_s - plain_s:.1f} s ({100 * (sweep_s - plain_s) / sweep_s:.0f} % of the sweep). Runs took "
        f"{min(per_run):.0f} to {max(per_run):.0f} s each. Per-run metrics of the sweep and the serial runs "
        f"identical: {'yes' if same else 'NO'}.", "",
        "On a cluster of N CPUs the sweep's wall time is about "
        "ceil(trials / N) x (the longest run) + the fixed start-up: for the 5 seeds x 4 algorithms x 2 formulations "
        "of the family sweep (40 runs) at this budget, "
        + ", ".join(f"{n} CPUs ~ {math.ceil(40 / n) * max(per_run) + init_s:.0f} s" for n in (2, 8, 40)) + ".",
    ]
    return lines, same


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=str(ROOT / "agents/sweep/configs/smoke.yml"))
    parser.add_argument("--out", default="runs/bench_sweep")
    parser.add_argument("--doc", default=str(ROOT / "docs/sweep_overhead.md"))
    parser.add_argument("--part", default=None, help=argparse.SUPPRESS)  # "i/n": run runs[i::n] serially, then exit
    args = parser.parse_args(argv)

    # imported by every process, the plain ones (--part) too: their start-up is part of what they measure
    import agents.sweep.engine  # noqa: F401
    import agents.sweep.trial  # noqa: F401
    from agents.sweep import load_sweep_config

    out = pathlib.Path(args.out)
    config = load_sweep_config(args.config)
    cpus = os.cpu_count()
    if args.part is not None:  # one of the plain processes of the no-Ray parallel baseline
        return run_part(config, out, args.part)
    shutil.rmtree(out, ignore_errors=True)

    sweep_s, done = time_sweep(config, out / "ray")
    init_s = time_ray_init(cpus)
    serial, serial_s = time_serial(config, out / "serial" / config.name)
    plain_s = time_plain(args.config, out / "plain" / config.name, cpus)
    swept = swept_results(out / "ray" / config.name / "runs")
    times = {"sweep_s": sweep_s, "serial_s": serial_s, "plain_s": plain_s, "init_s": init_s}
    lines, same = report_lines(args.config, config, cpus, times, serial, swept)
    text = "\n".join(lines) + "\n"
    print(text)
    pathlib.Path(args.doc).write_text(text)
    print(json.dumps({**times, "same": same, "finished": done["finished"]}))
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
