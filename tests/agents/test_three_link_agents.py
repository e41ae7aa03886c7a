"""The agents' tools on every arm: the arms read from the registry, and the three-link arm through
evaluate, train, compare and the sweep's configuration."""

import csv
import json
import math

import gymnasium as gym
import numpy as np
import pytest
import yaml

import agents  # noqa: F401 - registers FlexArm3Residual-v1
import flexarm_env  # noqa: F401
from agents.config import ConfigError
from agents.env_ids import ARM_ENV_IDS, ARMS, ENV_IDS, arm_of_id, horizon_of, residual_id_of
from agents.evaluate import ARM_CASES, CASE_ARMS, CASES, evaluate, reach_goals
from agents.policies import CONTROLLER_ARMS, CONTROLLER_NAMES, controller_spec
from agents.residual import RESIDUAL_ENVS


def test_the_arm_of_every_env_id_comes_from_the_registry():
    assert ARMS == ("one-link", "two-link", "three-link")
    assert ARM_ENV_IDS == {"one-link": "FlexArm-v0", "two-link": "FlexArm2-v0", "three-link": "FlexArm3-v0"}
    expected = {"FlexArm-v0": "one-link", "FlexArmResidual-v0": "one-link", "FlexArmTargets-v0": "one-link",
                "FlexArmUnmodelled-v0": "one-link", "FlexArmTargetsUnmodelled-v0": "one-link",
                "FlexArm2-v0": "two-link", "FlexArm2Goals-v0": "two-link", "FlexArm2Residual-v1": "two-link",
                "FlexArm3-v0": "three-link", "FlexArm3Residual-v1": "three-link"}
    assert {e: arm_of_id(e) for e in expected} == expected
    for arm in ("two-link", "three-link"):  # the registration and the env agree
        assert gym.make(ARM_ENV_IDS[arm]).unwrapped.config.arm == arm
    for bad in ("CartPole-v1", "NoSuchEnv-v0"):
        with pytest.raises(ValueError):
            arm_of_id(bad)
    # what an agent may train on: each arm's env, then its residual envs
    assert ENV_IDS == ("FlexArm-v0", "FlexArmResidual-v0", "FlexArm2-v0", "FlexArm2Residual-v1", "FlexArm3-v0",
                       "FlexArm3Residual-v1")
    assert set(RESIDUAL_ENVS) <= set(ENV_IDS)
    assert residual_id_of("FlexArm3-v0") == residual_id_of("FlexArm3Residual-v1") == "FlexArm3Residual-v1"
    assert residual_id_of("FlexArm-v0") == "FlexArmResidual-v0"
    with pytest.raises(ValueError, match="no residual env"):
        residual_id_of("FlexArmTargets-v0")
    assert horizon_of("one-link") == 3.0 and horizon_of("two-link") == 8.0 and horizon_of("three-link") == 10.0


def test_every_arm_has_its_cases_and_controllers():
    assert ARM_CASES["two-link"].cases == ("two_link", "two_link_goals")
    assert ARM_CASES["three-link"].cases == ("three_link", "three_link_goals")
    assert ARM_CASES["one-link"].nominal == "nominal" and ARM_CASES["three-link"].nominal == "three_link"
    assert ARM_CASES["three-link"].joints == ("shoulder", "elbow", "wrist")
    assert ARM_CASES["three-link"].title == "FlexArm3-v0 (shoulder solid, elbow dashed, wrist dotted)"
    assert ARM_CASES["two-link"].title == "FlexArm2-v0 (shoulder solid, elbow dashed)"
    assert {c for c, a in CASE_ARMS.items() if a == "three-link"} == {"three_link", "three_link_goals"}
    # the two-link cases as they have always been: (0, 0) -> (90, 45) deg, six goals of numpy seed 14
    ((kwargs, nominal, seeds),) = CASES["two_link"]
    assert kwargs == {} and seeds == [0]
    assert nominal == {"target": (90 * math.pi / 180, 45 * math.pi / 180), "initial": (0.0, 0.0)}
    old_goals = tuple(tuple(round(float(v), 4) for v in g)
                      for g in np.random.default_rng(14).uniform(-math.pi / 2, math.pi / 2, (6, 2)))
    assert [o["target"] for _, o, _ in CASES["two_link_goals"]] == list(old_goals)
    # the three-link ones: the arm's default target from rest, six goals of three joints in +-90 deg
    ((_, nominal, _),) = CASES["three_link"]
    config = gym.make("FlexArm3-v0").unwrapped.config
    assert nominal == {"target": tuple(config.task.target), "initial": (0.0, 0.0, 0.0)}
    goals = [o["target"] for _, o, _ in CASES["three_link_goals"]]
    assert goals == list(reach_goals(3)) and len(goals) == 6
    assert all(len(g) == 3 and all(abs(v) <= math.pi / 2 for v in g) for g in goals)
    assert all(o["initial"] == (0.0, 0.0, 0.0) for _, o, _ in CASES["three_link_goals"])
    # one policy name per (chain arm, chain controller), on the arm's env
    for arm in ("two-link", "three-link"):
        prefix = arm.replace("-", "_")
        for c in ("pd", "fl", "composite"):
            assert CONTROLLER_ARMS[f"{prefix}_{c}"] == (arm, c)
            assert controller_spec(f"{prefix}_{c}").env_id == ARM_ENV_IDS[arm]
    assert {"fl", "composite", "pd", "zv", "zvd", "time_optimal", "nmpc"} <= set(CONTROLLER_NAMES)
    assert controller_spec("pd").env_id == "FlexArm-v0"


def test_a_controller_on_the_three_link_arm_through_evaluate():
    rows, series = evaluate([controller_spec("three_link_pd")], ["three_link"])
    (row,) = rows
    assert row["policy"] == "three_link_pd" and row["case"] == "three_link"
    assert row["variant"] == "target (45, 30, 30) deg"
    joints = ("shoulder", "elbow", "wrist")
    for j in joints:
        assert f"{j}_settling_time" in row and f"{j}_peak_tip_deflection" in row
    assert row["peak_tip_deflection"] == pytest.approx(max(row[f"{j}_peak_tip_deflection"] for j in joints))
    assert row["peak_tip_deflection"] > 0 and math.isfinite(row["episode_return"])
    finite = [row[f"{j}_settling_time"] for j in joints if math.isfinite(row[f"{j}_settling_time"])]
    assert row["settling_time"] >= max(finite, default=0.0) - 1e-12
    run = series["three_link"]["target (45, 30, 30) deg"]["three_link_pd"]
    assert run["angles"].shape[1] == 3 and run["joints"] == joints
    assert len(run["t"]) == gym.spec("FlexArm3-v0").max_episode_steps + 1  # the whole 10 s episode
    # the two-link arm keeps exactly its columns: no wrist
    rows, _ = evaluate([controller_spec("two_link_pd")], ["two_link"])
    assert not any(k.startswith("wrist_") for k in rows[0]) and "elbow_settling_time" in rows[0]


def test_flexarm_evaluate_draws_the_three_link_case(tmp_path, capsys):
    from agents.evaluate import main

    assert main(["--controllers", "three_link_pd", "--cases", "three_link", "--out", str(tmp_path)]) == 0
    assert "three_link_pd" in capsys.readouterr().out
    with open(tmp_path / "metrics.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))
    assert row["case"] == "three_link" and "wrist_settling_time" in row
    pytest.importorskip("matplotlib")
    assert (tmp_path / "three_link.png").is_file()


def test_train_takes_any_env_id(tmp_path, capsys):
    from agents.train import env_id_of, main

    assert env_id_of(None, False) == "FlexArm-v0" and env_id_of(None, True) == "FlexArmResidual-v0"
    assert env_id_of("FlexArm3-v0", False) == "FlexArm3-v0"
    assert env_id_of("FlexArm3-v0", True) == "FlexArm3Residual-v1"
    assert env_id_of("FlexArm2-v0", True) == "FlexArm2Residual-v1"
    with pytest.raises(ConfigError, match="unknown env id"):
        env_id_of("FlexArm9-v0", False)
    hyper = tmp_path / "ppo.yml"
    hyper.write_text(yaml.safe_dump({"FlexArm3-v0": {
        "n_timesteps": 128, "policy": "MlpPolicy", "n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1,
        "policy_kwargs": {"net_arch": [8]}}}))
    status = main(["--algo", "ppo", "--env", "FlexArm3-v0", "--timesteps", "128", "--eval-freq", "1000000",
                   "--hyperparams", str(hyper), "--out", str(tmp_path / "runs"), "--no-progress"])
    out = capsys.readouterr().out
    assert status == 0, out
    run = json.loads(out.strip().splitlines()[-1])["run"]
    config = yaml.safe_load(open(f"{run}/config.yml"))
    assert config["env_id"] == "FlexArm3-v0" and config["algo"] == "ppo"
    from agents.policies import agent_spec

    spec = agent_spec(f"{run}/model.zip")
    assert spec.env_id == "FlexArm3-v0" and not spec.name.endswith("+residual")


def test_train_refuses_an_unknown_env(tmp_path, capsys):
    from agents.train import main

    with pytest.raises(SystemExit) as e:
        main(["--algo", "sac", "--env", "FlexArm9-v0", "--out", str(tmp_path)])
    assert e.value.code == 2
    assert "FlexArm3-v0" in capsys.readouterr().err  # argparse names the choices


def _config(**overrides):
    from agents.sweep.config import parse_sweep_config

    raw = {"name": "t", "algos": ["sac"], "seeds": [0], "env_ids": ["FlexArm3-v0", "FlexArm3Residual-v1"],
           "controllers": ["three_link_composite"], "hyperparams": {"sac": {"n_timesteps": 100}}}
    raw.update(overrides)
    return parse_sweep_config(raw, "test")


def test_a_three_link_sweep():
    from agents.sweep.config import ENV_SHORT
    from agents.sweep.trial import UNSETTLED_SCORE, score, unsettled_score

    assert ENV_SHORT == {"FlexArm-v0": "scratch", "FlexArmResidual-v0": "residual",
                         "FlexArm2-v0": "two_link_scratch", "FlexArm2Residual-v1": "two_link_residual",
                         "FlexArm3-v0": "three_link_scratch", "FlexArm3Residual-v1": "three_link_residual"}
    config = _config()
    assert config.cases == ("three_link",)  # the arm's nominal case by default
    assert [r.name.split("_")[1:3] for r in config.runs()] == [["three", "link"]] * 2
    assert _config(cases=["three_link_goals"]).cases == ("three_link", "three_link_goals")
    with pytest.raises(ConfigError, match="mixes the two-link and the three-link arm"):
        _config(env_ids=["FlexArm2-v0", "FlexArm3-v0"])
    with pytest.raises(ConfigError, match="not of the arm"):
        _config(cases=["two_link"])
    with pytest.raises(ConfigError, match="not of the arm"):
        _config(controllers=["two_link_composite"])
    assert UNSETTLED_SCORE == 6.0 == unsettled_score("one-link")
    assert unsettled_score("two-link") == 16.0 and unsettled_score("three-link") == 20.0
    row = {"case": "three_link", "settling_time": math.inf, "peak_tip_deflection": 0.01, "episode_return": -1.0,
           "torque_chatter": 0.0, "torque_chatter_episode": 0.0}
    assert score([row])["settling_score"] == 20.0


def test_the_report_names_the_arms_nominal_move():
    from agents.sweep.report import nominal_text

    assert nominal_text(["nominal", "payload"]) == "the nominal step (0 to 90 deg, 0.1 kg)"
    assert nominal_text(["two_link", "two_link_goals"]) == "the nominal move ((0, 0) to (90, 45) deg)"
    assert nominal_text(["three_link"]) == "the nominal move ((0, 0, 0) to (45, 30, 30) deg)"


def test_compare_takes_every_chain_arm(tmp_path, capsys, monkeypatch):
    from agents import compare, compare_chain

    assert compare.ARMS == ("one-link", "two-link", "three-link")
    calls = []

    def fake_main_chain(out, arm):
        calls.append(arm)
        return 0

    monkeypatch.setattr(compare, "main_chain", fake_main_chain)
    assert compare.main(["--arm", "three-link", "--out", str(tmp_path)]) == 0 and calls == ["three-link"]
    with pytest.raises(SystemExit) as e:
        compare.main(["--arm", "three-link", "--dt", "0.002", "--out", str(tmp_path)])
    assert e.value.code == 2
    assert "the three-link one runs FlexArm3-v0's own settings" in capsys.readouterr().err
    # the outputs are named after the arm, one column per joint
    series = {"time": np.array([0.0, 0.01]), "joint_angles": np.zeros((2, 3)), "tip_deflections": np.zeros((2, 3)),
              "torques": np.zeros((2, 3)), "joints": ("shoulder", "elbow", "wrist")}
    joint = {"settling_time": 1.0, "overshoot": 0.0, "peak_tip_deflection": 0.0, "peak_torque": 0.0}
    metrics = {"joints": [joint] * 3, "settling_time": 1.0, "episode_return": -1.0}
    files = compare_chain.write_chain_outputs(tmp_path, {"pd": (series, metrics, "joint PD")}, "three-link")
    assert files[:2] == ["three_link_metrics.csv", "three_link_timeseries.csv"]
    with open(tmp_path / "three_link_timeseries.csv", newline="") as f:
        assert next(csv.reader(f)) == ["controller", "t", "shoulder_angle", "elbow_angle", "wrist_angle", "link1_tip",
                                       "link2_tip", "link3_tip", "shoulder_torque", "elbow_torque", "wrist_torque"]
    with open(tmp_path / "three_link_metrics.csv", newline="") as f:
        assert [r[1] for r in list(csv.reader(f))[1:]] == ["shoulder", "elbow", "wrist"]
    assert "shoulder / elbow / wrist settle [s]" in compare_chain.format_table({"pd": (series, metrics, "joint PD")})


@pytest.mark.slow
def test_flexarm_compare_runs_the_three_link_arm(tmp_path, capsys):
    from agents.compare import main

    assert main(["--arm", "three-link", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("FlexArm3-v0: from rest at (0, 0, 0) to (45, 30, 30) degrees, |tau| <= (0.3, 0.15, 0.05) "
                          "N m, 10 s")
    assert (tmp_path / "three_link_metrics.csv").is_file() and (tmp_path / "three_link_timeseries.csv").is_file()
