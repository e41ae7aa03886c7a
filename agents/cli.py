"""The flexarm command: compare (classical baselines), train, evaluate, select, sweep, ship (agents), warmup.

Subcommands import their dependencies lazily: ``flexarm compare`` needs neither torch nor
Stable-Baselines3. A command that needs an optional dependency which is not installed says,
in one line, which extra installs it (``pip install 'flexarm[optimal]'``), and exits with 2.
"""

from __future__ import annotations

import importlib
import re
import sys

__all__ = ["USAGE", "EXTRAS", "main", "plain_text", "plural", "available", "missing_module", "missing_extra"]

#: The optional dependencies by top-level module: (the package's name, the extra that installs it).
EXTRAS = {
    "yaml": ("PyYAML", "rl"), "torch": ("PyTorch", "rl"), "stable_baselines3": ("Stable-Baselines3", "rl"),
    "tqdm": ("tqdm", "rl"), "rich": ("rich", "rl"), "matplotlib": ("matplotlib", "plot"),
    "casadi": ("CasADi", "optimal"), "ray": ("Ray", "sweep"), "optuna": ("Optuna", "sweep"),
    "rliable": ("rliable", "sweep"), "pandas": ("pandas", "sweep"), "rl_zoo3": ("rl-baselines3-zoo", "zoo"),
    "tensorboard": ("TensorBoard", "tensorboard"), "pygame": ("pygame", "render"), "moviepy": ("moviepy", "render"),
    "mujoco": ("MuJoCo", "bench"),
}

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


def available(module: str) -> bool:
    """True if the (optional) ``module`` imports."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def missing_module(exc: BaseException) -> str | None:
    """The optional module of :data:`EXTRAS` whose failed import raised ``exc`` (or, through its
    ``__cause__`` / ``__context__`` chain, caused it) and that does not import, or None (another
    error, such as a name missing from an installed package)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, ImportError) and exc.name:
            top = exc.name.split(".")[0]
            if top in EXTRAS and not available(top):
                return top
        exc = exc.__cause__ or exc.__context__
    return None


def missing_extra(module: str) -> str:
    """One line: ``module``'s package is not installed, and the extra that installs it."""
    package, extra = EXTRAS[module]
    return f"{package} is not installed: pip install 'flexarm[{extra}]'"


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
