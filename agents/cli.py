"""The flexarm command: compare (classical baselines), train, evaluate, select, sweep, ship (agents), warmup.

Subcommands import their dependencies lazily: ``flexarm compare`` needs neither torch nor
Stable-Baselines3.
"""

from __future__ import annotations

import re
import sys

__all__ = ["USAGE", "main", "plain_text", "plural"]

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


def plural(n: int, word: str, words: str | None = None) -> str:
    """``1 figure``, ``2 figures``; ``words`` for irregular plurals (``policies``)."""
    return f"{n} {word if n == 1 else (words or word + 's')}"


_RST_ROLE = re.compile(r":(?:mod|func|class|data|meth|attr|obj|exc):`~?([^`]+)`")
_RST_LITERAL = re.compile(r"``([^`]+)``")


def plain_text(text: str) -> str:
    """A reStructuredText docstring as plain text for ``--help``: ``x`` and :mod:`x` become x."""
    return _RST_LITERAL.sub(r"\1", _RST_ROLE.sub(r"\1", text))


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command == "compare":
        from agents.compare import main as run
    elif command == "train":
        from agents.train import main as run
    elif command == "evaluate":
        from agents.evaluate import main as run
    elif command == "select":
        from agents.select import main as run
    elif command == "sweep":
        from agents.sweep.cli import main as run
    elif command == "ship":
        from agents.sweep.ship import main as run
    elif command == "warmup":
        from flexarm_env.warmup import main as run
    else:
        print(f"flexarm: unknown command {command!r}\n\n{USAGE}", file=sys.stderr)
        return 2
    return run(rest)


if __name__ == "__main__":
    raise SystemExit(main())
