"""Zoo-style hyperparameters: loading, validation and conversion to SB3 arguments.

The YAML files in ``agents/hyperparams/`` follow rl-baselines3-zoo's layout (one mapping per
env id). Conversions are explicit, no ``eval``: ``lin_<x>`` learning rates and clip ranges
become linear schedules from x to 0, ``activation_fn`` names become torch modules,
``noise_type``/``noise_std`` become TD3's action noise, ``n_timesteps``, ``n_envs``,
``policy`` and ``vec_env`` (``dummy``, default, or ``batched``: the compiled batched
FlexArm-v0, an extension rl_zoo3 does not know) are taken out for the trainer. The numeric
hyperparameters are checked (:func:`check_hyperparams`) before anything is built.

YAML is read by :mod:`agents.yaml_files` (safe, YAML 1.2 floats, limits on size, nesting and
aliases).
"""

from __future__ import annotations

import copy
import math
import numbers
import pathlib

import numpy as np
import yaml

from .yaml_files import ConfigError, YamlLoader, load_yaml, read_yaml_file

__all__ = ["ALGOS", "HYPERPARAMS_DIR", "ConfigError", "YamlLoader", "algo_class", "check_hyperparams",
           "load_hyperparams", "load_yaml", "parse_env_kwargs", "positive_int", "read_yaml", "sb3_arguments"]

HYPERPARAMS_DIR = pathlib.Path(__file__).parent / "hyperparams"
ALGOS = ("sac", "td3", "ppo")
TRAINER_KEYS = ("n_timesteps", "n_envs", "policy", "noise_type", "noise_std", "vec_env")
#: Largest hyperparameter file [bytes] (the shipped ones are 1-3 kB).
MAX_HYPERPARAMS_BYTES = 1024 * 1024


def algo_class(algo: str):
    """The Stable-Baselines3 class of ``algo`` (one of :data:`ALGOS`)."""
    if algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    import stable_baselines3

    return getattr(stable_baselines3, algo.upper())


def positive_int(name: str, value, allow_none: bool = False, upper=None, minimum: int = 1):
    """``value`` as an int >= ``minimum`` (1, or 0) and <= ``upper``; a bool, a float or a
    smaller number is a :class:`ConfigError` naming ``name``."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        kind = "positive" if minimum >= 1 else "non-negative"
        raise ConfigError(f"{name} must be a {kind} integer, got {value!r}")
    if upper is not None and value > upper:
        raise ConfigError(f"{name} must be at most {upper}, got {value!r}")
    return int(value)


def read_yaml(path, kind: str):
    """The YAML document in ``path`` (:func:`~agents.yaml_files.read_yaml_file`: at most
    :data:`MAX_HYPERPARAMS_BYTES`, nesting and aliases limited); a missing, unreadable, binary,
    oversize or malformed file is a :class:`ConfigError` naming ``kind`` and the path."""
    return read_yaml_file(path, kind, max_bytes=MAX_HYPERPARAMS_BYTES)


def load_hyperparams(algo: str, env_id: str, path: str | pathlib.Path | None = None) -> dict:
    if algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    path = pathlib.Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    table = read_yaml(path, "hyperparameter file")
    if not isinstance(table, dict):
        raise ConfigError(f"{str(path)!r} must map env ids to hyperparameters")
    if env_id not in table or not isinstance(table[env_id], dict):
        raise ConfigError(f"{str(path)!r} has no hyperparameters for {env_id!r} (it has {sorted(table)})")
    return copy.deepcopy(table[env_id])


def _schedule(value, name):
    if isinstance(value, str):
        if not value.startswith("lin_"):
            raise ConfigError(f"{name}: only constants and 'lin_<value>' schedules are supported, got {value!r}")
        try:
            start = float(value[4:])
        except ValueError:
            raise ConfigError(f"{name}: cannot read {value!r}") from None
        if not (math.isfinite(start) and start > 0):
            raise ConfigError(f"hyperparameter {name} must start above 0 (lin_<positive number>), got {value!r}")
        return lambda progress_remaining: progress_remaining * start
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"hyperparameter {name} must be a positive number, got {value!r}")
        return float(value)
    raise ConfigError(f"{name} must be a number or 'lin_<value>', got {value!r}")


#: Whole-number hyperparameters and their least value (a float that is a whole number, 1e6, is taken).
WHOLE_HYPERPARAMS = {"n_timesteps": 1, "n_envs": 1, "n_steps": 1, "batch_size": 1, "buffer_size": 1, "n_epochs": 1,
                     "learning_starts": 0, "policy_delay": 1, "target_update_interval": 1}
#: Real hyperparameters and their range: (low, high, low included, high included).
REAL_HYPERPARAMS = {"gamma": (0.0, 1.0, False, True), "tau": (0.0, 1.0, False, True),
                    "gae_lambda": (0.0, 1.0, True, True), "max_grad_norm": (0.0, math.inf, False, False),
                    "noise_std": (0.0, math.inf, True, False)}


def _whole(name: str, value, minimum: int) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return positive_int(f"hyperparameter {name}", value, minimum=minimum)


def _real(name: str, value, low: float, high: float, low_in: bool, high_in: bool) -> float:
    interval = f"{'[' if low_in else '('}{low:g}, {high:g}{']' if high_in else ')'}"
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and not math.isnan(value)
    ok = ok and (low <= value if low_in else low < value) and (value <= high if high_in else value < high)
    if not ok:
        raise ConfigError(f"hyperparameter {name} must be a number in {interval}, got {value!r}")
    return float(value)


def check_hyperparams(hyper: dict) -> dict:
    """``hyper`` with its numeric entries checked: a value SB3 would crash on (``n_envs: 0``,
    ``train_freq: 0``) or silently misuse (``batch_size: 0``, ``learning_starts: -5``, ``gamma:
    1.5``) is a :class:`ConfigError` naming the hyperparameter and the value. Returns a copy
    with whole numbers given as floats (``buffer_size: 1e6``) made ints."""
    if not isinstance(hyper, dict):
        raise ConfigError(f"hyperparameters must be a mapping, got {hyper!r}")
    hyper = dict(hyper)
    for name, minimum in WHOLE_HYPERPARAMS.items():
        if name in hyper:
            hyper[name] = _whole(name, hyper[name], minimum)
    for name, bounds in REAL_HYPERPARAMS.items():
        if name in hyper:
            _real(name, hyper[name], *bounds)
    if "gradient_steps" in hyper and hyper["gradient_steps"] != -1:  # -1: as many as env steps
        try:
            hyper["gradient_steps"] = _whole("gradient_steps", hyper["gradient_steps"], 1)
        except ConfigError as e:
            raise ConfigError(f"{e} (or -1: one per env step)") from None
    if "train_freq" in hyper:  # n, or [n, "step" | "episode"]
        freq = hyper["train_freq"]
        if isinstance(freq, (list, tuple)):
            if len(freq) != 2 or freq[1] not in ("step", "episode"):
                raise ConfigError(f"hyperparameter train_freq must be n or [n, 'step' | 'episode'], got {freq!r}")
            hyper["train_freq"] = (_whole("train_freq", freq[0], 1), freq[1])  # SB3 takes a tuple
        else:
            hyper["train_freq"] = _whole("train_freq", freq, 1)
    for name in ("learning_rate", "clip_range"):
        if name in hyper:
            _schedule(hyper[name], name)
    return hyper


def sb3_arguments(algo: str, hyper: dict) -> tuple[dict, dict]:
    """(trainer settings, keyword arguments of the SB3 algorithm)."""
    import torch

    hyper = check_hyperparams(copy.deepcopy(hyper))
    trainer = {k: hyper.pop(k) for k in TRAINER_KEYS if k in hyper}
    trainer.setdefault("policy", "MlpPolicy")
    trainer.setdefault("n_envs", 1)
    trainer.setdefault("vec_env", "dummy")
    if trainer["vec_env"] not in ("dummy", "batched"):
        raise ConfigError(f"vec_env must be 'dummy' or 'batched', got {trainer['vec_env']!r}")
    if "n_timesteps" not in trainer:
        raise ConfigError("n_timesteps is missing")
    for key in ("learning_rate", "clip_range"):
        if key in hyper:
            hyper[key] = _schedule(hyper[key], key)
    pk = hyper.get("policy_kwargs")
    if pk is not None:
        if not isinstance(pk, dict):
            raise ConfigError(f"policy_kwargs must be a mapping, got {pk!r}")
        if "activation_fn" in pk:
            acts = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU, "leaky_relu": torch.nn.LeakyReLU}
            name = pk["activation_fn"]
            if name not in acts:
                raise ConfigError(f"activation_fn must be one of {sorted(acts)}, got {name!r}")
            pk["activation_fn"] = acts[name]
    if "noise_type" in trainer:
        if algo not in ("td3", "sac"):
            raise ConfigError(f"noise_type is for off-policy algorithms, not {algo}")
        from stable_baselines3.common.noise import NormalActionNoise

        if trainer["noise_type"] != "normal":
            raise ConfigError(f"noise_type must be 'normal', got {trainer['noise_type']!r}")
        std = float(trainer.get("noise_std", 0.1))
        hyper["action_noise"] = NormalActionNoise(mean=np.zeros(1), sigma=std * np.ones(1))
    return trainer, hyper


def parse_env_kwargs(pairs) -> dict:
    """``["key=value", ...]`` with YAML values (``observation_noise=0.01``,
    ``payload_mass_range=[0, 0.3]``, ``model=lagrange``, ``observation_noise=1e-3``)."""
    out = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise ConfigError(f"--env-kwargs entries are key=value, got {pair!r}")
        key, value = pair.split("=", 1)
        try:
            out[key.strip()] = load_yaml(value)
        except yaml.YAMLError:
            raise ConfigError(f"cannot read the value of {key!r}: {value!r}") from None
    return out
