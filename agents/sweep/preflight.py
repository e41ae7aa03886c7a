"""Checks that need the libraries, run on the driver before Ray starts: every env kwargs
combination makes its env, every hyperparameter combination makes its SB3 model.

A search is checked at both ends of every distribution (all lows, then all highs) and at each
choice. Building a model allocates its replay buffer; the check frees it at once.
"""

from __future__ import annotations

import itertools

import gymnasium as gym

import agents  # noqa: F401  (registers FlexArmResidual-v0)
import flexarm_env  # noqa: F401  (registers FlexArm-v0)

from ..config import ConfigError, algo_class, load_hyperparams, sb3_arguments
from ..train import make_env_fn
from .config import SweepConfig, _grid, _is_spec

__all__ = ["preflight"]


def _corners(table: dict) -> list[dict]:
    """For a search space: the fixed values with every distribution at its low end, then its
    high end, then each choice (one at a time)."""
    fixed = {k: v for k, v in table.items() if not _is_spec(v)}
    specs = {k: next(iter(v.items())) for k, v in table.items() if _is_spec(v)}
    if not specs:
        return [fixed]
    combos = []
    for end in (0, -1):
        combos.append({**fixed, **{k: arg[end] for k, (kind, arg) in specs.items()}})
    for k, (kind, arg) in specs.items():
        if kind == "choice":
            for value in arg:
                combos.append({**combos[0], k: value})
    return combos


def preflight(config: SweepConfig) -> None:
    """Raise :class:`ConfigError` naming the first combination the env or SB3 refuses."""
    expand = _corners if config.search is not None else _grid
    env_combos = expand(config.env_kwargs)
    envs = {}
    for env_id, kw in itertools.product(config.env_ids, env_combos):
        gym_id, _ = make_env_fn(env_id, kw)
        try:
            env = gym.make(gym_id, **kw)
        except (TypeError, ValueError) as e:
            raise ConfigError(f"{env_id} rejects env_kwargs {kw}: {e}") from None
        envs.setdefault(env_id, env)
    try:
        for algo, env_id in itertools.product(config.algos, config.env_ids):
            base = load_hyperparams(algo, env_id)
            for hyper in expand(config.hyperparams.get(algo, {})):
                merged = {**base, **hyper}
                trainer, kwargs = sb3_arguments(algo, merged)
                batched = gym.spec(env_id).vector_entry_point is not None
                if trainer.get("vec_env") == "batched" and not batched:
                    raise ConfigError(f"vec_env: batched needs an env with a batched version, not {env_id}")
                if "buffer_size" in kwargs:
                    kwargs["buffer_size"] = min(int(kwargs["buffer_size"]), 1000)  # the check needs no memory
                try:
                    model = algo_class(algo)(trainer["policy"], envs[env_id], device="cpu", verbose=0, **kwargs)
                except (TypeError, ValueError, AssertionError, KeyError) as e:
                    raise ConfigError(f"{algo.upper()} on {env_id} does not accept hyperparameters {hyper}: {e}") \
                        from None
                del model
    finally:
        for env in envs.values():
            env.close()
