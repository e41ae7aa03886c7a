"""Hardening of the envs' inputs: actions that are not real numbers (complex, strings, bytes,
objects, booleans) are refused like NaN, before anything changes, on FlexArm-v0, FlexArm2-v0,
their batched envs and the residual envs; FlexArm2-v0 refuses a joint step over 2 pi like
FlexArm-v0 does."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from flexarm_env.envs.chain import ChainEnv
from flexarm_env.envs.chain_config import ChainConfig
from flexarm_env.envs.chain_vector import ChainVectorEnv
from flexarm_env.envs.flexarm import FlexArmEnv
from flexarm_env.envs.vector import FlexArmVectorEnv


def _bad_actions(shape: tuple) -> dict:
    """Actions of the right shape (where they have one) that are not real numbers."""
    n = int(np.prod(shape))
    return {
        "complex array": np.full(shape, 0.5 + 2j),
        "complex with zero imaginary part": np.full(shape, 0.5 + 0j),
        "python complex list": np.full(shape, 1 + 2j).tolist(),
        "string": "0.5",
        "string array": np.full(shape, "a"),
        "numeric string array": np.full(shape, "0.5"),
        "bytes": b"0.5",
        "bytes array": np.full(shape, b"0.5"),
        "object array": np.array([0.5] * n, dtype=object).reshape(shape),
        "bool array": np.ones(shape, dtype=bool),
        "datetime array": np.full(shape, np.datetime64("2020-01-01")),
    }


def _snapshot(env) -> list:
    """Everything a refused step could have changed (copies)."""
    u = env.unwrapped
    if isinstance(u, FlexArmEnv):
        q, qd = u.physics.state_arrays()
        return [q.copy(), qd.copy(), u.physics.t, u._steps, u.task.torque, u.np_random.bit_generator.state]
    if isinstance(u, ChainEnv):
        s = u.simulator
        return [s.q.copy(), s.qd.copy(), s.t, u._steps, u.task.torques.copy(), u.np_random.bit_generator.state]
    return [u._sim.x.copy(), u._steps.copy(), u._autoreset.copy()]  # the batched envs


def _assert_same(before, after):
    for a, b in zip(before, after, strict=True):
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b


def _check_refused(env, action, what):
    before = _snapshot(env)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning (a silent cast), no other warning
        with pytest.raises(ValueError, match="action") as caught:
            env.step(action)
    message = str(caught.value)
    assert "\n" not in message
    dtype = np.asarray(action).dtype if not isinstance(action, (str, bytes)) else type(action).__name__
    assert str(dtype) in message or type(action).__name__ in message, (what, message)
    _assert_same(before, _snapshot(env))
    return message


SINGLE = {"FlexArm-v0": (lambda: FlexArmEnv(), (1,)), "FlexArm2-v0": (lambda: ChainEnv(), (2,))}


@pytest.mark.parametrize("env_id", SINGLE)
def test_single_env_refuses_actions_that_are_not_real_numbers(env_id):
    make, shape = SINGLE[env_id]
    env = make()
    env.reset(seed=0)
    for what, action in _bad_actions(shape).items():
        _check_refused(env, action, what)
    complex_message = _check_refused(env, np.full(shape, 1 + 2j), "complex")
    assert "complex128" in complex_message
    # real ints and floats of any precision still pass, and step
    for ok in (np.zeros(shape, dtype=np.float32), np.zeros(shape, dtype=np.int64), np.zeros(shape).tolist()):
        env.step(ok)
    if shape == (1,):
        env.step(0)
        env.step(np.float16(0.25))
    env.close()


@pytest.mark.parametrize("env_id", SINGLE)
def test_single_env_still_refuses_nan_and_wrong_shapes(env_id):
    make, shape = SINGLE[env_id]
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(shape, np.nan))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((3,)))
    env.close()


BATCHED = {"FlexArm-v0": (lambda: FlexArmVectorEnv(2), (2, 1)), "FlexArm2-v0": (lambda: ChainVectorEnv(2), (2, 2))}


@pytest.mark.parametrize("env_id", BATCHED)
def test_batched_env_refuses_actions_that_are_not_real_numbers(env_id):
    make, shape = BATCHED[env_id]
    env = make()
    env.reset(seed=0)
    for what, action in _bad_actions(shape).items():
        _check_refused(env, action, what)
    env.step(np.zeros(shape, dtype=np.float32))
    env.step(np.zeros(shape, dtype=np.int32))
    env.close()


def test_residual_envs_refuse_actions_that_are_not_real_numbers():
    import gymnasium as gym

    import agents  # noqa: F401  (registers the residual envs)

    for env_id, shape in (("FlexArmResidual-v0", (1,)), ("FlexArm2Residual-v1", (2,))):
        env = gym.make(env_id)
        env.reset(seed=0)
        inner = env.unwrapped
        for what, action in _bad_actions(shape).items():
            before = _snapshot(inner)
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                with pytest.raises(ValueError, match="action") as caught:
                    env.step(action)
            assert "\n" not in str(caught.value), what
            _assert_same(before, _snapshot(inner))
        env.step(np.zeros(shape, dtype=np.float32))
        env.close()


# -- FlexArm2-v0: a joint step over 2 pi ---------------------------------------------------------------------------


def test_two_link_config_refuses_a_joint_step_over_two_pi():
    with pytest.raises(ValueError, match="2 pi") as caught:
        ChainConfig.from_arguments(target=(4.0, 0.0), initial=(-3.0, 0.0))
    assert "shoulder" in str(caught.value) and "target" in str(caught.value)
    with pytest.raises(ValueError, match="2 pi"):
        ChainConfig.from_arguments(target=(0.0, 6.0), initial_range=((-0.5, 0.5), (-1.0, 0.0)))  # elbow: up to 7 rad
    with pytest.raises(ValueError, match="2 pi"):
        # shoulder: up to 6.5 rad
        ChainConfig.from_arguments(initial=(3.5, 0.0), target_range=((-3.0, 3.0), (0.0, 0.0)))
    ChainConfig.from_arguments(target=(3.0, -3.0), initial=(-3.0, 3.0))  # 6 rad: under 2 pi, accepted
    everywhere = ((-math.pi, math.pi),) * 2
    ChainConfig.from_arguments(initial_range=everywhere, target_range=everywhere)  # 2 pi at most


#: FlexArm2-v0 from rest at (-1, -1) rad to (0.5, 0.5) rad.
START_AND_TARGET = {"initial": (-1.0, -1.0), "target": (0.5, 0.5)}


@pytest.mark.parametrize("options", [
    {"target": (4.0, 0.0), "initial": (-3.0, 0.0)},  # the shoulder steps 7 rad
    {"target": (0.0, 5.5)},  # from the configured initial: the elbow steps 6.5 rad
    {"initial": (-6.0, 0.0)},  # to the configured target: the shoulder steps 6.5 rad
])
def test_two_link_reset_refuses_a_joint_step_over_two_pi_before_anything_changes(options):
    env = ChainEnv(**START_AND_TARGET)
    env.reset(seed=0)
    env.step(np.ones(2, dtype=np.float32))
    before = _snapshot(env)
    target = env.unwrapped.task.target.copy()
    with pytest.raises(ValueError, match="exceeds 2 pi"):
        env.reset(seed=5, options=options)
    _assert_same(before, _snapshot(env))
    np.testing.assert_array_equal(env.unwrapped.task.target, target)
    env.step(np.zeros(2, dtype=np.float32))  # still usable
    env.close()


def test_two_link_reset_refuses_a_step_a_drawn_start_could_make_too_large():
    env = ChainEnv(initial_range=((-1.0, 1.0), (0.0, 0.0)), target=(0.5, 0.0))
    env.reset(seed=0)
    before = _snapshot(env)
    with pytest.raises(ValueError, match="exceeds 2 pi"):
        env.reset(options={"target": (5.5, 0.0)})  # 5.5 - (-1) = 6.5 rad for some draws
    _assert_same(before, _snapshot(env))
    env.reset(options={"target": (5.0, 0.0)})  # at most 6 rad: accepted


def test_two_link_batched_reset_refuses_a_joint_step_over_two_pi_before_anything_changes():
    env = ChainVectorEnv(2, **START_AND_TARGET)
    env.reset(seed=0)
    env.step(np.ones((2, 2), dtype=np.float32))
    before = _snapshot(env)
    with pytest.raises(ValueError, match="sub-environment 1: .*exceeds 2 pi"):
        env.reset(options={"target": np.array([[0.5, 0.5], [0.0, 5.5]])})
    _assert_same(before, _snapshot(env))
