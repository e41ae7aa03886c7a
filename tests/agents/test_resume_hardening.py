"""Resume keeps the run's settings and is exclusive; run names that cannot be a folder are clear errors."""

import fcntl
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
import yaml

import agents  # noqa: F401
from agents.config import ConfigError
from agents.run_folder import RunFolder, validate_run_name
from agents.train import main as train_main
from agents.train import train

TINY_SAC = {"n_timesteps": 300, "policy": "MlpPolicy", "learning_starts": 50, "batch_size": 32, "buffer_size": 1000,
            "policy_kwargs": {"net_arch": [16, 16]}}
LOCK = ".train.lock"  # the run folder's lock file


@pytest.fixture
def hyper(tmp_path):
    path = tmp_path / "sac.yml"
    path.write_text(yaml.safe_dump({"FlexArm-v0": TINY_SAC}))
    return path


@pytest.fixture
def thread_calls(monkeypatch):
    """The torch thread counts that training sets (recorded, not applied: the test machine's cores are shared)."""
    import torch

    calls = []
    monkeypatch.setattr(torch, "set_num_threads", calls.append)
    return calls


def _timesteps(run):
    with np.load(run / "evaluations.npz") as d:
        return d["timesteps"].tolist()


def _buffers(run):
    return sorted(int(p.name.split("_")[3]) for p in (run / "checkpoints").glob("*.pkl"))


# -- resume restores the run's settings --------------------------------------------------------------
def test_resume_keeps_every_setting_of_the_run(tmp_path, hyper, capsys, thread_calls):
    run, _ = train("sac", timesteps=75, out=tmp_path, eval_freq=25, keep_buffers=0, threads=3, progress=False,
                   hyperparams_file=hyper)
    assert _timesteps(run) == [25, 50, 75] and thread_calls == [3]
    capsys.readouterr()

    assert train_main(["--resume", str(run), "--timesteps", "150", "--no-progress"]) == 0
    out = capsys.readouterr().out
    # evaluations go on every 25 steps, resume points every 5 of them, every buffer kept (keep_buffers 0)
    assert _timesteps(run) == [25, 50, 75, 100, 125, 150]
    assert (run / "checkpoints" / "resume_125_steps.zip").is_file()
    assert _buffers(run) == [75, 125, 150]
    assert thread_calls == [3, 3]
    config = RunFolder(run).read_config()
    last = config["sessions"][-1]
    assert (last["eval_freq"], last["keep_buffers"], last["threads"], last["device"]) == (25, 0, 3, "cpu")
    assert config["seed"] == 0 and config["hyperparams"]["policy_kwargs"]["net_arch"] == [16, 16]
    resuming = [line for line in out.splitlines() if line.startswith("flexarm train: resum")]
    assert len(resuming) == 1, out
    assert str(run) in resuming[0] and "step 75" in resuming[0] and "resume_75_steps.zip" in resuming[0]
    assert "overrides" not in out

    # an explicit setting overrides the run's, and says so
    assert train_main(["--resume", str(run), "--timesteps", "160", "--eval-freq", "40", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert any("--eval-freq 40 overrides the run's 25" in line for line in out.splitlines()), out
    assert _timesteps(run)[-1] == 160 and RunFolder(run).read_config()["sessions"][-1]["eval_freq"] == 40


def test_settings_that_a_resumed_run_keeps_are_still_refused(tmp_path, hyper):
    run, _ = train("sac", timesteps=60, out=tmp_path, eval_freq=1000, progress=False, hyperparams_file=hyper)
    for kwargs, message in (({"seed": 5}, "--seed"), ({"env_kwargs": {"observation_noise": 0.1}}, "--env-kwargs"),
                            ({"hyperparams_file": hyper}, "--hyperparams"), ({"algo": "td3"}, "--algo")):
        with pytest.raises(ConfigError, match=message):
            train(resume=run, timesteps=100, progress=False, **kwargs)


# -- one session at a time --------------------------------------------------------------------------
def _try_lock(path):
    with open(path, "a+") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
        return True


def test_a_run_is_trained_by_one_process_at_a_time(tmp_path, hyper, capsys):
    run = tmp_path / "locked"
    free_while_training = []

    def probe(line):  # called at every evaluation, while the run trains
        free_while_training.append(_try_lock(run / LOCK))

    train("sac", timesteps=60, out=tmp_path, eval_freq=30, progress=False, hyperparams_file=hyper, run_name="locked",
          printer=probe)
    assert free_while_training == [False, False]  # the first session holds the lock
    assert _try_lock(run / LOCK)  # and lets it go when it ends

    with open(run / LOCK, "a+") as held:  # another session is training the run
        fcntl.flock(held.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.seek(0)
        held.truncate()
        held.write(f"{os.getpid()} somehost\n")
        held.flush()
        before = RunFolder(run).read_config()
        code = train_main(["--resume", str(run), "--timesteps", "100", "--no-progress"])
        err = capsys.readouterr().err
        assert code == 2, err
        assert "another process" in err and str(os.getpid()) in err and str(run) in err, err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1
        assert RunFolder(run).read_config() == before

    # a process killed while holding the lock does not block the run
    holder = subprocess.Popen([sys.executable, "-c", "import fcntl, sys, time\n"
                               f"fh = open({str(run / LOCK)!r}, 'a+')\n"
                               "fcntl.flock(fh.fileno(), fcntl.LOCK_EX)\nprint('held', flush=True)\ntime.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    assert not _try_lock(run / LOCK)
    holder.send_signal(signal.SIGKILL)
    holder.wait(10)
    assert train_main(["--resume", str(run), "--timesteps", "100", "--no-progress"]) == 0
    assert RunFolder(run).read_config()["timesteps"] == 100
    assert _try_lock(run / LOCK)


# -- run names -------------------------------------------------------------------------------------------
def test_a_300_character_name_is_a_clear_error(tmp_path, hyper, capsys):
    out = tmp_path / "runs"
    code = train_main(["--algo", "sac", "--name", "x" * 300, "--out", str(out), "--hyperparams", str(hyper),
                       "--timesteps", "10", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "--name" in err and "300" in err and "at most 200" in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("name", ["a\nb", "tab\there", "esc\x1b[31m", "del\x7f", "ne\x85l", "line\u2028sep",
                                  "bidi\u202eexe.txt", "zero\u200bwidth"])
def test_names_with_control_characters_are_refused(name):
    with pytest.raises(ConfigError, match="--name .*control character"):
        validate_run_name(name)


def test_long_names_count_bytes_and_the_limit_itself_is_fine():
    assert validate_run_name("x" * 200) == "x" * 200
    assert validate_run_name("é" * 100) == "é" * 100
    for name in ("x" * 201, "é" * 101):
        with pytest.raises(ConfigError, match="at most 200"):
            validate_run_name(name)
    for name in ("sac_FlexArm-v0_0", "run 1", "ünïcode-名前"):
        assert validate_run_name(name) == name


def test_a_name_with_a_newline_is_refused_by_the_cli(tmp_path, hyper, capsys):
    out = tmp_path / "runs"
    code = train_main(["--algo", "sac", "--name", "two\nlines", "--out", str(out), "--hyperparams", str(hyper),
                       "--timesteps", "10", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "--name" in err and "'two\\nlines'" in err and len(err.strip().splitlines()) == 1
    assert not out.exists() or not any(out.iterdir())
