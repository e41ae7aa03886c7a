"""A sweep's YAML configuration: parsed, validated and expanded into training runs.

Every mistake is found here, before Ray starts and before any trial runs: an unknown key (with
the nearest known one), an unknown algorithm, env id, case or controller, an empty grid, a
hyperparameter the algorithm does not take, a value that is not finite, a search space in a
grid sweep (or a grid in a search). Layout (``agents/sweep/configs/`` has examples)::

    name: seeds_smoke            # the sweep folder, <out>/<name>
    algos: [sac, td3]            # grid axis
    seeds: [0, 1, 2]             # grid axis: each seed seeds torch, numpy and the envs of its run
    env_ids: [FlexArm-v0]        # grid axis: FlexArm-v0 (from scratch), FlexArmResidual-v0 (residual)
    timesteps: 3000              # env steps per run (default: the hyperparameter file's n_timesteps)
    eval_freq: 1000              # env steps between the runs' evaluation episodes (learning curves)
    hyperparams:                 # per algorithm, over agents/hyperparams/<algo>.yml
      sac: {learning_starts: 500, learning_rate: {grid: [0.0003, 0.001]}}
    env_kwargs: {tip_weight: {grid: [0.5, 1.5]}}   # FlexArm-v0 arguments, for training
    cases: [nominal, targets]    # flexarm evaluate's cases, run on each final model
    controllers: [composite, zvd]  # classical rows of the same table
    evaluate_model: final        # final (model.zip) or best (best_model.zip, chosen on the nominal step)
    bootstrap_samples: 2000      # resamples of the report's intervals (ours and rliable's)
    max_concurrent: null         # trials at once (default: as many as the CPUs allow); cpus_per_trial: 1
    max_failures: 1              # retries of a trial whose worker died; keep_buffers: 1 (replay buffers kept)

A value ``{grid: [...]}`` is a grid axis. With ``search:`` the sweep is a search instead
(Ray Tune's Optuna searcher): one algorithm and env id, values ``{loguniform: [lo, hi]}``,
``{uniform: [lo, hi]}``, ``{randint: [lo, hi]}`` or ``{choice: [...]}``, and every sampled
configuration is trained on every seed (inside one trial) and scored by the median over them
(reproduced exactly with ``max_concurrent: 1``; with more trials at once the sampler's
proposals depend on the order in which results arrive)::

    search: {algorithm: optuna, num_samples: 16, metric: return, mode: max, seed: 0}
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import inspect
import itertools
import json
import math
import numbers
import pathlib

from ..config import ALGOS, TRAINER_KEYS, ConfigError, positive_int, read_yaml
from ..model_files import ENV_IDS, TWO_LINK_ENV_IDS

__all__ = ["SweepConfig", "RunSpec", "SearchSpec", "load_sweep_config", "parse_sweep_config", "SEARCH_METRICS"]

ENV_SHORT = {"FlexArm-v0": "scratch", "FlexArmResidual-v0": "residual", "FlexArm2-v0": "two_link_scratch",
             "FlexArm2Residual-v0": "two_link_residual"}
KEYS = ("name", "algos", "seeds", "env_ids", "timesteps", "eval_freq", "hyperparams", "env_kwargs", "cases",
        "controllers", "evaluate_model", "search", "max_concurrent", "cpus_per_trial", "max_failures",
        "keep_buffers", "bootstrap_samples")
GRID = "grid"
DISTRIBUTIONS = ("loguniform", "uniform", "randint", "choice")
SEARCH_KEYS = ("algorithm", "num_samples", "metric", "mode", "seed")
#: Metrics a search may optimise (finite by construction: an unsettled step scores 2 x the episode).
SEARCH_METRICS = ("return", "settling_score", "peak_tip_deflection", "worst_settling_score")


@dataclasses.dataclass(frozen=True)
class SearchSpec:
    algorithm: str
    num_samples: int
    metric: str
    mode: str
    seed: int


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One training run: a configuration and a seed; ``name`` is its run folder in ``<sweep>/runs``."""

    name: str
    configuration: str
    algo: str
    env_id: str
    seed: int
    hyperparams: dict
    env_kwargs: dict
    timesteps: int | None
    eval_freq: int

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> RunSpec:
        return cls(**d)


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    name: str
    algos: tuple
    seeds: tuple
    env_ids: tuple
    timesteps: int | None
    eval_freq: int
    hyperparams: dict
    env_kwargs: dict
    cases: tuple
    controllers: tuple
    evaluate_model: str
    search: SearchSpec | None
    max_concurrent: int | None
    cpus_per_trial: float
    max_failures: int
    keep_buffers: int
    bootstrap_samples: int  # resamples of every interval of the report
    raw: dict  # the mapping as read, kept to recognise the same sweep on --resume

    # -- expansion -------------------------------------------------------------------------
    def runs(self) -> list[RunSpec]:
        """Every (configuration, seed) run of a grid sweep, configuration-major."""
        if self.search is not None:
            raise ConfigError("a search sweep samples its runs as it goes: there is no fixed list")
        out = []
        for algo, env_id in itertools.product(self.algos, self.env_ids):
            for hyper, env_kwargs in itertools.product(_grid(self.hyperparams.get(algo, {})), _grid(self.env_kwargs)):
                for seed in self.seeds:
                    out.append(self.run_spec(algo, env_id, seed, hyper, env_kwargs))
        names = [r.name for r in out]
        if len(set(names)) != len(names):
            raise ConfigError("the grid repeats a configuration (the same value twice in a grid axis?)")
        return out

    def run_spec(self, algo, env_id, seed, hyper, env_kwargs) -> RunSpec:
        label = configuration_label(algo, env_id, hyper, env_kwargs, self.varying())
        digest = hashlib.sha1(json.dumps([algo, env_id, hyper, env_kwargs, self.timesteps, self.eval_freq],
                                         sort_keys=True, default=str).encode()).hexdigest()[:8]
        name = f"{algo}_{ENV_SHORT[env_id]}_{digest}_s{seed}"
        return RunSpec(name, label, algo, env_id, int(seed), copy.deepcopy(hyper), copy.deepcopy(env_kwargs),
                       self.timesteps, self.eval_freq)

    def varying(self) -> set:
        """Names of the hyperparameters and env kwargs that take more than one value."""
        keys = set()
        for table in [*self.hyperparams.values(), self.env_kwargs]:
            keys |= {k for k, v in table.items() if _is_spec(v)}
        return keys

    def n_trials(self) -> int:
        return self.search.num_samples if self.search is not None else len(self.runs())


def configuration_label(algo, env_id, hyper, env_kwargs, varying=()) -> str:
    """``sac scratch``, ``sac residual learning_rate=0.001``: what tells a configuration apart."""
    parts = [algo, ENV_SHORT[env_id]]
    for table in (hyper, env_kwargs):
        for k in sorted(table):
            if k in varying:
                v = table[k]
                parts.append(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}")
    return " ".join(parts)


def _is_spec(value) -> bool:
    return isinstance(value, dict) and len(value) == 1 and next(iter(value)) in (GRID, *DISTRIBUTIONS)


def _grid(table: dict) -> list[dict]:
    """The cartesian product of a table's ``{grid: [...]}`` values (other values fixed)."""
    axes = [(k, v[GRID]) for k, v in table.items() if _is_spec(v)]
    fixed = {k: v for k, v in table.items() if not _is_spec(v)}
    combos = []
    for values in itertools.product(*(vals for _, vals in axes)):
        combos.append({**fixed, **dict(zip((k for k, _ in axes), values))})
    return combos


def _unknown(kind: str, key, known) -> ConfigError:
    close = difflib.get_close_matches(str(key), [str(k) for k in known], n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return ConfigError(f"unknown {kind} {key!r}{hint}; known: {', '.join(map(str, known))}")


def _list(raw: dict, key: str, default=None) -> list:
    value = raw.get(key, default)
    if value is None:
        raise ConfigError(f"{key!r} is required")
    if not isinstance(value, list):
        value = [value]
    if not value:
        raise ConfigError(f"{key!r} is empty: a sweep needs at least one value")
    if len(set(map(repr, value))) != len(value):
        raise ConfigError(f"{key!r} repeats a value: {value}")
    return value


def _check_finite(where: str, value) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where} is {value!r}: not a finite number")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(f"{where}.{k}", v)
    if isinstance(value, list):
        for i, v in enumerate(value):
            _check_finite(f"{where}[{i}]", v)


def _check_spec(where: str, value, search: bool) -> None:
    if not _is_spec(value):
        return
    kind, arg = next(iter(value.items()))
    if kind == GRID:
        if search:
            raise ConfigError(f"{where}: a search samples its values; give a distribution "
                              f"({', '.join(DISTRIBUTIONS)}), not a grid")
        if not isinstance(arg, list) or not arg:
            raise ConfigError(f"{where}: the grid is empty (give a non-empty list)")
        if len(set(map(repr, arg))) != len(arg):
            raise ConfigError(f"{where}: the grid repeats a value: {arg}")
        return
    if not search:
        raise ConfigError(f"{where}: {kind} is a search distribution; a grid sweep takes {{grid: [...]}} "
                          "(or add a search: section)")
    if kind == "choice":
        if not isinstance(arg, list) or not arg:
            raise ConfigError(f"{where}: choice needs a non-empty list")
        return
    if (not isinstance(arg, list) or len(arg) != 2
            or not all(isinstance(a, numbers.Real) and not isinstance(a, bool) for a in arg) or not arg[0] < arg[1]):
        raise ConfigError(f"{where}: {kind} needs [low, high] with low < high, got {arg!r}")
    if kind == "loguniform" and arg[0] <= 0:
        raise ConfigError(f"{where}: loguniform needs a positive low bound, got {arg[0]!r}")
    if kind == "randint" and not all(isinstance(a, numbers.Integral) for a in arg):
        raise ConfigError(f"{where}: randint needs integer bounds, got {arg!r}")


def _hyper_keys(algo: str) -> set:
    from ..config import algo_class

    cls = algo_class(algo)
    keys = set()
    for klass in cls.__mro__:
        if "__init__" in vars(klass):
            keys |= set(inspect.signature(klass.__init__).parameters) - {"self", "policy", "env", "args", "kwargs"}
    return keys | set(TRAINER_KEYS) - {"_init_setup_model", "device", "seed", "verbose", "tensorboard_log"}


def _parse_search(raw, algos, env_ids) -> SearchSpec | None:
    search = raw.get("search")
    if search is None:
        return None
    if not isinstance(search, dict):
        raise ConfigError(f"search must be a mapping ({', '.join(SEARCH_KEYS)}), got {search!r}")
    for k in search:
        if k not in SEARCH_KEYS:
            raise _unknown("search key", k, SEARCH_KEYS)
    algorithm = search.get("algorithm", "optuna")
    if algorithm != "optuna":
        raise ConfigError(f"search.algorithm must be 'optuna' (Ray Tune's OptunaSearch), got {algorithm!r}")
    metric = search.get("metric", "return")
    if metric not in SEARCH_METRICS:
        raise _unknown("search metric", metric, SEARCH_METRICS)
    mode = search.get("mode", "max" if metric == "return" else "min")
    if mode not in ("min", "max"):
        raise ConfigError(f"search.mode must be 'min' or 'max', got {mode!r}")
    if len(algos) != 1 or len(env_ids) != 1:
        raise ConfigError("a search explores one algorithm on one env id (its space is that algorithm's): "
                          f"got algos {algos} and env_ids {env_ids}")
    seed = search.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ConfigError(f"search.seed must be an integer, got {seed!r}")
    return SearchSpec(algorithm, positive_int("search.num_samples", search.get("num_samples")), metric, mode,
                      int(seed))


def parse_sweep_config(raw, source: str = "<config>") -> SweepConfig:
    """Validate a sweep's mapping (see the module docstring); raises :class:`ConfigError`."""
    from ..evaluate import CASES, TWO_LINK_CASES
    from ..policies import CONTROLLER_NAMES, TWO_LINK_CONTROLLER_NAMES

    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: a sweep config is a mapping of {', '.join(KEYS)}; got {type(raw).__name__}")
    for key in raw:
        if key not in KEYS:
            raise _unknown(f"key in {source}:", key, KEYS)
    _check_finite(source, raw)
    name = raw.get("name")
    if name is None:
        name = pathlib.Path(source).stem
    from ..run_folder import validate_run_name

    try:
        validate_run_name(name)
    except ConfigError:
        raise ConfigError(f"name must be a plain folder name, got {name!r}") from None
    algos = _list(raw, "algos")
    for a in algos:
        if a not in ALGOS:
            raise _unknown("algorithm", a, ALGOS)
    seeds = _list(raw, "seeds")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, numbers.Integral) or not 0 <= s < 2**32:
            raise ConfigError(f"seeds must be integers in [0, 2**32), got {s!r}")
    env_ids = _list(raw, "env_ids", ["FlexArm-v0"])
    for e in env_ids:
        if e not in ENV_IDS:
            raise _unknown("env id", e, ENV_IDS)
    search = _parse_search(raw, algos, env_ids)
    hyper = raw.get("hyperparams") or {}
    if not isinstance(hyper, dict):
        raise ConfigError(f"hyperparams must map algorithms to mappings, got {hyper!r}")
    for algo, table in hyper.items():
        if algo not in algos:
            raise ConfigError(f"hyperparams for {algo!r}, which is not in algos {algos}")
        if not isinstance(table, dict):
            raise ConfigError(f"hyperparams.{algo} must be a mapping, got {table!r}")
        known = _hyper_keys(algo)
        for k, v in table.items():
            if k not in known:
                raise _unknown(f"{algo.upper()} hyperparameter", k, sorted(known))
            _check_spec(f"hyperparams.{algo}.{k}", v, search is not None)
    env_kwargs = raw.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise ConfigError(f"env_kwargs must be a mapping, got {env_kwargs!r}")
    for k, v in env_kwargs.items():
        _check_spec(f"env_kwargs.{k}", v, search is not None)
    cases = _list(raw, "cases", ["nominal"])
    for c in cases:
        if c not in CASES:
            raise _unknown("case", c, list(CASES))
    two_link = [e in TWO_LINK_ENV_IDS for e in env_ids]
    if any(two_link) and not all(two_link):
        raise ConfigError(f"env_ids mixes the one-link and the two-link arm ({env_ids}): one sweep, one arm")
    nominal = "two_link" if all(two_link) else "nominal"  # the table's settling time, peak tip and return
    wrong = [c for c in cases if (c in TWO_LINK_CASES) != (nominal == "two_link")]
    if wrong:
        raise ConfigError(f"cases {wrong} are not of the arm of env_ids {env_ids}")
    if nominal not in cases:
        cases = [nominal, *cases]
    controllers = raw.get("controllers", ["composite"])
    controllers = [] if controllers is None else (controllers if isinstance(controllers, list) else [controllers])
    for c in controllers:
        if c not in CONTROLLER_NAMES:
            raise _unknown("controller", c, CONTROLLER_NAMES)
        if (c in TWO_LINK_CONTROLLER_NAMES) != (nominal == "two_link"):
            raise ConfigError(f"controller {c!r} is not of the arm of env_ids {env_ids}")
    evaluate_model = raw.get("evaluate_model", "final")
    if evaluate_model not in ("final", "best"):
        raise ConfigError(f"evaluate_model must be 'final' or 'best', got {evaluate_model!r}")
    cpus = raw.get("cpus_per_trial", 1)
    if isinstance(cpus, bool) or not isinstance(cpus, numbers.Real) or not 0 < cpus <= 256:
        raise ConfigError(f"cpus_per_trial must be a number in (0, 256], got {cpus!r}")
    config = SweepConfig(
        name=name, algos=tuple(algos), seeds=tuple(int(s) for s in seeds), env_ids=tuple(env_ids),
        timesteps=positive_int("timesteps", raw.get("timesteps"), allow_none=True),
        eval_freq=positive_int("eval_freq", raw.get("eval_freq", 10000)),
        hyperparams=copy.deepcopy(hyper), env_kwargs=copy.deepcopy(env_kwargs), cases=tuple(cases),
        controllers=tuple(controllers), evaluate_model=evaluate_model, search=search,
        max_concurrent=positive_int("max_concurrent", raw.get("max_concurrent"), allow_none=True),
        cpus_per_trial=float(cpus), max_failures=positive_int("max_failures", raw.get("max_failures", 1), minimum=0),
        keep_buffers=positive_int("keep_buffers", raw.get("keep_buffers", 1), minimum=0),
        bootstrap_samples=positive_int("bootstrap_samples", raw.get("bootstrap_samples", 2000)),
        raw=copy.deepcopy(raw))
    if config.timesteps is not None and config.eval_freq > config.timesteps:
        raise ConfigError(f"eval_freq {config.eval_freq} is more than timesteps {config.timesteps}: the runs would "
                          "have no evaluation (no learning curve)")
    if search is None:
        config.runs()  # repeated configurations are refused here
    return config


def load_sweep_config(path) -> SweepConfig:
    """Read and validate a sweep's YAML file (see :func:`parse_sweep_config`)."""
    return parse_sweep_config(read_yaml(path, "sweep config"), str(path))
