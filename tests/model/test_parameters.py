import dataclasses
import math

import pytest

from flexarm_env.model import ArmParameters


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
