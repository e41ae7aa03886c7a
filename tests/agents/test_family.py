"""Agents on the task family: the residual env's base and smoothness term, the interface an
agent keeps across evaluation cases, the cases pinned, the scores the sweep tables show."""

import math

import gymnasium as gym
import numpy as np
import pytest
import yaml

import agents  # noqa: F401
from agents.evaluate import CASES, NOMINAL, TARGETS, evaluate
from agents.policies import agent_spec, case_env_kwargs, interface_kwargs
from agents.residual import make_residual_env
from agents.sweep.report import format_markdown, table_rows
from agents.sweep.trial import score
from agents.train import train
from controllers import make_controller
from flexarm_env.envs import TASK_FAMILY, UNMODELLED_MODES


def _torques(env, policy=None, steps=80):
    obs, _ = env.reset(seed=0)
    out, state, start = [], None, np.ones(1, dtype=bool)
    for _ in range(steps):
        if policy is None:
            action = np.zeros(1, dtype=np.float32)
        else:
            action, state = policy.predict(obs, state=state, episode_start=start)
            start = np.zeros(1, dtype=bool)
        obs, _, _, _, info = env.step(action)
        out.append(info["torque"])
    return np.array(out)


def test_a_residual_agent_at_zero_is_its_base_controller():
    plain = gym.make("FlexArm-v0")
    for base in ("zvd", "composite"):
        residual = make_residual_env(base=base)
        assert np.allclose(_torques(residual), _torques(plain, make_controller(base, plain)), rtol=0, atol=1e-5)
    with pytest.raises(ValueError, match="base must be one of"):
        make_residual_env(base="lqr")


def test_the_action_rate_and_residual_terms():
    plain = make_residual_env(base="zvd")
    smooth = make_residual_env(base="zvd", action_rate_weight=0.5, residual_weight=0.25)
    plain.reset(seed=0)
    smooth.reset(seed=0)
    last = 0.0
    for a in (0.4, -0.6, -0.6, 1.0, 3.0):  # 3.0 is clipped to 1 like the torque
        _, r0, _, _, i0 = plain.step(np.array([a], dtype=np.float32))
        _, r1, _, _, i1 = smooth.step(np.array([a], dtype=np.float32))
        expected = -0.5 * (min(a, 1.0) - last) ** 2
        last = min(a, 1.0)
        assert i1["reward_action_rate"] == pytest.approx(expected)
        assert i1["reward_residual"] == pytest.approx(-0.25 * last**2)
        assert r1 == pytest.approx(r0 + expected - 0.25 * last**2)
        assert i0["reward_action_rate"] == 0.0 and i0["reward_residual"] == 0.0
    for bad in (-1.0, math.nan, True, "0.1"):
        for name in ("action_rate_weight", "residual_weight"):
            with pytest.raises(ValueError, match=name):
                make_residual_env(**{name: bad})


def test_observing_the_base_and_the_time():
    import warnings

    from stable_baselines3.common.env_checker import check_env

    env = make_residual_env(base="zvd", observe_base=True, **TASK_FAMILY)
    inner = env.env.observation_space
    assert env.observation_space.shape == (inner.shape[0] + 2,)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, warn=True)
    plain = make_residual_env(base="zvd", **TASK_FAMILY)
    obs, _ = env.reset(seed=3)
    ref, _ = plain.reset(seed=3)
    assert np.array_equal(obs[:-2], ref) and obs[-1] == 0.0
    for k in range(1, 60):
        action = np.array([0.3 * math.sin(k)], dtype=np.float32)
        announced = obs[-2]  # the base torque the coming step applies
        obs, _, _, _, info = env.step(action)
        ref, _, _, _, ref_info = plain.step(action)
        assert np.array_equal(obs[:-2], ref) and info["torque"] == ref_info["torque"]
        assert info["base_torque"] == pytest.approx(announced * 20.0, abs=1e-5)
        assert obs[-1] == pytest.approx(k * 0.005 / 3.0, rel=1e-6)
    with pytest.raises(ValueError, match="observe_base"):
        make_residual_env(observe_base=1)


def test_the_interface_of_a_policy_goes_into_every_case():
    trained = {**TASK_FAMILY, **UNMODELLED_MODES, "base": "zvd", "tip_weight": 1.5, "max_torque": 15.0}
    interface = interface_kwargs(trained)
    assert interface == {"observed_modes": 2, "max_torque": 15.0, "base": "zvd"}  # no task, no plant, no reward
    assert interface_kwargs({"n_modes": 3}) == {"observed_modes": 3}
    assert interface_kwargs({"n_modes": 3, "observation": "sensors"}) == {"observation": "sensors"}
    assert case_env_kwargs(interface, {"n_modes": 4, "observed_modes": 2}) == {
        "n_modes": 4, "observed_modes": 2, "max_torque": 15.0, "base": "zvd"}
    assert case_env_kwargs({"observed_modes": 3}, {})["n_modes"] == 3  # at least the modes it observes


def test_every_case_pins_the_task():
    from agents.evaluate import CASE_ARMS

    for case, variants in CASES.items():
        # a chain arm's task: target, initial; the one-link arm's: NOMINAL's
        pinned = NOMINAL if CASE_ARMS[case] == "one-link" else {"target": None, "initial": None}
        for _, options, _ in variants:
            assert set(options) == set(pinned), case
    assert [round(math.degrees(o["target"])) for _, o, _ in CASES["targets"]] == list(TARGETS)
    assert {15, 30, 60, 120, 180} <= set(TARGETS) and min(TARGETS) < 0


@pytest.mark.slow
def test_an_agent_trained_on_the_family_is_evaluated_on_the_pinned_cases(tmp_path):
    hyper = tmp_path / "sac.yml"
    hyper.write_text(yaml.safe_dump({"FlexArmResidual-v0": {
        "n_timesteps": 120, "policy": "MlpPolicy", "learning_starts": 50, "batch_size": 16, "buffer_size": 500,
        "policy_kwargs": {"net_arch": [8]}}}))
    kwargs = {**{k: list(v) if isinstance(v, tuple) else v for k, v in TASK_FAMILY.items()}, **UNMODELLED_MODES,
              "base": "zvd", "action_rate_weight": 0.02}
    run, _ = train("sac", "FlexArmResidual-v0", 120, 0, kwargs, tmp_path / "runs", 1000, progress=False,
                   hyperparams_file=hyper)
    spec = agent_spec(run / "model.zip")
    assert spec.env_id == "FlexArmResidual-v0"
    assert spec.env_kwargs == {"observed_modes": 2, "base": "zvd"}
    rows, series = evaluate([spec], ["nominal", "targets", "unmodelled"])
    assert [r["variant"] for r in rows] == (["90 deg, 0.1 kg"] + [f"target {d} deg" for d in TARGETS]
                                            + ["3 modes, 2 observed", "4 modes, 2 observed"])
    assert series["nominal"]["90 deg, 0.1 kg"][spec.name]["target"] == pytest.approx(math.pi / 2)
    assert series["targets"]["target -90 deg"][spec.name]["target"] == pytest.approx(-math.pi / 2)
    nominal = series["nominal"]["90 deg, 0.1 kg"][spec.name]
    assert nominal["theta"][0] == 0.0  # the start pinned, not drawn


def _row(case, variant, settle, chatter=0.1):
    return {"case": case, "variant": variant, "settling_time": settle, "peak_tip_deflection": 0.05,
            "episode_return": -30.0, "torque_chatter": 0.0, "torque_chatter_episode": chatter}


def test_the_scores_of_the_bar():
    rows = [_row("nominal", "n", 0.6), _row("payload", "p0", 0.75), _row("targets", "t15", 0.7),
            _row("noise", "n0.01", math.inf), _row("unmodelled", "3", 0.61, 0.2), _row("unmodelled", "4", 0.62, 0.3)]
    m = score(rows)
    assert m["worst_task_settling_time"] == 0.75  # noise is not the task
    assert m["worst_settling_time"] == math.inf
    assert (m["unmodelled_chatter"], m["unmodelled_settling_time"]) == (0.3, 0.62)
    assert m["torque_chatter_episode"] == 0.1
    assert math.isnan(score(rows[:3])["unmodelled_chatter"])


def test_the_table_shows_the_bar_columns():
    runs = []
    for seed, settle in enumerate((0.6, 0.7, 0.8)):
        metrics = score([_row("nominal", "n", settle), _row("targets", "t", settle + 0.1),
                         _row("unmodelled", "4", settle, 0.04 * (seed + 1))])
        runs.append({"spec": {"configuration": "sac residual", "seed": seed}, "metrics": metrics,
                     "timesteps": 100, "train_wall_time_s": 1.0})
    rows = table_rows(runs, {}, reps=200)
    assert rows[0]["worst_task_settling_time_median"] == pytest.approx(0.8)
    assert rows[0]["unmodelled_chatter_median"] == pytest.approx(0.08)
    text = format_markdown(rows, ("nominal", "targets", "unmodelled"), "t")
    assert "chatter, unmodelled plant [N m] median [95% CI]" in text and "0.080 [" in text
    # a sweep without the cases shows no empty columns
    plain = table_rows([{**r, "metrics": score([_row("nominal", "n", 0.6)])} for r in runs], {}, reps=50)
    assert "unmodelled" not in format_markdown(plain, ("nominal",), "t")


def test_ship_takes_the_median_seed_of_each_family_with_a_card(tmp_path):
    import json

    from agents.config import ConfigError
    from agents.manifest import load_manifest
    from agents.policies import pretrained_specs
    from agents.sweep.ship import choose, ship

    hyper = tmp_path / "sac.yml"
    hyper.write_text(yaml.safe_dump({"FlexArmResidual-v0": {
        "n_timesteps": 60, "policy": "MlpPolicy", "learning_starts": 50, "batch_size": 16, "buffer_size": 200,
        "policy_kwargs": {"net_arch": [8]}}}))
    sweep = tmp_path / "sweep"
    (sweep / "runs").mkdir(parents=True)
    (sweep / "sweep.yml").write_text(yaml.safe_dump({"config": {"name": "fam", "eval_freq": 1000}, "sessions": []}))
    for seed, ret in enumerate((-3.0, -1.0, -2.0)):
        name = f"sac_residual_x_s{seed}"
        run, config = train("sac", "FlexArmResidual-v0", 60, seed, {"base": "zvd", "observe_base": True},
                            sweep / "runs", 1000,
                            progress=False, hyperparams_file=hyper, run_name=name)
        rows = [{"case": "nominal", "variant": "90 deg, 0.1 kg", "settling_time": 1.0 + seed,
                 "peak_tip_deflection": 0.05, "episode_return": ret, "torque_chatter_episode": 0.1}]
        result = {"spec": {"name": name, "configuration": "sac residual", "seed": seed},
                  "metrics": {"return": ret, "settling_time": 1.0 + seed, "peak_tip_deflection": 0.05},
                  "rows": rows, "timesteps": 60, "train_wall_time_s": 1.5, "evaluated": "final"}
        (run / "sweep_result.json").write_text(json.dumps(result))
    out = tmp_path / "pretrained"
    entries = ship(sweep, out, printer=lambda *a: None)
    assert [e["seed"] for e in entries] == [2]  # returns -3, -1, -2: the median is seed 2's, not the best (1)
    assert (out / "sac_residual_fam.zip").stat().st_size < 5 * 2**20
    card = (out / "sac_residual_fam.md").read_text()
    assert "| 2 (shipped) |" in card and "base: zvd" in card and "median-return" in card
    assert "configs/fam.yml" in card and "evaluated every 1000" in card
    (spec,) = pretrained_specs(out)
    assert spec.env_kwargs == {"base": "zvd", "observe_base": True}  # its observation: 8 + 2 entries
    assert load_manifest(out)[0]["card"] == "sac_residual_fam.md"
    ship(sweep, out, printer=lambda *a: None)  # again: the entry is replaced, not repeated
    assert len(load_manifest(out)) == 1
    assert choose([{"seed": s, "metrics": {"return": r}} for s, r in enumerate((4, 1, 3, 2))])["seed"] == 3
    with pytest.raises(ConfigError, match="not a sweep folder"):
        ship(tmp_path / "pretrained", out)
    (sweep / "runs" / "sac_residual_x_s0" / "sweep_result.json").write_text("{not json")
    with pytest.raises(ConfigError, match="is not a sweep result"):
        ship(sweep, out)
