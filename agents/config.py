"""Zoo-style hyperparameters: loading, validation and conversion to SB3 arguments.

The YAML files in ``agents/hyperparams/`` follow rl-baselines3-zoo's layout (one mapping per
env id). Conversions are explicit, no ``eval``: ``lin_<x>`` learning rates and clip ranges
become linear schedules from x to 0, ``activation_fn`` names become torch modules,
``noise_type``/``noise_std`` become TD3's action noise, ``n_timesteps``, ``n_envs``,
``policy`` and ``vec_env`` (``dummy``, default, or ``batched``: the compiled batched
FlexArm-v0, an extension rl_zoo3 does not know) are taken out for the trainer.
"""

from __future__ import annotations

import copy
import pathlib

import yaml

__all__ = ["ALGOS", "HYPERPARAMS_DIR", "ConfigError", "algo_class", "load_hyperparams", "parse_env_kwargs",
           "positive_int", "read_yaml", "sb3_arguments"]

HYPERPARAMS_DIR = pathlib.Path(__file__).parent / "hyperparams"
ALGOS = ("sac", "td3", "ppo")
TRAINER_KEYS = ("n_timesteps", "n_envs", "policy", "noise_type", "noise_std", "vec_env")


def algo_class(algo: str):
    """The Stable-Baselines3 class of ``algo`` (one of :data:`ALGOS`)."""
    if algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    import stable_baselines3

    return getattr(stable_baselines3, algo.upper())


class ConfigError(ValueError):
    """A hyperparameter file or command-line setting that cannot be used."""


def positive_int(name: str, value, allow_none: bool = False, upper=None, minimum: int = 1):
    """``value`` as an int >= ``minimum`` (1, or 0) and <= ``upper``; a bool, a float or a
    smaller number is a :class:`ConfigError` naming ``name``."""
    import numbers

    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        kind = "positive" if minimum >= 1 else "non-negative"
        raise ConfigError(f"{name} must be a {kind} integer, got {value!r}")
    if upper is not None and value > upper:
        raise ConfigError(f"{name} must be at most {upper}, got {value!r}")
    return int(value)


def read_yaml(path, kind: str):
    """The YAML document in ``path`` (safe loader); a missing, unreadable, binary or malformed
    file is a :class:`ConfigError` naming ``kind`` and the path."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise ConfigError(f"{kind} {str(path)!r} not found")
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"{kind} {str(path)!r} is not UTF-8 text (a binary file?)") from None
    except OSError as e:
        raise ConfigError(f"{kind} {str(path)!r} cannot be read: {e.strerror or e}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"malformed YAML in {str(path)!r}: {e}") from None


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
        return lambda progress_remaining: progress_remaining * start
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    raise ConfigError(f"{name} must be a number or 'lin_<value>', got {value!r}")


def sb3_arguments(algo: str, hyper: dict) -> tuple[dict, dict]:
    """(trainer settings, keyword arguments of the SB3 algorithm)."""
    import numpy as np
    import torch

    hyper = copy.deepcopy(hyper)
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
    ``payload_mass_range=[0, 0.3]``, ``model=lagrange``)."""
    out = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise ConfigError(f"--env-kwargs entries are key=value, got {pair!r}")
        key, value = pair.split("=", 1)
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise ConfigError(f"cannot read the value of {key!r}: {value!r}") from None
    return out
