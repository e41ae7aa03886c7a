"""The optional dependencies and the extras that install them: a missing one is one line, not a traceback."""

from __future__ import annotations

import importlib

__all__ = ["EXTRAS", "available", "missing_module", "missing_extra"]

#: The optional dependencies by top-level module: (the package's name, the extra that installs it).
EXTRAS = {
    "yaml": ("PyYAML", "rl"), "torch": ("PyTorch", "rl"), "stable_baselines3": ("Stable-Baselines3", "rl"),
    "tqdm": ("tqdm", "rl"), "rich": ("rich", "rl"), "matplotlib": ("matplotlib", "plot"),
    "casadi": ("CasADi", "optimal"), "ray": ("Ray", "sweep"), "optuna": ("Optuna", "sweep"),
    "rliable": ("rliable", "sweep"), "pandas": ("pandas", "sweep"), "rl_zoo3": ("rl-baselines3-zoo", "zoo"),
    "tensorboard": ("TensorBoard", "tensorboard"), "pygame": ("pygame", "render"), "moviepy": ("moviepy", "render"),
    "mujoco": ("MuJoCo", "bench"),
}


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
