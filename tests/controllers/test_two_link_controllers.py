"""The two-link controllers (controllers.two_link): their laws against the Lagrange model, and the bar."""

import math

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401
from controllers.two_link import TwoLinkComposite, TwoLinkFeedbackLinearization, TwoLinkPD
from flexarm_env.envs.two_link_config import DEFAULT_PARAMETERS
from flexarm_env.model.two_link_lagrange import TwoLinkLagrangeModel


def test_multibody_feedback_linearization_is_the_reduced_models_computed_torque(rng):
    """On the rigid coordinates' rows of the multibody model, with the modal accelerations zero, the
    torques equal M_L[:2] (a, 0) - h[:2] of the reduced Lagrange model: both are the joint rows of
    Lagrange's equations (the constraint forces drop out)."""
    fl = TwoLinkFeedbackLinearization(max_torque=(1e9, 1e9))
    lag = TwoLinkLagrangeModel(DEFAULT_PARAMETERS)
    for _ in range(5):
        angles, rates = rng.uniform(-2, 2, 2), rng.normal(size=2)
        q_f, q_f_dot = rng.normal(size=4) * 0.01, rng.normal(size=4) * 0.1
        tau = fl.control(0.0, angles, rates, q_f, q_f_dot)
        x = np.r_[angles, q_f, rates, q_f_dot]
        M = lag.mass_matrix(x[:lag.n])
        h = M @ lag.accelerations(x, np.zeros(2)) + lag.K @ x[:lag.n]  # Lagrange's velocity terms
        a = np.r_[fl.commanded_acceleration(angles, rates), np.zeros(4)]
        np.testing.assert_allclose(tau, M[:2] @ a - h[:2], rtol=1e-9, atol=1e-12)


def test_the_composite_fast_loop_is_stable_and_its_quasi_steady_forces_hold_the_modes():
    cc = TwoLinkComposite()
    for elbow in (0.0, math.pi / 4, math.pi / 2, -1.0):
        K = cc.fast_gain(elbow)
        assert K.shape == (2, 8) and np.all(np.isfinite(K))
    # the quasi-steady elastic forces at rest: with q_f = K_ff^-1 zeta_bar the slow torque leaves the
    # modes unaccelerated, to the second-order change of P with q_f (halving the torque halves the ratio)
    angles, rates = np.array([0.3, 0.6]), np.zeros(2)
    lag = cc.model
    _, _, P_fr, P_ff = cc._blocks(angles[1])
    ratios = []
    for scale in (1.0, 0.5):
        slow = scale * cc.slow_torque(angles, rates)
        q_f = np.linalg.solve(cc.K_ff, np.linalg.solve(P_ff, P_fr @ slow))
        held = lag.accelerations(np.r_[angles, q_f, rates, np.zeros(4)], slow)[2:]
        free = lag.accelerations(np.r_[angles, np.zeros(4), rates, np.zeros(4)], slow)[2:]
        ratios.append(np.abs(held).max() / np.abs(free).max())
    assert ratios[0] < 1e-2 and 1.8 < ratios[0] / ratios[1] < 2.2  # measured 5.3e-3


def test_controllers_as_policies_and_their_errors():
    env = gym.make("FlexArm2Goals-v0")
    pd = TwoLinkPD.for_env(env)
    obs, info = env.reset(seed=3)
    action, state = pd.predict(obs)
    assert state is None and action.shape == (2,) and np.all(np.abs(action) <= 1)
    np.testing.assert_allclose(pd.target, info["target"], atol=1e-6)  # read from the observation
    batch, _ = pd.predict(np.stack([obs, obs]))
    np.testing.assert_allclose(batch[0], action)
    with pytest.raises(ValueError, match="state observation"):
        TwoLinkPD.for_env(gym.make("FlexArm2-v0", observation="sensors"))
    with pytest.raises(ValueError, match="observation_spec"):
        TwoLinkPD().predict(obs)
    with pytest.raises(ValueError, match="max_torque"):
        TwoLinkPD(max_torque=(0.3, 0.0))
    with pytest.raises(ValueError, match="bandwidth"):
        TwoLinkPD(bandwidth=-1.0)


@pytest.mark.slow
def test_composite_control_settles_the_90_45_move_with_the_smallest_tip_deflections(tmp_path, capsys):
    """The issue's bar, through ``flexarm compare --arm two-link``. Measured: composite settles in
    6.92 s with peaks 39.6 / 4.4 mm; FL 6.34 s, 51.2 / 5.7 mm; PD does not settle in 8 s (its elbow
    creeps), 44.1 / 5.0 mm."""
    import csv

    from agents.compare import main

    assert main(["--arm", "two-link", "--out", str(tmp_path)]) == 0
    assert "composite control" in capsys.readouterr().out
    rows = list(csv.DictReader(open(tmp_path / "two_link_metrics.csv", encoding="utf-8")))
    assert len(rows) == 6 and (tmp_path / "two_link_timeseries.csv").is_file()
    peak = {(r["controller"], r["joint"]): float(r["peak_tip_deflection"]) for r in rows}
    settle = {r["controller"]: float(r["arm_settling_time"]) for r in rows}
    assert math.isfinite(settle["composite"])
    for other in ("pd", "fl"):
        for joint in ("shoulder", "elbow"):
            assert peak["composite", joint] < peak[other, joint]
    for r in rows:
        assert float(r["peak_torque"]) <= {"shoulder": 0.3, "elbow": 0.1}[r["joint"]] + 1e-12
    with pytest.raises(SystemExit) as exit_info:
        main(["--arm", "two-link", "--dt", "0.002", "--out", str(tmp_path)])
    assert exit_info.value.code == 2 and "--dt set the one-link comparison" in capsys.readouterr().err
