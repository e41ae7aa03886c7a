"""The DAE integrators on the arm: accuracy against the ODE model, order, invariants, failures."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg

from flexarm_env import SimulationError
from flexarm_env.model import ArmParameters, chain_arm
from flexarm_env.model.lagrange import LagrangeModel
from flexarm_env.simulation import MBDArm, MBDSimulator, simulate

from ..conftest import bang_bang


@pytest.fixture(scope="module")
def reference():
    """Lagrange model, DOP853 at rtol 1e-12, sampled every 0.5 ms."""
    return simulate(bang_bang, 2.0, "lagrange", "DOP853", 0.5e-3, rtol=1e-12, atol=1e-14)


def test_mbd_hht_matches_lagrange_dop853_on_the_bang_bang_slew(reference):
    mbd = simulate(bang_bang, 2.0, "mbd", "hht", 1e-3)
    lag = simulate(bang_bang, 2.0, "lagrange", "DOP853", 1e-3, rtol=1e-10, atol=1e-12)
    peak = np.abs(lag.tip_deflection).max()
    assert np.degrees(lag.theta[-1]) == pytest.approx(90.0, abs=1.0)  # the slew is about 90 degrees
    assert np.abs(mbd.theta - lag.theta).max() < 1e-4
    assert np.abs(mbd.tip_deflection - lag.tip_deflection).max() < 0.01 * peak
    assert np.abs(lag.theta - reference.theta[::2]).max() < 1e-8  # DOP853 at 1e-10 is converged
    assert mbd.constraint_residual.max() < 1e-10


@pytest.mark.parametrize("integrator", ["newmark", "hht", "generalized-alpha"])
def test_second_order_convergence(integrator, reference):
    dts = (4e-3, 2e-3, 1e-3, 0.5e-3)
    errors = []
    for dt in dts:
        r = simulate(bang_bang, 2.0, "mbd", integrator, dt)
        stride = round(dt / 0.5e-3)
        errors.append(np.abs(r.theta - reference.theta[::stride]).max())
    slopes = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(slopes > 1.8), slopes
    assert np.mean(slopes) > 1.9


def test_torque_changes_restart_from_consistent_accelerations():
    """A zero-step call at a new torque gives the accelerations the ODE model has for it."""
    arm = MBDArm(dt=1e-3)
    arm.reset()
    arm.step(3.0, 0)  # zero steps: only the consistent restart
    lag = LagrangeModel()
    expected = lag.accelerations(np.zeros(6), 3.0)
    np.testing.assert_allclose(arm.sim.qdd[[2, 3, 4]], expected, rtol=1e-12)
    assert arm.t == 0.0


def _free_vibration(integrator, seconds=10.0):
    arm = MBDArm(integrator=integrator, dt=1e-3)
    arm.reset()
    arm.step(2.0, 100)  # a 0.1 s pulse, then free motion
    out = []
    for _ in range(int(seconds / 1e-3)):
        arm.step(0.0, 1)
        H, T, U = arm.system.momentum_and_energy(arm.sim.q, arm.sim.qd)
        out.append((H, T + U, arm.joint_rate(), *arm.modal_coordinates(), *arm.modal_rates()))
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["newmark", "hht"])
def test_angular_momentum_is_conserved(integrator):
    H = _free_vibration(integrator)[:, 0]
    assert np.abs(H - H[0]).max() < 1e-7 * abs(H[0])


@pytest.mark.slow
def test_newmark_energy_is_bounded_without_drift():
    E = _free_vibration("newmark")[:, 1]
    assert np.abs(E - E[0]).max() < 1e-5 * E[0]
    assert abs(E[-1000:].mean() - E[:1000].mean()) < 1e-7 * E[0]


def _modal_amplitudes(run, params=ArmParameters()):
    """Amplitudes of the pinned-arm eigenmodes (linear, mass-normalized) along a run."""
    lag = LagrangeModel(params)
    n = params.n_modes
    M = lag.mass_matrix(np.zeros(n))
    K = scipy.linalg.block_diag(0.0, lag.K)
    w2, Phi = scipy.linalg.eigh(K, M)
    w = np.sqrt(np.abs(w2[1:]))
    Phi = Phi[:, 1:]
    # elastic modes only: the rigid mode is removed by M-orthogonality
    z = np.column_stack([np.zeros(len(run)), run[:, 3 : 3 + n]])
    zd = np.column_stack([run[:, 2], run[:, 3 + n :]])
    eta = z @ M @ Phi
    etad = zd @ M @ Phi
    return np.hypot(eta, etad / w)


@pytest.mark.slow
def test_hht_dissipates_only_the_high_mode():
    """HHT (alpha = -0.05, dt = 1 ms) damps mode 2 (33 Hz) and leaves mode 1 (5 Hz) alone."""
    amp = _modal_amplitudes(_free_vibration("hht"))
    first, last = amp[:1000].mean(axis=0), amp[-1000:].mean(axis=0)
    assert last[0] / first[0] > 1 - 1e-3  # mode 1: < 0.1 % over 10 s
    assert last[1] / first[1] < 0.97  # mode 2: several percent
    amp_nm = _modal_amplitudes(_free_vibration("newmark"))
    assert abs(amp_nm[-1000:, 1].mean() / amp_nm[:1000, 1].mean() - 1) < 1e-3  # Newmark: none


def test_mass_matrix_is_symmetric_positive_definite_along_a_trajectory():
    arm = MBDArm(dt=1e-3)
    arm.reset()
    for k in range(200):
        arm.step(bang_bang(k * 1e-2), 10)
        M = arm.system.mass_matrix(arm.sim.q)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-15)
        # positive definite on the motions the joint allows (R fixed): the (theta, q_f) block
        assert np.linalg.eigvalsh(M[2:, 2:]).min() > 0


def test_rigid_limit():
    """EI -> 1e9: theta'' = T / J with J = J_h + M L^2/3 + M_p L^2 + J_p = 0.741 kg m^2."""
    params = ArmParameters(flexural_rigidity=1e9)
    assert params.rigid_inertia == pytest.approx(0.741)
    # At t = 0 the undeformed beam carries no elastic force, so the first instant's
    # acceleration is T / (J - s^T M_ff^-1 s); the rigid limit holds for the motion.
    r = simulate(1.0, 0.5, "mbd", "hht", 1e-3, params)
    J = 0.741
    np.testing.assert_allclose(r.theta, 0.5 / J * r.t**2, rtol=0, atol=1e-7)
    k = np.arange(100, 400, 50)
    second_difference = (r.theta[k + 100] - 2 * r.theta[k] + r.theta[k - 100]) / 0.1**2
    np.testing.assert_allclose(second_difference, 1.0 / J, rtol=1e-6)
    assert np.abs(r.tip_deflection).max() < 1e-8


def test_newton_tolerance_is_reached_in_few_iterations():
    loose = MBDArm(dt=1e-3)
    tight = MBDArm(dt=1e-3, newton_tol=1e-14)
    for arm in (loose, tight):
        arm.reset()
        for k in range(100):
            arm.step(bang_bang(k * 1e-2 * 2), 10)
            assert arm.sim.newton_iterations <= 3
    assert abs(loose.joint_angle() - tight.joint_angle()) < 1e-10
    assert np.abs(loose.modal_coordinates() - tight.modal_coordinates()).max() < 1e-10


def test_newton_failure_raises_simulation_error_and_keeps_the_last_good_state():
    sim = MBDSimulator(chain_arm(ArmParameters()), dt=1e-3, max_iterations=1, newton_tol=1e-300)
    with pytest.raises(SimulationError) as err:
        sim.step([1.0], 5)
    e = err.value
    assert e.time == pytest.approx(1e-3) and e.iterations == 1 and e.residual > 0
    assert "did not converge" in str(e)
    assert np.all(np.isfinite(sim.q)) and sim.t == 0.0


def test_non_finite_state_raises_simulation_error():
    sim = MBDSimulator(chain_arm(ArmParameters()), dt=1e-3)
    with pytest.raises(SimulationError):
        sim.step([1e300], 10)
    assert np.all(np.isfinite(sim.q))


def test_bad_input():
    with pytest.raises(ValueError, match="finite"):
        simulate(lambda t, s: float("nan") if t > 0.01 else 1.0, 0.1)
    with pytest.raises(ValueError, match="dt"):
        simulate(0.0, 1.0, dt=0.0)
    with pytest.raises(ValueError, match="dt"):
        simulate(0.0, 1.0, dt=-1e-3)
    with pytest.raises(ValueError, match="whole multiple"):
        simulate(0.0, 1.0, dt=0.3)
    with pytest.raises(ValueError, match="t_final"):
        simulate(0.0, float("inf"))
    with pytest.raises(ValueError, match="model"):
        simulate(0.0, 0.1, model="fem")
    with pytest.raises(ValueError, match="integrator"):
        simulate(0.0, 0.1, integrator="euler")
    with pytest.raises(ValueError, match="ODE method"):
        simulate(0.0, 0.1, model="lagrange", integrator="hht")
    with pytest.raises(ValueError, match="alpha"):
        MBDArm(integrator=__import__("flexarm_env.simulation.integrators", fromlist=["hht"]).hht(-0.5))
    sim = MBDSimulator(chain_arm(ArmParameters()))
    with pytest.raises(ValueError, match="joint torque"):
        sim.step([float("inf")])
    with pytest.raises(ValueError, match="joint torque"):
        sim.step([1.0, 2.0])
    assert sim.t == 0.0


def test_simulate_returns_all_read_outs():
    r = simulate(bang_bang, 0.2, dt=1e-3, params=dataclasses.replace(ArmParameters(), n_modes=3))
    assert r.t.shape == (201,) and r.q.shape == (201, 3) and r.q_dot.shape == (201, 3)
    assert r.lam.shape == (201, 2) and r.constraint_residual.shape == (201,)
    assert r.torque[0] == 4.66 and r.integrator == "hht"
    # lambda is the force of the ground on the hub: it accelerates the arm's centre of mass
    assert np.all(np.isfinite(r.lam)) and np.abs(r.lam).max() > 0


def _merged_vs_constrained(params, dt):
    a = MBDArm(params, dt=dt)
    b = MBDArm(params, dt=dt, merge_welds=False)
    assert b.system.n_constraints == 8 and a.system.n_constraints == 2
    for arm in (a, b):
        arm.reset()
        for k in range(100):
            arm.step(bang_bang(k * 1e-2), round(1e-2 / dt))
    assert b.constraint_residual() < 1e-10
    return abs(a.joint_angle() - b.joint_angle()), abs(a.tip_deflection() - b.tip_deflection())


def test_merged_and_constrained_welds_are_one_linear_elastic_model():
    """Welds eliminated (lumped hub and payload) vs kept as 6 constraint rows: without
    foreshortening the eliminated energy is exact, and the gap closes at second order."""
    params = ArmParameters(geometric_stiffening=False)
    (d1, t1), (d2, t2) = (_merged_vs_constrained(params, dt) for dt in (1e-3, 5e-4))
    assert d1 < 1e-5 and t1 < 1e-5
    assert d2 < d1 / 3.5 and t2 < t1 / 3.5


def test_merged_welds_truncate_the_payload_energy_like_the_beams():
    """With foreshortening the constrained payload keeps 3rd/4th-order energy terms: a small,
    step-independent model difference (about 2e-5 rad on the slew)."""
    (d1, t1), (d2, t2) = (_merged_vs_constrained(ArmParameters(), dt) for dt in (1e-3, 5e-4))
    assert d1 < 5e-5 and t1 < 2e-4
    assert abs(d2 - d1) < 0.1 * d1  # not a discretization error


def test_closed_loop_zero_order_hold_agrees_between_formulations():
    """A PD law sampled every 5 ms: a torque jump every 5 steps, none of them smeared."""

    def pd(t, s):
        return 20.0 * (np.pi / 2 - s.theta) - 8.0 * s.theta_dot

    mbd = simulate(pd, 2.0, "mbd", "hht", 1e-3, control_dt=5e-3)
    lag = simulate(pd, 2.0, "lagrange", "DOP853", 1e-3, control_dt=5e-3, rtol=1e-10, atol=1e-12)
    assert np.abs(mbd.theta - lag.theta).max() < 1e-4
    assert np.abs(mbd.tip_deflection - lag.tip_deflection).max() < 0.01 * np.abs(lag.tip_deflection).max()
    np.testing.assert_array_equal(mbd.torque[:5], mbd.torque[0])  # held over the control period


def test_geometric_stiffening_matters_on_the_slew():
    """Leaving it out changes the slew's tip deflection by about 5 % of its peak."""
    on = simulate(bang_bang, 2.0, "lagrange", "DOP853", 1e-3, rtol=1e-10, atol=1e-12)
    off = simulate(bang_bang, 2.0, "lagrange", "DOP853", 1e-3, ArmParameters(geometric_stiffening=False),
                   rtol=1e-10, atol=1e-12)
    change = np.abs(on.tip_deflection - off.tip_deflection).max() / np.abs(on.tip_deflection).max()
    assert 0.03 < change < 0.07


def test_a_failed_first_step_leaves_accelerations_multipliers_and_input_at_the_last_good_step():
    sim = MBDSimulator(chain_arm(ArmParameters()), dt=1e-3)
    sim.step([1.0], 3)
    before = [a.copy() for a in (sim.q, sim.qd, sim.qdd, sim.lam, sim.input)] + [sim.t]
    with pytest.raises(SimulationError):
        sim.step([1e300], 10)  # the torque jump succeeds, its first step overflows
    for a, b in zip(before, [sim.q, sim.qd, sim.qdd, sim.lam, sim.input, sim.t], strict=True):
        np.testing.assert_array_equal(a, b)
    sim.step([1.0], 2)  # and the next step restarts from there
    assert np.all(np.isfinite(sim.lam)) and sim.t == pytest.approx(5e-3)


def test_a_failure_after_good_steps_leaves_the_state_of_the_last_good_one():
    params = ArmParameters(hub_inertia=0.0, payload_mass=0.0, payload_inertia=0.0)
    arm, twin = MBDArm(params), MBDArm(params)
    for a in (arm, twin):
        a.reset()
    with pytest.raises(SimulationError) as err:
        arm.step(1e4, 5)  # Newton fails in the fifth step
    assert err.value.time == pytest.approx(5e-3)
    twin.step(1e4, 4)
    assert arm.t == twin.t
    for a, b in [(arm.state_arrays(), twin.state_arrays()), (arm.accelerations(), twin.accelerations()),
                 (arm.multipliers(), twin.multipliers())]:
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


def test_lagrange_failure_keeps_the_accelerations_and_an_over_stiff_solution_fails_instead_of_hanging(monkeypatch):
    from flexarm_env.simulation import arm as physics

    arm = physics.LagrangeArm()
    arm.step(1.0, 10)
    before = arm.accelerations()
    with pytest.raises(SimulationError):
        arm.step(1e308, 1)
    assert arm.accelerations()[0] == before[0] and arm.t == pytest.approx(1e-2)
    np.testing.assert_array_equal(arm.accelerations()[1], before[1])
    monkeypatch.setattr(physics, "MAX_RHS_CALLS", 200)
    rest = physics.LagrangeArm()
    with pytest.raises(SimulationError, match="evaluations"):
        rest.step(1e200, 1)  # stiffens without bound: solve_ivp would run for hours
    assert rest.t == 0.0 and rest.joint_rate() == 0.0


def test_simulator_arguments_take_numpy_numbers_and_refuse_bad_step_counts():
    sim = MBDSimulator(chain_arm(ArmParameters()), dt=np.float64(1e-3), newton_tol=np.float32(1e-10),
                       max_iterations=np.int64(25))
    sim.step([1.0], np.int64(2))
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="n_steps"):
            sim.step([1.0], bad)
    assert sim.t == pytest.approx(2e-3)  # time never runs backwards
    for kwargs, name in [({"dt": 1e-300}, "dt"), ({"newton_tol": 1.0}, "newton_tol"),
                         ({"max_iterations": 10**6}, "max_iterations")]:
        with pytest.raises(ValueError, match=name):
            MBDSimulator(chain_arm(ArmParameters()), **kwargs)


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        ((0.0, 1e308), {}, "t_final"),
        ((0.0, 0.1), {"dt": 1e-300}, "dt"),
        ((0.0, 0.1), {"control_dt": 1e308}, "control_dt"),
        ((0.0, 100.0), {"dt": 1e-5}, "9999999"),
        (("1", 0.1), {}, "torque"),
        ((lambda t, s: "1", 0.1), {}, "callable"),
        ((0.0, 0.1), {"model": "lagrange", "initial_state": {"theta": float("nan")}}, "theta"),
        ((0.0, 0.1), {"initial_state": {"theta_dot": 1e200}}, "theta_dot"),
        ((0.0, 0.1), {"initial_state": {"q": [0.0, 0.0, 0.0]}}, "q"),
        ((0.0, 0.1), {"initial_state": {"omega": 1.0}}, "omega"),
        ((0.0, 0.1), {"model": "lagrange", "rtol": float("nan")}, "rtol"),
        ((0.0, 0.1), {"model": "lagrange", "atol": -1.0}, "atol"),
        ((0.0, 0.1), {"merge_welds": "no"}, "merge_welds"),
    ],
)
def test_simulate_refuses_bad_inputs_with_a_value_error_naming_them(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate(*args, **kwargs)
