"""simulate(): any assembled system, torque(t) per step, feedback laws, named read-outs."""

import math

import numpy as np
import pytest

from flexarm_env import SimulationError
from flexarm_env.simulation import MBDArm, MBDSimulator, simulate

from ..conftest import bang_bang
from ..model.systems import two_link_flexible


def _hand_loop(system, inputs, dt=1e-3):
    """The reference: one MBDSimulator.step per step, the state read before each step."""
    sim = MBDSimulator(system, dt=dt)
    sim.reset()
    qs, lams = [], []
    for u in inputs:
        sim.step(u, 0)  # the input jump, as simulate() records it
        qs.append(sim.q.copy())
        lams.append(sim.lam.copy())
        sim.step(u, 1)
    qs.append(sim.q.copy())
    lams.append(sim.lam.copy())
    return np.array(qs), np.array(lams)


def test_a_two_link_system_with_a_time_function_matches_the_step_by_step_loop_bitwise():
    system = two_link_flexible()

    def torque(t):
        return [math.sin(20 * t), 0.5 * math.cos(15 * t)]

    res = simulate(torque, 0.05, system=system, readouts={"elbow": lambda t, q, qd: q[2]})
    inputs = np.array([torque(k * 1e-3) for k in range(50)])
    q_ref, lam_ref = _hand_loop(system, inputs)
    np.testing.assert_array_equal(res.q, q_ref)
    np.testing.assert_array_equal(res.lam, lam_ref)
    np.testing.assert_array_equal(res.input[:50], inputs)
    np.testing.assert_array_equal(res.readouts["elbow"], res.q[:, 2])
    name = system.coordinate_names[3]
    np.testing.assert_array_equal(res[name], res.q[:, 3])
    assert res.point(system.body_names[0], (0.0, 0.0)).shape == (51, 2)
    assert res.constraint_residual.max() < 1e-9


def test_a_feedback_law_on_a_system_is_held_over_its_control_period():
    system = two_link_flexible()
    seen = []

    def law(t, state):
        seen.append(t)
        assert state.q.shape == (system.n_coordinates,) and state.t == pytest.approx(t)
        return [0.1 + t, -0.1]

    res = simulate(law, 0.02, system=system, control_dt=5e-3)
    assert seen == pytest.approx([0.0, 0.005, 0.01, 0.015, 0.02])
    assert np.all(res.input[0:5] == res.input[0]) and np.all(res.input[5:10] == res.input[5])


def test_arm_runs_are_unchanged_by_the_arm_cache_and_a_time_function_equals_the_law_form():
    a = simulate(bang_bang, 0.3)
    b = simulate(bang_bang, 0.3)
    c = simulate(lambda t: bang_bang(t), 0.3)  # torque(t): sampled every step, as a law with control_dt = dt
    for r in (b, c):
        np.testing.assert_array_equal(a.theta, r.theta)
        np.testing.assert_array_equal(a.lam, r.lam)
    # the same numbers as stepping the arm by hand
    arm = MBDArm()
    arm.reset()
    for k in range(300):
        arm.step(bang_bang(k * 1e-3), 1)
    assert arm.joint_angle() == a.theta[-1]


def test_bad_inputs_of_the_general_simulate_are_named():
    system = two_link_flexible()
    with pytest.raises(ValueError, match="interpolation='linear' is for a torque"):
        simulate(lambda t: [0.0, 0.0], 0.01, system=system, control_dt=5e-3, interpolation="linear")
    with pytest.raises(ValueError, match="interpolation must be one of"):
        simulate(lambda t: [0.0, 0.0], 0.01, system=system, interpolation="cubic")
    with pytest.raises(ValueError, match="2 number"):
        simulate(lambda t: 1.0, 0.01, system=system)
    with pytest.raises(ValueError, match="finite"):
        simulate(lambda t: [math.nan, 0.0], 0.01, system=system)
    with pytest.raises(ValueError, match="readouts"):
        simulate([0.0, 0.0], 0.01, system=system, readouts={"x": 1})
    with pytest.raises(ValueError, match="model must be 'mbd'"):
        simulate([0.0, 0.0], 0.01, system=system, model="lagrange")
    with pytest.raises(ValueError, match="readouts are for a system"):
        simulate(0.0, 0.01, readouts={"x": lambda t, q, qd: 0.0})


def test_a_failing_run_raises_and_the_next_run_of_the_same_arm_starts_clean():
    from flexarm_env.model import ArmParameters

    p = ArmParameters(hub_inertia=0.0, payload_mass=0.0, payload_inertia=0.0)
    with pytest.raises(SimulationError):
        simulate(1e4, 0.05, params=p)
    a = simulate(1.0, 0.05, params=p)
    fresh = MBDArm(p)
    fresh.reset()
    fresh.step(1.0, 50)
    assert a.theta[-1] == fresh.joint_angle()


def test_simulate_and_the_env_agree_to_the_last_bit():
    """The same arm, torque and steps: simulate()'s read-outs are FlexArm-v0's info values."""
    import gymnasium as gym

    import flexarm_env  # noqa: F401

    env = gym.make("FlexArm-v0")
    env.reset(seed=0)
    infos = [env.step(np.array([0.3], np.float32))[4] for _ in range(60)]
    r = simulate(float(np.float32(0.3)) * 20.0, 0.3)
    for key, series in (("theta", r.theta), ("theta_dot", r.theta_dot), ("tip_deflection", r.tip_deflection)):
        np.testing.assert_array_equal([i[key] for i in infos], series[5::5])
    np.testing.assert_array_equal([i["multipliers"] for i in infos][-1], env.unwrapped.physics.multipliers())


def test_a_time_function_with_a_control_period_is_held_like_a_law_and_linear_equals_hold_for_a_constant():
    system = two_link_flexible()

    def torque(t):
        return [math.sin(20 * t), 0.5 * math.cos(15 * t)]

    held = simulate(torque, 0.02, system=system, control_dt=5e-3)
    law = simulate(lambda t, state: torque(t), 0.02, system=system, control_dt=5e-3)
    np.testing.assert_array_equal(held.q, law.q)
    np.testing.assert_array_equal(held.input, law.input)
    assert np.all(held.input[0:5] == held.input[0]) and np.all(held.input[5:10] == held.input[5])
    constant = simulate(lambda t: [0.3, -0.1], 0.02, system=system)
    linear = simulate(lambda t: [0.3, -0.1], 0.02, system=system, interpolation="linear")
    np.testing.assert_array_equal(constant.q, linear.q)
    # a smooth torque: linear differs from hold by O(dt), and records the samples it used
    smooth = simulate(torque, 0.02, system=system, interpolation="linear")
    hold = simulate(torque, 0.02, system=system)
    np.testing.assert_array_equal(smooth.input, hold.input)
    assert 0 < np.abs(smooth.q - hold.q).max() < 1e-3
