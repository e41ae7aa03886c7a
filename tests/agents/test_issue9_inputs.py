"""Issue 9, the last gaps: plurals, the disk-cost check, bad hyperparameters, YAML 1.2 numbers,
a failed run that no longer blocks its re-run, and flexarm compare's own arguments."""

import math
import pathlib
import shutil
import types

import gymnasium as gym
import pytest
import yaml

import agents  # noqa: F401  (registers FlexArmResidual-v0)
from agents import config
from agents import train as train_module
from agents.config import ConfigError, load_hyperparams, parse_env_kwargs
from agents.train import main as train_main
from agents.train import train

SAC = {"n_timesteps": 300, "policy": "MlpPolicy", "learning_starts": 50, "batch_size": 32, "buffer_size": 1000,
       "policy_kwargs": {"net_arch": [16, 16]}}
PPO = {"n_timesteps": 256, "policy": "MlpPolicy", "n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 2,
       "policy_kwargs": {"net_arch": [16, 16]}}


def write_hyperparams(path: pathlib.Path, hyper: dict) -> pathlib.Path:
    path.write_text(yaml.safe_dump({"FlexArm-v0": hyper}))
    return path


# -- plurals: one helper -------------------------------------------------------------------------
def test_plural_is_one_helper_used_by_every_command():
    from agents import evaluate
    from agents.sweep import cli as sweep_cli
    from agents.sweep import ship
    from agents.text import plural

    assert plural(1, "trial") == "1 trial" and plural(2, "trial") == "2 trials" and plural(0, "run") == "0 runs"
    assert plural(1, "policy", "policies") == "1 policy" and plural(3, "policy", "policies") == "3 policies"
    assert evaluate.plural is plural and ship.plural is plural
    assert "plural(" in pathlib.Path(sweep_cli.__file__).read_text()


def one_trial_config(tmp_path: pathlib.Path) -> pathlib.Path:
    path = tmp_path / "one.yml"
    path.write_text(yaml.safe_dump({"name": "one", "algos": ["sac"], "seeds": [0], "timesteps": 256, "eval_freq": 128,
                                    "hyperparams": {"sac": {"learning_starts": 64, "batch_size": 32,
                                                            "buffer_size": 1000,
                                                            "policy_kwargs": {"net_arch": [16, 16]}}},
                                    "cases": ["nominal"], "controllers": ["composite"]}))
    return path


def test_sweep_dry_run_of_one_trial_says_1_trial(tmp_path, capsys):
    from agents.sweep.cli import main

    assert main([str(one_trial_config(tmp_path)), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "1 trial; config valid" in out and "1 trials" not in out


def test_sweep_summary_line_counts_in_the_singular(tmp_path, capsys, monkeypatch):
    from agents.sweep import cli, engine

    def one_run(*args, **kwargs):
        return {"sweep_dir": tmp_path, "failed": [], "finished": 1, "unfinished": 1, "wall_s": 1.0, "files": []}

    monkeypatch.setattr(engine, "run_sweep", one_run)
    assert cli.main([str(one_trial_config(tmp_path))]) == 130  # one trial unfinished: resume
    out = capsys.readouterr().out
    assert "1 run finished" in out and "1 trial unfinished" in out and "1 runs" not in out


def test_model_card_of_a_one_seed_family_says_1_seed():
    from agents.sweep.ship import _card

    run = {"seed": 0, "path": pathlib.Path("runs/sac_0"), "rows": [],
           "metrics": {"settling_time": 1.0, "peak_tip_deflection": 0.01, "return": -5.0}}
    card = _card("sac (tiny)", run, [run], {"algo": "sac", "env_id": "FlexArm-v0"}, {"name": "tiny"},
                 "median-return", "sac_tiny.zip")
    assert "family's 1 seed [0]" in card and "1 seeds" not in card


# -- the disk-cost check of flexarm train ----------------------------------------------------------
def fake_disk(free: float):
    return lambda path: types.SimpleNamespace(total=2 * free, used=free, free=free)


def test_train_refuses_a_session_whose_checkpoints_would_fill_the_disk(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(shutil, "disk_usage", fake_disk(100e9))
    hyper = write_hyperparams(tmp_path / "sac.yml", SAC)
    out = tmp_path / "runs"
    with pytest.warns(UserWarning, match="100000000 evaluations"):
        code = train_main(["--algo", "sac", "--eval-freq", "1", "--timesteps", "100000000", "--hyperparams",
                           str(hyper), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "may write" in err and "100.00 GB are free" in err and "--eval-freq" in err, err
    assert "Traceback" not in err
    assert not any(out.iterdir())  # no run folder


def test_the_disk_check_counts_the_replay_buffers_kept(tmp_path, monkeypatch):
    """A short run on a nearly full disk: the policy zips and the kept buffers do not fit."""
    monkeypatch.setattr(shutil, "disk_usage", fake_disk(1e5))
    with pytest.raises(ConfigError, match=r"may write 0\.\d\d GB .*keeping 2 replay buffers.* are free"):
        train("sac", timesteps=300, out=tmp_path, eval_freq=100, progress=False,
              hyperparams_file=write_hyperparams(tmp_path / "sac.yml", SAC))
    assert [p.name for p in tmp_path.iterdir()] == ["sac.yml"]


# -- bad hyperparameter values: a message, exit code 2, no folder ---------------------------------
@pytest.mark.parametrize("algo, key, value", [
    ("sac", "n_envs", 0), ("sac", "train_freq", 0), ("sac", "train_freq", [0, "step"]), ("sac", "batch_size", 0),
    ("sac", "buffer_size", 0), ("sac", "learning_starts", -5), ("sac", "gradient_steps", 0),
    ("sac", "learning_rate", 0), ("sac", "learning_rate", -3e-4), ("sac", "learning_rate", "lin_0"),
    ("sac", "gamma", 0), ("sac", "gamma", 1.5), ("sac", "tau", 0), ("sac", "tau", 1.5), ("sac", "batch_size", 2.5),
    ("ppo", "n_steps", 0), ("ppo", "n_epochs", 0), ("ppo", "batch_size", 0), ("ppo", "gae_lambda", 2),
])
def test_bad_hyperparameter_values_are_refused_before_any_folder(algo, key, value, tmp_path, capsys):
    hyper = write_hyperparams(tmp_path / "h.yml", {**(SAC if algo == "sac" else PPO), key: value})
    out = tmp_path / "runs"
    code = train_main(["--algo", algo, "--hyperparams", str(hyper), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"hyperparameter {key}" in err and repr(value if not isinstance(value, list) else value[0]) in err, err
    assert "Traceback" not in err
    assert not out.exists()


def test_valid_hyperparameters_pass_and_whole_floats_become_ints():
    checked = config.check_hyperparams({"buffer_size": 1e6, "batch_size": 256, "gradient_steps": -1,
                                        "learning_starts": 0, "train_freq": [1, "episode"], "gamma": 1, "tau": 1.0,
                                        "learning_rate": "lin_3e-4"})
    assert checked["buffer_size"] == 1_000_000 and isinstance(checked["buffer_size"], int)
    assert checked["train_freq"] == (1, "episode") and checked["gradient_steps"] == -1
    for algo in ("sac", "td3", "ppo"):
        for env_id in ("FlexArm-v0", "FlexArmResidual-v0"):  # every shipped file passes
            config.check_hyperparams(load_hyperparams(algo, env_id))


# -- a run that failed before its first resume point does not block its re-run ---------------------
def test_a_failed_run_without_resume_point_is_moved_aside_by_its_rerun(tmp_path, monkeypatch):
    from stable_baselines3 import SAC as SACClass

    hyper = write_hyperparams(tmp_path / "sac.yml", SAC)

    def boom(self, *args, **kwargs):
        raise RuntimeError("boom")

    with monkeypatch.context() as m:
        m.setattr(SACClass, "learn", boom)
        with pytest.raises(RuntimeError, match="boom"):
            train("sac", timesteps=100, out=tmp_path / "runs", eval_freq=100, progress=False, hyperparams_file=hyper)
    run_path = tmp_path / "runs" / "sac_FlexArm-v0_0"
    assert yaml.safe_load((run_path / "config.yml").read_text())["status"] == "failed"
    with pytest.raises(ConfigError, match="no resume point.*run its command again without --resume"):
        train(resume=run_path, progress=False)

    said = []
    run, config = train("sac", timesteps=100, out=tmp_path / "runs", eval_freq=100, progress=False,
                        hyperparams_file=hyper, printer=said.append)
    assert run == run_path and config["status"] == "finished" and (run / "model.zip").is_file()
    moved = list((tmp_path / "runs" / ".abandoned").iterdir())
    assert len(moved) == 1 and moved[0].name.startswith("sac_FlexArm-v0_0-")
    assert yaml.safe_load((moved[0] / "config.yml").read_text())["status"] == "failed"  # kept, not deleted
    assert any("failed before its first resume point" in line and str(moved[0]) in line for line in said)


@pytest.mark.parametrize("status, resume_point", [("failed", True), ("running", False), ("finished", False)])
def test_other_existing_run_folders_still_block(tmp_path, status, resume_point):
    run_path = tmp_path / "sac_FlexArm-v0_0"
    (run_path / "checkpoints").mkdir(parents=True)
    (run_path / "config.yml").write_text(yaml.safe_dump({"algo": "sac", "env_id": "FlexArm-v0", "status": status}))
    if resume_point:
        (run_path / "checkpoints" / "resume_100_steps.zip").write_bytes(b"")
    with pytest.raises(ConfigError, match="exists: continue it with --resume"):
        train("sac", timesteps=100, out=tmp_path, eval_freq=100, progress=False,
              hyperparams_file=write_hyperparams(tmp_path / "sac.yml", SAC))
    assert not train_module._failed_without_resume_point(run_path)
    assert (run_path / "config.yml").is_file() and not (tmp_path / ".abandoned").exists()


# -- YAML numbers: 1e-3 is a float ----------------------------------------------------------------
@pytest.mark.parametrize("text, value", [
    ("1e-3", 1e-3), ("3e-4", 3e-4), ("1E5", 1e5), ("-2.5e-3", -2.5e-3), ("+1e3", 1e3), ("1.0e5", 1e5), (".5", 0.5),
    ("-.5", -0.5), (".inf", math.inf), ("-.inf", -math.inf), ("0.0003", 3e-4), ("10", 10), ("1_000", 1000),
])
def test_yaml_reads_yaml_1_2_floats(text, value):
    got = config.load_yaml(text)
    assert got == value and type(got) is type(value)


def test_yaml_nan_strings_and_safety():
    assert math.isnan(config.load_yaml(".nan"))
    for text in ("1e", "e5", "1.2.3", "lin_3e-4", "inf", "nan"):
        assert config.load_yaml(text) == text
    assert issubclass(config.YamlLoader, yaml.SafeLoader)
    with pytest.raises(yaml.YAMLError):
        config.load_yaml("!!python/object/apply:os.system ['echo pwned']")
    assert yaml.safe_load("1e-3") == "1e-3"  # PyYAML's own SafeLoader is left as it is


def test_env_kwargs_and_hyperparams_files_take_exponent_floats(tmp_path):
    kwargs = parse_env_kwargs(["observation_noise=1e-3", "payload_mass_range=[0, 3e-1]"])
    assert kwargs == {"observation_noise": 1e-3, "payload_mass_range": [0, 0.3]}
    gym.make("FlexArm-v0", **kwargs).close()
    path = tmp_path / "sac.yml"
    path.write_text("FlexArm-v0:\n  n_timesteps: 1000\n  learning_rate: 3e-4\n  buffer_size: 1e4\n")
    hyper = load_hyperparams("sac", "FlexArm-v0", path)
    assert hyper["learning_rate"] == 3e-4
    from agents.config import sb3_arguments

    trainer, kwargs = sb3_arguments("sac", hyper)
    assert kwargs["learning_rate"] == 3e-4 and kwargs["buffer_size"] == 10_000


# -- flexarm compare's own arguments -------------------------------------------------------------
@pytest.mark.parametrize("args, says", [
    (["--max-torque", "1e308"], "--max-torque must be in [1e-06, 1e+06] N m, got 1e+308"),
    (["--max-torque", "1e7"], "--max-torque must be in [1e-06, 1e+06] N m, got 10000000.0"),
    (["--max-torque", "0"], "--max-torque must be in"),
    (["--max-torque", "nan"], "--max-torque must be finite, got nan"),
    (["--max-torque", "1e6"], "--max-torque 1e+06 N m: the reference time-optimal slew"),
    (["--control-dt", "0.5"], "--control-dt must divide 0.025 s"),
    (["--control-dt", "1e308"], "--control-dt must be in [1e-06, 1] s, got 1e+308"),
    (["--control-dt", "0.0015"], "--control-dt = 0.0015 s is not a whole multiple of --dt = 0.001 s"),
    (["--dt", "0"], "--dt must be in [1e-06, 1] s, got 0.0"),
    (["--t-final", "1e308"], "--t-final must be in (0, 604800] s, got 1e+308"),
])
def test_compare_checks_its_arguments_before_any_work(args, says, tmp_path, capsys):
    from agents.compare import main

    out = tmp_path / "compare"
    with pytest.raises(SystemExit) as exit_:
        main(["--out", str(out), *args])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and says in err, err
    assert "identify_time" not in err and "9000000" not in err and "Traceback" not in err
    assert not out.exists()


def test_compare_bounds_are_the_envs():
    from agents.compare import check_arguments
    from flexarm_env.envs.config import TORQUE_RANGE

    check_arguments(3.0, 1e-3, 5e-3, 20.0)  # the defaults
    check_arguments(3.0, 1e-3, 2.5e-2, TORQUE_RANGE[0])
    with pytest.raises(ValueError):
        check_arguments(3.0, 1e-3, 5e-3, TORQUE_RANGE[1] * 1.01)
    for torque in TORQUE_RANGE:  # the env takes both ends
        gym.make("FlexArm-v0", max_torque=torque).close()
