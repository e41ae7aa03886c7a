import numpy as np
import pytest

from flexarm_env.model import ArmParameters


def bang_bang(t, state=None):
    """The issue's open-loop slew: +4.66 N m on [0, 0.5), -4.66 on [0.5, 1.0), then 0."""
    return 4.66 if t < 0.5 else (-4.66 if t < 1.0 else 0.0)


@pytest.fixture
def paper():
    return ArmParameters()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(autouse=True, scope="session")
def _private_config_home(tmp_path_factory):
    """The run-signing key of flexarm train lives in $XDG_CONFIG_HOME: the tests use their own."""
    import os

    previous = os.environ.get("XDG_CONFIG_HOME")
    os.environ["XDG_CONFIG_HOME"] = str(tmp_path_factory.mktemp("config"))
    yield
    if previous is None:
        os.environ.pop("XDG_CONFIG_HOME", None)
    else:
        os.environ["XDG_CONFIG_HOME"] = previous
