"""A bumped env id: the old one warns and is its successor, for one minor release."""

import gymnasium as gym
import numpy as np
import pytest

import agents  # noqa: F401  (registers the residual envs)
from agents.env_ids import ENV_IDS
from agents.residual import DEPRECATED_ENVS


@pytest.mark.parametrize("old", sorted(DEPRECATED_ENVS))
def test_a_deprecated_id_warns_and_runs_its_successor(old):
    new = DEPRECATED_ENVS[old]
    assert old not in ENV_IDS and new in ENV_IDS  # nothing trains on the old id
    with pytest.warns(DeprecationWarning, match=new):
        env = gym.make(old)
    twin = gym.make(new)
    a = np.full(env.action_space.shape, 0.3, dtype=np.float32)
    for e in (env, twin):
        e.reset(seed=1)
    for _ in range(3):
        one, two = env.step(a), twin.step(a)
        np.testing.assert_array_equal(one[0], two[0])
        assert one[1] == two[1]
