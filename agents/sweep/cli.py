"""flexarm sweep: seeds, algorithms and hyperparameters on Ray Tune, reported over seeds.

    flexarm sweep CONFIG.yml [--out runs/sweeps] [--resume] [--address ADDRESS] [--dry-run]

Without --address (and without RAY_ADDRESS) an embedded Ray starts on this machine: one CPU
and one torch thread per trial. --address host:port (or ray://host:port, or auto) runs the
same sweep on an existing Ray cluster; its workers get this checkout as their working
directory (add packages with --runtime-env FILE.yml, a Ray runtime_env mapping).
"""

from __future__ import annotations

import argparse
import shlex
import sys

from ..config import ConfigError
from ..ray_cluster import check_address
from ..text import plural
from ..yaml_files import read_yaml_file
from . import engine, preflight
from .config import load_sweep_config

EPILOG = """\
files:
  <out>/<name>/ holds sweep.yml, runs/<run>/ (flexarm train run folders with sweep_result.json),
  ray/ (Ray Tune's state), runs.csv, results.csv, results.md, learning_curves.png and, with
  rliable, rliable.png / rliable.csv. A sweep folder is never overwritten.

interruption:
  Ctrl-C (SIGINT) or SIGTERM stops the sweep: every running trial saves a resume point, as
  flexarm train does, and Ray Tune saves its state (a second Ctrl-C stops at once).
  'flexarm sweep CONFIG.yml --resume' continues it: finished runs are not trained again,
  unfinished ones continue from their newest resume point, failed ones are retried.

exit status:
  0 every trial finished, 1 some trial failed (the others ran; see runs.csv), 2 a bad config
  or option (nothing started), 130 interrupted (unfinished trials: resume).

security:
  Model (.zip) and replay-buffer (.pkl) files can hold code; a sweep loads only the files its
  own runs wrote (buffers signed by this user's flexarm key, see 'flexarm train --help').
"""


def load_runtime_env(path: str) -> dict:
    """``--runtime-env FILE``: a Ray runtime_env mapping, in YAML or JSON (read with the limits of
    :func:`~agents.yaml_files.read_yaml_file`); ConfigError in one line naming the file (not
    readable, not text, not YAML or JSON, not a mapping of names)."""
    value = read_yaml_file(path, "--runtime-env")
    if not isinstance(value, dict):
        got = "an empty file" if value is None else f"a {type(value).__name__}"
        raise ConfigError(f"--runtime-env {path!r} must hold a mapping (a Ray runtime_env), got {got}")
    if not all(isinstance(k, str) for k in value):
        raise ConfigError(f"--runtime-env {path!r}: its keys must be names, got {sorted(map(repr, value))}")
    env_vars = value.get("env_vars", {})
    if not isinstance(env_vars, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                 for k, v in env_vars.items()):
        raise ConfigError(f"--runtime-env {path!r}: env_vars must map names to strings")
    return value


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="flexarm sweep", description=__doc__.split("\n\n")[0],
                                     epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config", metavar="CONFIG.yml", help="the sweep (see agents/sweep/configs/)")
    parser.add_argument("--out", default="runs/sweeps", help="folder of the sweep folders (default: runs/sweeps)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the sweep of CONFIG in --out (default: start it; an existing sweep folder "
                             "is refused)")
    parser.add_argument("--address", default=None,
                        help="a Ray cluster: host:port, ray://host:port or auto; 'local' forces an embedded Ray "
                             "(default: $RAY_ADDRESS, else local)")
    parser.add_argument("--num-cpus", type=int, default=None,
                        help="CPUs of the embedded local Ray (default: all of this machine's)")
    parser.add_argument("--runtime-env", default=None, metavar="FILE.yml",
                        help="a Ray runtime_env mapping merged into the workers' (e.g. pip: [...]) (default: none)")
    parser.add_argument("--dry-run", action="store_true",
                        help="validate the config, list the runs, start nothing (default: run the sweep)")
    args = parser.parse_args(argv)

    def fail(message) -> int:
        print(f"flexarm sweep: error: {message}", file=sys.stderr)
        return 2

    try:
        config = load_sweep_config(args.config)
        if args.num_cpus is not None and args.num_cpus < 1:
            raise ConfigError(f"--num-cpus must be a positive integer, got {args.num_cpus}")
        runtime_env = None if args.runtime_env is None else load_runtime_env(args.runtime_env)
        if args.dry_run:
            check_address(args.address)
            preflight.preflight(config)  # the module's, at the call: tests replace it
            if config.search is None:
                for r in config.runs():
                    print(f"{r.name:40s} {r.configuration} seed {r.seed}")
            print(f"{plural(config.n_trials(), 'trial')}; config valid")
            return 0
        done = engine.run_sweep(config, args.out, args.resume, args.address, args.num_cpus, runtime_env,
                                printer=lambda line: print(line, flush=True))
    except ConfigError as e:
        return fail(e)
    except KeyboardInterrupt:
        print(f"flexarm sweep: interrupted; continue with: flexarm sweep {shlex.quote(args.config)} --resume"
              + (f" --out {shlex.quote(args.out)}" if args.out != "runs/sweeps" else ""), file=sys.stderr)
        return 130
    out = done["sweep_dir"]
    for f in done["failed"]:
        print(f"flexarm sweep: run {f['spec']['name']} failed: {f['error']}", file=sys.stderr)
    if (out / "results.md").is_file():
        print((out / "results.md").read_text())
    print(f"flexarm sweep: {plural(done['finished'], 'run')} finished, {len(done['failed'])} failed, "
          f"{plural(done['unfinished'], 'trial')} unfinished, in {done['wall_s']:.0f} s; wrote "
          f"{', '.join(p.name for p in done['files']) or 'nothing'} to {out}")
    if done["unfinished"]:
        print(f"flexarm sweep: interrupted; continue with: flexarm sweep {shlex.quote(args.config)} --resume"
              + (f" --out {shlex.quote(args.out)}" if args.out != "runs/sweeps" else ""), file=sys.stderr)
        return 130
    return 1 if done["failed"] else 0
