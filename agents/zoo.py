"""Run an rl-baselines3-zoo script with flexarm's envs registered (the ``zoo`` extra).

    python -m agents.zoo SCRIPT [zoo arguments]

``SCRIPT`` is a module of ``rl_zoo3`` (``train``, ``enjoy``, ``record_video``,
``record_training``, ``plots.plot_train``, ...). ``rl_zoo3.train`` and ``enjoy`` take
``--gym-packages flexarm_env`` themselves; ``record_video`` and the plots do not, and
Gymnasium's registry is per process, so they cannot find FlexArm-v0 on their own: this
imports :mod:`flexarm_env` and :mod:`agents` (FlexArm-v0, FlexArmResidual-v0) first. Zoo
scripts load models with SB3's full loader (they unpickle the file) and ``eval`` some
hyperparameter strings: use them on files you trust; ``flexarm evaluate`` loads zoo models
safely.
"""

from __future__ import annotations

import importlib.util
import runpy
import sys

import agents  # noqa: F401  (registers FlexArmResidual-v0)
import flexarm_env  # noqa: F401  (registers FlexArm-v0)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    script = argv[0]
    module = f"rl_zoo3.{script}"
    try:
        found = importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        found = False
    if not found:
        print(f"agents.zoo: no module {module!r} (is rl_zoo3 installed? pip install \"flexarm[zoo]\")",
              file=sys.stderr)
        return 2
    sys.argv = [module, *argv[1:]]
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
