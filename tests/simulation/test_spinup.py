"""Kane, Ryan and Banerjee (1987): spin-up of a beam with a prescribed hub angle.

The joint angle follows a driving constraint theta - theta_d(t) = 0 (the paper's
time-dependent phi(q, t)), spinning the arm up smoothly to 30 rad/s in 5 s, above its
first clamped frequency (26.4 rad/s), then holding the speed.
"""

import numpy as np
import pytest

from flexarm_env import SimulationError
from flexarm_env.model import ArmParameters, chain_arm
from flexarm_env.simulation import MBDSimulator

OMEGA, T_SPIN = 30.0, 5.0


def spin_up(t):
    """theta_d, its rate and acceleration (KRB's profile)."""
    if t < T_SPIN:
        c = T_SPIN / (2 * np.pi)
        a = OMEGA / T_SPIN
        angle = a * (t * t / 2 + c * c * (np.cos(t / c) - 1))
        return np.array([[angle, a * (t - c * np.sin(t / c)), a * (1 - np.cos(t / c))]])
    return np.array([[OMEGA * (t - T_SPIN / 2), OMEGA, 0.0]])


def run(stiffening, seconds=10.0, dt=1e-3):
    system = chain_arm(ArmParameters(geometric_stiffening=stiffening), drivers=("shoulder",))
    assert system.n_inputs == 0 and system.driver_names == ["shoulder"]
    sim = MBDSimulator(system, dt=dt, drive=spin_up)
    S = system.point_data("link1", 1.2).S
    tip, rate, residual = [], [], []
    try:
        for _ in range(int(seconds / dt)):
            sim.step(np.zeros(0), 1)
            tip.append(S @ sim.q[3:])
            rate.append(sim.qd[2])
            residual.append(sim.constraint_residual())
            if abs(tip[-1]) > 0.12:  # a tenth of the length: the model has run away
                break
    except SimulationError:
        tip.append(np.inf)
    return np.array(tip), np.array(rate), np.array(residual)


@pytest.mark.slow
def test_spin_up_with_geometric_stiffening_stays_bounded_and_small():
    tip, rate, residual = run(True)
    assert tip.size == 10000
    assert rate[-1] == pytest.approx(OMEGA, rel=1e-9)
    assert np.abs(tip).max() < 0.03  # 2 cm peak while accelerating
    assert np.abs(tip[-2000:]).max() < 1e-4  # quiet at constant speed
    assert residual.max() < 1e-10


@pytest.mark.slow
def test_spin_up_without_stiffening_diverges():
    tip, rate, _ = run(False)
    assert tip.size < 10000 and abs(tip[-1]) > 0.12  # grows without bound
    # it softens: it ran away before the spin-up ended, once the speed passed the
    # softening limit sqrt(K_11 / M_tt,11) of the floating frame
    assert tip.size * 1e-3 < T_SPIN
