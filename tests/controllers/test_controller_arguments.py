"""The controllers' common arguments are checked where they are given (flexarm_env.validation)."""

import math

import numpy as np
import pytest

from controllers import CONTROLLERS, make_controller
from controllers.one_link import OneLinkController
from flexarm_env.envs.task import DEFAULT_CONTROL_DT

BAD_CONTROL_DT = [0, 0.0, -1, -1e-3, math.nan, math.inf, 1e308, "x", "0.005", None, True]


@pytest.mark.parametrize("control_dt", BAD_CONTROL_DT, ids=repr)
def test_a_bad_control_dt_is_a_value_error_naming_it(control_dt):
    with pytest.raises(ValueError, match="control_dt"):
        OneLinkController(control_dt=control_dt)


@pytest.mark.parametrize("name", list(CONTROLLERS))
@pytest.mark.parametrize("control_dt", [0, -1, math.nan, 1e308, "x"], ids=repr)
def test_every_controller_checks_control_dt_before_building_anything(name, control_dt):
    with pytest.raises(ValueError, match="control_dt"):
        make_controller(name, control_dt=control_dt)


@pytest.mark.parametrize("control_dt", [1e-6, 1e-3, DEFAULT_CONTROL_DT, 1.0, 1, np.float32(0.01), np.float64(2e-3)],
                         ids=repr)
def test_a_good_control_dt_is_kept_as_a_float(control_dt):
    c = OneLinkController(control_dt=control_dt)
    assert type(c.control_dt) is float and c.control_dt == float(control_dt)


def test_the_default_control_dt_is_the_envs():
    assert OneLinkController().control_dt == DEFAULT_CONTROL_DT == 5e-3
