"""One registry: make_controller(name, env) builds a controller for any arm it applies to and
names the arms it does not."""

import gymnasium as gym
import pytest

import agents  # noqa: F401  (registers the residual envs)
import flexarm_env  # noqa: F401
from controllers import REGISTRY, CompositeControl, FeedbackLinearization, PDController, arm_of, make_controller
from controllers.chain import ChainComposite, ChainFeedbackLinearization, ChainPD
from controllers.registry import controllers_for

ONE_LINK = ("FlexArm-v0", "FlexArmTargets-v0", "FlexArmUnmodelled-v0", "FlexArmTargetsUnmodelled-v0",
            "FlexArmResidual-v0")
CHAINS = ("FlexArm2-v0", "FlexArm2Goals-v0", "FlexArm2Residual-v1", "FlexArm3-v0", "FlexArm3Residual-v1")


@pytest.mark.parametrize("env_id", ONE_LINK + CHAINS)
def test_the_arm_of_every_registered_env(env_id):
    assert arm_of(gym.make(env_id)) == ("chain" if env_id in CHAINS else "one-link")


@pytest.mark.parametrize("name, one, two", [("pd", PDController, ChainPD),
                                            ("fl", FeedbackLinearization, ChainFeedbackLinearization),
                                            ("composite", CompositeControl, ChainComposite)])
def test_the_same_name_builds_each_arms_controller(name, one, two):
    assert type(make_controller(name, gym.make("FlexArm-v0"))) is one
    for env_id in ("FlexArm2-v0", "FlexArm3-v0"):
        controller = make_controller(name, gym.make(env_id))
        assert type(controller) is two
        env = gym.make(env_id)
        obs, _ = env.reset(seed=0)
        action, _ = controller.predict(obs)
        assert env.action_space.contains(action) and action.shape == (env.unwrapped.n_joints,)


@pytest.mark.parametrize("name", ["zv", "zvd", "time_optimal", "nmpc"])
def test_a_controller_names_the_arms_it_applies_to(name):
    for env_id in ("FlexArm2-v0", "FlexArm3-v0"):
        with pytest.raises(ValueError, match=rf"controller '{name}' applies to the one-link arm, not to the chain "
                                             rf"arm of '{env_id}'; the chain arm's controllers are"):
            make_controller(name, gym.make(env_id))


def test_unknown_names_and_foreign_envs_are_refused():
    with pytest.raises(ValueError, match="unknown controller 'two_link_pd'"):
        make_controller("two_link_pd", gym.make("FlexArm2-v0"))
    with pytest.raises(ValueError, match="is not a flexarm env"):
        make_controller("pd", gym.make("Pendulum-v1"))
    assert controllers_for("chain") == ["fl", "composite", "pd"]
    assert controllers_for("one-link") == list(REGISTRY)
