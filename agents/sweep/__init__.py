"""``flexarm sweep``: training sweeps over algorithms, seeds and hyperparameters on Ray Tune.

:mod:`.config` (the YAML, validated and expanded), :mod:`.preflight` (checks that need the
libraries), :mod:`.trial` (one trial on a worker: train, evaluate, record; idempotent),
:mod:`.engine` (Ray and Tune), :mod:`.stats` (median, IQM, bootstrap intervals),
:mod:`.report` (tables, learning curves, rliable), :mod:`.cli`. Ray, Optuna and rliable are
the ``sweep`` extra; nothing here imports them until a sweep runs.
"""

from .config import RunSpec, SweepConfig, load_sweep_config, parse_sweep_config
from .engine import run_sweep

__all__ = ["RunSpec", "SweepConfig", "load_sweep_config", "parse_sweep_config", "run_sweep"]
