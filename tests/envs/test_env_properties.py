"""Property-based tests of FlexArm-v0's constructor and step (hypothesis)."""


import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexarm_env.envs.flexarm import FlexArmEnv

VALID = {
    "target": st.floats(-3.0, 3.0),
    "initial_angle": st.floats(-1.0, 1.0),
    "horizon": st.sampled_from([0.05, 0.1, 0.5]),
    "control_dt": st.sampled_from([1e-3, 2e-3, 5e-3, 1e-2]),
    "max_torque": st.floats(0.1, 50.0),
    "model": st.sampled_from(["mbd", "lagrange"]),
    "n_modes": st.integers(1, 4),
    "geometric_stiffening": st.booleans(),
    "observation": st.sampled_from(["state", "sensors"]),
    "observation_noise": st.floats(0.0, 1.0),
    "sensor_noise": st.floats(0.0, 3.0),
    "payload_mass_range": st.sampled_from([None, (0.0, 0.3), (0.1, 0.1)]),
    "angle_weight": st.floats(0.0, 10.0),
    "settle_weight": st.floats(0.0, 10.0),
}

INVALID = [
    ("target", float("nan")),
    ("target", 100.0),
    ("horizon", 0.0),
    ("horizon", 0.0123),
    ("control_dt", -5e-3),
    ("control_dt", 1.5e-3),
    ("dt", float("inf")),
    ("max_torque", 0.0),
    ("model", "fem"),
    ("integrator", "euler"),
    ("n_modes", 0),
    ("n_modes", 9),
    ("geometric_stiffening", "yes"),
    ("observation", "pixels"),
    ("observation_noise", -0.1),
    ("sensor_noise", float("nan")),
    ("payload_mass_range", (0.3, 0.1)),
    ("payload_mass_range", (-1.0, 0.1)),
    ("payload_inertia_range", "wide"),
    ("angle_weight", -1.0),
    ("tip_weight", None),
    ("render_exaggeration", 0.0),
    ("params", {"length": 1.0}),
]


@pytest.mark.parametrize("name, value", INVALID)
def test_invalid_arguments_raise_value_error_naming_them(name, value):
    with pytest.raises(ValueError, match=name):
        FlexArmEnv(**{name: value})


def test_invalid_render_mode():
    with pytest.raises(ValueError, match="render_mode"):
        FlexArmEnv(render_mode="ascii")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kwargs=st.fixed_dictionaries({}, optional=VALID),
    actions=st.lists(st.floats(allow_nan=False, allow_infinity=False, width=32), min_size=1, max_size=12),
    seed=st.integers(0, 2**31 - 1),
)
def test_valid_arguments_and_actions_never_crash(kwargs, actions, seed):
    # |target - initial_angle| <= 4 < 2 pi over VALID's ranges: every draw is a valid env
    env = FlexArmEnv(**kwargs)
    obs, info = env.reset(seed=seed)
    assert obs in env.observation_space
    for a in actions:
        obs, r, term, trunc, info = env.step(np.array([a], dtype=np.float32))
        assert obs in env.observation_space and np.isfinite(r)
        if term or trunc:
            obs, info = env.reset()
