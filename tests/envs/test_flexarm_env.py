"""FlexArm-v0 against Gymnasium's and SB3's checkers, and its documented behaviour."""

import inspect
import math
import os
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import flexarm_env  # noqa: F401
from flexarm_env.envs.flexarm import FlexArmEnv
from flexarm_env.envs.task import REWARD_TERMS

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

REWARD_KEYS = [f"reward_{t}" for t in REWARD_TERMS] + ["reward_termination"]


def rollout(env, actions, seed=0, options=None):
    obs, info = env.reset(seed=seed, options=options)
    out = [(obs, 0.0, False, False, info)]
    for a in actions:
        out.append(env.step(a))
        if out[-1][2] or out[-1][3]:
            break
    return out


def test_gymnasium_check_env_passes_without_warnings():
    env = gym.make("FlexArm-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("kwargs", [{}, {"observation": "sensors"}, {"model": "lagrange"}])
def test_sb3_check_env_passes_without_warnings(kwargs):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make("FlexArm-v0", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, warn=True)


def test_registration_and_make_without_import():
    env = gym.make("FlexArm-v0")
    assert env.spec.max_episode_steps == 600
    code = "import gymnasium as gym; e = gym.make('flexarm_env:FlexArm-v0'); print(e.spec.max_episode_steps)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "600"


def test_same_seed_same_actions_are_bit_identical():
    kwargs = dict(payload_mass_range=(0.0, 0.3), payload_inertia_range=(0.0, 0.002), observation_noise=0.01)
    a, b = gym.make("FlexArm-v0", **kwargs), gym.make("FlexArm-v0", **kwargs)
    actions = np.random.default_rng(1).uniform(-1, 1, size=(300, 1)).astype(np.float32)
    ra, rb = rollout(a, actions, seed=7), rollout(b, actions, seed=7)
    assert len(ra) == len(rb)
    for (oa, rwa, ta, tra, ia), (ob, rwb, tb, trb, ib) in zip(ra, rb, strict=True):
        assert oa.tobytes() == ob.tobytes() and rwa == rwb and ta == tb and tra == trb
        assert ia.keys() == ib.keys()
        for k in ia:
            assert np.array_equal(ia[k], ib[k]), k
    # different seeds differ when randomization is on
    rc = rollout(gym.make("FlexArm-v0", **kwargs), actions, seed=8)
    assert rc[0][4]["payload_mass"] != ra[0][4]["payload_mass"]
    assert not np.array_equal(rc[5][0], ra[5][0])


def test_pickle_round_trip_continues_identically():
    env = gym.make("FlexArm-v0").unwrapped
    env.reset(seed=3)
    for _ in range(20):
        env.step(np.array([0.5], dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        o1, r1, *_ = env.step(np.array([-0.3], dtype=np.float32))
        o2, r2, *_ = clone.step(np.array([-0.3], dtype=np.float32))
        assert o1.tobytes() == o2.tobytes() and r1 == r2


@pytest.mark.slow
def test_runs_under_sb3_subproc_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # worker processes start fresh: the module-qualified id imports flexarm_env there
    venv = make_vec_env("flexarm_env:FlexArm-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    obs = venv.reset()
    assert obs.shape == (2, 8)
    for _ in range(50):
        obs, rewards, dones, infos = venv.step(np.zeros((2, 1), dtype=np.float32))
    assert np.all(np.isfinite(rewards)) and "theta" in infos[0]
    venv.close()


def test_truncation_exactly_at_the_horizon():
    env = gym.make("FlexArm-v0")
    env.reset(seed=0)
    for k in range(1, 601):
        _, _, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        assert not term
        assert trunc == (k == 600), k
    assert info["time"] == pytest.approx(3.0)
    short = gym.make("FlexArm-v0", horizon=1.0, control_dt=0.01, max_episode_steps=100)
    short.reset(seed=0)
    flags = [short.step(np.zeros(1, dtype=np.float32))[3] for _ in range(100)]
    assert flags == [False] * 99 + [True]
    assert short.unwrapped.substeps == 10


def test_reward_is_the_sum_of_its_terms_and_terms_are_in_info():
    env = gym.make("FlexArm-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(100):
        _, r, term, trunc, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        assert r == pytest.approx(sum(info[k] for k in REWARD_KEYS), abs=1e-12)
        assert all(info[k] <= 0 for k in REWARD_KEYS)


def test_settled_arm_pays_only_small_costs():
    """At rest at the target with no torque, the only cost is zero: the optimum is reachable."""
    env = FlexArmEnv(initial_angle=math.pi / 2)
    env.reset(seed=0)
    _, r, *_, info = env.step(np.zeros(1, dtype=np.float32))
    assert r == 0.0 and info["settled"]


def test_termination_on_state_bounds_with_penalty():
    env = gym.make("FlexArm-v0")
    env.reset(seed=0)
    for k in range(600):  # noqa: B007 - k counts the steps taken
        _, r, term, trunc, info = env.step(np.ones(1, dtype=np.float32))  # spins up past 20 rad/s
        if term:
            break
    assert term and not trunc and info["out_of_bounds"] == "joint rate"
    remaining = (600 - (k + 1)) * 0.005
    rate = env.unwrapped.task.max_cost_rate(env.unwrapped.task.band)
    assert info["reward_termination"] == pytest.approx(-remaining * rate)
    # ending early never pays: the penalty exceeds anything the remaining steps could cost
    assert r < -remaining * 100


def test_simulation_error_terminates_with_the_error_in_info():
    env = FlexArmEnv(max_torque=1e6, dt=1e-2, control_dt=5e-2, horizon=1.0)  # Newton fails in the first step
    obs0, _ = env.reset(seed=0)
    obs, r, term, trunc, info = env.step(np.ones(1, dtype=np.float32))
    assert term and "simulation_error" in info and info["simulation_error"]
    assert np.isfinite(r) and obs in env.observation_space
    assert np.array_equal(obs, obs0)  # the state stays at the last good step


def test_invalid_actions_raise_before_any_change_and_large_ones_are_clipped():
    env = FlexArmEnv()
    env.reset(seed=0)
    env.step(np.array([0.3], dtype=np.float32))
    for bad in (np.array([np.nan], dtype=np.float32), np.array([np.inf]), [0.1, 0.2], np.zeros((2, 1))):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    ref = FlexArmEnv()
    ref.reset(seed=0)
    ref.step(np.array([0.3], dtype=np.float32))
    o1, *_ = env.step(np.array([5.0]))
    o2, *_ = ref.step(np.array([1.0]))
    assert o1.tobytes() == o2.tobytes()


@pytest.mark.slow
def test_ten_thousand_random_steps_with_randomization_and_noise():
    env = gym.make(
        "FlexArm-v0", payload_mass_range=(0.0, 0.3), payload_inertia_range=(0.0, 0.003), observation_noise=0.05
    )
    env.reset(seed=11)
    env.action_space.seed(11)
    space = env.observation_space
    worst_residual, episodes = 0.0, 0
    for _ in range(10_000):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert obs in space and np.isfinite(r)
        worst_residual = max(worst_residual, info["constraint_residual"])
        if term or trunc:
            obs, info = env.reset()
            episodes += 1
            assert obs in space
    assert worst_residual < 1e-10 and episodes >= 16


def test_state_observation_carries_the_full_state():
    env = gym.make("FlexArm-v0")
    obs, _ = env.reset(seed=0)
    for _ in range(40):
        obs, *_ = env.step(np.array([0.6], dtype=np.float32))
    d = env.unwrapped.observation_spec.decode(obs)
    ph = env.unwrapped.physics
    assert d["theta"] == pytest.approx(ph.joint_angle(), rel=1e-6)
    assert d["theta_dot"] == pytest.approx(ph.joint_rate(), rel=1e-6)
    np.testing.assert_allclose(d["q"], ph.modal_coordinates(), rtol=1e-6)
    np.testing.assert_allclose(d["q_dot"], ph.modal_rates(), rtol=1e-6)
    assert d["tip_deflection"] == pytest.approx(ph.tip_deflection(), rel=1e-6)
    assert d["target"] == pytest.approx(math.pi / 2)


def test_sensor_observation():
    env = gym.make("FlexArm-v0", observation="sensors", sensor_noise=0.0)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (6,) and obs[0] == pytest.approx(-1.0)
    for _ in range(40):
        obs, *_ = env.step(np.array([0.5], dtype=np.float32))
    ph = env.unwrapped.physics
    assert obs[0] * math.pi / 2 == pytest.approx(ph.joint_angle() - math.pi / 2, rel=1e-6)
    assert obs[1] * 10 == pytest.approx(ph.joint_rate(), rel=1e-6)
    noisy = gym.make("FlexArm-v0", observation="sensors")
    o1, _ = noisy.reset(seed=0)
    o2, _ = noisy.reset(seed=1)
    assert o1[0] != o2[0]  # encoder noise, from np_random


def test_tip_accelerometer_is_the_second_derivative_of_the_tip_position():
    """The sensor formula against central differences of the simulated tip position."""
    env = FlexArmEnv(observation="sensors", sensor_noise=0.0, dt=1e-4, control_dt=1e-4, horizon=1.0)
    env.reset(seed=0)
    positions, readings, angles = [], [], []
    for k in range(300):
        obs, *_ = env.step(np.array([0.8 if k < 150 else -0.5], dtype=np.float32))
        positions.append(env.physics.tip_position())
        readings.append(obs[3:5] * 10.0)
        angles.append(env.physics.joint_angle())
    h = 1e-4
    for k in (100, 200, 280):
        acc = (positions[k + 1] - 2 * positions[k] + positions[k - 1]) / h**2
        c, s = math.cos(angles[k]), math.sin(angles[k])
        body = np.array([c * acc[0] + s * acc[1], -s * acc[0] + c * acc[1]])
        np.testing.assert_allclose(readings[k], body, rtol=0.02, atol=0.02 * np.abs(body).max())


def test_reset_options():
    env = gym.make("FlexArm-v0")
    obs, info = env.reset(seed=0, options={"target": 0.5, "initial_angle": 0.2, "payload_mass": 0.25})
    assert info["target"] == 0.5 and info["theta"] == 0.2 and info["payload_mass"] == 0.25
    assert obs[0] == pytest.approx((0.2 - 0.5) / (math.pi / 2), rel=1e-6)
    for bad in ({"target": float("nan")}, {"payload_mass": -1.0}, {"speed": 3}, {"target": 100.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            env.reset(options=bad)


def test_heavier_payload_is_slower():
    env = gym.make("FlexArm-v0")
    angles = []
    for m in (0.0, 0.3):
        env.reset(seed=0, options={"payload_mass": m})
        for _ in range(40):
            _, _, _, _, info = env.step(np.ones(1, dtype=np.float32))
        angles.append(info["theta"])
    assert angles[0] > angles[1]


def test_lagrange_env_agrees_with_mbd_env():
    actions = np.random.default_rng(3).uniform(-0.3, 0.3, size=(100, 1)).astype(np.float32)
    a = rollout(gym.make("FlexArm-v0"), actions)
    b = rollout(gym.make("FlexArm-v0", model="lagrange", integrator="DOP853"), actions)
    for x, y in zip(a, b, strict=True):
        assert abs(x[4]["theta"] - y[4]["theta"]) < 1e-4
        assert abs(x[4]["tip_deflection"] - y[4]["tip_deflection"]) < 2e-4


def test_rgb_array_frames_show_the_arm_and_change_when_it_moves():
    env = gym.make("FlexArm-v0", render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    assert f0.dtype == np.uint8 and f0.shape == (500, 500, 3)
    assert (f0 < 250).any(axis=2).mean() > 0.005  # not blank
    for _ in range(60):
        env.step(np.ones(1, dtype=np.float32))
    f1 = env.render()
    assert np.abs(f1.astype(int) - f0.astype(int)).sum() > 1000


def test_human_render_headless():
    """render_mode="human" shows in a pygame window (SDL's dummy driver here) exactly the frame
    that rgb_array returns, and close() shuts the window, twice without error."""
    import pygame

    env = gym.make("FlexArm-v0", render_mode="human")
    ref = gym.make("FlexArm-v0", render_mode="rgb_array")
    env.reset(seed=0)
    ref.reset(seed=0)
    env.step(np.full(1, 0.5, dtype=np.float32))
    ref.step(np.full(1, 0.5, dtype=np.float32))
    window = env.unwrapped._renderer.window
    assert window is not None and window.get_size() == (500, 500)
    shown = np.transpose(pygame.surfarray.array3d(window), (1, 0, 2))
    expected = ref.render()
    assert shown.shape == expected.shape and np.array_equal(shown, expected)
    assert len(np.unique(expected.reshape(-1, 3), axis=0)) > 2  # the arm is drawn, not a blank frame
    env.close()
    assert env.unwrapped._renderer is None and not pygame.display.get_init()
    env.close()


@pytest.mark.slow
def test_record_video(tmp_path):
    env = gym.wrappers.RecordVideo(
        gym.make("FlexArm-v0", render_mode="rgb_array", horizon=0.5, max_episode_steps=100),
        str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True,
    )
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.array([0.5], dtype=np.float32))
        done = term or trunc
    env.close()
    assert any(p.suffix == ".mp4" and p.stat().st_size > 1000 for p in (tmp_path / "videos").iterdir())


def test_docstring_lists_every_argument_with_its_default():
    doc = FlexArmEnv.__doc__
    for name, p in inspect.signature(FlexArmEnv.__init__).parameters.items():
        if name == "self":
            continue
        default = "pi/2" if name == "target" else repr(p.default)
        assert f"| `{name}` | `{default}` |" in doc, name
    for section in ("## Description", "## Action Space", "## Observation Space", "## Rewards",
                    "## Starting State", "## Episode End", "## Arguments", "## Version History"):
        assert section in doc
