"""Smoke tests of the training and evaluation commands, and their bad-input paths."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import yaml

import agents  # noqa: F401
from agents.config import ConfigError, load_hyperparams, parse_env_kwargs, sb3_arguments
from agents.train import train

TINY = {
    "sac": {"n_timesteps": 300, "policy": "MlpPolicy", "learning_starts": 50, "batch_size": 32, "buffer_size": 1000,
            "policy_kwargs": {"net_arch": [16, 16]}},
    "td3": {"n_timesteps": 300, "policy": "MlpPolicy", "learning_starts": 50, "batch_size": 32, "buffer_size": 1000,
            "noise_type": "normal", "noise_std": 0.1, "policy_kwargs": {"net_arch": [16, 16]}},
    "ppo": {"n_timesteps": 256, "policy": "MlpPolicy", "n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 2,
            "learning_rate": "lin_0.0003", "policy_kwargs": {"net_arch": [16, 16], "activation_fn": "tanh"}},
}


@pytest.fixture
def tiny_yaml(tmp_path):
    def write(algo, env_id="FlexArm-v0"):
        path = tmp_path / f"{algo}.yml"
        path.write_text(yaml.safe_dump({env_id: TINY[algo]}))
        return path

    return write


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_train_save_load_predict(algo, tmp_path, tiny_yaml):
    run, config = train(algo, seed=3, out=tmp_path / "runs", eval_freq=128, progress=False,
                        hyperparams_file=tiny_yaml(algo), command="flexarm train (test)")
    for name in ("model.zip", "best_model.zip", "config.yml", "command.txt", "evaluations.npz"):
        assert (run / name).is_file(), name
    assert config["timesteps"] >= TINY[algo]["n_timesteps"] and config["seed"] == 3
    saved = yaml.safe_load((run / "config.yml").read_text())
    assert saved["hyperparams"]["policy_kwargs"]["net_arch"] == [16, 16]
    from stable_baselines3 import PPO, SAC, TD3

    model = {"sac": SAC, "td3": TD3, "ppo": PPO}[algo].load(run / "model.zip", device="cpu")
    env = gym.make("FlexArm-v0")
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (1,) and env.action_space.contains(action.astype(np.float32))
    assert (run / "model.zip").stat().st_size < 5e6


def test_residual_env_starts_as_composite_control():
    from controllers import make_controller

    env = gym.make("FlexArmResidual-v0")
    ref = gym.make("FlexArm-v0")
    cc = make_controller("composite", ref)
    obs, _ = env.reset(seed=0)
    obs_r, _ = ref.reset(seed=0)
    state, start = None, np.ones(1, dtype=bool)
    for _ in range(100):
        a, state = cc.predict(obs_r, state, start)
        start = np.zeros(1, dtype=bool)
        obs_r, r_ref, *_ = ref.step(a)
        obs, r, *_, info = env.step(np.zeros(1, dtype=np.float32))
        assert obs.tobytes() == obs_r.tobytes() and r == r_ref
    with pytest.raises(ValueError, match="residual_bound"):
        gym.make("FlexArmResidual-v0", residual_bound=0.0)


def test_config_parsing():
    hyper = load_hyperparams("ppo", "FlexArm-v0")
    trainer, kwargs = sb3_arguments("ppo", hyper)
    assert trainer["n_envs"] == 64 and trainer["vec_env"] == "batched" and callable(kwargs["learning_rate"])
    assert kwargs["learning_rate"](1.0) == pytest.approx(3e-4) and kwargs["learning_rate"](0.5) == pytest.approx(1.5e-4)
    assert parse_env_kwargs(["payload_mass_range=[0, 0.3]", "model=lagrange"]) == {
        "payload_mass_range": [0, 0.3], "model": "lagrange"}
    with pytest.raises(ConfigError, match="key=value"):
        parse_env_kwargs(["observation_noise"])
    with pytest.raises(ConfigError, match="no hyperparameters"):
        load_hyperparams("sac", "CartPole-v1")
    for algo in ("sac", "td3", "ppo"):
        for env_id in ("FlexArm-v0", "FlexArmResidual-v0"):
            sb3_arguments(algo, load_hyperparams(algo, env_id))


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "agents.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, message",
    [
        (["train", "--algo", "dqn"], "invalid choice: 'dqn'"),
        (["train", "--algo", "sac", "--env-kwargs", "n_modes=0"], "n_modes"),
        (["train", "--algo", "sac", "--env-kwargs", "speed=3"], "speed"),
        (["train", "--algo", "sac", "--hyperparams", "MALFORMED"], "malformed YAML"),
        (["train", "--algo", "sac", "--resume", "missing.zip", "--timesteps", "10"], "not found"),
        (["evaluate", "--agent", "sac=missing.zip"], "not found"),
        (["evaluate", "--agent", "dqn=x.zip"], "unknown algorithm"),
        (["evaluate", "--cases", "storm"], "invalid choice"),
        (["unknown"], "unknown command"),
    ],
)
def test_bad_input_gives_a_message_and_no_traceback(args, message, tmp_path):
    if "MALFORMED" in args:
        bad = tmp_path / "bad.yml"
        bad.write_text("FlexArm-v0: {policy: [unclosed\n")
        args = [str(bad) if a == "MALFORMED" else a for a in args]
    out = cli(*args, "--out", str(tmp_path)) if args[0] in ("train", "evaluate") else cli(*args)
    assert out.returncode != 0
    assert message in out.stderr, out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.slow
def test_batched_evaluation_gives_the_single_env_numbers():
    from agents.evaluate import TARGETS, evaluate
    from agents.policies import PolicySpec

    specs = [PolicySpec("fl", "controller"), PolicySpec("zvd", "controller")]
    rows_b, _ = evaluate(specs, ["targets"], batched=True)
    rows_s, _ = evaluate(specs, ["targets"], batched=False)
    assert len(rows_b) == len(rows_s) == 2 * len(TARGETS)
    for a, b in zip(rows_b, rows_s):
        assert (a["policy"], a["variant"]) == (b["policy"], b["variant"])
        for k in ("settling_time", "peak_tip_deflection", "itae", "episode_return", "control_energy"):
            assert a[k] == pytest.approx(b[k], rel=1e-9, abs=1e-12), k


def test_ppo_trains_on_the_batched_vec_env(tmp_path):
    path = tmp_path / "ppo.yml"
    path.write_text(yaml.safe_dump({"FlexArm-v0": {**TINY["ppo"], "vec_env": "batched", "n_envs": 4}}))
    run, config = train("ppo", out=tmp_path, eval_freq=128, progress=False, hyperparams_file=path)
    assert (run / "model.zip").is_file() and config["timesteps"] >= 256
    with pytest.raises(ConfigError, match="vec_env"):
        sb3_arguments("ppo", {**TINY["ppo"], "vec_env": "subproc"})


@pytest.mark.slow
def test_select_ranks_checkpoints_by_the_bar(tmp_path, tiny_yaml):
    from agents.select import rank_checkpoints

    run, _ = train("sac", timesteps=200, out=tmp_path, eval_freq=100, progress=False, hyperparams_file=tiny_yaml("sac"))
    rows = rank_checkpoints(run)
    assert rows[0]["checkpoint"] == "composite control" and rows[0]["passes"]
    assert len(rows) == 1 + 2 + 2  # composite, two checkpoints, best and final model
    assert not any(r["passes"] for r in rows[1:])  # 200 steps of SAC do not settle the slew
    out = cli("select", str(tmp_path / "nothing"))
    assert out.returncode == 2 and "not a run folder" in out.stderr
