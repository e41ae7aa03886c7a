"""A rigid two-link arm assembled from bodies and joints against its textbook equations.

Spong, Hutchinson and Vidyasagar, Robot Modeling and Control (2006), sec. 7.3.2, with the
relative elbow angle q2, in the horizontal plane:

    d11 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos q2) + I1 + I2
    d12 = m2 (lc2^2 + l1 lc2 cos q2) + I2,   d22 = m2 lc2^2 + I2,   h = -m2 l1 lc2 sin q2
    tau1 = d11 q1'' + d12 q2'' + h q2'^2 + 2 h q1' q2'
    tau2 = d12 q1'' + d22 q2'' - h q1'^2
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexarm_env.model import GROUND, Assembly, Revolute, RigidBody
from flexarm_env.simulation import MBDSimulator

m1, l1, lc1, I1 = 1.3, 0.9, 0.4, 0.09
m2, l2, lc2, I2 = 0.7, 0.6, 0.35, 0.03


def textbook_accelerations(q, qd, tau):
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    d22 = m2 * lc2**2 + I2
    h = -m2 * l1 * lc2 * s2
    D = np.array([[d11, d12], [d12, d22]])
    rhs = np.array([tau[0] - h * qd[1] ** 2 - 2 * h * qd[0] * qd[1], tau[1] + h * qd[0] ** 2])
    return np.linalg.solve(D, rhs)


def two_link():
    return Assembly(
        [RigidBody("link1", m1, I1), RigidBody("link2", m2, I2)],
        [
            Revolute("shoulder", GROUND, "link1", (0.0, 0.0), (-lc1, 0.0)),
            Revolute("elbow", "link1", "link2", (l1 - lc1, 0.0), (-lc2, 0.0)),
        ],
    ).build()


def absolute_state(q, qd):
    """Body coordinates (centre of mass position, angle) from the joint angles."""
    t1, t2 = q[0], q[0] + q[1]
    w1, w2 = qd[0], qd[0] + qd[1]
    e1, e2 = np.array([np.cos(t1), np.sin(t1)]), np.array([np.cos(t2), np.sin(t2)])
    n1, n2 = np.array([-np.sin(t1), np.cos(t1)]), np.array([-np.sin(t2), np.cos(t2)])
    R1, R2 = lc1 * e1, l1 * e1 + lc2 * e2
    V1, V2 = lc1 * w1 * n1, l1 * w1 * n1 + lc2 * w2 * n2
    return np.array([*R1, t1, *R2, t2]), np.array([*V1, w1, *V2, w2])


def test_instantaneous_accelerations_match_the_textbook(rng):
    system = two_link()
    for _ in range(5):
        q, qd, tau = rng.normal(size=2) * 2, rng.normal(size=2) * 3, rng.normal(size=2) * 2
        x, v = absolute_state(q, qd)
        a, _ = system.consistent_accelerations(x, v, tau)
        joint = np.array([a[2], a[5] - a[2]])
        np.testing.assert_allclose(joint, textbook_accelerations(q, qd, tau), rtol=1e-11, atol=1e-11)


def _worst_joint_error(integrator, dt, T=1.0):
    system = two_link()
    tau = lambda t: np.array([2.0 * np.cos(3 * t), -0.8 + 0.5 * np.sin(5 * t)])  # noqa: E731
    sim = MBDSimulator(system, integrator, dt=dt)
    q0, qd0 = np.array([0.3, 0.8]), np.array([0.5, -1.0])
    sim.reset(*absolute_state(q0, qd0))
    ode_t, ode_x = 0.0, np.concatenate([q0, qd0])
    worst, residual = 0.0, 0.0
    for k in range(round(T / dt)):
        u = tau(k * dt)  # zero-order hold in both; the torque changes every step
        sim.step(u, 1)
        sol = solve_ivp(lambda t, x, u=u: np.concatenate([x[2:], textbook_accelerations(x[:2], x[2:], u)]),
                        (ode_t, ode_t + dt), ode_x, method="DOP853", rtol=1e-12, atol=1e-12)
        ode_t, ode_x = ode_t + dt, sol.y[:, -1]
        joint = np.array([sim.q[2], sim.q[5] - sim.q[2]])
        worst = max(worst, np.abs(joint - ode_x[:2]).max())
        residual = max(residual, sim.constraint_residual())
    assert residual < 1e-10  # the nonlinear pin constraints hold at every step
    return worst


@pytest.mark.parametrize("integrator", ["hht", "newmark"])
def test_trajectory_matches_the_textbook_ode_at_second_order(integrator):
    e1, e2 = _worst_joint_error(integrator, 1e-3), _worst_joint_error(integrator, 5e-4)
    assert e1 < 1e-4
    assert e2 < e1 / 3.5
