"""The joint-2 stator inertia study (docs/two_link_stator.md): the facts FlexArm2-v0's default rests on."""

import numpy as np
import pytest

from flexarm_env.model.arms import TwoLinkParameters
from flexarm_env.model.chain import chain_arm, chain_readouts
from flexarm_env.simulation import simulate

# the paper's arm has no stator inertia: its basis warning is tested once, in test_two_link.py
pytestmark = pytest.mark.filterwarnings("ignore::flexarm_env.errors.ModeBasisWarning")


def _elbow_step(stator, link1_modes, dt=1e-4, t_final=0.5):
    system = chain_arm(TwoLinkParameters(stator_inertia=stator, n_modes=(link1_modes, 2)))
    readouts = {k: f for k, f in chain_readouts(system).items() if k in ("elbow_angle", "link1_tip_deflection")}
    return simulate(np.array([0.0, 0.1]), t_final, system=system, dt=dt, readouts=readouts).readouts


def _error(run, reference, key):
    return np.abs(run[key] - reference[key]).max() / np.abs(reference[key]).max()


def test_without_a_stator_the_elbow_step_converges_like_1_over_n_and_with_1e_3_kg_m2_in_3_modes():
    bare = _elbow_step(0.0, 8)
    assert _error(_elbow_step(0.0, 6), bare, "elbow_angle") > 1e-2  # measured 2.4e-2: like 1/n
    stator = _elbow_step(1e-3, 8)
    three, four = _elbow_step(1e-3, 3), _elbow_step(1e-3, 4)
    assert _error(three, stator, "elbow_angle") < 1e-3  # measured 6.7e-4 (FlexArm2-v0: 3 link-1 modes)
    assert _error(three, stator, "link1_tip_deflection") < 1e-4  # 5.2e-5
    assert _error(four, stator, "elbow_angle") < 1e-4  # 4.8e-5
