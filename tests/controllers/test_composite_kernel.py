"""Composite control compiled (controllers.composite_kernel) against its reference laws, and the chains'
gain schedule (controllers.gain_schedule) against the gains solved at the exact angles."""

import math

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import flexarm_env  # noqa: F401
from controllers import CompositeControl, make_controller
from controllers.chain import ChainComposite, ChainController
from controllers.gain_schedule import INTERPOLATION_BOUND, GainSchedule
from controllers.lqr import sampled_lqr, sampled_lqr_kernel
from controllers.one_link import OneLinkController

#: What the compiled laws must match of the reference ones (measured 1e-14 on one link, 2e-12 on the chains).
RTOL = 1e-9


def one_link_observation(spec, theta, rate, q, q_dot, target, tip=1e-3):
    """FlexArm-v0's observation of a state (float64, so that it decodes to these values to rounding)."""
    return np.concatenate([[theta - target, rate], q, q_dot, [tip, target]]) / spec.scales


def test_the_one_link_compiled_law_is_the_reference_law(rng):
    """predict's torque (its last_split) against control() at random states, and the slow part against
    slow_torque(); the actions saturate and scale as the reference's."""
    env = gym.make("FlexArm-v0")
    policy = make_controller("composite", env)
    spec = env.unwrapped.observation_spec
    for _ in range(50):
        theta, rate, target = rng.uniform(-4, 4), rng.uniform(-6, 6), rng.uniform(-2, 2)
        q, q_dot = rng.normal(0, 0.02, 2), rng.normal(0, 0.3, 2)
        v = one_link_observation(spec, theta, rate, q, q_dot, target) * spec.scales  # what predict decodes
        theta, rate, q, q_dot, target = v[0] + v[-1], v[1], v[2:4], v[4:6], v[-1]
        action, _ = policy.predict(one_link_observation(spec, theta, rate, q, q_dot, target))
        slow, fast = policy.last_split
        reference = policy.control(0.0, theta, rate, q, q_dot, target, 0.0)
        np.testing.assert_allclose(slow + fast, reference, rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(slow, policy.slow_torque(theta, rate, target), rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(action[0], policy.saturate(reference) / policy.max_torque, rtol=1e-6, atol=1e-7)
    assert policy.compiled_constants() is not None


def test_the_one_link_compiled_predict_keeps_the_policy_state(rng):
    """The same actions and policy states as OneLinkController.predict (the reference), with and without a state,
    with episode starts, on a batch; a model without the rotational symmetry keeps the reference path."""
    env = gym.make("FlexArm-v0")
    policy, reference = make_controller("composite", env), make_controller("composite", env)
    obs, _ = env.reset(seed=0)
    state = ref_state = None
    for k in range(40):
        start = np.array([k % 7 == 0])
        a, state = policy.predict(obs, state=state, episode_start=start)
        b, ref_state = OneLinkController.predict(reference, obs, state=ref_state, episode_start=start)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)  # float32 actions of torques equal to 1e-14
        np.testing.assert_array_equal(state, ref_state)
        obs, *_ = env.step(a)
    batch = np.stack([obs, env.unwrapped.observation_spec.scales * 0.0, obs])
    for kwargs in ({}, {"state": np.array([[1.0, 0.2], [2.0, 0.3], [0.5, 0.1]])},
                   {"state": np.ones((3, 2)), "episode_start": np.array([True, False, False])}):
        a, s = policy.predict(batch, **kwargs)
        b, t = OneLinkController.predict(reference, batch, **kwargs)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(s, t)
        assert a.shape == (3, 1) and a.dtype == np.float32

    def tilted(theta, theta_dot, target, slow=None):  # a slow law that is not the same at every angle
        return CompositeControl.slow_torque(policy, theta, theta_dot, target, slow) + 0.1 * math.sin(theta)

    policy.slow_torque = reference.slow_torque = tilted
    policy._law = policy.compiled_constants()
    assert policy._law is None
    np.testing.assert_array_equal(policy.predict(batch)[0], OneLinkController.predict(reference, batch)[0])


def chain_observation(controller, angles, rates, q_f, q_f_dot, target):
    """The state observation of a chain controller's env at these values (float64)."""
    i_target, i_error, i_rate, i_q, i_qd = controller._observation_names()
    spec = controller.observation_spec
    v = np.zeros(len(spec.scales))
    v[i_target], v[i_error], v[i_rate], v[i_q], v[i_qd] = target, angles - target, rates, q_f, q_f_dot
    return v / spec.scales


def decoded(controller, obs):
    """(angles, rates, q_f, q_f_dot, target) that predict reads from ``obs``."""
    i_target, i_error, i_rate, i_q, i_qd = controller._observation_names()
    v = obs * controller.observation_spec.scales
    return v[i_target] + v[i_error], v[i_rate], v[i_q], v[i_qd], v[i_target]


@pytest.mark.parametrize("env_id", ["FlexArm2-v0", "FlexArm3-v0"])
def test_the_chain_compiled_law_is_the_reference_law(env_id, rng):
    """At random states (and targets): the compiled slow torque equals the reference slow_torque (today's
    law, from the projected multibody terms) and the whole compiled law equals control() (the same
    schedule), both to RTOL; the actions are the reference's saturated and scaled torques."""
    cc = ChainComposite.for_env(gym.make(env_id))
    nj, nf = cc.n_joints, cc.model.n - cc.n_joints
    for _ in range(20):
        target = rng.uniform(-1.5, 1.5, nj)
        obs = chain_observation(cc, rng.uniform(-3, 3, nj), rng.normal(0, 1.0, nj), rng.normal(0, 0.01, nf),
                                rng.normal(0, 0.1, nf), target)
        angles, rates, q_f, q_f_dot, target = decoded(cc, obs)
        action, state = cc.predict(obs)
        assert state is None
        slow, fast = cc.last_split
        np.testing.assert_allclose(cc.target, target, atol=1e-6)
        reference = cc.control(0.0, angles, rates, q_f, q_f_dot)
        np.testing.assert_allclose(slow + fast, reference, rtol=RTOL, atol=1e-12)
        if cc.slow_frame == "root":
            angles, rates = cc.root_angles(angles, q_f), cc.root_angles(rates, q_f_dot)
        np.testing.assert_allclose(slow, cc.slow_torque(angles, rates), rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(action, np.clip(reference, -cc.max_torque, cc.max_torque) / cc.max_torque,
                                   rtol=1e-6, atol=1e-7)  # float32


def test_the_chain_compiled_predict_acts_as_the_reference_predict():
    """Over the FlexArm3-v0 move and on a batch: the actions of the Python loop of ChainController.predict,
    the target read from the observation, the same schedule nodes solved."""
    env = gym.make("FlexArm3-v0")
    cc, reference = ChainComposite.for_env(env), ChainComposite.for_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(100):
        a, _ = cc.predict(obs)
        b, _ = ChainController.predict(reference, obs)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)  # float32 actions of torques equal to 1e-12
        obs, *_ = env.step(a)
    assert len(cc.schedule) == len(reference.schedule) > 4
    other = obs.copy()
    i_target = cc._observation_names()[0]
    other[i_target] = 0.2 / cc.observation_spec.scales[i_target]
    batch = np.stack([obs, other, obs])
    a, _ = cc.predict(batch)
    b, _ = ChainController.predict(reference, batch)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)
    np.testing.assert_allclose(cc.target, reference.target)
    with pytest.raises(ValueError, match="finite"):
        cc.predict(np.full_like(obs, np.nan))


@pytest.mark.parametrize("env_id", ["FlexArm2-v0", "FlexArm3-v0"])
def test_the_interpolated_gain_is_within_its_bound_of_the_solved_gain(env_id, rng):
    """At random angles: the schedule's gain within INTERPOLATION_BOUND of the largest entry of the gain solved
    there (scipy), and closer than the former rounding to 0.01 rad was; the nodes the compiled regulator
    solved equal scipy's to 1e-9."""
    cc = ChainComposite.for_env(gym.make(env_id))
    d = cc.n_joints - 1
    errors, rounded = [], []
    for _ in range(12):
        scheduled = rng.uniform(-math.pi, math.pi, d)
        exact = cc.solved_gain(scheduled)
        errors.append(np.abs(cc.fast_gain(scheduled) - exact).max() / np.abs(exact).max())
        rounded.append(np.abs(cc.solved_gain(np.round(scheduled / 0.01) * 0.01) - exact).max() / np.abs(exact).max())
    assert max(errors) < INTERPOLATION_BOUND  # measured over 150 angles: at most 0.9e-3 (two links), 2.1e-3 (three)
    assert np.median(errors) < np.median(rounded)
    node = (3,) * d
    slot = cc.schedule.add(node)
    exact = cc.solved_gain(cc.schedule.node_angles(node))
    np.testing.assert_allclose(cc.schedule.gains[slot], exact, rtol=0, atol=1e-9 * np.abs(exact).max())


def test_the_interpolated_gain_keeps_the_three_link_loop_stable_at_its_target():
    """The fast loop's spectral radius over one control period at the target (root-frame angles), with the
    interpolated gain and with the gain solved there: both below 1 (measured 0.996915 with both)."""
    env = gym.make("FlexArm3-v0")
    cc = ChainComposite.for_env(env)
    scheduled = cc.target[1:]  # the env's target (root-frame angles at rest)
    A, B = cc.fast_subsystem(scheduled)
    n, m = B.shape
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * (cc.control_dt / cc.epsilon))
    for K in (cc.fast_gain(scheduled), cc.solved_gain(scheduled)):
        assert np.max(np.abs(np.linalg.eigvals(E[:n, :n] - E[:n, n:] @ K))) < 1.0


def test_the_compiled_sampled_data_regulator_is_scipys(rng):
    """sampled_lqr_kernel (Pade exponential, doubling) against sampled_lqr (scipy's expm and DARE), on random
    stabilizable systems and on a chain's fast subsystem: the gain and the Riccati solution to 1e-9."""
    cc = ChainComposite()
    systems = [cc.fast_subsystem(np.array([0.7]))]
    for n, m in ((3, 1), (6, 2)):
        systems.append((rng.normal(size=(n, n)), rng.normal(size=(n, m))))
    for A, B in systems:
        n, m = B.shape
        Q, R = np.diag(rng.uniform(1, 40, n)), np.diag(rng.uniform(1, 10, m))
        K, S, doublings = sampled_lqr_kernel(A, B, Q, R, 0.05)
        K_ref, S_ref, _ = sampled_lqr(A, B, Q, R, 0.05)
        assert doublings > 0
        np.testing.assert_allclose(K, K_ref, rtol=0, atol=1e-9 * np.abs(K_ref).max())
        np.testing.assert_allclose(S, S_ref, rtol=0, atol=1e-9 * np.abs(S_ref).max())


def test_the_schedule_grows_and_interpolates_multilinearly():
    """A schedule of a known bilinear-plus-quadratic function: exact on the nodes, the bilinear part exact
    everywhere, the quadratic's error at most h^2/8 per axis; the table keeps every node as it grows."""
    def f(angles):
        a, b = angles
        return np.array([[1.0 + 2.0 * a - b + 0.5 * a * b, a * a]])

    schedule = GainSchedule(f, 2, (1, 2), nodes_per_turn=64)
    h = schedule.step
    rng = np.random.default_rng(0)
    for _ in range(200):
        angles = rng.uniform(0.0, 2 * math.pi - h, 2)
        K = schedule.gain(angles)
        assert abs(K[0, 0] - f(angles)[0, 0]) < 1e-12
        assert -1e-12 <= K[0, 1] - angles[0] ** 2 <= h * h / 8 * 2 + 1e-12  # h^2/8 max|f''|, f'' = 2
    assert len(schedule) > 32 and len(schedule.gains) >= len(schedule)  # grown past its first 32 rows
    for node in ((0, 0), (5, 7), (63, 1)):
        np.testing.assert_allclose(schedule.gain(schedule.node_angles(node)), f(schedule.node_angles(node)))
    np.testing.assert_allclose(schedule.gain(np.array([-h, 2 * math.pi])), schedule.gain(np.array([2 * math.pi - h,
                                                                                                 0.0])))
