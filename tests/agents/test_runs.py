"""A run folder loses no data: resume appends, re-runs are refused, interrupts save, bad settings fail early."""

import hashlib
import os
import pathlib
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

import agents  # noqa: F401
from agents.config import ConfigError
from agents.run_folder import RunFolder
from agents.train import train

TINY_SAC = {"n_timesteps": 300, "policy": "MlpPolicy", "learning_starts": 50, "batch_size": 32, "buffer_size": 1000,
            "policy_kwargs": {"net_arch": [16, 16]}}


@pytest.fixture
def hyper(tmp_path):
    path = tmp_path / "sac.yml"
    path.write_text(yaml.safe_dump({"FlexArm-v0": TINY_SAC}))
    return path


def _digests(folder):
    return {p.relative_to(folder): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in folder.rglob("*") if p.is_file()}


def _buffer_size(path):
    with open(path, "rb") as fh:
        buffer = pickle.load(fh)  # written by the test's own run
    return buffer.size() * buffer.n_envs


@pytest.mark.slow
def test_resume_continues_its_own_run_and_appends(tmp_path, hyper):
    out = tmp_path / "runs"
    other, _ = train("sac", timesteps=80, seed=1, out=out, eval_freq=40, progress=False, hyperparams_file=hyper,
                     command="first other")
    run, config = train("sac", timesteps=200, out=out, eval_freq=40, progress=False, hyperparams_file=hyper,
                        command="first")
    assert config["status"] == "finished" and config["timesteps"] == 200
    # the resume point's buffer holds every transition up to its step count
    assert _buffer_size(run / "checkpoints" / "resume_replay_buffer_200_steps.pkl") == 200
    # make the recorded best unbeatable: resume must not replace best_model.zip by a worse model
    with np.load(run / "evaluations.npz") as d:
        saved = {k: d[k] for k in d}
    saved["results"][0, 0] = 1e9
    np.savez(run / "evaluations.npz", **saved)
    before, before_other = _digests(run), _digests(other)
    wall_before = config["train_wall_time_s"]

    run2, config2 = train(resume=run, timesteps=400, eval_freq=40, progress=False, command="second")
    assert run2 == run
    assert _digests(other) == before_other  # another run is never touched
    after = _digests(run)
    # nothing overwritten: config, history, commands and signatures grow; model.zip is the newest session's
    # final model (the earlier one stays as its resume point, checked below)
    for name, digest in before.items():
        if name.name not in ("config.yml", "evaluations.npz", "command.txt", "signatures.json", "model.zip"):
            assert after[name] == digest, name
    with np.load(run / "evaluations.npz") as d:
        assert d["timesteps"].tolist() == [40, 80, 120, 160, 200, 240, 280, 320, 360, 400]
        assert d["results"][0, 0] == 1e9 and d["results"].shape == (10, 1)
    commands = (run / "command.txt").read_text()
    assert commands.index("first") < commands.index("second") and commands.count("# 20") == 2
    assert [s["status"] for s in config2["sessions"]] == ["finished", "finished"]
    assert config2["train_wall_time_s"] == pytest.approx(wall_before + config2["sessions"][1]["wall_time_s"], abs=0.11)
    assert _buffer_size(run / "checkpoints" / "resume_replay_buffer_400_steps.pkl") == 400
    assert before[pathlib.Path("model.zip")] != after[pathlib.Path("model.zip")]
    assert (run / "checkpoints" / "resume_200_steps.zip").is_file()
    assert config2["timesteps"] == 400 and yaml.safe_load((run / "config.yml").read_text())["timesteps"] == 400


def test_rerun_and_stale_resume_are_refused(tmp_path, hyper):
    run, _ = train("sac", timesteps=200, out=tmp_path, eval_freq=40, progress=False, hyperparams_file=hyper)
    before = _digests(run)
    with pytest.raises(ConfigError, match="exists"):
        train("sac", timesteps=200, out=tmp_path, eval_freq=40, progress=False, hyperparams_file=hyper)
    with pytest.raises(ConfigError, match="rewrite the run's history"):
        train(resume=run / "checkpoints" / "rl_model_80_steps.zip", timesteps=400, eval_freq=40, progress=False)
    with pytest.raises(ConfigError, match="keeps its settings"):
        train("ppo", resume=run, timesteps=400, progress=False)
    with pytest.raises(ConfigError, match="must be larger"):
        train(resume=run, timesteps=100, progress=False)
    assert _digests(run) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([run.name, "sac.yml"])  # no folder left by a failure


def test_every_run_ends_resumable_and_buffers_are_pruned(tmp_path, hyper):
    import tempfile

    sb3_logs = set(pathlib.Path(tempfile.gettempdir()).glob("SB3-*"))
    run, _ = train("sac", timesteps=70, out=tmp_path, eval_freq=1000, progress=False, hyperparams_file=hyper)
    assert (run / "checkpoints" / "resume_70_steps.zip").is_file()  # shorter than one evaluation period
    assert _buffer_size(run / "checkpoints" / "resume_replay_buffer_70_steps.pkl") == 70
    run, _ = train("sac", timesteps=200, out=tmp_path, eval_freq=10, progress=False, hyperparams_file=hyper,
                   run_name="pruned", keep_buffers=2)
    buffers = sorted(p.name for p in (run / "checkpoints").glob("*.pkl"))
    assert buffers == ["resume_replay_buffer_150_steps.pkl", "resume_replay_buffer_200_steps.pkl"]
    assert len(list((run / "checkpoints").glob("resume_*_steps.zip"))) == 4  # the policies stay
    assert set(pathlib.Path(tempfile.gettempdir()).glob("SB3-*")) == sb3_logs  # no log folders left in /tmp


def test_a_resume_points_zip_is_written_after_its_signed_buffer(tmp_path, hyper, monkeypatch):
    """The zip is a resume point's commit mark: a process killed before it leaves no zip without
    its buffer (a sweep's retried trial would otherwise find no usable point and start again)."""
    import agents.callbacks as callbacks

    seen, save = [], callbacks.save_model

    def recording(model, path, meta, replace=False):
        if path.name.startswith("resume_"):
            run = RunFolder(path.parent.parent)
            buffer = run.buffer_path(int(path.name.split("_")[1]))
            seen.append(buffer.is_file() and buffer.name in run._signatures())
        return save(model, path, meta, replace)

    monkeypatch.setattr(callbacks, "save_model", recording)
    train("sac", timesteps=100, out=tmp_path, eval_freq=50, progress=False, hyperparams_file=hyper)
    assert seen and all(seen)


def test_a_buffer_from_elsewhere_is_not_loaded(tmp_path, hyper):
    run, _ = train("sac", timesteps=60, out=tmp_path, eval_freq=1000, progress=False, hyperparams_file=hyper)
    buffer = run / "checkpoints" / "resume_replay_buffer_60_steps.pkl"
    buffer.write_bytes(buffer.read_bytes() + b"\x00")  # not what the tool wrote
    with pytest.raises(ConfigError, match="not written by flexarm train"):
        train(resume=run, timesteps=100, progress=False)


@pytest.mark.parametrize("kwargs, message", [
    ({"eval_freq": 0}, "--eval-freq must be a positive integer"),
    ({"eval_freq": -5}, "--eval-freq must be a positive integer"),
    ({"threads": 0}, "--threads must be a positive integer"),
    ({"run_name": "../../x"}, "plain folder name"),
    ({"run_name": "/tmp/x"}, "plain folder name"),
    ({"run_name": ".."}, "plain folder name"),
    ({"timesteps": 0}, "--timesteps must be a positive integer"),
    ({"keep_buffers": -1}, "--keep-buffers"),
])
def test_bad_settings_fail_before_any_file(tmp_path, hyper, kwargs, message):
    out = tmp_path / "deep" / "runs"
    with pytest.raises(ConfigError, match=message):
        train("sac", **{"timesteps": 100, "out": out, "progress": False, "hyperparams_file": hyper, **kwargs})
    assert not (tmp_path / "x").exists() and not any((tmp_path / "deep").rglob("*.zip"))


def test_binary_hyperparams_and_unwritable_out(tmp_path):
    binary = tmp_path / "bin.yml"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(ConfigError, match="hyperparameter file"):
        train("sac", timesteps=10, out=tmp_path, progress=False, hyperparams_file=binary)
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ConfigError, match="not a writable folder"):
        train("sac", timesteps=10, out=blocker / "runs", progress=False)


def test_a_run_shorter_than_learning_starts_warns(tmp_path, hyper):
    with pytest.warns(UserWarning, match="before learning starts"):
        train("sac", timesteps=40, out=tmp_path, eval_freq=1000, progress=False, hyperparams_file=hyper)


def test_a_corrupt_run_config_is_a_clear_error(tmp_path):
    run = tmp_path / "r"
    run.mkdir()
    (run / "config.yml").write_text("algo: [unclosed\n")
    with pytest.raises(ConfigError, match="malformed run config"):
        RunFolder(run).read_config()
    (run / "config.yml").write_text("algo: sac\n")
    with pytest.raises(ConfigError, match="no 'env_id'"):
        RunFolder(run).read_config()


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "agents.cli", *args], capture_output=True, text=True, **kw)


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_saves_a_resumable_checkpoint(tmp_path, hyper, signum):
    """Ctrl-C / SIGTERM during training: a resume point (model + full buffer) and the config; exit 128 + signal;
    the run then resumes."""
    out = tmp_path / "runs"
    proc = subprocess.Popen([sys.executable, "-m", "agents.cli", "train", "--algo", "sac", "--hyperparams",
                             str(hyper), "--out", str(out), "--eval-freq", "50", "--timesteps", "1000000",
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()  # the first evaluation: training is under way
    assert line.startswith("eval at"), line + proc.stderr.read()
    time.sleep(0.5)
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, stderr
    assert "Traceback" not in stderr and "resume point" in stderr
    run = RunFolder(out / "sac_FlexArm-v0_0")
    config = run.read_config()
    steps = config["timesteps"]
    assert config["status"] == "interrupted" and steps >= 50
    assert run.checkpoint_path("resume", steps).is_file()
    assert _buffer_size(run.buffer_path(steps)) == steps
    done = cli("train", "--resume", str(run.path), "--timesteps", str(steps + 20), "--no-progress")
    assert done.returncode == 0, done.stderr
    assert run.read_config()["status"] == "finished" and run.read_config()["timesteps"] == steps + 20


@pytest.mark.slow
@pytest.mark.parametrize("args, message", [
    (["train", "--algo", "sac", "--eval-freq", "0"], "--eval-freq must be a positive integer"),
    (["train", "--algo", "sac", "--threads", "0"], "--threads must be a positive integer"),
    (["train", "--algo", "sac", "--name", "../../x"], "plain folder name"),
    (["train", "--resume", "CORRUPT"], "not a readable zip"),
    (["train", "--algo", "ppo", "--resume", "RUN"], "keeps its settings"),
    (["evaluate", "--agent", "sac=PPO_ZIP"], "holds a PPO model, not SAC"),
    (["evaluate", "--agent", "sac=EMPTY_ZIP"], "not an SB3 model file"),
    (["evaluate", "--out", "BLOCKED"], "not a writable folder"),
    (["select", "NOENV"], "no 'env_id'"),
    (["select", "MALFORMED"], "malformed run config"),
])
def test_cli_errors_name_the_problem(tmp_path, args, message):
    import zipfile

    from agents.manifest import PRETRAINED_DIR

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yml").write_text("algo: sac\nenv_id: FlexArm-v0\nseed: 0\nhyperparams: {}\n")
    corrupt = run / "checkpoints" / "resume_5_steps.zip"
    corrupt.write_bytes(b"garbage")
    empty = tmp_path / "empty.zip"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("x", "y")
    (tmp_path / "blocked").write_text("")
    for name, text in (("noenv", "algo: sac\n"), ("malformed", "algo: [\n")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "config.yml").write_text(text)
    subs = {"CORRUPT": str(corrupt), "RUN": str(run), "PPO_ZIP": str(PRETRAINED_DIR / "ppo_residual.zip"),
            "EMPTY_ZIP": str(empty), "BLOCKED": str(tmp_path / "blocked" / "out"), "NOENV": str(tmp_path / "noenv"),
            "MALFORMED": str(tmp_path / "malformed")}
    for key, value in subs.items():
        args = [a.replace(key, value) for a in args]
    if args[0] == "train" and "--out" not in args:
        args += ["--out", str(tmp_path / "out"), "--timesteps", "10"]
    before = sorted(os.listdir(tmp_path))
    result = cli(*args, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr, result.stderr
    assert sorted(os.listdir(tmp_path)) == before or set(os.listdir(tmp_path)) - set(before) <= {"out"}
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())  # no empty run folder


@pytest.mark.slow
def test_a_run_killed_past_its_resume_point_resumes_and_keeps_what_it_wrote(tmp_path, hyper):
    """A session killed hard (SIGKILL, power loss) leaves evaluations and policy checkpoints after its
    newest resume point: resuming from that point moves them aside (nothing deleted) and goes on."""
    run, _ = train("sac", timesteps=200, out=tmp_path, eval_freq=40, progress=False, hyperparams_file=hyper)
    train(resume=run, timesteps=400, eval_freq=40, progress=False)
    # what a kill at step ~400 before the final resume point would leave
    (run / "checkpoints" / "resume_400_steps.zip").unlink()
    (run / "checkpoints" / "resume_replay_buffer_400_steps.pkl").unlink()
    best = hashlib.sha256((run / "best_model.zip").read_bytes()).hexdigest()
    with np.load(run / "evaluations.npz") as d:
        best_return = d["results"].max()
    with pytest.raises(ConfigError, match="newer resume point"):
        train(resume=run / "checkpoints" / "rl_model_80_steps.zip", timesteps=500, progress=False)
    _, config = train(resume=run, timesteps=320, eval_freq=40, progress=False)
    aside = next((run / "abandoned").iterdir())
    assert sorted(p.name for p in aside.glob("rl_model_*")) == [f"rl_model_{s}_steps.zip" for s in (240, 280, 320,
                                                                                                     360, 400)]
    with np.load(aside / "evaluations.npz") as d:
        assert d["timesteps"].tolist() == [240, 280, 320, 360, 400]
    with np.load(run / "evaluations.npz") as d:
        assert d["timesteps"].tolist() == [40, 80, 120, 160, 200, 240, 280, 320]
        replaced = d["results"][5:].max() > best_return
    assert (hashlib.sha256((run / "best_model.zip").read_bytes()).hexdigest() == best) != replaced
    assert config["timesteps"] == 320 and config["sessions"][-1]["set_aside"]["after_step"] == 200
