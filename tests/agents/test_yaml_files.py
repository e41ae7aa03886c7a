"""Every YAML file flexarm reads (hyperparameters, the agent manifest, a runtime env, sweep
configs) goes through one reader with limits: an alias bomb, deep nesting or an oversize file
is one ConfigError line, at once."""

import time

import pytest

from agents.config import MAX_HYPERPARAMS_BYTES, ConfigError, load_hyperparams
from agents.manifest import load_manifest
from agents.sweep.cli import load_runtime_env
from agents.yaml_files import MAX_DEPTH, MAX_NODES, read_yaml_file


def alias_bomb(levels: int = 18) -> str:
    lines = ["a0: &a0 [x, x]"]
    lines += [f"a{k}: &a{k} [*a{k - 1}, *a{k - 1}]" for k in range(1, levels)]
    return "\n".join(lines) + "\n"  # 2**levels values once expanded


def nested(depth: int) -> str:
    return "[" * depth + "]" * depth


HOSTILE = {"alias bomb": (alias_bomb(), f"more than {MAX_NODES} values"),
           "deep nesting": (nested(MAX_DEPTH + 5), f"nested more than {MAX_DEPTH} deep"),
           "recursive alias": ("a: &a [x, *a]\n", "inside its own anchor")}


@pytest.mark.parametrize("name", list(HOSTILE))
def test_hyperparameter_files_are_read_with_limits(tmp_path, name):
    text, says = HOSTILE[name]
    path = tmp_path / "sac.yml"
    path.write_text(text)
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=says):
        load_hyperparams("sac", "FlexArm-v0", path)
    assert time.perf_counter() - start < 1.0


@pytest.mark.parametrize("name", list(HOSTILE))
def test_the_agent_manifest_and_a_runtime_env_are_read_with_limits(tmp_path, name):
    text, says = HOSTILE[name]
    (tmp_path / "manifest.yml").write_text(text)
    with pytest.raises(ConfigError, match=says):
        load_manifest(tmp_path)
    (tmp_path / "runtime.yml").write_text(text)
    with pytest.raises(ConfigError, match=says):
        load_runtime_env(str(tmp_path / "runtime.yml"))


def test_an_oversize_hyperparameter_file_is_refused(tmp_path):
    path = tmp_path / "sac.yml"
    path.write_text("FlexArm-v0:\n  learning_rate: 0.001\n" + "#" * MAX_HYPERPARAMS_BYTES + "\n")
    with pytest.raises(ConfigError, match=f"more than the {MAX_HYPERPARAMS_BYTES} bytes"):
        load_hyperparams("sac", "FlexArm-v0", path)


def test_plain_files_read_as_before(tmp_path):
    path = tmp_path / "sac.yml"
    path.write_text("FlexArm-v0:\n  learning_rate: 3e-4\n  policy_kwargs: {net_arch: [16, 16]}\n")
    assert load_hyperparams("sac", "FlexArm-v0", path) == {"learning_rate": 3e-4,
                                                           "policy_kwargs": {"net_arch": [16, 16]}}
    assert read_yaml_file(path, "file") == {"FlexArm-v0": {"learning_rate": 3e-4,
                                                          "policy_kwargs": {"net_arch": [16, 16]}}}
