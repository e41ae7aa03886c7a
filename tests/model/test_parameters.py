import dataclasses
import math

import numpy as np
import pytest

from flexarm_env.model import ArmParameters
from flexarm_env.model.parameters import PARAMETER_RANGES


def test_defaults_are_the_papers_arm():
    p = ArmParameters()
    assert (p.beam_mass, p.length, p.flexural_rigidity) == (0.2, 1.2, 60.0)
    assert (p.payload_mass, p.payload_inertia, p.hub_inertia) == (0.1, 0.001, 0.5)
    assert p.n_modes == 2 and p.damping_ratio == 0.0 and p.geometric_stiffening
    assert math.isclose(p.rigid_inertia, 0.741, rel_tol=1e-12)


@pytest.mark.parametrize(
    "field, value",
    [
        ("beam_mass", -0.2),
        ("beam_mass", 0.0),
        ("length", 0.0),
        ("length", float("nan")),
        ("flexural_rigidity", float("inf")),
        ("payload_mass", -1e-3),
        ("hub_inertia", -0.5),
        ("damping_ratio", -0.1),
        ("n_modes", 0),
        ("n_modes", 9),
        ("n_modes", 2.0),
        ("beam_mass", "0.2"),
        ("geometric_stiffening", 1),
    ],
)
def test_invalid_values_name_field_and_value(field, value):
    with pytest.raises(ValueError) as err:
        ArmParameters(**{field: value})
    assert field in str(err.value) and repr(value) in str(err.value)


def test_frozen_and_replace():
    p = ArmParameters()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.length = 2.0
    q = dataclasses.replace(p, payload_mass=0.3)
    assert q.payload_mass == 0.3 and p.payload_mass == 0.1
    with pytest.raises(ValueError, match="payload_mass"):
        dataclasses.replace(p, payload_mass=-1.0)


@pytest.mark.parametrize(
    "field, value",
    [
        ("length", 1e308),
        ("length", 1e-300),
        ("flexural_rigidity", 1e40),
        ("flexural_rigidity", 1e-300),
        ("beam_mass", 1e308),
        ("payload_mass", 1e308),
        ("payload_inertia", 1e308),
        ("hub_inertia", 1e308),
        ("damping_ratio", 1e308),
        ("n_modes", True),
        ("n_modes", 2.5),
        ("geometric_stiffening", np.int64(1)),
    ],
)
def test_out_of_physical_range_values_name_field_and_value(field, value):
    with pytest.raises(ValueError) as err:
        ArmParameters(**{field: value})
    assert f"ArmParameters.{field}" in str(err.value) and repr(value) in str(err.value)


def test_every_range_end_is_accepted_and_numpy_scalars_become_python_numbers():
    for field, (low, high, _) in PARAMETER_RANGES.items():
        for value in (low, high):
            assert getattr(ArmParameters(**{field: value}), field) == value
    p = ArmParameters(length=np.float32(1.5), beam_mass=np.int64(1), n_modes=np.int64(3),
                      geometric_stiffening=np.bool_(False))
    assert (p.length, p.beam_mass, p.n_modes, p.geometric_stiffening) == (1.5, 1.0, 3, False)
    assert (type(p.length), type(p.beam_mass), type(p.n_modes), type(p.geometric_stiffening)) == (
        float, float, int, bool)
    assert p == ArmParameters(length=1.5, beam_mass=1.0, n_modes=3, geometric_stiffening=False)


def test_bodies_and_joints_take_numpy_numbers_and_refuse_strings():
    from flexarm_env.model import FlexibleBeam, Revolute, RigidBody, Weld

    beam = FlexibleBeam("beam", np.float32(1.5), np.int64(1), 60, n_modes=np.int64(2))
    assert (beam.length, beam.mass, beam.n_modes) == (1.5, 1.0, 2) and type(beam.mass) is float
    assert RigidBody("hub", np.float64(0.0), np.int64(1)).inertia == 1.0
    assert Weld("w", "a", "b", np.float32(0.5), (0, np.int64(2)), angle=np.float32(0.5)).child_point == (0.0, 2.0)
    for bad in ("12", (1.0, 2.0, 3.0), True, (0.0, float("nan"))):
        with pytest.raises(ValueError, match="parent_point"):
            Revolute("j", "ground", "b", bad)
    with pytest.raises(ValueError, match="n_modes"):
        FlexibleBeam("beam", 1.0, 1.0, 1.0, n_modes=True)
