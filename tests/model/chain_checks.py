"""The checks of a chain's reduced Lagrange model against its multibody model, for any number of links."""

import numpy as np
import pytest

from flexarm_env.model.chain import chain_arm
from flexarm_env.model.chain_lagrange import ChainLagrangeModel


def random_state(model, rng):
    """A state x = [z, z'] of ``model``: joint angles in +-pi, small modal coordinates, brisk rates."""
    nj, nm = model.n_links, model.n - model.n_links
    return np.r_[rng.uniform(-np.pi, np.pi, nj), rng.normal(size=nm) * 0.02,
                 rng.normal(size=nj) * 2.0, rng.normal(size=nm) * 0.3]


def check_accelerations_at_random_states(params, rng, draws: int = 4):
    """At ``draws`` random states and torques: the multibody state assembles and maps back, its consistent
    accelerations are the reduced model's (to 1e-12 of their largest), and so are the energy and momentum."""
    model, system = ChainLagrangeModel(params), chain_arm(params)
    nj = model.n_links
    modal = np.array([i for i, c in enumerate(system.coordinate_names) if ".q" in c])
    thetas = [system.coordinate_index(f"{link}.theta") for link in model.params.links]
    slices = [modal[sl.start - nj:sl.stop - nj] for sl in model.modal_slices]
    for _ in range(draws):
        x = random_state(model, rng)
        tau = rng.normal(size=nj)
        q, qd = model.multibody_state(system, x)
        assert system.constraints(q) == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(model.reduced_state(system, q, qd), x, atol=1e-13)
        a, _ = system.consistent_accelerations(q, qd, tau)
        # joint k's angle is theta_k - theta_{k-1} - psi_{k-1}^T q_{k-1} (linear in the coordinates)
        joints = [a[thetas[0]]] + [a[thetas[k]] - a[thetas[k - 1]] - model.links[k - 1].slope @ a[slices[k - 1]]
                                   for k in range(1, nj)]
        z_dd = np.r_[joints, a[modal]]
        expected = model.accelerations(x, tau)
        np.testing.assert_allclose(z_dd, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
        momentum, kinetic, strain = system.momentum_and_energy(q, qd)
        assert model.angular_momentum(x) == pytest.approx(momentum, rel=1e-12)
        assert model.energy(x) == pytest.approx((kinetic, strain), rel=1e-12)
