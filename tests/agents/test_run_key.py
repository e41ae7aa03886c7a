"""The run key that signs replay buffers: private, created once, and each signature tied to its run and file."""

import hashlib
import hmac
import json
import multiprocessing
import os
import shutil
import stat
import threading

import pytest
import yaml

import agents  # noqa: F401
from agents import run_folder
from agents.config import ConfigError
from agents.run_folder import RunFolder
from agents.train import main as train_main
from agents.train import train

TINY_SAC = {"n_timesteps": 300, "policy": "MlpPolicy", "learning_starts": 50, "batch_size": 32, "buffer_size": 1000,
            "policy_kwargs": {"net_arch": [16, 16]}}


@pytest.fixture
def home(tmp_path, monkeypatch):
    """A config home of the test's own, with no key in it yet; returns the key's path."""
    config = tmp_path / "config"
    config.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(config))
    return config / "flexarm" / "run-key"


def _write_key(path, data=b"k" * 32, mode=0o600):
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    path.write_bytes(data)
    os.chmod(path, mode)
    return data


# -- the key file ------------------------------------------------------------------------------
def test_a_new_key_is_private_complete_and_kept(home):
    key = run_folder._key()
    assert len(key) == 32 and home.read_bytes() == key
    assert stat.S_IMODE(home.stat().st_mode) == 0o600
    assert stat.S_IMODE(home.parent.stat().st_mode) == 0o700
    assert sorted(p.name for p in home.parent.iterdir()) == ["run-key"]  # no temporary file left
    assert run_folder._key() == key  # read, not made again


def test_a_symlinked_key_is_refused(home, tmp_path):
    real = tmp_path / "elsewhere"
    real.write_bytes(b"s" * 32)
    os.chmod(real, 0o600)
    home.parent.mkdir(parents=True, mode=0o700)
    home.symlink_to(real)
    with pytest.raises(ConfigError, match="symlink") as e:
        run_folder._key()
    assert str(home) in str(e.value)
    assert home.is_symlink() and real.read_bytes() == b"s" * 32  # nothing replaced


@pytest.mark.parametrize("mode", [0o644, 0o602, 0o640, 0o620, 0o604], ids=lambda m: f"{m:04o}")
def test_a_key_other_users_can_read_or_write_is_refused(home, mode):
    data = _write_key(home, mode=mode)
    with pytest.raises(ConfigError, match=f"{mode:04o}") as e:
        run_folder._key()
    assert str(home) in str(e.value) and "group or other" in str(e.value)
    assert home.read_bytes() == data and stat.S_IMODE(home.stat().st_mode) == mode  # not touched


def test_a_key_of_another_user_is_refused(home, monkeypatch):
    _write_key(home)
    mine = os.geteuid()
    monkeypatch.setattr(os, "geteuid", lambda: mine + 1)
    monkeypatch.setattr(os, "getuid", lambda: mine + 1)
    with pytest.raises(ConfigError, match="owned by") as e:
        run_folder._key()
    assert str(home) in str(e.value)


def test_a_short_key_is_refused_not_overwritten(home):
    _write_key(home, data=b"short")
    with pytest.raises(ConfigError, match="5 bytes") as e:
        run_folder._key()
    assert str(home) in str(e.value)
    assert home.read_bytes() == b"short"


def test_concurrent_first_creations_agree_on_one_key_threads(home, monkeypatch):
    """Every thread makes its key at the same moment (the key file absent for all): one wins, all use it."""
    n = 6
    barrier = threading.Barrier(n, timeout=5)
    real = run_folder.secrets.token_bytes

    def in_step(nbytes=None):
        try:
            barrier.wait()
        except threading.BrokenBarrierError:
            pass
        return real(nbytes)

    monkeypatch.setattr(run_folder.secrets, "token_bytes", in_step)
    keys, errors = [], []

    def first_run():
        try:
            keys.append(run_folder._key())
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=first_run) for _ in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert not errors, errors
    assert len(keys) == n and len(set(keys)) == 1
    assert home.read_bytes() == keys[0]
    assert sorted(p.name for p in home.parent.iterdir()) == ["run-key"]


def _key_in_process(barrier, queue):
    barrier.wait()
    queue.put(run_folder._key().hex())


def test_concurrent_first_creations_agree_on_one_key_processes(home):
    ctx = multiprocessing.get_context("fork")
    n = 4
    barrier, queue = ctx.Barrier(n), ctx.Queue()
    procs = [ctx.Process(target=_key_in_process, args=(barrier, queue)) for _ in range(n)]
    for p in procs:
        p.start()
    keys = [queue.get(timeout=20) for _ in range(n)]
    for p in procs:
        p.join(10)
        assert p.exitcode == 0
    assert len(set(keys)) == 1 and home.read_bytes().hex() == keys[0]


# -- signatures: of this run, of this file ----------------------------------------------------------
def _run(path, run_id="r" * 32):
    (path / "checkpoints").mkdir(parents=True)
    config = {"algo": "sac", "env_id": "FlexArm-v0"}
    if run_id is not None:
        config["run_id"] = run_id
    (path / "config.yml").write_text(yaml.safe_dump(config))
    return RunFolder(path)


def _buffer(run, steps=60, data=b"pretend pickle"):
    path = run.buffer_path(steps)
    path.write_bytes(data)
    return path


def _table(run):
    return json.loads((run.path / "signatures.json").read_text())


def test_a_buffer_signed_in_one_run_is_refused_in_another(tmp_path, home):
    a, b = _run(tmp_path / "a", "a" * 32), _run(tmp_path / "b", "b" * 32)
    buffer = _buffer(a)
    a.sign(buffer)
    a.verify(buffer)  # its own run takes it
    copied = b.buffer_path(60)
    shutil.copyfile(buffer, copied)
    (b.path / "signatures.json").write_text(json.dumps(_table(a)))
    with pytest.raises(ConfigError, match="another run") as e:
        b.verify(copied)
    assert str(copied) in str(e.value)


def test_a_renamed_buffer_is_refused(tmp_path, home):
    run = _run(tmp_path / "a")
    buffer = _buffer(run, 60)
    run.sign(buffer)
    renamed = run.buffer_path(120)
    buffer.rename(renamed)
    table = _table(run)
    table[renamed.name] = table.pop(buffer.name)
    (run.path / "signatures.json").write_text(json.dumps(table))
    with pytest.raises(ConfigError, match="renamed") as e:
        run.verify(renamed)
    assert str(renamed) in str(e.value)


def test_a_run_without_a_run_id_is_refused_with_what_to_do(tmp_path, home):
    """An older run: its buffers' signatures cover their bytes only; they are not taken on trust."""
    run = _run(tmp_path / "old", run_id=None)
    buffer = _buffer(run)
    old = hmac.new(run_folder._key(), buffer.read_bytes(), hashlib.sha256).hexdigest()
    (run.path / "signatures.json").write_text(json.dumps({buffer.name: old}))
    with pytest.raises(ConfigError, match="--trust-model-file") as e:
        run.verify(buffer)
    assert "older" in str(e.value) and str(buffer) in str(e.value)


def test_a_buffer_copied_from_another_run_is_refused_on_resume(tmp_path, capsys):
    hyper = tmp_path / "sac.yml"
    hyper.write_text(yaml.safe_dump({"FlexArm-v0": TINY_SAC}))
    a, _ = train("sac", timesteps=60, seed=1, out=tmp_path, eval_freq=1000, progress=False, hyperparams_file=hyper,
                 run_name="a")
    b, _ = train("sac", timesteps=60, seed=1, out=tmp_path, eval_freq=1000, progress=False, hyperparams_file=hyper,
                 run_name="b")
    name = "resume_replay_buffer_60_steps.pkl"
    shutil.copyfile(a / "checkpoints" / name, b / "checkpoints" / name)
    table = json.loads((b / "signatures.json").read_text())
    table[name] = json.loads((a / "signatures.json").read_text())[name]
    (b / "signatures.json").write_text(json.dumps(table))
    code = train_main(["--resume", str(b), "--timesteps", "100", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert str(b / "checkpoints" / name) in err and "Traceback" not in err
    assert RunFolder(b).read_config()["timesteps"] == 60
