"""FlexArm2-v0: the two-link env's conventions (checkers, determinism, pickling, errors) and its physics read-outs."""

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import flexarm_env  # noqa: F401 - registers the envs
from flexarm_env.envs.chain import ChainEnv
from flexarm_env.envs.chain_config import ChainConfig
from flexarm_env.tasks.reach import DEFAULT_PARAMETERS


def _smooth_actions(n, seed=0):
    rng = np.random.default_rng(seed)
    a = np.zeros((n, 2))
    for k in range(1, n):
        a[k] = 0.9 * a[k - 1] + 0.3 * rng.normal(size=2)
    return np.clip(a, -1.0, 1.0)


@pytest.mark.parametrize("kwargs", [{}, {"observation": "sensors"}, {"observation_noise": 0.1}],
                         ids=["state", "sensors", "noisy"])
def test_gymnasium_and_sb3_checkers_pass(kwargs):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("FlexArm2-v0", **kwargs)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped)
    assert env.action_space.shape == (2,) and env.spec.max_episode_steps == 800


def test_a_seed_fixes_the_episode_and_a_pickled_env_continues_identically():
    def rollout(env, actions):
        return np.array([env.step(a)[0] for a in actions])

    actions = _smooth_actions(50)
    a, b = gym.make("FlexArm2Goals-v0").unwrapped, gym.make("FlexArm2Goals-v0").unwrapped
    oa, ia = a.reset(seed=7)
    ob, ib = b.reset(seed=7)
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(ia["target"], ib["target"])
    assert not np.array_equal(a.reset(seed=8)[1]["target"], ia["target"])  # the seed draws the goal
    a.reset(seed=7)
    first = rollout(a, actions[:20])
    clone = pickle.loads(pickle.dumps(a))
    np.testing.assert_array_equal(rollout(clone, actions[20:]), rollout(a, actions[20:]))
    np.testing.assert_array_equal(first, rollout(b, actions[:20]))


def test_info_reads_the_arm_as_the_multibody_system_does_and_the_reward_is_its_terms():
    env = gym.make("FlexArm2-v0").unwrapped
    env.reset(seed=0)
    system, sim = env.system, env.simulator
    total = 0.0
    for a in _smooth_actions(120):
        _, reward, terminated, truncated, info = env.step(a)
        assert not (terminated or truncated)
        shoulder = system.joint_angle("shoulder", sim.q, sim.qd)
        elbow = system.joint_angle("elbow", sim.q, sim.qd)
        np.testing.assert_allclose(info["joint_angles"], [shoulder[0], elbow[0]], atol=1e-14)
        np.testing.assert_allclose(info["joint_rates"], [shoulder[1], elbow[1]], atol=1e-13)
        np.testing.assert_allclose(info["tip_position"], system.point_position("link2", 0.5, sim.q), atol=1e-14)
        terms = [info[f"reward_{k}"] for k in ("angle", "tip", "rate", "torque", "settle")]
        assert reward == pytest.approx(sum(terms) + info["reward_termination"], rel=1e-12)
        np.testing.assert_allclose(info["torques"], np.clip(a, -1, 1) * np.array([0.3, 0.1]))
        total += reward
    assert info["time"] == pytest.approx(1.2) and total < 0
    decoded = env.observation_spec.decode(env.step(np.zeros(2))[0])
    assert decoded["shoulder_error"] == pytest.approx(env.task.readout[0] - math.pi / 2, abs=1e-6)
    assert decoded["link2_tip_deflection"] == pytest.approx(env.task.readout[5], abs=1e-8)


def test_the_sensors_read_encoders_strain_gauges_and_tip_accelerometers():
    env = gym.make("FlexArm2-v0", observation="sensors", sensor_noise=0.0).unwrapped
    env.reset(seed=0)
    spec = env.observation_spec
    for a in [np.array([1.0, 0.5])] * 30:
        obs = spec.decode(env.step(a)[0])
    np.testing.assert_allclose([obs["shoulder_error"] + math.pi / 2, obs["elbow_error"] + math.pi / 4],
                               env.task.readout[0:2], atol=1e-6)
    # each accelerometer: the tip's inertial acceleration across its link, against a complex-step
    # second derivative of the tip position along the current motion (q + s qd + s^2/2 qdd)
    sim, system = env.simulator, env.system
    q, qd, qdd = sim.q.copy(), sim.qd.copy(), sim.qdd.copy()
    for link, length in (("link1", 0.5), ("link2", 0.5)):
        def tip(s, link=link, length=length):
            return system.point_position(link, length, q + s * qd + 0.5 * s * s * qdd)
        h = 1e-4
        second = (tip(h) - 2 * tip(0.0) + tip(-h)) / h**2  # inertial tip acceleration [m/s^2]
        frame = q[system.coordinate_index(f"{link}.theta")]
        across = -math.sin(frame) * second[0] + math.cos(frame) * second[1]
        assert obs[f"{link}_tip_accel"] == pytest.approx(across, rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("kwargs, message", [
    ({"max_torque": (0.3,)}, "max_torque"),
    ({"max_torque": (0.3, -1.0)}, r"max_torque\[1\]"),
    ({"target": (1.0, math.nan)}, r"target\[1\]"),
    ({"target_range": ((0, 1), (1, 0))}, r"target_range\[1\]"),
    ({"dt": 3e-3}, "control_dt"),
    ({"integrator": "euler"}, "integrator"),
    ({"observation": "pixels"}, "observation"),
    ({"params": 3}, "params"),
    ({"geometric_stiffening": "yes"}, "geometric_stiffening"),
    ({"settle_weight": -1.0}, "settle_weight"),
])
def test_bad_arguments_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ChainEnv(**kwargs)


def test_bad_actions_and_options_raise_before_anything_changes():
    env = ChainEnv()
    env.reset(seed=0)
    env.step(np.array([0.5, 0.5]))
    q = env.simulator.q.copy()
    for bad in ([0.1], [[0.1, 0.2]], [math.nan, 0.0], "x"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    np.testing.assert_array_equal(env.simulator.q, q)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"goal": (0, 0)})
    with pytest.raises(ValueError, match="target"):
        env.reset(options={"target": (0.0, 10.0)})
    np.testing.assert_array_equal(env.simulator.q, q)
    _, info = env.reset(options={"target": (0.3, -0.2), "initial": (0.1, 0.0)})
    assert info["target"].tolist() == [0.3, -0.2] and info["joint_angles"].tolist() == [0.1, 0.0]
    assert env.step([2.0, -3.0])[4]["torques"].tolist() == [0.3, -0.1]  # clipped to the limits


def test_leaving_the_state_bounds_terminates_with_the_cost_of_the_time_left():
    env = ChainEnv(max_torque=(50.0, 20.0))
    env.reset(seed=0)
    for k in range(200):  # noqa: B007 - k counts the steps taken
        _, reward, terminated, truncated, info = env.step(np.array([1.0, -1.0]))
        if terminated:
            break
    assert terminated and info["out_of_bounds"] in ("joint rate", "tip deflection", "modal coordinate", "modal rate")
    left = (800 - (k + 1)) * 0.01
    assert info["reward_termination"] == pytest.approx(-left * env.task.cost_rate_at_bounds(env.task.bands))
    assert np.all(np.isfinite(env.step(np.zeros(2))[0]))


def test_a_settled_arm_is_reported_settled():
    env = ChainEnv()
    env.reset(seed=0, options={"target": (0.0, 0.0)})
    _, _, _, _, info = env.step(np.zeros(2))
    assert info["settled"] and info["reward_settle"] == 0.0 and info["reward_angle"] == 0.0


@pytest.mark.parametrize("torques", ["smooth", "bang-bang"])
def test_the_env_step_follows_the_arm_under_held_torques(torques):
    """docs/two_link_stator.md: 6 s of held torques, the default 2 ms step against 0.25 ms."""
    if torques == "smooth":
        actions = _smooth_actions(600)
    else:
        actions = np.repeat(np.sign(np.random.default_rng(1).normal(size=(12, 2))), 50, axis=0)

    def run(dt):
        env = ChainEnv(dt=dt)
        env.reset(seed=0)
        return np.array([np.r_[info["joint_angles"], info["tip_deflections"]]
                         for info in (env.step(a)[4] for a in actions)])

    reference, default = run(2.5e-4), run(ChainConfig().dt)
    error = np.abs(default - reference).max(axis=0)
    peaks = np.abs(reference).max(axis=0)
    assert error[0] < 5e-4 and error[1] < 5e-3  # measured 2.1e-4 and 2.5e-3 rad (smooth)
    assert np.all(error[2:] / peaks[2:] < 1e-2)  # 0.27 % and 0.71 %


def test_the_default_arm_is_documented():
    assert DEFAULT_PARAMETERS.stator_inertias == (1e-2,) and DEFAULT_PARAMETERS.n_modes == (2, 2)
    assert "{arguments}" not in ChainEnv.__doc__ and "| `max_torque` |" in ChainEnv.__doc__


def test_vectorised_by_gymnasium_and_rendered():
    venv = gym.make_vec("FlexArm2Goals-v0", num_envs=3, vectorization_mode="sync")
    obs, info = venv.reset(seed=[0, 1, 2])
    assert obs.shape == (3, 16) and info["target"].shape == (3, 2)  # 2 + 2 modes: 8 + 4 + 4 entries
    assert len({tuple(t) for t in info["target"]}) == 3  # one goal per seed
    obs, reward, terminated, truncated, info = venv.step(np.zeros((3, 2), dtype=np.float32))
    assert reward.shape == (3,) and not terminated.any()
    venv.close()
    env = gym.make("FlexArm2-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (500, 500, 3) and frame.dtype == np.uint8 and frame.min() < 100  # links drawn
    with pytest.raises(ValueError, match="render_mode"):
        ChainEnv(render_mode="ascii")


def _single_rollout(seed, actions, **kwargs):
    """One sub-environment's series as a single env with NEXT_STEP autoreset would give them."""
    env = ChainEnv(**kwargs)
    obs, info = env.reset(seed=seed)
    out, reset_next = [(obs, 0.0, False, False, info["joint_angles"])], False
    for a in actions:
        if reset_next:
            obs, info = env.reset()
            out.append((obs, 0.0, False, False, info["joint_angles"]))
            reset_next = False
            continue
        obs, r, te, tr, info = env.step(a)
        out.append((obs, r, te, tr, info["joint_angles"]))
        reset_next = te or tr
    return out


@pytest.mark.parametrize("kwargs", [{}, {"observation_noise": 0.05, "horizon": 0.3}], ids=["plain", "noisy-short"])
def test_the_batched_env_is_n_single_envs_bit_for_bit(kwargs):
    from flexarm_env.envs.chain_vector import ChainVectorEnv

    N, steps = 3, 45
    actions = np.stack([_smooth_actions(steps, seed=s) for s in range(N)], axis=1)  # (steps, N, 2)
    venv = gym.make_vec("FlexArm2Goals-v0", num_envs=N, vectorization_mode="vector_entry_point", **kwargs)
    assert isinstance(venv.unwrapped, ChainVectorEnv)
    obs, info = venv.reset(seed=10)
    series = [(obs, np.zeros(N), np.zeros(N, bool), np.zeros(N, bool), info["joint_angles"])]
    for k in range(steps):
        o, r, te, tr, info = venv.step(actions[k].astype(np.float32))
        series.append((o, r, te, tr, info["joint_angles"]))
    for i in range(N):
        single = _single_rollout(10 + i, actions[:, i].astype(np.float32), target_range=((-1.5707963267948966,
                                 1.5707963267948966),) * 2, **kwargs)
        for (so, sr, ste, str_, sa), (bo, br, bte, btr, ba) in zip(single, series, strict=True):
            np.testing.assert_array_equal(bo[i], so)
            assert br[i] == sr and bte[i] == ste and btr[i] == str_
            np.testing.assert_array_equal(ba[i], sa)
    venv.close()


def test_the_batched_env_checks_its_input_and_resets_in_the_same_step():
    from gymnasium.vector import AutoresetMode

    from flexarm_env.envs.chain_vector import ChainVectorEnv

    venv = ChainVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP, horizon=0.05)
    venv.reset(seed=0)
    for bad in (np.zeros((2, 1)), np.zeros(4), [[0.0, math.nan], [0.0, 0.0]]):
        with pytest.raises(ValueError, match="actions"):
            venv.step(bad)
    x = venv._sim.x.copy()
    with pytest.raises(ValueError, match="sub-environment 1"):
        venv.reset(options={"target": [[0.1, 0.1], [0.1, 99.0]]})
    np.testing.assert_array_equal(venv._sim.x, x)  # nothing changed
    for _ in range(4):
        venv.step(np.ones((2, 2), dtype=np.float32))
    obs, _, _, truncated, info = venv.step(np.ones((2, 2), dtype=np.float32))
    assert truncated.all() and info["_final_obs"].all()
    assert info["time"].tolist() == [0.0, 0.0] and info["final_info"]["time"][0] == pytest.approx(0.05)
    assert not np.array_equal(info["final_obs"][0], obs[0])  # the first observation of the next episode
    with pytest.raises(ValueError, match="sync"):
        ChainVectorEnv(2, observation="sensors")
