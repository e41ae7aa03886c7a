"""The two-link arm in time: multibody (HHT, Newmark) against its Lagrange ODE, conservation,
convergence order, the rigid limit against the textbook two-link equations.

Torque profiles are smooth (one sine period on each joint, then free motion), and
simulate() runs them with interpolation="linear", the second-order way to feed a smooth
torque to the step equations (a zero-order hold per step is first order: the errors halve
with the step, measured 1.1e-4 / 5.4e-5 / 2.7e-5 rad at 1 / 0.5 / 0.25 ms).
"""

import numpy as np
import pytest

from flexarm_env.model.arms import TwoLinkParameters
from flexarm_env.model.chain import chain_arm, chain_readouts
from flexarm_env.model.chain_lagrange import ChainLagrangeModel
from flexarm_env.simulation import simulate

from .free_motion import free_motion_errors

# the paper's arm has no stator inertia: its basis warning is tested once, in test_two_link.py
pytestmark = pytest.mark.filterwarnings("ignore::flexarm_env.errors.ModeBasisWarning")

PERIOD, T_FINAL = 1.5, 2.0


def smooth_torques(t):
    """[N m]: a sine period on both joints; peaks 0.13 rad (shoulder), 0.06 rad (elbow), 27 and 3 mm tips."""
    s = np.sin(2 * np.pi * t / PERIOD) if t < PERIOD else 0.0
    return np.array([0.2 * s, 0.05 * s])


def _errors(result, reference, model, every):
    r = result.readouts
    tips = np.array([model.tip_deflections(x[:model.n]) for x in reference])
    return {
        "shoulder": np.abs(r["shoulder_angle"][::every] - reference[:, 0]).max(),
        "elbow": np.abs(r["elbow_angle"][::every] - reference[:, 1]).max(),
        "tip1": np.abs(r["link1_tip_deflection"][::every] - tips[:, 0]).max() / np.abs(tips[:, 0]).max(),
        "tip2": np.abs(r["link2_tip_deflection"][::every] - tips[:, 1]).max() / np.abs(tips[:, 1]).max(),
    }


@pytest.mark.slow
@pytest.mark.parametrize("stiffening", [True, False], ids=["stiffening", "no-stiffening"])
def test_multibody_matches_the_lagrange_ode_at_second_order(stiffening):
    params = TwoLinkParameters(geometric_stiffening=stiffening)
    model, system = ChainLagrangeModel(params), chain_arm(params)
    t_ref = np.linspace(0.0, T_FINAL, 201)
    reference = model.simulate(smooth_torques, t_ref)
    readouts = chain_readouts(system)
    errors = {}
    for integrator in ("hht", "newmark"):
        for dt in (1e-3, 5e-4, 2.5e-4):
            result = simulate(smooth_torques, T_FINAL, system=system, dt=dt, integrator=integrator,
                              interpolation="linear", readouts=readouts)
            assert result.constraint_residual.max() < 1e-10
            errors[integrator, dt] = _errors(result, reference, model, round(0.01 / dt))
        fine = errors[integrator, 2.5e-4]
        assert fine["shoulder"] < 1e-5 and fine["elbow"] < 1e-5  # measured 1.2e-7 / 8.7e-6 rad (HHT)
        assert fine["tip1"] < 1e-4 and fine["tip2"] < 1e-4  # relative to the peaks
        for coarse, finer in ((1e-3, 5e-4), (5e-4, 2.5e-4)):
            ratio = errors[integrator, coarse]["elbow"] / errors[integrator, finer]["elbow"]
            assert ratio > 3.5, (integrator, coarse, ratio)  # second order: 4 per halving


def _free_motion_errors(system, q0, qd0, integrator, dt, t_final=2.0):
    """Largest relative errors of angular momentum and energy over a free motion, and the final energy error."""
    momentum, energy = free_motion_errors(system, q0, qd0, integrator, dt, t_final)
    return np.abs(momentum).max(), np.abs(energy).max(), energy[-1]


@pytest.mark.slow
def test_free_motion_conserves_angular_momentum_and_energy():
    """Newmark's errors are bounded oscillations of second order (no drift): the elbow's pin is
    nonlinear, so the trapezoidal rule conserves them only to O(dt^2) (exactly for the one-link
    arm's linear pin). Measured: momentum 2.1e-7 / 5.3e-8, energy 4.2e-7 / 1.0e-7 at 1 / 0.5 ms."""
    params = TwoLinkParameters(stator_inertia=1e-3)
    model, system = ChainLagrangeModel(params), chain_arm(params)
    x0 = np.r_[0.0, 0.8, 0.01, -0.001, 0.003, 0.0005, 1.5, -2.0, 0.0, 0.0, 0.05, 0.0]
    q0, qd0 = model.multibody_state(system, x0)
    coarse = _free_motion_errors(system, q0, qd0, "newmark", 1e-3)
    fine = _free_motion_errors(system, q0, qd0, "newmark", 5e-4)
    assert coarse[0] < 5e-7 and coarse[1] < 1e-6
    assert coarse[0] / fine[0] > 3.5 and coarse[1] / fine[1] > 3.5  # second order
    assert abs(coarse[2]) < 0.2 * coarse[1]  # it ends near where it started: no drift
    hht = _free_motion_errors(system, q0, qd0, "hht", 1e-3)
    assert hht[0] < 1e-5 and hht[1] < 1e-5 and hht[2] < 0  # HHT dissipates, a little (measured 2.7e-6)
    # and the Lagrange ODE itself
    t = np.linspace(0.0, 2.0, 21)
    states = model.simulate(lambda t: (0.0, 0.0), t, x0=x0)
    h = np.array([model.angular_momentum(x) for x in states])
    e = np.array([sum(model.energy(x)) for x in states])
    assert np.abs(h / h[0] - 1).max() < 1e-8 and np.abs(e / e[0] - 1).max() < 1e-8


def textbook_rigid(params):
    """The rigid two-link arm (Spong's equations) with the flexible arm's masses: tau -> joint accelerations."""
    p = params
    m1, m2 = p.link_masses
    L1, L2 = p.link1_length, p.link2_length
    J1 = p.hub_inertia + m1 * L1**2 / 3 + p.joint2_mass * L1**2 + p.stator_inertia  # about the shoulder
    J2 = p.rotor2_inertia + m2 * L2**2 / 3 + p.payload_mass * L2**2 + p.payload_inertia  # about the elbow
    M2 = m2 + p.payload_mass
    first = m2 * L2 / 2 + p.payload_mass * L2  # link 2's first moment about the elbow [kg m]

    def rhs(t, x, torque):
        th2, w1, w2 = x[1], x[2], x[3]
        c, s = np.cos(th2), np.sin(th2)
        M = np.array([[J1 + J2 + M2 * L1**2 + 2 * L1 * first * c, J2 + L1 * first * c], [J2 + L1 * first * c, J2]])
        h = L1 * first * s
        tau = np.asarray(torque(t))
        f = tau + np.array([h * (2 * w1 * w2 + w2**2), -h * w1**2])
        return np.r_[w1, w2, np.linalg.solve(M, f)]

    return rhs


@pytest.mark.slow
def test_the_stiff_arm_tends_to_the_textbook_rigid_two_link_arm():
    from scipy.integrate import solve_ivp

    def torques(t):
        return np.array([2.0 * np.sin(np.pi * t), -0.5 * np.sin(2 * np.pi * t)])

    errors = []
    for EI in (1e3, 1e4):
        p = TwoLinkParameters(link1_flexural_rigidity=EI, link2_flexural_rigidity=EI, n_modes=(1, 1))
        system = chain_arm(p)
        result = simulate(torques, 1.0, system=system, dt=2.5e-4, interpolation="linear",
                          readouts={k: v for k, v in chain_readouts(system).items() if k.endswith("angle")})
        t = result.t[::40]
        rigid = solve_ivp(textbook_rigid(p), (0.0, 1.0), np.zeros(4), t_eval=t, rtol=1e-12, atol=1e-12,
                          args=(torques,)).y
        joint = np.c_[result.readouts["shoulder_angle"][::40], result.readouts["elbow_angle"][::40]]
        errors.append(np.abs(joint - rigid[:2].T).max())
    peak = np.abs(rigid[:2]).max()
    # measured 2.9e-4 and 3.0e-5 rad against a 2.57 rad swing: the gap closes like 1/EI
    assert errors[1] < 2e-5 * peak
    assert errors[0] / errors[1] > 8
