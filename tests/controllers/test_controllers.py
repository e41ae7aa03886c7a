"""The paper's controllers and the baselines: exactness, the paper's claims, discretisation."""

import math

import numpy as np
import pytest

from controllers import CompositeControl, FeedbackLinearization, PDController, ShapedSlew, make_controller
from controllers.arm_model import ArmModel
from controllers.gains import gains_from_first_mode
from controllers.input_shaping import first_mode, time_optimal_slew
from controllers.lqr import dlqr, lqr, sampled_lqr
from controllers.metrics import step_metrics
from flexarm_env.model import GROUND, ArmParameters, Assembly, Revolute, RigidBody
from flexarm_env.simulation import simulate

TARGET = math.pi / 2


@pytest.fixture(scope="module")
def runs():
    """Both controllers on MBD-HHT, MBD-Newmark and Lagrange-RK45 at the env's 5 ms."""
    out = {}
    for name in ("fl", "composite"):
        for model, integ in (("mbd", "hht"), ("mbd", "newmark"), ("lagrange", "RK45")):
            out[name, model, integ] = simulate(make_controller(name), 3.0, model, integ, 1e-3, control_dt=5e-3)
    return out


def metrics(r):
    return step_metrics(r.t, r.theta, r.tip_deflection, r.torque, TARGET, 0.0, 20.0)


def test_gain_rule():
    g = gains_from_first_mode()
    assert g.omega_1 == pytest.approx(2 * math.pi * 4.2072, rel=1e-4)
    assert g.omega_c == pytest.approx(g.omega_1 / 5)
    assert (g.kp, g.kv) == (pytest.approx(27.95, abs=0.01), pytest.approx(10.57, abs=0.01))


def rigid_arm():
    """The paper's arm with a rigid beam: one rigid body (hub, beam, payload) pinned at its end."""
    p = ArmParameters()
    m = p.beam_mass + p.payload_mass
    xc = (p.beam_mass * p.length / 2 + p.payload_mass * p.length) / m
    J_com = p.rigid_inertia - m * xc**2
    return Assembly([RigidBody("arm", m, J_com)], [Revolute("shoulder", GROUND, "arm", (0.0, 0.0), (-xc, 0.0))]).build()


def test_feedback_linearization_is_exact_on_the_rigid_model(rng):
    """theta'' = a_q to solver precision, through M, phi_q, lambda and Q_v of the MBD form."""
    system = rigid_arm()
    fl = FeedbackLinearization(model=ArmModel(system=system), kp=30.0, kv=11.0, max_torque=1e9)
    for _ in range(10):
        theta, rate = rng.uniform(-3, 3), rng.uniform(-5, 5)
        q, qd = fl.model.configuration(theta, np.zeros(0), rate, np.zeros(0))
        T = fl.control(0.0, theta, rate, np.zeros(0), np.zeros(0), TARGET, 0.0)
        a, lam = system.consistent_accelerations(q, qd, [T])
        assert a[2] == pytest.approx(fl.commanded_acceleration(theta, rate, TARGET), rel=1e-12, abs=1e-12)
        assert np.abs(lam).max() > 0  # the pin's reaction enters through lambda


def test_feedback_linearization_with_a_stiff_beam_follows_the_linear_closed_loop():
    """EI -> 1e9: the joint follows theta'' = kp (theta* - theta) - kv theta' (critically damped)."""
    params = ArmParameters(flexural_rigidity=1e9)
    fl = FeedbackLinearization(params=params, kp=25.0, kv=10.0, max_torque=1e9, control_dt=1e-3)
    r = simulate(fl, 1.5, "mbd", "hht", 1e-3, params)
    t = r.t
    exact = TARGET * (1 - (1 + 5 * t) * np.exp(-5 * t))  # omega = 5, zeta = 1
    assert np.abs(r.theta - exact).max() < 2e-3  # the zero-order hold at 1 ms


def test_lqr_closed_form_scalar_case():
    for Q, R in ((35.0, 8.0), (1.0, 1.0), (4.0, 0.25)):
        K, S, E = lqr([[0.0]], [[1.0]], [[Q]], [[R]])
        assert S[0, 0] == pytest.approx(math.sqrt(Q * R))
        assert K[0, 0] == pytest.approx(S[0, 0] / R)
        assert E[0] == pytest.approx(-K[0, 0])
    K, S, E = lqr([[0.0]], [[1.0]], [[35.0]], [[8.0]])
    for h in (1e-2, 1e-3, 1e-5):  # sampled-data tends to continuous
        Kd, _, _ = sampled_lqr([[0.0]], [[1.0]], [[35.0]], [[8.0]], h)
        assert abs(Kd[0, 0] - K[0, 0]) < 2 * h * K[0, 0] ** 2
    Kd, Sd, Ed = dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    assert Sd[0, 0] == pytest.approx((1 + math.sqrt(5)) / 2)  # golden ratio: S = 1 + S / (1 + S)


def test_fast_subsystem_closed_loop_is_stable_over_the_slew():
    for dt in (5e-3, 1e-3):
        cc = CompositeControl(control_dt=dt)
        for theta in np.linspace(-0.1, TARGET + 0.1, 9):
            A, B, _, P22 = cc.fast_subsystem(theta)
            assert np.all(np.linalg.eigvals(A).real == pytest.approx(0.0, abs=1e-9))  # open loop: undamped
            Kc, _, Ec = lqr(A, B, cc.Q, cc.R)
            assert np.all(Ec.real < 0)
            _, _, Ed = cc.fast_gain(theta)
            assert np.all(np.abs(Ed) < 1)  # the sampled-data loop the controller uses


@pytest.mark.parametrize("name", ["fl", "composite"])
def test_controllers_reach_90_degrees(runs, name):
    r = runs[name, "mbd", "hht"]
    assert abs(math.degrees(r.theta[-1]) - 90) < 0.5
    if name == "composite":
        assert metrics(r)["settling_time"] < 2.0  # tip inside +-1 mm from then on


def test_composite_beats_feedback_linearization_as_the_paper_claims(runs):
    fl, cc = runs["fl", "mbd", "hht"], runs["composite", "mbd", "hht"]
    assert np.abs(cc.q[:, 0]).max() < 0.8 * np.abs(fl.q[:, 0]).max()
    mf, mc = metrics(fl), metrics(cc)
    assert mc["residual_vibration"] < mf["residual_vibration"]
    assert mc["settling_time"] < mf["settling_time"]


@pytest.mark.parametrize("name", ["fl", "composite"])
@pytest.mark.parametrize("integrator", ["hht", "newmark"])
def test_formulations_agree_in_closed_loop(runs, name, integrator):
    mbd, lag = runs[name, "mbd", integrator], runs[name, "lagrange", "RK45"]
    assert np.abs(mbd.theta - lag.theta).max() < 1e-3
    assert np.abs(mbd.q[:, 0] - lag.q[:, 0]).max() < 0.02 * np.abs(lag.q[:, 0]).max()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fl", "composite", "pd", "zv", "zvd"])
def test_env_control_period_performs_as_continuous_time(name):
    """5 ms hold vs 1 ms: the step response metrics agree (tolerances in the closing note)."""
    m5, m1 = (metrics(simulate(make_controller(name, control_dt=h), 3.0, "mbd", "hht", 1e-3, control_dt=h))
              for h in (5e-3, 1e-3))
    for key in ("rise_time", "settling_time", "peak_tip_deflection", "itae"):
        assert m5[key] == pytest.approx(m1[key], rel=0.05), key
    # the composite's sampled-data fast gain differs from the near-continuous one: it spends
    # 8 % more energy with an 8 % lower peak; the others within 5 %
    tol = 0.10 if name == "composite" else 0.05
    assert m5["control_energy"] == pytest.approx(m1["control_energy"], rel=tol)
    assert m5["peak_torque"] == pytest.approx(m1["peak_torque"], rel=tol)
    # near-zero quantities, compared absolutely
    assert abs(m5["overshoot"] - m1["overshoot"]) < 0.1  # percentage points
    assert abs(m5["steady_state_error"] - m1["steady_state_error"]) < 1e-4  # rad
    assert abs(m5["residual_vibration"] - m1["residual_vibration"]) < 5e-5  # m, of ~0.2 mm tails


def test_torque_saturation_is_reported(runs):
    m = metrics(runs["fl", "mbd", "hht"])
    assert m["saturated"] and m["peak_torque"] == 20.0 and m["saturation_time"] > 0
    assert np.abs(runs["fl", "mbd", "hht"].torque).max() <= 20.0


def test_input_shaping_references():
    assert first_mode() == pytest.approx(5.097, rel=1e-3)
    zv, zvd = ShapedSlew(shaper="ZV"), ShapedSlew(shaper="ZVD")
    assert 2 * math.sqrt(TARGET * 0.741 / 20) == pytest.approx(0.482, abs=1e-3)
    assert zv.slew_time(TARGET) == pytest.approx(0.581, abs=2e-3)
    assert zvd.slew_time(TARGET) == pytest.approx(0.679, abs=2e-3)
    t_opt, switches = time_optimal_slew()
    assert t_opt == pytest.approx(0.49142, abs=1e-5)  # not the spurious root 0.4905 (mode left swinging)
    assert switches[1] == pytest.approx(t_opt / 2)
    # the shaped reference is rest to rest, reaches the target, and its torque stays within the limit
    acc, rate, angle = zvd.reference(zvd.slew_time(TARGET) + 1e-9, TARGET)
    assert (acc, rate) == (0.0, pytest.approx(0.0, abs=1e-12)) and angle == pytest.approx(TARGET)


def test_zvd_slew_settles_fastest_of_the_baselines():
    r = simulate(make_controller("zvd"), 3.0, "mbd", "hht", 1e-3, control_dt=5e-3)
    m = metrics(r)
    assert m["settling_time"] < 0.8 and abs(math.degrees(r.theta[-1]) - 90) < 0.05


def test_pd_equals_feedback_linearization_without_configuration_terms():
    fl, pd = FeedbackLinearization(), PDController()
    q, qd = np.array([0.02, -1e-4]), np.array([0.3, 0.01])
    Tfl = fl.control(0, 0.3, 2.0, q, qd, TARGET, 0)
    Tpd = pd.control(0, 0.3, 2.0, q, qd, TARGET, 0)
    assert Tfl == pytest.approx(Tpd, rel=1e-3) and Tfl != Tpd


def test_bad_input():
    with pytest.raises(ValueError, match="controller"):
        make_controller("mpc")
    with pytest.raises(ValueError, match="shaper"):
        ShapedSlew(shaper="EI")
    with pytest.raises(ValueError, match="max_torque"):
        PDController(max_torque=0.0)
    with pytest.raises(ValueError, match="discretization"):
        CompositeControl(discretization="tustin")
