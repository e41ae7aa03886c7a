"""The task family (targets, starts, payloads drawn) and a plant richer than its observation."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401
from flexarm_env.envs import TASK_FAMILY, UNMODELLED_MODES, VARIANTS
from flexarm_env.envs.config import FlexArmConfig
from flexarm_env.envs.flexarm import FlexArmEnv
from flexarm_env.envs.vector import FlexArmVectorEnv

DEG = math.pi / 180


def _episode_start(env, seed, options=None):
    _, info = env.reset(seed=seed, options=options)
    u = env.unwrapped
    return info["target"], u.physics.joint_angle(), info["payload_mass"], u.task.initial_angle


def test_flexarm_v0_keeps_its_defaults():
    env = FlexArmEnv()
    for seed in range(3):
        target, theta, mass, initial = _episode_start(env, seed)
        assert (target, theta, mass, initial) == (math.pi / 2, 0.0, 0.1, 0.0)
    c = FlexArmConfig()
    t = c.task
    assert (t.step_range, t.step_sign, t.initial_angle_range, c.observation.observed_modes) == (None, None, None, None)
    assert c.observed_mode_count == 2


def test_the_family_draws_every_episode_from_np_random():
    env = FlexArmEnv(**TASK_FAMILY)
    starts = [_episode_start(env, seed) for seed in range(200)]
    steps = np.array([t - i for t, _, _, i in starts])
    assert np.all((np.abs(steps) >= 15 * DEG - 1e-12) & (np.abs(steps) <= math.pi + 1e-12))
    assert 0.35 < np.mean(steps > 0) < 0.65  # either sign
    initial = np.array([i for *_, i in starts])
    assert np.all(np.abs(initial) <= math.pi) and initial.std() > 1.0
    assert np.allclose([th for _, th, _, _ in starts], initial)  # the arm starts where the episode says
    masses = np.array([m for _, _, m, _ in starts])
    assert masses.min() >= 0 and masses.max() <= 0.3 and masses.std() > 0.05
    # the same seed, the same episode; another env instance agrees
    again = FlexArmEnv(**TASK_FAMILY)
    assert [_episode_start(again, s) for s in (5, 7)] == [starts[5], starts[7]]
    # a reset without a seed continues the generator (a new episode)
    first = _episode_start(env, 11)
    assert _episode_start(env, None) != first


def test_options_pin_what_they_name_and_the_draws_do_not_move():
    env = FlexArmEnv(**TASK_FAMILY)
    free = _episode_start(env, 3)
    pinned = _episode_start(env, 3, {"target": 0.7, "initial_angle": 0.2, "payload_mass": 0.05})
    assert pinned == (0.7, 0.2, 0.05, 0.2)
    # the start pinned, the drawn (signed) step kept: the target moves with the start
    start_only = _episode_start(env, 3, {"initial_angle": 0.5})
    assert start_only[3] == 0.5
    assert start_only[0] - 0.5 == pytest.approx(free[0] - free[3], abs=1e-12)
    assert start_only[2] == free[2]  # the payload draw is the same


@pytest.mark.parametrize("sign, expected", [("positive", 1), ("negative", -1)])
def test_a_fixed_step_with_a_sign(sign, expected):
    env = FlexArmEnv(target=1.0, initial_angle=0.25, step_sign=sign)
    target, _, _, initial = _episode_start(env, 0)
    assert target - initial == pytest.approx(expected * 0.75)
    either = FlexArmEnv(target=1.0, step_sign="either")
    signs = {np.sign(_episode_start(either, s)[0]) for s in range(20)}
    assert signs == {-1.0, 1.0}


def test_a_grid_of_slews():
    grid = tuple(math.radians(d) for d in (15, 90, 180))
    env = FlexArmEnv(step_values=grid, step_sign="either")
    steps = [round(math.degrees(t - i)) for t, _, _, i in (_episode_start(env, s) for s in range(60))]
    assert set(steps) == {15, 90, 180, -15, -90, -180}


def test_a_start_range_alone_keeps_the_target():
    env = FlexArmEnv(initial_angle_range=(-0.5, 0.5))
    targets = {_episode_start(env, s)[0] for s in range(10)}
    assert targets == {math.pi / 2}


@pytest.mark.parametrize("kwargs, message", [
    ({"step_range": (0.5, 0.4)}, "low <= high"),
    ({"step_range": (0.1, 4.0)}, "step_range[1]"),
    ({"step_range": (-0.1, 1.0)}, "step_range[0]"),
    ({"step_range": 1.0}, "(low, high) pair"),
    ({"step_sign": "up"}, "step_sign"),
    ({"step_values": ()}, "non-empty"),
    ({"step_values": (0.5, 0.5)}, "twice"),
    ({"step_values": (0.0,)}, "step_values[0]"),
    ({"step_values": (0.5,), "step_range": (0.1, 1.0)}, "not both"),
    ({"initial_angle_range": (-4.0, 0.0)}, "initial_angle_range[0]"),
    ({"initial_angle": 5.0, "step_range": (0.1, 3.0)}, "beyond 2 pi"),
    ({"target": 6.0, "initial_angle_range": (-3.0, 0.0)}, "exceeds 2 pi"),
    ({"observed_modes": 3}, "observed_modes"),
    ({"observed_modes": 0, "n_modes": 4}, "observed_modes"),
    ({"observed_modes": 2.0, "n_modes": 4}, "observed_modes"),
    ({"observed_modes": 2, "n_modes": 4, "observation": "sensors"}, "state observation"),
])
def test_bad_family_settings_name_the_argument(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        FlexArmEnv(**kwargs)


def test_observing_fewer_modes_than_are_simulated():
    nominal, rich = FlexArmEnv(), FlexArmEnv(**UNMODELLED_MODES)
    # the observed entries mean and scale exactly what the 2-mode arm's do
    assert rich.observation_space == nominal.observation_space
    assert rich.observation_spec.names == nominal.observation_spec.names
    assert rich.params.n_modes == 4 and rich.physics.modal_coordinates().size == 4
    obs_n, _ = nominal.reset(seed=0)
    obs_r, _ = rich.reset(seed=0)
    a = np.array([0.6], dtype=np.float32)
    for _ in range(30):
        obs_n, *_ = nominal.step(a)
        obs_r, *_ = rich.step(a)
    d = rich.observation_spec.decode(obs_r)
    q = rich.physics.modal_coordinates()
    assert np.allclose(d["q"], q[:2], rtol=1e-5, atol=1e-9)  # the first two of four, as simulated
    assert d["tip_deflection"] == pytest.approx(rich.physics.tip_deflection(), rel=1e-5)  # the whole beam
    assert np.any(np.abs(q[2:]) > 1e-7)  # the third and fourth modes are excited ...
    # ... and the plant differs from the 2-mode one, though only a little on this slew
    assert not np.allclose(obs_r, obs_n, rtol=0, atol=1e-6)
    assert np.allclose(obs_r[:2], obs_n[:2], atol=0.05)


def test_the_batched_env_matches_the_single_env_on_the_family():
    kwargs = {**TASK_FAMILY, **UNMODELLED_MODES}
    single = [FlexArmEnv(**kwargs) for _ in range(3)]
    venv = FlexArmVectorEnv(3, **kwargs)
    obs_v, info_v = venv.reset(seed=[4, 5, 6])
    obs_s = np.stack([e.reset(seed=s)[0] for e, s in zip(single, (4, 5, 6))])
    assert np.allclose(obs_v, obs_s)
    assert np.allclose(info_v["target"], [e.unwrapped.task.target for e in single])
    for k in range(25):
        a = np.array([[0.9], [-0.5], [0.3]], dtype=np.float32) * (1 if k < 12 else -1)
        obs_v, r_v, *_ = venv.step(a)
        steps = [e.step(a[i]) for i, e in enumerate(single)]
        assert np.allclose(obs_v, np.stack([s[0] for s in steps]), rtol=1e-6, atol=1e-6)
        assert np.allclose(r_v, [s[1] for s in steps], rtol=1e-9)


@pytest.mark.parametrize("env_id", sorted(VARIANTS))
def test_every_variant_is_registered_and_passes_both_checkers(env_id):
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id)
    assert env.spec.max_episode_steps == 600
    config = env.unwrapped.config
    arguments = {**config.arguments(), "n_modes": config.params.n_modes}  # n_modes is the params'
    for key, value in VARIANTS[env_id].items():
        assert arguments[key] == value
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped)
        check_env(env.unwrapped, warn=True)
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    assert venv.unwrapped.config.task.step_range == VARIANTS[env_id].get("step_range")
    venv.close()
