"""Issue 9 (hardening): the state after a simulator failure, checked options and actions,
clear errors for out-of-range arguments, finite observation bounds for every accepted arm."""

import math
import re
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from flexarm_env.envs.flexarm import FlexArmEnv
from flexarm_env.envs.vector import FlexArmVectorEnv
from flexarm_env.model import ArmParameters

# Accepted settings whose full-torque step fails: at 1e6 N m Newton does not converge in
# the first 10 ms substep (FAIL_FIRST); without hub and payload, 1e4 N m fails in the
# fifth 1 ms substep (FAIL_LATE, after four good ones).
FAIL_FIRST = dict(max_torque=1e6, dt=1e-2, control_dt=5e-2, horizon=1.0)
FAIL_LATE = dict(max_torque=1e4, horizon=1.0, params=ArmParameters(hub_inertia=0.0, payload_mass=0.0,
                                                                    payload_inertia=0.0))


def _state(physics):
    q, qd = physics.state_arrays()
    return [q.copy(), qd.copy(), physics.acceleration_array().copy(), physics.multipliers(), physics.t]


@pytest.mark.parametrize("observation", ["state", "sensors"])
def test_simulation_error_leaves_the_env_at_the_last_good_step(observation):
    env = FlexArmEnv(observation=observation, sensor_noise=0.0, **FAIL_FIRST)
    obs0, info0 = env.reset(seed=0)
    before = _state(env.physics)
    obs, reward, term, trunc, info = env.step(np.ones(1, dtype=np.float32))
    assert term and "did not converge" in info["simulation_error"] and np.isfinite(reward)
    assert obs.tobytes() == obs0.tobytes()
    np.testing.assert_array_equal(info["multipliers"], info0["multipliers"])
    assert np.all(np.isfinite(info["multipliers"])) and info["time"] == 0.0
    for a, b in zip(before, _state(env.physics), strict=True):
        np.testing.assert_array_equal(a, b)


def test_simulation_error_in_a_later_substep_reports_its_last_good_time():
    env = FlexArmEnv(**FAIL_LATE)
    env.reset(seed=0)
    obs, reward, term, trunc, info = env.step(np.ones(1, dtype=np.float32))
    assert term and "t = 0.005 s" in info["simulation_error"]
    assert info["time"] == env.physics.t == 4 * 1e-3
    assert np.all(np.isfinite(info["multipliers"])) and obs in env.observation_space


@pytest.mark.parametrize("kwargs", [FAIL_FIRST, FAIL_LATE], ids=["first-substep", "later-substep"])
def test_batched_failing_sub_env_keeps_its_last_good_step_like_the_single_env(kwargs):
    kwargs = dict(kwargs, observation="sensors", sensor_noise=0.0)
    batched = FlexArmVectorEnv(3, **kwargs)
    obs0, info0 = batched.reset(seed=0)
    single = FlexArmEnv(**kwargs)
    single.reset(seed=1)
    obs, rewards, term, trunc, info = batched.step(np.array([[0.0], [1.0], [0.0]], dtype=np.float32))
    s_obs, s_reward, s_term, _, s_info = single.step(np.ones(1, dtype=np.float32))
    assert term[1] and s_term and not term[0] and not term[2]
    assert info["simulation_error"][1] == s_info["simulation_error"] != ""
    assert obs[1].tobytes() == s_obs.tobytes() and rewards[1] == s_reward
    assert info["time"][1] == s_info["time"]
    np.testing.assert_array_equal(info["multipliers"][1], s_info["multipliers"])
    assert np.all(np.isfinite(info["multipliers"]))
    if kwargs["max_torque"] == FAIL_FIRST["max_torque"]:  # failed in the first substep: the reset state
        assert obs[1].tobytes() == obs0[1].tobytes() and info["time"][1] == 0.0
        np.testing.assert_array_equal(info["multipliers"][1], info0["multipliers"][1])


def _same_steps(a, b, actions, n=3):
    for _ in range(n):
        ra, rb = a.step(actions), b.step(actions)
        for x, y in zip(ra[:4], rb[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        for key in ("time", "theta", "payload_mass", "target"):
            np.testing.assert_array_equal(ra[4][key], rb[4][key])


def test_vector_reset_checks_every_option_and_seed_before_changing_anything():
    kwargs = dict(payload_mass_range=(0.0, 0.3), observation_noise=0.01)
    env, twin = FlexArmVectorEnv(4, **kwargs), FlexArmVectorEnv(4, **kwargs)
    for e in (env, twin):
        e.reset(seed=0)
        e.step(np.full((4, 1), 0.5, dtype=np.float32))
    bad = [
        ({"options": {"target": [1.0, 1.2, math.nan, 0.5]}}, re.escape("sub-environment 2: options['target']")),
        ({"options": {"payload_mass": [0.1, 0.2, 0.3, -1.0]}}, re.escape("sub-environment 3: options['payload_mass']")),
        ({"options": {"initial_angle": 0.1, "speed": 1.0}}, "unknown reset option"),
        ({"seed": [0, 1, -2, 3]}, re.escape("seed[2]")),
        ({"seed": 1.5}, "seed"),
    ]
    for kwargs_reset, match in bad:
        with pytest.raises(ValueError, match=match):
            env.reset(**kwargs_reset)
    _same_steps(env, twin, np.full((4, 1), -0.3, dtype=np.float32))
    for e in (env, twin):  # the generators are untouched too: the same payloads are drawn
        e.reset(options={"target": 1.0})
    _same_steps(env, twin, np.zeros((4, 1), dtype=np.float32))


def test_vector_actions_must_have_shape_n_by_1_or_n():
    env, twin = FlexArmVectorEnv(6), FlexArmVectorEnv(6)
    env.reset(seed=0)
    twin.reset(seed=0)
    for shape in [(2, 3), (6, 1, 1), (1, 6), (3, 2), (12,)]:
        with pytest.raises(ValueError, match=re.escape(f"got shape {shape}")):
            env.step(np.zeros(shape, dtype=np.float32))
    with pytest.raises(ValueError, match="actions"):
        env.step(["a"] * 6)
    _same_steps(env, twin, np.full(6, 0.25, dtype=np.float32), 1)  # (N,) is (N, 1)
    a = np.full((6, 1), 0.25, dtype=np.float32)
    _same_steps(env, twin, a, 1)


def test_sb3_adapter_checks_the_action_shape():
    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    venv = FlexArmSB3VecEnv(6, horizon=0.05)
    venv.reset()
    for shape in [(2, 3), (6, 1, 1)]:
        with pytest.raises(ValueError, match=re.escape(f"got shape {shape}")):
            venv.step(np.zeros(shape, dtype=np.float32))
    obs, rewards, dones, infos = venv.step(np.zeros(6, dtype=np.float32))
    assert obs.shape == (6, 8)


def test_single_env_action_shape():
    env = FlexArmEnv()
    env.reset(seed=0)
    for bad in (np.zeros((1, 1)), np.zeros((1, 1, 1)), "a"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    env.step(np.float32(0.5))  # a scalar is a (1,) action


@pytest.mark.parametrize(
    "kwargs, name, value",
    [
        ({"dt": 1e-300}, "dt", "1e-300"),
        ({"dt": 1e-7}, "dt", "1e-07"),
        ({"dt": 2.0, "control_dt": 2.0, "horizon": 4.0}, "dt", "2.0"),
        ({"control_dt": 1e308}, "control_dt", "1e+308"),
        ({"horizon": 1e308}, "horizon", "1e+308"),
        ({"horizon": 1e6}, "horizon", "1000000.0"),
        ({"dt": 1e-6, "control_dt": 0.1}, "control_dt", "100000 steps"),
        ({"max_torque": 1e308}, "max_torque", "1e+308"),
        ({"max_torque": 1e-300}, "max_torque", "1e-300"),
        ({"n_modes": 2.5}, "n_modes", "2.5"),
        ({"n_modes": True}, "n_modes", "True"),
        ({"n_modes": np.float64(2.0)}, "n_modes", "2.0"),
        ({"geometric_stiffening": 1}, "geometric_stiffening", "1"),
        ({"target": 6.0, "initial_angle": -6.0}, "initial_angle", "-6.0"),
        ({"payload_mass_range": "12"}, "payload_mass_range", "'12'"),
        ({"payload_mass_range": (True, True)}, "payload_mass_range", "True"),
        ({"payload_inertia_range": (0.0, 1e308)}, "payload_inertia_range", "1e+308"),
        ({"angle_weight": 1e308}, "angle_weight", "1e+308"),
        ({"observation_noise": 1e308}, "observation_noise", "1e+308"),
        ({"sensor_noise": 1e308}, "sensor_noise", "1e+308"),
        ({"render_exaggeration": 1e308}, "render_exaggeration", "1e+308"),
        ({"params": ArmParameters(payload_mass=200.0)}, "payload", "200.0"),
        ({"max_torque": 1e-6, "params": ArmParameters(length=1e-3, flexural_rigidity=1e12, beam_mass=1e-6,
                                                        payload_mass=0.0, payload_inertia=0.0, hub_inertia=1e8)},
         "observation bounds", "max_torque = 1e-06"),
    ],
)
def test_out_of_range_arguments_raise_value_error_at_construction(kwargs, name, value):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ValueError, never a numpy warning or an OverflowError
        with pytest.raises(ValueError) as err:
            FlexArmEnv(**kwargs)
    assert name in str(err.value) and value in str(err.value)


@pytest.mark.parametrize(
    "option, value",
    [("payload_inertia", 1e308), ("payload_mass", 1e308), ("payload_mass", 1e7), ("target", math.inf),
     ("initial_angle", True)],
)
def test_out_of_range_reset_options_raise_before_anything_changes(option, value):
    env, twin = FlexArmEnv(observation_noise=0.1), FlexArmEnv(observation_noise=0.1)
    for e in (env, twin):
        e.reset(seed=0)
        e.step(np.full(1, 0.5, dtype=np.float32))
    with pytest.raises(ValueError, match=re.escape(f"options['{option}']")):
        env.reset(seed=5, options={option: value})
    a = np.full(1, -0.5, dtype=np.float32)
    for x, y in zip(env.step(a)[:4], twin.step(a)[:4], strict=True):  # the generator was not reseeded either
        np.testing.assert_array_equal(x, y)


def test_numpy_scalars_are_accepted_where_python_numbers_are():
    env = FlexArmEnv(n_modes=np.int64(3), geometric_stiffening=np.bool_(True), max_torque=np.float32(20.0),
                     horizon=np.int64(1), control_dt=np.float64(5e-3), dt=np.float64(1e-3))
    assert env.params.n_modes == 3 and type(env.params.n_modes) is int
    ref = FlexArmEnv(n_modes=3, horizon=1)
    obs, _ = env.reset(seed=0, options={"payload_mass": np.float32(0.25), "target": np.int64(1)})
    ref_obs, _ = ref.reset(seed=0, options={"payload_mass": float(np.float32(0.25)), "target": 1.0})
    assert obs.tobytes() == ref_obs.tobytes()
    v = FlexArmVectorEnv(np.int64(2), max_episode_steps=np.int64(10))
    assert v.max_steps == 10
    with pytest.raises(ValueError, match="max_episode_steps"):
        FlexArmVectorEnv(2, max_episode_steps=2.5)
    with pytest.raises(ValueError, match="num_envs"):
        FlexArmVectorEnv(10**9)


@pytest.mark.parametrize(
    "params, max_torque",
    [
        (dict(length=1e-3, flexural_rigidity=1e12, beam_mass=1e-6, payload_mass=0.0, payload_inertia=0.0,
              hub_inertia=0.0, n_modes=8), 1e-6),  # the stiffest arm, the weakest motor
        (dict(length=100.0, flexural_rigidity=1e-6, beam_mass=1e6, payload_mass=1e6, hub_inertia=1e8), 1e6),
        (dict(flexural_rigidity=1e12, n_modes=8), 1e6),
    ],
)
def test_observation_bounds_stay_finite_at_the_corners_of_the_accepted_ranges(params, max_torque):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = FlexArmEnv(params=ArmParameters(**params), max_torque=max_torque, horizon=0.05)
        assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))
        check_env(env, skip_render_check=True)


def test_sb3_adapter_runs_any_batched_env_id_as_its_single_envs():
    """FlexArm3-v0 through the SB3 VecEnv: the single env's numbers, its final info, and a clear refusal
    of an id without a batched version (the residual envs, which wrap a Python controller, have none)."""
    import gymnasium as gym

    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    venv = FlexArmSB3VecEnv(2, env_id="FlexArm3-v0", horizon=0.05)  # 5 steps of 10 ms
    venv.seed(3)
    obs = venv.reset()
    single = gym.make("FlexArm3-v0", horizon=0.05).unwrapped
    s_obs, _ = single.reset(seed=4)  # sub-environment 1: seed 3 + 1
    np.testing.assert_array_equal(obs[1], s_obs)
    a = np.array([[0.5, -0.25, 1.0]] * 2, dtype=np.float32)
    for _ in range(5):
        obs, rewards, dones, infos = venv.step(a)
        s_obs, s_reward, terminated, truncated, s_info = single.step(a[1])
        assert rewards[1] == np.float32(s_reward)
    assert dones.all() and truncated and infos[1]["TimeLimit.truncated"]
    np.testing.assert_array_equal(infos[1]["terminal_observation"], s_obs)
    np.testing.assert_array_equal(infos[1]["joint_angles"], s_info["joint_angles"])
    with pytest.raises(ValueError, match=re.escape("got shape (2, 1)")):
        venv.step(np.zeros((2, 1), dtype=np.float32))
    with pytest.raises(ValueError, match="has no batched version"):
        FlexArmSB3VecEnv(2, env_id="Acrobot-v1")
