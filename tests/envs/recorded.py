"""Recorded rollouts of every registered env, the reference that keeps refactors bit-for-bit.

Each registered id (the residual envs of ``agents`` included) is reset with a fixed seed (and,
where it has them, fixed reset options) and stepped with actions drawn from a fixed generator;
the observations, rewards, termination flags and every numeric ``info`` value are stored in
``tests/envs/recorded/<env id>.npz``. ``tests/envs/test_recorded.py`` replays them. Per the
CHANGELOG's version policy a difference above 1e-12 is a new env version, never a new
recording; re-record only for a new id::

    python -m tests.envs.recorded FlexArm3-v0     # one id
    python -m tests.envs.recorded                 # every id without a recording
"""

from __future__ import annotations

import pathlib
import sys

import gymnasium as gym
import numpy as np

import agents  # noqa: F401  (registers the residual envs)
import flexarm_env  # noqa: F401

FOLDER = pathlib.Path(__file__).with_name("recorded")
#: The ids recorded (every registered flexarm env).
ENV_IDS = ("FlexArm-v0", "FlexArmTargets-v0", "FlexArmUnmodelled-v0", "FlexArmTargetsUnmodelled-v0",
           "FlexArmResidual-v0", "FlexArm2-v0", "FlexArm2Goals-v0", "FlexArm2Residual-v1", "FlexArm3-v0",
           "FlexArm3Residual-v1")
STEPS = 150
SEEDS = (0, 7)


def flexarm_ids() -> list[str]:
    """The flexarm envs in Gymnasium's registry (but the deprecated ids, which are their successors)."""
    return sorted(i for i, spec in gym.registry.items()
                  if str(spec.entry_point).startswith(("flexarm_env.", "agents."))
                  and not str(spec.entry_point).endswith("make_deprecated_env"))


def rollout(env_id: str) -> dict[str, np.ndarray]:
    """The recorded arrays of ``env_id``: ``SEEDS`` episodes of up to ``STEPS`` steps; the
    reset observations as ``reset_obs`` (one row per episode), then one row per step."""
    env = gym.make(env_id)
    actions = np.random.default_rng(20261219)
    rows: list[dict] = []
    reset_obs = []
    for episode, seed in enumerate(SEEDS):
        obs, _ = env.reset(seed=seed)
        reset_obs.append(np.asarray(obs, dtype=float))
        for _ in range(STEPS):
            action = actions.uniform(env.action_space.low, env.action_space.high).astype(env.action_space.dtype)
            obs, reward, terminated, truncated, info = env.step(action)
            rows.append({"episode": episode, "action": action, "obs": obs, "reward": reward,
                         "terminated": terminated, "truncated": truncated, **numeric(info)})
            if terminated or truncated:
                break
    env.close()
    names = [k for k in rows[0] if all(k in row for row in rows)]
    return {"reset_obs": np.asarray(reset_obs), **{k: np.asarray([np.asarray(row[k], dtype=float) for row in rows])
                                                   for k in names}}


def numeric(info: dict) -> dict:
    """The numeric entries of ``info``, as ``info.<key>``."""
    return {f"info.{k}": v for k, v in info.items()
            if isinstance(v, (bool, int, float, np.number, np.bool_))
            or (isinstance(v, np.ndarray) and v.dtype.kind in "biuf")}


def main(argv: list[str]) -> int:
    FOLDER.mkdir(exist_ok=True)
    ids = argv or [i for i in ENV_IDS if not (FOLDER / f"{i}.npz").exists()]
    for env_id in ids:
        arrays = rollout(env_id)
        np.savez_compressed(FOLDER / f"{env_id}.npz", **arrays)
        print(f"{env_id}: {len(arrays['obs'])} steps, {len(arrays)} arrays")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
