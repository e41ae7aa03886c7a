"""The conservation check every arm's free-motion test runs: momentum and energy along a torque-free motion."""

import numpy as np

from flexarm_env.simulation import MBDSimulator


def free_motion_errors(system, q0, qd0, integrator, dt, t_final=2.0):
    """(momentum, energy): their relative errors every 10 ms of a free motion from (q0, qd0), all inputs zero."""
    sim = MBDSimulator(system, integrator, dt=dt)
    sim.reset(q0, qd0)
    h0, k0, s0 = system.momentum_and_energy(sim.q, sim.qd)
    momentum, energy = [], []
    for _ in range(round(t_final / 0.01)):
        sim.step(np.zeros(system.n_inputs), round(0.01 / dt))
        h, k, s = system.momentum_and_energy(sim.q, sim.qd)
        momentum.append(h / h0 - 1)
        energy.append((k + s) / (k0 + s0) - 1)
    return np.array(momentum), np.array(energy)
