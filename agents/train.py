"""``flexarm train``: train an SB3 agent on FlexArm-v0 (or the residual env).

    flexarm train --algo sac [--timesteps N] [--seed S] [--env-kwargs key=value ...]
                  [--residual] [--out runs] [--eval-freq 10000] [--tensorboard] [--resume CKPT]

Each run writes into ``<out>/<algo>_<env>_<seed>/``: ``model.zip`` (final), ``best_model.zip``
(best periodic evaluation, deterministic, on the same env settings), ``evaluations.npz``,
``checkpoints/`` (the policy at every evaluation; every fifth, ``resume_<steps>_steps.zip``
with the replay buffer, for ``--resume``), ``config.yml`` (the resolved
hyperparameters, env kwargs, seed, versions, wall time) and ``command.txt``.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shlex
import sys
import time

from .config import ALGOS, ConfigError, load_hyperparams, parse_env_kwargs, sb3_arguments

__all__ = ["main", "train"]

ENV_ID = "FlexArm-v0"


def _algo_class(algo: str):
    from stable_baselines3 import PPO, SAC, TD3

    return {"sac": SAC, "td3": TD3, "ppo": PPO}[algo]


def make_env_fn(env_id: str, env_kwargs: dict):
    """A picklable env factory for worker processes (module-qualified ids)."""
    qualified = {"FlexArm-v0": "flexarm_env:FlexArm-v0", "FlexArmResidual-v0": "agents.residual:FlexArmResidual-v0"}
    return qualified.get(env_id, env_id), env_kwargs


def replay_buffer_of(checkpoint: pathlib.Path) -> pathlib.Path:
    """SB3's name for the replay buffer saved with ``<prefix>_<steps>_steps.zip``."""
    prefix, steps = checkpoint.stem.rsplit("_", 2)[0], checkpoint.stem.rsplit("_", 2)[1]
    return checkpoint.with_name(f"{prefix}_replay_buffer_{steps}_steps.pkl")


def train(algo, env_id=ENV_ID, timesteps=None, seed=0, env_kwargs=None, out="runs", eval_freq=10000,
          tensorboard=False, resume=None, threads=1, progress=True, hyperparams_file=None, command=None,
          run_name=None):
    import gymnasium as gym
    import numpy as np
    import stable_baselines3
    import torch
    import yaml
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.monitor import Monitor

    import agents  # noqa: F401  (registers FlexArmResidual-v0)
    import flexarm_env  # noqa: F401

    torch.set_num_threads(threads)
    env_kwargs = dict(env_kwargs or {})
    hyper = load_hyperparams(algo, env_id, hyperparams_file)
    trainer, kwargs = sb3_arguments(algo, hyper)
    total = int(timesteps if timesteps is not None else trainer["n_timesteps"])
    if total < 1:
        raise ConfigError(f"--timesteps must be positive, got {total}")
    gym_id, _ = make_env_fn(env_id, env_kwargs)
    try:
        probe = gym.make(gym_id, **env_kwargs)
        probe.close()
    except (TypeError, ValueError) as e:
        raise ConfigError(f"the env rejects --env-kwargs {env_kwargs}: {e}") from None
    run = pathlib.Path(out) / (run_name or f"{algo}_{env_id}_{seed}")
    run.mkdir(parents=True, exist_ok=True)
    if trainer["vec_env"] == "batched":
        if env_id != ENV_ID:
            raise ConfigError(f"vec_env: batched is for {ENV_ID} (the residual env wraps a Python controller)")
        from stable_baselines3.common.vec_env import VecMonitor

        from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

        venv = VecMonitor(FlexArmSB3VecEnv(int(trainer["n_envs"]), **env_kwargs))
        venv.seed(seed)
    else:
        venv = make_vec_env(gym_id, n_envs=int(trainer["n_envs"]), seed=seed, env_kwargs=env_kwargs)
    eval_env = Monitor(gym.make(gym_id, **env_kwargs))
    if trainer["vec_env"] == "batched":  # evaluation on one single env, wrapped like the training env
        from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

        eval_env = VecMonitor(DummyVecEnv([lambda: gym.make(gym_id, **env_kwargs)]))
    cls = _algo_class(algo)
    if tensorboard:
        try:
            import tensorboard as _tb  # noqa: F401
        except ImportError:
            raise ConfigError('--tensorboard needs the tensorboard package: pip install "flexarm[tensorboard]"') from None
    tb = str(run / "tensorboard") if tensorboard else None
    if resume:
        resume = pathlib.Path(resume)
        if not resume.is_file():
            raise ConfigError(f"checkpoint {str(resume)!r} not found")
        model = cls.load(resume, env=venv, device="cpu", tensorboard_log=tb)
        if hasattr(model, "load_replay_buffer"):
            buffer = replay_buffer_of(resume)
            if not buffer.is_file():
                raise ConfigError(f"no replay buffer {str(buffer)!r} next to the checkpoint; resume from a "
                                  "'resume_<steps>_steps.zip' checkpoint, which keeps one")
            model.load_replay_buffer(buffer)
        remaining = max(total - model.num_timesteps, 0)
    else:
        model = cls(trainer["policy"], venv, seed=seed, device="cpu", verbose=0, tensorboard_log=tb, **kwargs)
        remaining = total
    n_envs = int(trainer["n_envs"])
    callbacks = [
        EvalCallback(eval_env, best_model_save_path=str(run), log_path=str(run), n_eval_episodes=1,
                     eval_freq=max(eval_freq // n_envs, 1), deterministic=True, verbose=0),
        # the policy at every evaluation (for model selection), and every fifth a resume point
        CheckpointCallback(save_freq=max(eval_freq // n_envs, 1), save_path=str(run / "checkpoints"), verbose=0),
        CheckpointCallback(save_freq=max(5 * eval_freq // n_envs, 1), save_path=str(run / "checkpoints"),
                           name_prefix="resume", save_replay_buffer=algo in ("sac", "td3"), verbose=0),
    ]
    def write_config(timesteps, wall):
        config = {
            "algo": algo,
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "seed": seed,
            "timesteps": timesteps,
            "hyperparams": hyper,
            "train_wall_time_s": wall,
            "threads": threads,
            "versions": {"stable_baselines3": str(stable_baselines3.__version__), "torch": str(torch.__version__),
                         "gymnasium": str(gym.__version__), "numpy": str(np.__version__)},
        }
        (run / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
        return config

    # written at the start (the run can be inspected while it trains) and completed at the end
    write_config(total, None)
    (run / "command.txt").write_text((command or "") + "\n")
    t0 = time.perf_counter()
    model.learn(remaining, callback=callbacks, progress_bar=progress, reset_num_timesteps=not resume)
    wall = time.perf_counter() - t0
    model.save(run / "model.zip")
    config = write_config(int(model.num_timesteps), round(wall, 1))
    venv.close()
    return run, config


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="flexarm train", description=__doc__.splitlines()[0])
    parser.add_argument("--algo", required=True, choices=ALGOS)
    parser.add_argument("--residual", action="store_true", help="train on FlexArmResidual-v0 (composite + correction)")
    parser.add_argument("--timesteps", type=int, default=None, help="default: n_timesteps of the YAML")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE")
    parser.add_argument("--hyperparams", default=None, help="YAML file (default: agents/hyperparams/<algo>.yml)")
    parser.add_argument("--out", default="runs")
    parser.add_argument("--name", default=None, help="run folder name (default: <algo>_<env>_<seed>)")
    parser.add_argument("--eval-freq", type=int, default=10000, help="env steps between evaluations")
    parser.add_argument("--tensorboard", action="store_true")
    parser.add_argument("--resume", default=None, help="checkpoint .zip to continue from")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1 per run: 2 runs on 2 cores)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    argv_list = sys.argv[1:] if argv is None else list(argv)
    command = "flexarm train " + " ".join(shlex.quote(a) for a in argv_list)
    env_id = "FlexArmResidual-v0" if args.residual else ENV_ID
    try:
        env_kwargs = parse_env_kwargs(args.env_kwargs)
        run, config = train(args.algo, env_id, args.timesteps, args.seed, env_kwargs, args.out, args.eval_freq,
                            args.tensorboard, args.resume, args.threads, not args.no_progress, args.hyperparams,
                            command, args.name)
    except ConfigError as e:
        print(f"flexarm train: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps({"run": str(run), "timesteps": config["timesteps"], "wall_s": config["train_wall_time_s"]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
