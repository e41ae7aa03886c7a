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

Every number has a range (:data:`LIMITS` and the constants below it), checked here: a sweep
that could not run (a network that does not fit in memory, 10**10 runs, a fraction of a CPU
Ray cannot schedule) is refused with the field, the value and the range. The file itself is
read with limits (:func:`agents.yaml_files.read_yaml_file`): its size, its nesting, and what its YAML aliases
expand to (a few hundred bytes of anchors can expand to 10**9 values).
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

from ..config import ALGOS, TRAINER_KEYS, ConfigError, algo_class
from ..env_ids import ARMS, ENV_IDS, ONE_LINK, ONE_LINK_ENV_ID, arm_of_id, arm_slug, is_residual
from ..evaluate import ARM_CASES, CASES
from ..policies import CONTROLLER_ARMS, CONTROLLER_NAMES
from ..run_folder import validate_run_name
from ..yaml_files import MAX_DEPTH, read_yaml_file

__all__ = ["SweepConfig", "RunSpec", "SearchSpec", "load_sweep_config", "parse_sweep_config", "SEARCH_METRICS",
           "LIMITS", "HYPER_LIMITS"]



def _env_short(env_id: str) -> str:
    """An env id in run names: ``scratch`` / ``residual`` on the one-link arm (the default arm), prefixed with
    the arm on a chain (``two_link_scratch``, ``three_link_residual``)."""
    arm = arm_of_id(env_id)
    kind = "residual" if is_residual(env_id) else "scratch"
    return kind if arm == ONE_LINK else f"{arm_slug(arm)}_{kind}"


#: Each env id's name in run names (:func:`_env_short`).
ENV_SHORT = {env_id: _env_short(env_id) for env_id in ENV_IDS}
KEYS = ("name", "algos", "seeds", "env_ids", "timesteps", "eval_freq", "hyperparams", "env_kwargs", "cases",
        "controllers", "evaluate_model", "search", "max_concurrent", "cpus_per_trial", "max_failures",
        "keep_buffers", "bootstrap_samples")
GRID = "grid"
DISTRIBUTIONS = ("loguniform", "uniform", "randint", "choice")
SEARCH_KEYS = ("algorithm", "num_samples", "metric", "mode", "seed")
#: Metrics a search may optimise (finite by construction: an unsettled step scores 2 x the episode).
SEARCH_METRICS = ("return", "settling_score", "peak_tip_deflection", "worst_settling_score")

MAX_NAME = 100  # characters of the sweep's name (its folder)
MAX_SEEDS = 1000  # seeds of a sweep
MAX_VALUES = 1000  # values of one grid axis or choice
MAX_RUNS = 10_000  # runs of a sweep: configurations x seeds (a search: samples x seeds)
MAX_TIMESTEPS = 10**9  # env steps of a run: about 12 days at 1000 steps/s
SEED_MAX = 2**32 - 1  # numpy's and torch's seeds
#: cpus_per_trial: Ray's resources have a resolution of 1e-4; a trial runs on one node.
MIN_CPUS, MAX_CPUS = 1e-4, 256
#: policy_kwargs.net_arch: layers and width of a network, and its parameters (a trial holds
#: several networks, their targets and their optimizer state in memory; the project's are 256 x 256,
#: about 80 000 parameters). The parameters are counted for an observation of NET_INPUTS entries.
MAX_LAYERS = 64
MAX_WIDTH = 100_000
MAX_NET_PARAMETERS = 10_000_000
NET_INPUTS = 64
#: The integer fields of a sweep and their range [low, high].
LIMITS = {"timesteps": (1, MAX_TIMESTEPS), "eval_freq": (1, MAX_TIMESTEPS), "max_concurrent": (1, MAX_RUNS),
          "max_failures": (0, 100), "keep_buffers": (0, 1000), "bootstrap_samples": (1, 100_000),
          "search.num_samples": (1, MAX_RUNS), "search.seed": (0, SEED_MAX)}
#: Hyperparameters (of the sweep's tables) that size a run's memory or time, and their range.
HYPER_LIMITS = {"n_timesteps": (1, MAX_TIMESTEPS), "learning_starts": (0, MAX_TIMESTEPS),
                "train_freq": (1, MAX_TIMESTEPS), "target_update_interval": (1, MAX_TIMESTEPS),
                "buffer_size": (1, 10_000_000), "batch_size": (1, 1_000_000), "n_steps": (1, 1_000_000),
                "n_envs": (1, 1024), "n_epochs": (1, 1000), "gradient_steps": (1, 10_000), "policy_delay": (1, 10_000)}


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


# -- checks ---------------------------------------------------------------------------------------
def _unknown(kind: str, key, known) -> ConfigError:
    close = difflib.get_close_matches(str(key), [str(k) for k in known], n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return ConfigError(f"unknown {kind} {key!r}{hint}; known: {', '.join(map(str, known))}")


def _list(raw: dict, key: str, default=None, names: bool = False) -> list:
    """The list ``raw[key]`` (a single value is a list of one): not empty, no repeats, at most
    :data:`MAX_VALUES` long (:data:`MAX_SEEDS` seeds); ``names``: each a string."""
    value = raw.get(key, default)
    if value is None:
        raise ConfigError(f"{key!r} is required")
    if not isinstance(value, list):
        value = [value]
    if not value:
        raise ConfigError(f"{key!r} is empty: a sweep needs at least one value")
    most = MAX_SEEDS if key == "seeds" else MAX_VALUES
    if len(value) > most:
        raise ConfigError(f"{key} has {len(value)} {key if key == 'seeds' else 'values'}: a sweep takes [1, {most}]")
    if names:
        for v in value:
            if not isinstance(v, str):
                raise ConfigError(f"{key} must be a list of names, got {v!r} in it")
    if len(set(map(repr, value))) != len(value):
        raise ConfigError(f"{key!r} repeats a value: {value}")
    return value


def _check_finite(where: str, value, depth: int = 0) -> None:
    """No NaN or infinity anywhere in ``value``, and no deeper nesting than :data:`MAX_DEPTH`
    (a mapping given in Python, maybe circular, is not checked by the YAML reader)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where} is {value!r}: not a finite number")
    if isinstance(value, (dict, list)) and depth >= MAX_DEPTH:
        raise ConfigError(f"{where.split('.')[0]}: mappings and lists nested more than {MAX_DEPTH} deep")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(f"{where}.{k}", v, depth + 1)
    if isinstance(value, list):
        for i, v in enumerate(value):
            _check_finite(f"{where}[{i}]", v, depth + 1)


def _int_in(name: str, value, allow_none: bool = False) -> int | None:
    """``value`` as an integer in :data:`LIMITS`'s range of ``name``; anything else names the
    field, the value and the range."""
    if value is None and allow_none:
        return None
    low, high = LIMITS[name]
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not low <= value <= high:
        raise ConfigError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return int(value)


def _candidates(value) -> list:
    """The values a table entry takes: a grid's or a choice's values, a distribution's bounds."""
    if _is_spec(value):
        arg = next(iter(value.values()))
        return list(arg) if isinstance(arg, list) else [arg]
    return [value]


def _check_net_arch(where: str, arch) -> None:
    """``policy_kwargs.net_arch``: layer widths (or ``{pi: [...], qf/vf: [...]}``) of networks
    that fit in memory (:data:`MAX_LAYERS`, :data:`MAX_WIDTH`, :data:`MAX_NET_PARAMETERS`)."""
    nets = list(arch.items()) if isinstance(arch, dict) else [(None, arch)]
    for key, layers in nets:
        name = where if key is None else f"{where}.{key}"
        if not isinstance(layers, list):
            raise ConfigError(f"{name} must be a list of layer widths (or {{pi: [...], qf: [...]}}), got {layers!r}")
        if len(layers) > MAX_LAYERS:
            raise ConfigError(f"{name} has {len(layers)} layers: a network may have [0, {MAX_LAYERS}] layers")
        for width in layers:
            if isinstance(width, bool) or not isinstance(width, numbers.Integral) or not 1 <= width <= MAX_WIDTH:
                raise ConfigError(f"{name}: a layer width must be an integer in [1, {MAX_WIDTH}], got {width!r} "
                                  f"(in {layers!r})")
        sizes = [NET_INPUTS, *layers, 1]
        parameters = sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))
        if parameters > MAX_NET_PARAMETERS:
            raise ConfigError(f"{name} {layers!r} has about {parameters:.2g} parameters: a sweep's network may have "
                              f"at most {MAX_NET_PARAMETERS} parameters, in [1, {MAX_NET_PARAMETERS}] (a trial holds "
                              "several networks and their optimizer state in memory)")


def _check_hyper_limits(where: str, name: str, value) -> None:
    """Every value ``name`` may take within its range (:data:`HYPER_LIMITS`); the networks of
    ``policy_kwargs`` within :func:`_check_net_arch`'s. Other values are SB3's to check."""
    for v in _candidates(value):
        if name in HYPER_LIMITS:
            n = v[0] if name == "train_freq" and isinstance(v, list) and v else v
            if isinstance(n, numbers.Real) and not isinstance(n, bool) and not (name == "gradient_steps" and n == -1):
                low, high = HYPER_LIMITS[name]
                if not low <= n <= high:
                    extra = " (or -1: one per env step)" if name == "gradient_steps" else ""
                    raise ConfigError(f"{where} must be in [{low}, {high}]{extra}, got {n!r}")
        if name == "policy_kwargs" and isinstance(v, dict) and "net_arch" in v:
            _check_net_arch(f"{where}.net_arch", v["net_arch"])


def _grid_size(table: dict) -> int:
    return math.prod(len(v[GRID]) for v in table.values() if _is_spec(v) and GRID in v)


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
        if len(arg) > MAX_VALUES:
            raise ConfigError(f"{where}: the grid has {len(arg)} values: a grid axis takes [1, {MAX_VALUES}]")
        if len(set(map(repr, arg))) != len(arg):
            raise ConfigError(f"{where}: the grid repeats a value: {arg}")
        return
    if not search:
        raise ConfigError(f"{where}: {kind} is a search distribution; a grid sweep takes {{grid: [...]}} "
                          "(or add a search: section)")
    if kind == "choice":
        if not isinstance(arg, list) or not arg:
            raise ConfigError(f"{where}: choice needs a non-empty list")
        if len(arg) > MAX_VALUES:
            raise ConfigError(f"{where}: the choice has {len(arg)} values: a choice takes [1, {MAX_VALUES}]")
        return
    if (not isinstance(arg, list) or len(arg) != 2
            or not all(isinstance(a, numbers.Real) and not isinstance(a, bool) for a in arg) or not arg[0] < arg[1]):
        raise ConfigError(f"{where}: {kind} needs [low, high] with low < high, got {arg!r}")
    if kind == "loguniform" and arg[0] <= 0:
        raise ConfigError(f"{where}: loguniform needs a positive low bound, got {arg[0]!r}")
    if kind == "randint" and not all(isinstance(a, numbers.Integral) for a in arg):
        raise ConfigError(f"{where}: randint needs integer bounds, got {arg!r}")


def _hyper_keys(algo: str) -> set:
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
    if not isinstance(algorithm, str) or algorithm != "optuna":
        raise ConfigError(f"search.algorithm must be 'optuna' (Ray Tune's OptunaSearch), got {algorithm!r}")
    metric = search.get("metric", "return")
    if not isinstance(metric, str) or metric not in SEARCH_METRICS:
        raise _unknown("search metric", metric, SEARCH_METRICS)
    mode = search.get("mode", "max" if metric == "return" else "min")
    if not isinstance(mode, str) or mode not in ("min", "max"):
        raise ConfigError(f"search.mode must be 'min' or 'max', got {mode!r}")
    if len(algos) != 1 or len(env_ids) != 1:
        raise ConfigError("a search explores one algorithm on one env id (its space is that algorithm's): "
                          f"got algos {algos} and env_ids {env_ids}")
    seed = _int_in("search.seed", search.get("seed", 0))
    return SearchSpec(algorithm, _int_in("search.num_samples", search.get("num_samples")), metric, mode, seed)


def _name(raw: dict, source: str) -> str:
    """The sweep's name (default: the file's stem): a plain, printable folder name."""
    name = raw.get("name")
    if name is None:
        name = pathlib.Path(source).stem
    try:
        validate_run_name(name)
        plain = name.isprintable() and len(name) <= MAX_NAME
    except ConfigError:
        plain = False
    if not plain:
        raise ConfigError(f"name must be a plain folder name (no '/' or '..', printable, at most {MAX_NAME} "
                          f"characters), got {name!r}")
    return name


def _algos_seeds_envs(raw: dict) -> tuple[list, list, list]:
    """``algos``, ``seeds`` and ``env_ids``, each checked against what exists."""
    algos = _list(raw, "algos", names=True)
    for a in algos:
        if a not in ALGOS:
            raise _unknown("algorithm", a, ALGOS)
    seeds = _list(raw, "seeds")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, numbers.Integral) or not 0 <= s < 2**32:
            raise ConfigError(f"seeds must be integers in [0, 2**32), got {s!r}")
    env_ids = _list(raw, "env_ids", [ONE_LINK_ENV_ID], names=True)
    for e in env_ids:
        if e not in ENV_IDS:
            raise _unknown("env id", e, ENV_IDS)
    return algos, seeds, env_ids


def _hyperparams(raw: dict, algos: list, searched: bool) -> dict:
    """``hyperparams``: per algorithm of ``algos``, its known hyperparameters within their limits."""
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
            _check_spec(f"hyperparams.{algo}.{k}", v, searched)
            _check_hyper_limits(f"hyperparams.{algo}.{k}", k, v)
    return hyper


def _env_kwargs(raw: dict, searched: bool) -> dict:
    env_kwargs = raw.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise ConfigError(f"env_kwargs must be a mapping, got {env_kwargs!r}")
    for k, v in env_kwargs.items():
        _check_spec(f"env_kwargs.{k}", v, searched)
    return env_kwargs


def _cases_and_controllers(raw: dict, env_ids: list) -> tuple[list, list]:
    """``cases`` (with the arm's nominal case first if missing) and ``controllers``, all of the
    one arm of ``env_ids`` (a sweep mixing the arms is refused)."""
    arms = sorted({arm_of_id(e) for e in env_ids}, key=ARMS.index)
    if len(arms) > 1:
        raise ConfigError(f"env_ids mixes the {' and the '.join(arms)} arm ({env_ids}): one sweep, one arm")
    (arm,) = arms
    nominal = ARM_CASES[arm].nominal  # the table's settling time, peak tip and return
    cases = _list(raw, "cases", [nominal], names=True)
    for c in cases:
        if c not in CASES:
            raise _unknown("case", c, list(CASES))
    wrong = [c for c in cases if c not in ARM_CASES[arm].cases]
    if wrong:
        raise ConfigError(f"cases {wrong} are not of the arm of env_ids {env_ids}")
    if nominal not in cases:
        cases = [nominal, *cases]
    controllers = raw.get("controllers", ["composite"])
    controllers = [] if controllers is None else (controllers if isinstance(controllers, list) else [controllers])
    for c in controllers:
        if not isinstance(c, str) or c not in CONTROLLER_NAMES:
            raise _unknown("controller", c, CONTROLLER_NAMES)
        if CONTROLLER_ARMS[c][0] != arm:
            raise ConfigError(f"controller {c!r} is not of the arm of env_ids {env_ids}")
    return cases, controllers


def _check_run_count(search, env_ids, seeds, env_kwargs, hyper, algos) -> None:
    """At most :data:`MAX_RUNS` runs, counted before any grid is expanded."""
    if search is None:
        runs = len(env_ids) * len(seeds) * _grid_size(env_kwargs) * sum(_grid_size(hyper.get(a, {})) for a in algos)
        what = "configurations x seeds"
    else:
        runs, what = search.num_samples * len(seeds), "search.num_samples x seeds"
    if runs > MAX_RUNS:
        raise ConfigError(f"the sweep has {runs} runs ({what}): a sweep may have [1, {MAX_RUNS}] runs")


def parse_sweep_config(raw, source: str = "<config>") -> SweepConfig:
    """Validate a sweep's mapping (see the module docstring); raises :class:`ConfigError`."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: a sweep config is a mapping of {', '.join(KEYS)}; got {type(raw).__name__}")
    for key in raw:
        if key not in KEYS:
            raise _unknown(f"key in {source}:", key, KEYS)
    _check_finite(source, raw)
    name = _name(raw, source)
    algos, seeds, env_ids = _algos_seeds_envs(raw)
    search = _parse_search(raw, algos, env_ids)
    hyper = _hyperparams(raw, algos, search is not None)
    env_kwargs = _env_kwargs(raw, search is not None)
    cases, controllers = _cases_and_controllers(raw, env_ids)
    evaluate_model = raw.get("evaluate_model", "final")
    if not isinstance(evaluate_model, str) or evaluate_model not in ("final", "best"):
        raise ConfigError(f"evaluate_model must be 'final' or 'best', got {evaluate_model!r}")
    cpus = raw.get("cpus_per_trial", 1)
    if isinstance(cpus, bool) or not isinstance(cpus, numbers.Real) or not MIN_CPUS <= cpus <= MAX_CPUS:
        raise ConfigError(f"cpus_per_trial must be a number in [{MIN_CPUS:g}, {MAX_CPUS}] (Ray's resolution is "
                          f"{MIN_CPUS:g} CPU; a trial runs on one node), got {cpus!r}")
    _check_run_count(search, env_ids, seeds, env_kwargs, hyper, algos)
    config = SweepConfig(
        name=name, algos=tuple(algos), seeds=tuple(int(s) for s in seeds), env_ids=tuple(env_ids),
        timesteps=_int_in("timesteps", raw.get("timesteps"), allow_none=True),
        eval_freq=_int_in("eval_freq", raw.get("eval_freq", 10000)),
        hyperparams=copy.deepcopy(hyper), env_kwargs=copy.deepcopy(env_kwargs), cases=tuple(cases),
        controllers=tuple(controllers), evaluate_model=evaluate_model, search=search,
        max_concurrent=_int_in("max_concurrent", raw.get("max_concurrent"), allow_none=True),
        cpus_per_trial=float(cpus), max_failures=_int_in("max_failures", raw.get("max_failures", 1)),
        keep_buffers=_int_in("keep_buffers", raw.get("keep_buffers", 1)),
        bootstrap_samples=_int_in("bootstrap_samples", raw.get("bootstrap_samples", 2000)),
        raw=copy.deepcopy(raw))
    if config.timesteps is not None and config.eval_freq > config.timesteps:
        raise ConfigError(f"eval_freq {config.eval_freq} is more than timesteps {config.timesteps}: the runs would "
                          "have no evaluation (no learning curve)")
    if search is None:
        config.runs()  # repeated configurations are refused here
    return config


def load_sweep_config(path) -> SweepConfig:
    """Read (:func:`~agents.yaml_files.read_yaml_file`) and validate a sweep's YAML file
    (see :func:`parse_sweep_config`)."""
    return parse_sweep_config(read_yaml_file(path, "sweep config"), str(path))
