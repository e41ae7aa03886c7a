"""The compiled kernel against the energy reference and finite differences."""

import numpy as np
import pytest

from flexarm_env.model import kernel
from flexarm_env.model.reference import ReferenceEnergy

from .systems import zoo

SYSTEMS = zoo()


def random_state(system, rng, scale_f=0.05):
    n = system.n_coordinates
    q = rng.normal(size=n) * 0.3
    qd = rng.normal(size=n) * 2.0
    a = rng.normal(size=n) * 5.0
    for b in range(len(system.body_names)):
        f0, k = system.model.body_f[b], system.model.body_nm[b]
        q[f0 : f0 + k] = rng.normal(size=k) * scale_f
        qd[f0 : f0 + k] = rng.normal(size=k) * scale_f * 10
    lam = rng.normal(size=system.n_constraints)
    u = rng.normal(size=system.n_inputs)
    return q, qd, a, lam, u


def fd(fun, x, h=1e-6):
    cols = []
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        cols.append((fun(x + e) - fun(x - e)) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("name", SYSTEMS)
def test_mass_matrix_and_Qv_match_the_kinetic_energy(name, rng):
    system = SYSTEMS[name]
    ref = ReferenceEnergy(system)
    for _ in range(2):
        q, qd, *_ = random_state(system, rng)
        M = system.mass_matrix(q)
        np.testing.assert_allclose(M, ref.mass_matrix(q), rtol=0, atol=1e-12 * np.abs(M).max())
        Qv = system.quadratic_velocity_vector(q, qd)
        Qr = ref.quadratic_velocity_vector(q, qd)
        np.testing.assert_allclose(Qv, Qr, rtol=0, atol=1e-7 * np.abs(Qr).max())


@pytest.mark.parametrize("name", SYSTEMS)
def test_tangents_are_exact_derivatives(name, rng):
    """T1..T4 of eqs. 23-24: d(M a)/dq, d(phi_q^T lambda + K q - Q_v)/dq, d(C qd - Q_v)/dqd."""
    system = SYSTEMS[name]
    q, qd, a, lam, u = random_state(system, rng)
    e = system.evaluate(q, qd, a, lam, u)
    Ma = lambda x: system.mass_matrix(x) @ a  # noqa: E731
    f_q = lambda x: system.evaluate(x, qd, a, lam, u, tangents=False).f  # noqa: E731
    f_v = lambda v: system.evaluate(q, v, a, lam, u, tangents=False).f  # noqa: E731
    for exact, numeric in ((e.dMa_dq, fd(Ma, q)), (e.df_dq, fd(f_q, q)), (e.df_dqd, fd(f_v, qd))):
        np.testing.assert_allclose(exact, numeric, rtol=0, atol=1e-7 * max(1.0, np.abs(numeric).max()))


@pytest.mark.parametrize("name", SYSTEMS)
def test_constraint_jacobian_gamma_and_curvature(name, rng):
    system = SYSTEMS[name]
    q, qd, a, *_ = random_state(system, rng)
    e = system.evaluate(q, qd, a)
    np.testing.assert_allclose(e.phi_q, fd(system.constraints, q), atol=1e-8)
    # gamma: d^2/dt^2 phi(q + t qd + t^2/2 a) at t = 0 equals phi_q a - gamma.
    h = 1e-4
    path = lambda t: system.constraints(q + t * qd + 0.5 * t * t * a)  # noqa: E731
    second = (path(h) - 2 * path(0.0) + path(-h)) / h**2
    np.testing.assert_allclose(e.phi_q @ a - e.gamma, second, atol=1e-5 * max(1.0, np.abs(second).max()))
    # Curvature terms used by the linearization.
    m, n = system.n_constraints, system.n_coordinates
    dPa, dgq, dgv = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n))
    kernel.constraint_tangents(system.model, q, qd, a, dPa, dgq, dgv, np.zeros(kernel.work_size(system.model)))
    np.testing.assert_allclose(dPa, fd(lambda x: system.constraint_jacobian(x) @ a, q), atol=1e-7)
    np.testing.assert_allclose(dgq, fd(lambda x: system.evaluate(x, qd, tangents=False).gamma, q), atol=1e-6)
    np.testing.assert_allclose(dgv, fd(lambda v: system.evaluate(q, v, tangents=False).gamma, qd), atol=1e-6)


@pytest.mark.parametrize("name", ["one_link", "two_link"])
def test_generalized_force_is_the_virtual_work_of_the_joint_torques(name, rng):
    """F . dq = sum tau_j d(theta_rel_j) for any virtual displacement dq."""
    system = SYSTEMS[name]
    q, qd, *_ = random_state(system, rng)
    u = rng.normal(size=system.n_inputs)
    F = system.generalized_force(u)
    dq = rng.normal(size=system.n_coordinates) * 1e-6
    work = sum(
        tau * (system.joint_angle(j, q + dq, qd)[0] - system.joint_angle(j, q, qd)[0])
        for tau, j in zip(u, system.input_names)
    )
    assert F @ dq == pytest.approx(work, rel=1e-6)


def test_angular_momentum_is_the_sum_of_r_cross_mv(rng):
    """The kernel's momentum (conjugate to a global rotation) against material points."""
    system = SYSTEMS["two_link"]
    q, qd, *_ = random_state(system, rng)
    ref = ReferenceEnergy(system)
    H, T, _ = system.momentum_and_energy(q, qd)
    # Global rotation generator: dR = J R, dtheta = 1, dq_f = 0; momentum = d T / d omega.
    w = np.zeros(system.n_coordinates)
    for b in range(len(system.body_names)):
        r = 3 * b
        w[r], w[r + 1], w[r + 2] = -q[r + 1], q[r], 1.0
    h = 1e-6
    dT = (ref.kinetic_energy(q, qd + h * w) - ref.kinetic_energy(q, qd - h * w)) / (2 * h)
    assert H == pytest.approx(dT, rel=1e-7)
    assert T == pytest.approx(ref.kinetic_energy(q, qd), rel=1e-12)
