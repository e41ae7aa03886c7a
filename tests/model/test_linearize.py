"""Linearization of the constrained model against finite differences and the ODE model."""

import numpy as np
import pytest
import scipy.linalg

from flexarm_env.model import ArmParameters, chain_arm
from flexarm_env.model.lagrange import LagrangeModel
from flexarm_env.model.linearize import linearize

from .systems import two_link_flexible


def reduced_dynamics(system, idx, q_ref, z, zd, u):
    """Nonlinear reduced model: assemble the dependent coordinates, solve the DAE."""
    n = system.n_coordinates
    q = q_ref.copy()
    qd = np.zeros(n)
    q[idx] = z
    qd[idx] = zd
    q, qd = system.assemble(q, qd, idx)
    a, _ = system.consistent_accelerations(q, qd, u)
    return a[idx]


def fd_linearization(system, idx, q, qd, u, h=1e-6):
    z, zd = q[idx], qd[idx]
    k = len(idx)
    A = np.zeros((2 * k, 2 * k))
    A[:k, k:] = np.eye(k)
    for j in range(k):
        e = np.zeros(k)
        e[j] = h
        A[k:, j] = (reduced_dynamics(system, idx, q, z + e, zd, u)
                    - reduced_dynamics(system, idx, q, z - e, zd, u)) / (2 * h)
        A[k:, k + j] = (reduced_dynamics(system, idx, q, z, zd + e, u)
                        - reduced_dynamics(system, idx, q, z, zd - e, u)) / (2 * h)
    B = np.zeros((2 * k, system.n_inputs))
    for j in range(system.n_inputs):  # exactly linear in u: a unit step has no truncation error
        e = np.zeros(system.n_inputs)
        e[j] = 1.0
        B[k:, j] = (reduced_dynamics(system, idx, q, z, zd, u + e) - reduced_dynamics(system, idx, q, z, zd, u - e)) / 2
    return A, B


def test_one_link_linearization_matches_finite_differences_and_the_lagrange_model():
    system = chain_arm(ArmParameters())
    q = np.array([0.0, 0.0, 0.7, 0.02, -0.003])
    qd = np.array([0.0, 0.0, 4.0, 0.3, -0.2])
    A, B, names = linearize(system, q, qd, [1.5], independent=["link1.theta", "link1.q1", "link1.q2"])
    assert names[:3] == ["link1.theta", "link1.q1", "link1.q2"] and A.shape == (6, 6) and B.shape == (6, 1)
    Afd, Bfd = fd_linearization(system, [2, 3, 4], q, qd, np.array([1.5]))
    np.testing.assert_allclose(A, Afd, rtol=1e-6, atol=1e-6 * np.abs(A).max())
    np.testing.assert_allclose(B, Bfd, rtol=1e-6)
    Al, Bl = LagrangeModel().linearize(np.array([0.7, 0.02, -0.003, 4.0, 0.3, -0.2]), 1.5)
    np.testing.assert_allclose(A, Al, rtol=1e-9, atol=1e-9 * np.abs(A).max())
    np.testing.assert_allclose(B, Bl, rtol=1e-10)


def test_lagrange_linearization_matches_finite_differences():
    lag = LagrangeModel(ArmParameters(n_modes=3, damping_ratio=0.01))
    x = np.array([0.3, 0.01, -0.002, 0.0005, 3.0, 0.2, -0.1, 0.05])
    A, B = lag.linearize(x, 2.0)
    h = 1e-6
    Afd = np.column_stack([(lag.rhs(0, x + h * e, 2.0) - lag.rhs(0, x - h * e, 2.0)) / (2 * h) for e in np.eye(8)])
    np.testing.assert_allclose(A, Afd, rtol=1e-6, atol=1e-6 * np.abs(A).max())
    np.testing.assert_allclose(B[:, 0], (lag.rhs(0, x, 2.0 + h) - lag.rhs(0, x, 2.0 - h)) / (2 * h), rtol=1e-6)


@pytest.mark.slow
def test_two_link_flexible_linearization_with_nonlinear_constraints(rng):
    system = two_link_flexible(merge_welds=False)
    n = system.n_coordinates
    independent = ["beam1.theta", "beam2.theta", "tool.theta"] + [c for c in system.coordinate_names if ".q" in c]
    guess = np.zeros(n)
    guess[system.coordinate_index("beam1.theta")] = 0.4
    guess[system.coordinate_index("beam2.theta")] = 1.1
    for c in system.coordinate_names:
        if ".q" in c:
            guess[system.coordinate_index(c)] = rng.normal() * 0.01
    velocity = np.zeros(n)
    velocity[system.coordinate_index("beam1.theta")] = 1.5
    velocity[system.coordinate_index("beam2.theta")] = -2.0
    q, qd = system.assemble(guess, velocity, independent)
    u = np.array([1.0, -0.5])
    A, B, _ = linearize(system, q, qd, u, independent)
    idx = [system.coordinate_index(c) for c in independent]
    Afd, Bfd = fd_linearization(system, idx, q, qd, u)
    np.testing.assert_allclose(A, Afd, rtol=1e-5, atol=1e-5 * np.abs(A).max())
    np.testing.assert_allclose(B, Bfd, rtol=1e-9, atol=1e-9 * np.abs(B).max())


def test_linear_model_has_the_shape_riccati_solvers_expect():
    system = chain_arm(ArmParameters())
    A, B, _ = linearize(system, np.zeros(5), np.zeros(5), [0.0], independent=[2, 3, 4])
    P = scipy.linalg.solve_continuous_are(A, B, np.eye(6), np.eye(1))
    K = np.linalg.solve(np.eye(1), B.T @ P)
    assert np.all(np.linalg.eigvals(A - B @ K).real < 0)
    # at rest the linear model's elastic frequencies are the pinned-hub ones
    w = np.sort(np.abs(np.linalg.eigvals(A).imag))[::2]
    np.testing.assert_allclose(w[1:] / (2 * np.pi), [5.097, 32.75], rtol=5e-3)
