"""Agent files are data: loading one runs no code from it, and it says which env it acts on."""

import base64
import json
import os
import pickle
import zipfile

import gymnasium as gym
import numpy as np
import pytest

import agents  # noqa: F401
from agents.manifest import PRETRAINED_DIR, load_manifest
from agents.model_files import ModelFileError, describe, load_agent, read_metadata
from agents.policies import parse_agent

SAC_ZIP = PRETRAINED_DIR / "sac.zip"
RESIDUAL_ZIP = PRETRAINED_DIR / "sac_residual.zip"
PPO_ZIP = PRETRAINED_DIR / "ppo_residual.zip"


class _Touch:
    """A pickle that, when loaded, creates a file: the attack of a crafted model file."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def _rewrite(src, dst, data=None, members=None):
    """Copy an SB3 zip, with its data JSON changed by ``data(d)`` and members replaced/added."""
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for info in z.infolist():
            content = z.read(info.filename)
            if members and info.filename in members:
                continue
            if info.filename == "data" and data is not None:
                d = json.loads(content)
                data(d)
                content = json.dumps(d).encode()
            out.writestr(info, content)
        for name, content in (members or {}).items():
            out.writestr(name, content)
    return dst


def _serialized(obj):
    return {":type:": "<class 'x'>", ":serialized:": base64.b64encode(pickle.dumps(obj)).decode()}


@pytest.fixture
def marker(tmp_path):
    return tmp_path / "PWNED"


@pytest.mark.parametrize("key", ["extra_entry", "observation_space", "policy_class", "lr_schedule"])
def test_a_crafted_data_entry_is_never_unpickled(tmp_path, marker, key):
    def inject(d):
        d[key] = _serialized(_Touch(marker)) if key == "extra_entry" else {**d[key], **_serialized(_Touch(marker))}

    evil = _rewrite(SAC_ZIP, tmp_path / "evil.zip", data=inject)
    env = gym.make("FlexArm-v0")
    if key == "extra_entry":  # an entry a flexarm agent does not have: refused, named
        with pytest.raises(ModelFileError, match="extra_entry"):
            load_agent(evil, env, env_id="FlexArm-v0")
    else:  # an entry the loader supplies itself: the file's pickle is not read
        load_agent(evil, env, env_id="FlexArm-v0")
    assert not marker.exists()


def test_trust_model_file_restores_the_full_load(tmp_path, marker):
    evil = _rewrite(SAC_ZIP, tmp_path / "evil.zip", data=lambda d: d.update(extra_entry=_serialized(_Touch(marker))))
    load_agent(evil, gym.make("FlexArm-v0"), env_id="FlexArm-v0", trust_model_file=True)
    assert marker.exists()  # the documented risk of --trust-model-file


def test_weights_that_are_not_plain_tensors_are_refused(tmp_path, marker):
    import io

    import torch

    buf = io.BytesIO()
    torch.save({"x": _Touch(marker)}, buf)
    evil = _rewrite(SAC_ZIP, tmp_path / "evil.zip", members={"pytorch_variables.pth": buf.getvalue()})
    with pytest.raises(ModelFileError, match="pytorch_variables.pth is not plain weights"):
        load_agent(evil, gym.make("FlexArm-v0"))
    assert not marker.exists()


@pytest.mark.parametrize("path", [SAC_ZIP, RESIDUAL_ZIP, PPO_ZIP], ids=lambda p: p.name)
def test_safe_load_acts_exactly_as_sb3s_full_load(path):
    from stable_baselines3 import PPO, SAC

    algo, env_id, _, _ = describe(path)
    env = gym.make(env_id)
    safe = load_agent(path, env).model
    full = {"sac": SAC, "ppo": PPO}[algo].load(path, device="cpu")
    obs = np.random.default_rng(0).uniform(-1, 1, (64, *env.observation_space.shape)).astype(np.float32)
    assert np.array_equal(safe.predict(obs, deterministic=True)[0], full.predict(obs, deterministic=True)[0])


def test_every_shipped_agent_says_its_env():
    for entry in load_manifest():
        meta = read_metadata(entry["path"])
        assert meta["env_id"] == entry["env_id"] and meta["algo"] == entry["algo"]


def test_a_residual_agent_is_not_evaluated_on_the_plain_env():
    with pytest.raises(ModelFileError, match="trained on FlexArmResidual-v0"):
        parse_agent(f"sac={RESIDUAL_ZIP}@FlexArm-v0")
    with pytest.raises(ModelFileError, match="trained on FlexArmResidual-v0"):
        load_agent(RESIDUAL_ZIP, gym.make("FlexArm-v0"), env_id="FlexArm-v0")
    assert parse_agent(f"sac={RESIDUAL_ZIP}").env_id == "FlexArmResidual-v0"  # read from the file
    assert parse_agent(str(RESIDUAL_ZIP)).algo == "sac"


def test_the_algorithm_is_read_from_the_file():
    with pytest.raises(ModelFileError, match="holds a PPO model, not SAC"):
        parse_agent(f"sac={PPO_ZIP}")


def test_a_model_for_another_observation_is_refused():
    env = gym.make("FlexArm-v0", n_modes=3)
    with pytest.raises(ModelFileError, match="observation_space"):
        load_agent(SAC_ZIP, env)


@pytest.mark.parametrize("content, message", [
    (b"\x00\x01 not a zip", "not a readable zip"),
    (None, "not an SB3 model file"),
])
def test_files_that_are_not_models_get_a_clear_error(tmp_path, content, message):
    path = tmp_path / "x.zip"
    if content is None:
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("readme.txt", "hello")
    else:
        path.write_bytes(content)
    with pytest.raises(ModelFileError, match=message):
        load_agent(path, gym.make("FlexArm-v0"), env_id="FlexArm-v0")


def test_metadata_of_a_run_folder_file_comes_from_its_config(tmp_path):
    """A file without flexarm.json (older runs) is described by its run's config.yml."""
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    with zipfile.ZipFile(RESIDUAL_ZIP) as z, zipfile.ZipFile(run / "checkpoints" / "rl_model_5_steps.zip", "w") as o:
        for info in z.infolist():
            if info.filename != "flexarm.json":
                o.writestr(info, z.read(info.filename))
    (run / "config.yml").write_text("algo: sac\nenv_id: FlexArmResidual-v0\n")
    algo, env_id, _, source = describe(run / "checkpoints" / "rl_model_5_steps.zip")
    assert (algo, env_id) == ("sac", "FlexArmResidual-v0") and source.endswith("config.yml")
    assert os.path.basename(source) == "config.yml"


def test_select_runs_no_code_from_a_checkpoint(tmp_path, marker, capsys):
    from agents.select import rank_checkpoints

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yml").write_text("algo: sac\nenv_id: FlexArm-v0\n")
    _rewrite(SAC_ZIP, run / "checkpoints" / "rl_model_10_steps.zip",
             data=lambda d: d.update(extra_entry=_serialized(_Touch(marker))))
    rows = rank_checkpoints(run)
    assert [r["checkpoint"] for r in rows] == ["composite control"]  # the crafted file is skipped, named
    assert "extra_entry" in capsys.readouterr().err and not marker.exists()
