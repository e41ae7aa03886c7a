"""The flexarm command: compare (classical baselines), train, evaluate, select, sweep, ship (agents), warmup.

Subcommands import their dependencies lazily: ``flexarm compare`` needs neither torch nor
Stable-Baselines3. A command that needs an optional dependency which is not installed says,
in one line, which extra installs it (``pip install 'flexarm[optimal]'``), and exits with 2.
"""

from __future__ import annotations

import importlib
import sys

from .extras import missing_extra, missing_module

__all__ = ["USAGE", "main"]

USAGE = """usage: flexarm {compare,train,evaluate,select,sweep,ship,warmup} [options]

  compare    the paper's example: both controllers on both formulations, metrics and figures
  train      train an SB3 agent (sac, td3, ppo) on FlexArm-v0 or FlexArmResidual-v0
  evaluate   evaluate agents and classical controllers on the step, payload, noise, targets, unmodelled modes
  select     rank a training run's checkpoints on the nominal step by the bar
  sweep      algorithms x seeds x hyperparameters on Ray Tune (local, or a cluster), tables over seeds
  ship       export one agent per family of a finished sweep, by a rule fixed in advance, with model cards
  warmup     compile the simulator kernels into numba's cache (the first run otherwise does)

'flexarm <command> --help' for the options of a command.
Model (.zip) and replay-buffer (.pkl) files can hold code: flexarm loads them without
running it, and --trust-model-file, where offered, lifts that guard for files you trust."""


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    modules = {"compare": "agents.compare", "train": "agents.train", "evaluate": "agents.evaluate",
               "select": "agents.select", "sweep": "agents.sweep.cli", "ship": "agents.sweep.ship",
               "warmup": "flexarm_env.warmup"}
    if command not in modules:
        print(f"flexarm: unknown command {command!r}\n\n{USAGE}", file=sys.stderr)
        return 2
    try:
        return importlib.import_module(modules[command]).main(rest)
    except ImportError as e:  # an optional dependency the command needs: one line, not a traceback
        module = missing_module(e)
        if module is None:
            raise
        print(f"flexarm {command}: error: {missing_extra(module)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
