"""The simulator's public layout: what upper layers read instead of offsets of their own."""

import numpy as np
import pytest

from flexarm_env.model import ArmParameters, chain_arm
from flexarm_env.simulation import MBDArm, MBDSimulator, StateLayout
from flexarm_env.simulation.layout import BAD_INPUT, OK, STATUS_MESSAGES

from ..model.systems import two_link_flexible


@pytest.mark.parametrize("system", [chain_arm(ArmParameters()), two_link_flexible()], ids=["one-link", "two-link"])
def test_layout_slices_are_the_simulator_s_state(system):
    sim = MBDSimulator(system)
    sim.reset()
    sim.step(np.full(system.n_inputs, 0.7), 5)
    lay = sim.layout
    assert lay == StateLayout.of(system)
    x = sim._x
    assert lay.size == x.size == 2 * (5 * system.n_coordinates + system.n_constraints) + system.n_inputs
    np.testing.assert_array_equal(x[lay.positions], sim.q)
    np.testing.assert_array_equal(x[lay.velocities], sim.qd)
    np.testing.assert_array_equal(x[lay.accelerations], sim.qdd)
    np.testing.assert_array_equal(x[lay.multipliers], sim.lam)
    np.testing.assert_array_equal(x[lay.held_input], sim.input)
    assert lay.next_state.stop - lay.next_state.start == lay.multipliers.stop
    views = lay.views(x)
    np.testing.assert_array_equal(views.q, sim.q)
    np.testing.assert_array_equal(views.lam, sim.lam)
    # the blocks tile the vector: nothing overlaps, nothing is left out
    blocks = [lay.positions, lay.velocities, lay.accelerations, lay.inertial_forces, lay.internal_forces,
              lay.multipliers, lay.next_state, lay.held_input]
    assert [b.start for b in blocks[1:]] == [b.stop for b in blocks[:-1]] and blocks[-1].stop == lay.size


def test_status_codes_and_settings_are_public():
    sim = MBDSimulator(chain_arm(ArmParameters()), "newmark", dt=2e-3, newton_tol=1e-9, max_iterations=7)
    assert STATUS_MESSAGES[OK] == "ok" and BAD_INPUT in STATUS_MESSAGES
    s = sim.settings
    assert (s.h, s.tol, s.max_iterations) == (2e-3, 1e-9, 7)
    np.testing.assert_array_equal(s.coefficients, sim.integrator.coefficients)


def test_arm_coordinates_name_the_joint_and_the_modes():
    arm = MBDArm()
    c = arm.coordinates
    names = arm.system.coordinate_names
    assert names[c.theta] == "link1.theta"
    assert [names[c.modes + i] for i in range(c.n_modes)] == ["link1.q1", "link1.q2"]
    arm.reset(theta=0.3, q=[0.01, -0.002])
    q, _ = arm.state_arrays()
    assert q[c.theta] == 0.3 and arm.tip_deflection() == pytest.approx(c.tip_shape @ q[c.modes:c.modes + 2])
