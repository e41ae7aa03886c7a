"""The two-link controllers (controllers.chain): their laws against the Lagrange model, and the bar."""

import math

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import flexarm_env  # noqa: F401
from controllers.chain import ChainComposite, ChainFeedbackLinearization, ChainPD
from flexarm_env.model.chain_lagrange import ChainLagrangeModel
from flexarm_env.tasks.reach import DEFAULT_PARAMETERS


def test_multibody_feedback_linearization_is_the_reduced_models_computed_torque(rng):
    """On the rigid coordinates' rows of the multibody model, with the modal accelerations zero, the
    torques equal M_L[:2] (a, 0) - h[:2] of the reduced Lagrange model: both are the joint rows of
    Lagrange's equations (the constraint forces drop out)."""
    fl = ChainFeedbackLinearization(max_torque=(1e9, 1e9))
    lag = ChainLagrangeModel(DEFAULT_PARAMETERS)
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
    cc = ChainComposite()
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
    pd = ChainPD.for_env(env)
    obs, info = env.reset(seed=3)
    action, state = pd.predict(obs)
    assert state is None and action.shape == (2,) and np.all(np.abs(action) <= 1)
    np.testing.assert_allclose(pd.target, info["target"], atol=1e-6)  # read from the observation
    batch, _ = pd.predict(np.stack([obs, obs]))
    np.testing.assert_allclose(batch[0], action)
    with pytest.raises(ValueError, match="state observation"):
        ChainPD.for_env(gym.make("FlexArm2-v0", observation="sensors"))
    with pytest.raises(ValueError, match="observation spec"):
        ChainPD().predict(obs)
    with pytest.raises(ValueError, match="max_torque"):
        ChainPD(max_torque=(0.3, 0.0))
    with pytest.raises(ValueError, match="bandwidth"):
        ChainPD(bandwidth=-1.0)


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


def test_on_three_links_feedback_linearization_is_the_reduced_models_computed_torque(rng):
    """As on two links: the multibody inverse dynamics on the rigid rows equal the joint rows of the
    reduced Lagrange model of the three-link arm (the model of its own: no shared invariants)."""
    env = gym.make("FlexArm3-v0")
    fl = ChainFeedbackLinearization.for_env(env)
    fl.max_torque[:] = 1e9
    lag = ChainLagrangeModel(env.unwrapped.config.params)
    nf = lag.n - 3
    for _ in range(4):
        angles, rates = rng.uniform(-2, 2, 3), rng.normal(size=3)
        q_f, q_f_dot = rng.normal(size=nf) * 0.01, rng.normal(size=nf) * 0.1
        tau = fl.control(0.0, angles, rates, q_f, q_f_dot)
        x = np.r_[angles, q_f, rates, q_f_dot]
        M = lag.mass_matrix(x[:lag.n])
        h = M @ lag.accelerations(x, np.zeros(3)) + lag.K @ x[:lag.n]
        a = np.r_[fl.commanded_acceleration(angles, rates), np.zeros(nf)]
        np.testing.assert_allclose(tau, M[:3] @ a - h[:3], rtol=1e-9, atol=1e-12)


def test_pd_and_feedback_linearization_bring_the_three_link_arm_to_its_target():
    """FlexArm3-v0's (45, 30, 30) degree move at its torque limits, 10 s. Measured: joint errors at
    the end, PD (-0.4, 3.1, 6.7) mrad, FL (-0.3, 1.1, -1.0) mrad; peak tips PD 39.6 / 13.9 / 2.3 mm,
    FL 42.0 / 17.9 / 3.0 mm (the links keep ringing: neither settles the tips within 1 mm)."""
    for cls, bound in ((ChainPD, 1e-2), (ChainFeedbackLinearization, 2e-3)):
        env = gym.make("FlexArm3-v0")
        controller = cls.for_env(env)
        obs, _ = env.reset(seed=0)
        peaks = np.zeros(3)
        for _ in range(env.spec.max_episode_steps):
            action, _ = controller.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            assert not terminated
            peaks = np.maximum(peaks, np.abs(info["tip_deflections"]))
        assert truncated and np.all(np.abs(info["joint_angles"] - info["target"]) < bound), cls.name
        assert np.all(peaks < 0.05)


def test_the_three_link_composite_fast_design_is_stable_in_its_own_model():
    env = gym.make("FlexArm3-v0")
    cc = ChainComposite.for_env(env)
    for scheduled in ((0.0, 0.0), (math.pi / 4, math.pi / 6), (-1.0, 0.5)):
        K = cc.fast_gain(np.array(scheduled))
        assert K.shape == (3, 12) and np.all(np.isfinite(K))
        _, _, P_fr, P_ff = cc._blocks(np.array(scheduled))
        A = np.block([[np.zeros((6, 6)), np.eye(6)], [-cc.K_tilde @ P_ff, np.zeros((6, 6))]])
        B = np.vstack([np.zeros((6, 3)), cc.K_tilde @ P_fr])
        h = cc.control_dt / cc.epsilon
        E = scipy.linalg.expm(np.block([[A, B], [np.zeros((3, 15))]]) * h)
        radius = np.max(np.abs(np.linalg.eigvals(E[:12, :12] - E[:12, 12:] @ K)))
        assert radius < 1.0  # measured 0.9975 straight


def _three_link_move(controller):
    """FlexArm3-v0's move under ``controller``: (terminated, settled from [s] or None, peak tips [m], last info)."""
    env = gym.make("FlexArm3-v0")
    obs, _ = env.reset(seed=0)
    settled_at, peaks = None, np.zeros(3)
    for _ in range(env.spec.max_episode_steps):
        action, _ = controller.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        peaks = np.maximum(peaks, np.abs(info["tip_deflections"]))
        settled_at = (settled_at or info["time"]) if info["settled"] else None
        if terminated or truncated:
            break
    return terminated, settled_at, peaks, info


def test_composite_control_settles_the_three_joint_move_with_smaller_peaks_than_pd():
    """FlexArm3-v0's (45, 30, 30) degree move: composite control (the arm's defaults: the slow law on the links'
    root-frame angles, its torque within 0.9 of the limits) settles it, which PD does not within the 10 s, with
    smaller peak tips on every link than PD at the same bandwidth. Measured: settled from 8.97 s, end errors
    (-0.8, -1.4, -3.2) mrad, peak tips 26.4 / 11.7 / 1.95 mm against PD's 39.6 / 13.9 / 2.27 mm. Unscaled
    (torque_margin=None) the peaks are 52.9 / 25.7 / 4.0 mm, above PD's."""
    env = gym.make("FlexArm3-v0")
    composite = ChainComposite.for_env(env)
    assert composite.slow_frame == "root" and composite.torque_margin == 0.9
    terminated, settled_at, peaks, info = _three_link_move(composite)
    assert not terminated and settled_at is not None and settled_at < 9.2
    assert np.all(np.abs(info["joint_angles"] - info["target"]) < 5e-3)
    _, pd_settled, pd_peaks, _ = _three_link_move(ChainPD.for_env(env))
    assert pd_settled is None and np.all(peaks < 0.9 * pd_peaks), (peaks, pd_peaks)  # 33 / 16 / 14 % below
    _, _, unscaled_peaks, _ = _three_link_move(ChainComposite.for_env(env, torque_margin=None))
    assert np.all(unscaled_peaks > pd_peaks)  # the margin is what brings them below


def test_the_torque_margin_keeps_the_slow_torque_within_the_limits_in_the_commanded_direction():
    env = gym.make("FlexArm3-v0")
    composite = ChainComposite.for_env(env)
    rng = np.random.default_rng(3)
    scaled = 0
    for _ in range(50):
        angles, rates = rng.uniform(-1.0, 1.0, 3), rng.uniform(-0.5, 0.5, 3)
        M, h = composite._rigid_terms(angles, rates)
        inertial = M[:3, :3] @ composite.commanded_acceleration(angles, rates)
        s = composite.feasible_scale(inertial, h[:3])
        slow = composite.slow_torque(angles, rates)
        np.testing.assert_allclose(slow, s * inertial - h[:3], rtol=1e-12, atol=1e-15)
        assert 0.0 <= s <= 1.0
        excess = np.abs(slow) - 0.9 * composite.max_torque
        if 0.0 < s < 1.0:  # scaled: within the margin on every joint, on it on one
            scaled += 1
            assert np.all(excess <= 1e-12) and np.max(excess) > -1e-12
        elif s == 1.0:
            assert np.all(excess <= 1e-12)
    assert scaled > 10
    with pytest.raises(ValueError, match="torque_margin"):
        ChainComposite.for_env(env, torque_margin=1.5)
    assert ChainComposite.for_env(gym.make("FlexArm2-v0")).torque_margin is None


def test_composite_control_on_the_measured_joint_angles_diverges_on_three_links():
    """On the measured joint angles the three-link law diverges (joint errors beyond 0.1 rad): the previous
    links' tip slopes reach the slow law's rate feedback."""
    env = gym.make("FlexArm3-v0")
    terminated, settled_at, _, info = _three_link_move(ChainComposite.for_env(env, slow_frame="joint"))
    assert settled_at is None and (terminated or np.abs(info["joint_angles"] - info["target"]).max() > 0.1)
    assert ChainComposite.for_env(gym.make("FlexArm2-v0")).slow_frame == "joint"
    with pytest.raises(ValueError, match="slow_frame must be one of"):
        ChainComposite.for_env(gym.make("FlexArm3-v0"), slow_frame="tip")
