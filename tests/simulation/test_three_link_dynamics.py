"""The three-link arm THREE_LINK in time, as the two-link arm is checked: multibody (HHT, Newmark)
against its Lagrange ODE with second-order convergence, conservation in free motion, and the stiff
arm's limit against a rigid three-link arm's textbook equations written here.

Torque profiles are smooth (one sine period on each joint, then free motion), run with
interpolation="linear" (second order in dt, as the two-link tests do).
"""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexarm_env.model import THREE_LINK
from flexarm_env.model.chain import chain_arm, chain_readouts
from flexarm_env.model.chain_lagrange import ChainLagrangeModel
from flexarm_env.simulation import simulate

from .free_motion import free_motion_errors

PERIOD, T_FINAL = 1.5, 2.0
JOINTS = THREE_LINK.joints


def smooth_torques(t):
    """[N m]: a sine period on the three joints; peaks 0.10, 0.16 and 0.025 rad, tips 29, 11 and 1.6 mm."""
    s = np.sin(2 * np.pi * t / PERIOD) if t < PERIOD else 0.0
    return np.array([0.2 * s, 0.05 * s, 0.01 * s])


def _errors(result, reference, model, every):
    """Largest joint-angle errors [rad] and tip-deflection errors relative to each tip's peak, per joint / link."""
    r = result.readouts
    tips = np.array([model.tip_deflections(x[:model.n]) for x in reference])
    angles = np.array([np.abs(r[f"{j}_angle"][::every] - reference[:, k]).max() for k, j in enumerate(JOINTS)])
    deflections = np.array([np.abs(r[f"link{k + 1}_tip_deflection"][::every] - tips[:, k]).max()
                            / np.abs(tips[:, k]).max() for k in range(len(JOINTS))])
    return angles, deflections


def _convergence(params, integrators, steps):
    """{(integrator, dt): (angle errors, tip errors)} against the Lagrange ODE over the run."""
    model, system = ChainLagrangeModel(params), chain_arm(params)
    reference = model.simulate(smooth_torques, np.linspace(0.0, T_FINAL, 201))
    readouts = {k: f for k, f in chain_readouts(system).items() if k.endswith(("_angle", "_tip_deflection"))}
    errors = {}
    for integrator in integrators:
        for dt in steps:
            result = simulate(smooth_torques, T_FINAL, system=system, dt=dt, integrator=integrator,
                              interpolation="linear", readouts=readouts)
            assert result.constraint_residual.max() < 1e-10
            errors[integrator, dt] = _errors(result, reference, model, round(0.01 / dt))
    return errors


def _second_order(errors, integrator, steps, least=3.5):
    for coarse, finer in zip(steps, steps[1:]):
        ratio = errors[integrator, coarse][0] / errors[integrator, finer][0]
        assert np.all(ratio > least), (integrator, coarse, ratio)  # second order: 4 per halving, every joint


def test_multibody_matches_the_lagrange_ode_at_second_order_hht():
    """Measured (HHT): angles 1.7e-6 / 4.0e-6 / 2.1e-6 rad at 1 ms, 4.1e-7 / 9.8e-7 / 5.3e-7 at 0.5 ms
    (shoulder / elbow / wrist); tips 8.5e-6 / 1.3e-5 / 1.6e-5 of their peaks at 0.5 ms."""
    steps = (1e-3, 5e-4)
    errors = _convergence(THREE_LINK, ("hht",), steps)
    angles, tips = errors["hht", 5e-4]
    assert np.all(angles < 1.5e-6) and np.all(tips < 2.5e-5)
    _second_order(errors, "hht", steps)


@pytest.mark.slow
@pytest.mark.parametrize("stiffening", [True, False], ids=["stiffening", "no-stiffening"])
def test_multibody_matches_the_lagrange_ode_at_second_order(stiffening):
    """Both integrators, down to 0.25 ms. Measured at 0.25 ms (shoulder / elbow / wrist, tips of links 1-3):

    - stiffening, HHT: 9.4e-8 / 2.4e-7 / 1.3e-7 rad, tips 2.1e-6 / 3.2e-6 / 3.8e-6 of their peaks;
      Newmark: 9.6e-8 / 2.2e-7 / 1.1e-7 rad, 1.9e-6 / 2.8e-6 / 3.5e-6; x3.9 to x4.3 per halving;
    - no stiffening, Newmark as clean (x4.0); HHT 1.6e-7 / 3.2e-7 / 1.4e-7 rad, but its shoulder error
      halves less and less (x3.6, x3.3, then x3.0 to 0.125 ms: 1.96e-6, 5.46e-7, 1.64e-7, 5.5e-8 rad, a
      first-order part of about 2e-4 dt rad/s; the two-link arm's shoulder shows the same, its test checks
      the elbow only), which is what its weaker bound records.
    """
    steps = (1e-3, 5e-4, 2.5e-4)
    errors = _convergence(dataclasses.replace(THREE_LINK, geometric_stiffening=stiffening), ("hht", "newmark"), steps)
    for integrator in ("hht", "newmark"):
        angles, tips = errors[integrator, 2.5e-4]
        assert np.all(angles < 4e-7) and np.all(tips < 6e-6), (integrator, angles, tips)
        _second_order(errors, integrator, steps, 3.5 if stiffening or integrator == "newmark" else 3.2)


#: a tumbling free motion: the joints at (0, 0.8, -0.6) rad turning at (1.5, -2, 1) rad/s, every link bent
FREE_START = np.r_[0.0, 0.8, -0.6, 0.01, -0.001, 0.004, 0.0005, 0.002, -0.0003,
                   1.5, -2.0, 1.0, 0.0, 0.0, 0.05, 0.0, -0.1, 0.0]


def test_free_motion_conserves_angular_momentum_and_energy():
    """Newmark's errors are of second order and bounded (the pins are nonlinear: the trapezoidal rule keeps
    a modified energy, not the energy). Measured over 2 s: momentum 2.4e-7 / 6.0e-8, energy 7.2e-7 /
    1.8e-7 at 1 / 0.5 ms; HHT dissipates (energy -1.2e-5 at 1 ms)."""
    model, system = ChainLagrangeModel(THREE_LINK), chain_arm(THREE_LINK)
    q0, qd0 = model.multibody_state(system, FREE_START)
    (h1, e1), (h2, e2) = (free_motion_errors(system, q0, qd0, "newmark", dt) for dt in (1e-3, 5e-4))
    assert np.abs(h1).max() < 3e-7 and np.abs(e1).max() < 9e-7
    assert np.abs(h1).max() / np.abs(h2).max() > 3.5 and np.abs(e1).max() / np.abs(e2).max() > 3.5  # second order
    assert e1[-1] / e2[-1] == pytest.approx(4.0, rel=0.05)  # at the end too: an O(dt^2) offset, nothing else
    half = len(e1) // 2
    assert np.abs(e1[half:]).max() <= np.abs(e1[:half]).max()  # no drift: the second second's no worse
    h, e = free_motion_errors(system, q0, qd0, "hht", 1e-3)
    assert np.abs(h).max() < 1e-5 and np.abs(e).max() < 2e-5 and e[-1] < 0  # HHT dissipates, a little
    assert np.abs(e[half:]).max() > np.abs(e[:half]).max()  # and keeps on
    # the Lagrange ODE itself, over the first second
    t = np.linspace(0.0, 1.0, 11)
    states = model.simulate(lambda t: (0.0, 0.0, 0.0), t, x0=FREE_START)
    h = np.array([model.angular_momentum(x) for x in states])
    e = np.array([sum(model.energy(x)) for x in states])
    assert np.abs(h / h[0] - 1).max() < 1e-10 and np.abs(e / e[0] - 1).max() < 1e-10  # measured 7e-15, 5e-14
    # the multibody arm's angular momentum is the Lagrange model's at its own state
    assert system.momentum_and_energy(q0, qd0)[0] == pytest.approx(h[0], rel=1e-12)


def textbook_rigid(params):
    """The rigid planar chain with the flexible arm's masses, by Lagrange: tau -> joint accelerations.

    Segment a is link a (a uniform rod from its root) with what turns rigidly with it: hub 1 or joint a's
    rotor at its root, joint a+1's motor and stator (or the payload) at its tip. With absolute angles
    phi_a = theta_1 + ... + theta_a and segment a's mass m_a, first moment s_a and inertia I_a about its
    root, the kinetic energy is T = 1/2 sum_ab A_ab cos(phi_a - phi_b) phi_a' phi_b', where
    A_aa = I_a + L_a^2 sum_{c>a} m_c and A_ab = L_a (s_b + L_b sum_{c>b} m_c) (a < b), so

        sum_b A_ab cos(phi_a - phi_b) phi_b'' + sum_b A_ab sin(phi_a - phi_b) phi_b'^2 = tau_a - tau_{a+1}.
    """
    p = params
    n = len(p.lengths)
    L = np.array(p.lengths)
    rods = np.array(p.densities) * L
    tip_mass = np.r_[p.joint_masses, p.payload_mass]
    tip_inertia = np.r_[p.stator_inertias, p.payload_inertia]
    root_inertia = np.r_[p.hub_inertia, p.rotor_inertias]
    mass = rods + tip_mass
    first = rods * L / 2 + tip_mass * L
    inertia = rods * L**2 / 3 + tip_mass * L**2 + tip_inertia + root_inertia
    beyond = np.array([mass[a + 1:].sum() for a in range(n)])
    A = np.diag(inertia + beyond * L**2)
    for a in range(n):
        for b in range(a + 1, n):
            A[a, b] = A[b, a] = L[a] * (first[b] + beyond[b] * L[b])
    D = np.tril(np.ones((n, n)))  # phi = D theta

    def rhs(t, x, torque):
        phi, rates = D @ x[:n], D @ x[n:]
        diff = phi[:, None] - phi[None, :]
        tau = np.asarray(torque(t), dtype=float)
        f = tau - np.r_[tau[1:], 0.0] - (A * np.sin(diff)) @ rates**2
        return np.r_[x[n:], np.linalg.solve(D, np.linalg.solve(A * np.cos(diff), f))]

    return rhs


def test_the_stiff_arm_tends_to_the_textbook_rigid_three_link_arm():
    """EI 1e3 and 1e4 times THREE_LINK's (the same masses), one mode per link. Measured: 3.2e-4 and
    3.5e-5 rad against a 2.27 rad swing (the elbow's): the gap closes like 1 / EI."""
    def torques(t):
        return np.array([2.0 * np.sin(np.pi * t), -0.5 * np.sin(2 * np.pi * t), 0.1 * np.sin(3 * np.pi * t)])

    errors = []
    for scale in (1e3, 1e4):
        stiff = tuple(scale * EI for EI in THREE_LINK.flexural_rigidities)
        p = dataclasses.replace(THREE_LINK, flexural_rigidities=stiff, n_modes=(1, 1, 1))
        system = chain_arm(p)
        result = simulate(torques, 1.0, system=system, dt=2.5e-4, interpolation="linear",
                          readouts={k: v for k, v in chain_readouts(system).items() if k.endswith("angle")})
        t = result.t[::40]
        rigid = solve_ivp(textbook_rigid(p), (0.0, 1.0), np.zeros(6), t_eval=t, rtol=1e-12, atol=1e-12,
                          args=(torques,)).y
        joint = np.column_stack([result.readouts[f"{j}_angle"][::40] for j in JOINTS])
        errors.append(np.abs(joint - rigid[:3].T).max())
    peak = np.abs(rigid[:3]).max()
    assert peak > 2.0  # a large, nonlinear swing
    assert errors[1] < 2e-5 * peak
    assert errors[0] / errors[1] > 8
