"""The metrics on signals with known answers."""

import math

import numpy as np
import pytest

from controllers.metrics import step_metrics


def test_metrics_of_a_known_response():
    t = np.linspace(0, 4, 4001)
    target = 1.0
    theta = np.clip(t, 0, 1)  # a ramp to the target in 1 s
    tip = np.where(t < 2.0, 0.005 * np.sin(20 * t), 0.0)
    torque = np.where(t < 0.5, 20.0, np.where(t < 1.0, -5.0, 0.0))
    m = step_metrics(t, theta, tip, torque, target, 0.0, max_torque=20.0, rewards=[-1.0, -2.0])
    assert m["rise_time"] == pytest.approx(0.8, abs=2e-3)
    assert m["settling_time"] == pytest.approx(2.0, abs=2e-3)  # the tip leaves the band last
    assert m["overshoot"] == 0.0 and m["steady_state_error"] == 0.0
    assert m["peak_tip_deflection"] == pytest.approx(0.005, rel=1e-3)
    assert m["residual_vibration"] == 0.0
    assert m["peak_torque"] == 20.0 and m["saturated"] and m["saturation_time"] == pytest.approx(0.5, abs=2e-3)
    assert m["control_energy"] == pytest.approx(400 * 0.5 + 25 * 0.5, rel=1e-3)
    assert m["itae"] == pytest.approx(1 / 6, rel=1e-3)  # int_0^1 t (1 - t) dt
    assert m["episode_return"] == -3.0
    assert m["torque_chatter"] == 0.0
    chatter = step_metrics(t, theta, tip, np.where(np.arange(t.size) % 2, 10.0, -10.0), target, 0.0)
    assert chatter["torque_chatter"] == pytest.approx(20.0)


def test_overshoot_unsettled_and_negative_steps():
    t = np.linspace(0, 3, 3001)
    theta = -1.0 - 0.3 * np.exp(-t) * np.sin(10 * t)  # a step to -1 that overshoots below it
    m = step_metrics(t, theta, 0 * t, 0 * t, -1.0, 0.0)
    assert m["overshoot"] > 0
    ringing = step_metrics(t, np.ones_like(t), 0.01 * np.sin(30 * t), 0 * t, 1.0, 0.0)
    assert ringing["settling_time"] == math.inf
    assert ringing["residual_vibration"] == pytest.approx(0.01 / math.sqrt(2), rel=0.02)  # over the last second
    with pytest.raises(ValueError):
        step_metrics(t, theta[:-1], 0 * t, 0 * t, 1.0)


def test_chatter_over_the_episode_sees_what_the_last_second_misses():
    t = 0.005 * np.arange(601)  # 3 s of 5 ms control steps
    torque = np.zeros(601)
    torque[60:120] = np.where(np.arange(60) % 2, -5.0, 5.0)  # +-5 N m alternating over 0.3-0.6 s only
    m = step_metrics(t, np.ones_like(t), 0 * t, torque, 1.0, 0.0)
    assert m["torque_chatter"] == 0.0
    # 599 steps between the 600 held torques: 0 -> 5, 59 times 10, -5 -> 0
    assert m["torque_chatter_episode"] == pytest.approx((5 + 59 * 10 + 5) / 599, rel=1e-12)
    steady = step_metrics(t, np.ones_like(t), 0 * t, np.full(601, 3.0), 1.0, 0.0)
    assert steady["torque_chatter_episode"] == 0.0


def test_the_torque_variation_floor():
    from controllers.metrics import torque_variation_floor

    # equality for the rigid bang-bang slew: level A for t_f/2, then -A (Singh's rigid bound)
    J, theta, A = 0.741, math.pi / 2, 20.0
    t_f = 2 * math.sqrt(theta * J / A)
    assert torque_variation_floor(J, theta, t_f, band=0.0) == pytest.approx(4 * A)  # 0 -> A -> -A -> 0
    assert torque_variation_floor(J, -theta, t_f, band=0.0) == pytest.approx(4 * A)
    for bad in ({"inertia": 0.0}, {"settling_time": math.inf}, {"band": 1.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            torque_variation_floor(**{"inertia": J, "step": theta, "settling_time": 0.5, **bad})


@pytest.mark.slow
def test_every_controller_varies_its_torque_more_than_the_floor():
    from agents.evaluate import evaluate
    from agents.policies import PolicySpec
    from controllers.metrics import torque_variation_floor
    from flexarm_env.model import ArmParameters

    J = ArmParameters().rigid_inertia
    rows, _ = evaluate([PolicySpec(n, "controller") for n in ("fl", "composite", "zvd")], ["nominal", "targets"])
    for r in rows:
        if not math.isfinite(r["settling_time"]):
            continue
        step = math.radians(90 if r["case"] == "nominal" else float(r["variant"].split()[1]))
        variation = r["torque_chatter_episode"] * 599  # the mean over the 599 differences of 600 held torques
        floor = torque_variation_floor(J, step, r["settling_time"])
        assert variation >= floor, (r["policy"], r["variant"], variation, floor)
