"""One controller family: every controller is a Controller on n joints, and at n = 1 the chain
family's laws are the one-link family's (the paper's equations written out)."""

import math

import gymnasium as gym
import numpy as np
import pytest

import agents  # noqa: F401  (registers the residual envs)
import flexarm_env  # noqa: F401
from controllers import (
    REGISTRY,
    ChainComposite,
    ChainController,
    ChainFeedbackLinearization,
    ChainPD,
    CompositeControl,
    Controller,
    FeedbackLinearization,
    OneLinkController,
    PDController,
    make_controller,
)
from controllers.gains import gains_from_first_mode
from flexarm_env.model import ArmParameters
from flexarm_env.simulation.arm import ArmState

PAIRS = [(PDController, ChainPD), (FeedbackLinearization, ChainFeedbackLinearization),
         (CompositeControl, ChainComposite)]


def random_states(n_modes, count, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-1.0, 2.5), rng.uniform(-3.0, 3.0), rng.normal(0.0, 0.01, n_modes),
               rng.normal(0.0, 0.1, n_modes))


@pytest.mark.parametrize("one, chain", PAIRS, ids=lambda c: c.__name__)
def test_the_chain_law_on_one_link_is_the_one_link_law(one, chain):
    """The n-joint law on the paper's arm as a 1-link chain, at the one-link gains' bandwidth, gives the
    one-link law's torque at random states: one family, whose one-link members are the paper's equations."""
    params = ArmParameters()
    bandwidth = gains_from_first_mode(params).omega_c
    a = one(target=math.pi / 2, max_torque=1e9)
    b = chain(target=[math.pi / 2], max_torque=[1e9], params=params.chain(), bandwidth=bandwidth, control_dt=0.005)
    assert a.n_joints == b.n_joints == 1
    worst = 0.0
    for theta, theta_dot, q, q_dot in random_states(params.n_modes, 25):
        expected = a.torques(0.1, np.array([theta]), np.array([theta_dot]), q, q_dot)
        got = b.torques(0.1, np.array([theta]), np.array([theta_dot]), q, q_dot)
        assert expected.shape == got.shape == (1,)
        worst = max(worst, abs(got[0] - expected[0]) / max(1.0, abs(expected[0])))
    assert worst < 1e-12  # measured 2.3e-14 (composite), 1.7e-14 (feedback linearization), 0 (PD)


def test_another_bandwidth_is_another_law():
    """The agreement above is not vacuous: at another bandwidth the chain law's torque differs."""
    params = ArmParameters()
    a = FeedbackLinearization(target=math.pi / 2, max_torque=1e9)
    b = ChainFeedbackLinearization(target=[math.pi / 2], max_torque=[1e9], params=params.chain(),
                                   bandwidth=1.1 * gains_from_first_mode(params).omega_c)
    theta, theta_dot, q, q_dot = next(random_states(params.n_modes, 1))
    args = (0.0, np.array([theta]), np.array([theta_dot]), q, q_dot)
    assert abs(a.torques(*args)[0] - b.torques(*args)[0]) > 1e-3


@pytest.mark.parametrize("env_id", ["FlexArm-v0", "FlexArm2-v0", "FlexArm3-v0"])
def test_every_registered_controller_is_a_controller_on_the_envs_joints(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    n = env.unwrapped.n_joints
    for name in REGISTRY:
        if name in ("time_optimal", "nmpc"):  # solve a plan on first use: tests/controllers/test_optimal.py
            continue
        try:
            controller = make_controller(name, env)
        except ValueError as error:
            assert "applies to the" in str(error)
            continue
        assert isinstance(controller, Controller)
        family = OneLinkController if env_id == "FlexArm-v0" else ChainController
        assert isinstance(controller, family)
        assert controller.n_joints == n and controller.torque_limits.shape == (n,)
        action, _ = controller.predict(obs)
        assert action.shape == env.action_space.shape and env.action_space.contains(action)


def test_one_link_torques_is_its_torque():
    controller = CompositeControl(target=1.0)
    for theta, theta_dot, q, q_dot in random_states(2, 5, seed=1):
        state = ArmState(t=0.2, theta=theta, theta_dot=theta_dot, q=q, q_dot=q_dot)
        assert controller.torques(0.2, [theta], [theta_dot], q, q_dot)[0] == controller.torque(0.2, state)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "20", True, None])
def test_both_families_check_their_torque_limits_alike(bad):
    with pytest.raises(ValueError, match="max_torque must be"):
        PDController(max_torque=bad)
    with pytest.raises(ValueError, match=r"max_torque\[1\] must be"):
        ChainPD(max_torque=[0.3, bad])
    with pytest.raises(ValueError, match="max_torque must each hold 2 values"):
        ChainPD(max_torque=[0.3, 0.1, 0.2])


def test_predict_without_the_observation_spec_names_the_class():
    for controller in (PDController(), ChainPD()):
        with pytest.raises(ValueError, match=rf"{type(controller).__name__}.predict\(\) needs the env's observation"):
            controller.predict(np.zeros(8))
