"""The two-link arm's Lagrange model against the multibody one, state by state.

The Lagrange model (reduced coordinates, complex-step derivatives of its own mass matrix)
shares only the mode shapes with the multibody model (invariants, closed-form Q_v,
constraints and multipliers): equal accelerations at random states check both.
"""

import numpy as np
import pytest

from flexarm_env.model.arms import TwoLinkParameters
from flexarm_env.model.chain import chain_arm, chain_readouts
from flexarm_env.model.chain_lagrange import ChainLagrangeModel

from .chain_checks import check_accelerations_at_random_states, random_state

# the paper's arm has no stator inertia: its basis warning is tested once, in test_two_link.py
pytestmark = pytest.mark.filterwarnings("ignore::flexarm_env.errors.ModeBasisWarning")

CASES = [
    TwoLinkParameters(),
    TwoLinkParameters(geometric_stiffening=False),
    TwoLinkParameters(stator_inertia=1e-3, n_modes=(3, 2)),
    TwoLinkParameters(link2_length=0.3, link1_flexural_rigidity=2.0, payload_mass=0.3, n_modes=(1, 3)),
]


@pytest.mark.parametrize("params", CASES, ids=["paper", "no-stiffening", "stator", "other-arm"])
def test_accelerations_equal_the_multibody_models_at_random_states(params, rng):
    check_accelerations_at_random_states(params, rng)


def test_the_frame_map_its_jacobian_and_the_read_outs_agree(rng):
    params = TwoLinkParameters(stator_inertia=1e-3)
    model, system = ChainLagrangeModel(params), chain_arm(params)
    readouts = chain_readouts(system)
    for _ in range(3):
        x = random_state(model, rng)
        z = x[:model.n]
        np.testing.assert_allclose(model.frame_jacobians(z)[1], model.frame_jacobian_by_complex_step(z, 1),
                                   atol=1e-15)
        M = model.mass_matrix(z)
        assert np.allclose(M, M.T, rtol=0, atol=1e-15) and np.all(np.linalg.eigvalsh(M) > 0)
        q, qd = model.multibody_state(system, x)
        values = {name: f(0.0, q, qd) for name, f in readouts.items()}
        assert values["shoulder_angle"] == pytest.approx(x[0], abs=1e-14)
        assert values["elbow_angle"] == pytest.approx(x[1], abs=1e-13)
        assert (values["shoulder_rate"], values["elbow_rate"]) == pytest.approx(x[model.n:model.n + 2], abs=1e-13)
        assert (values["link1_tip_deflection"], values["link2_tip_deflection"]) == pytest.approx(
            model.tip_deflections(z), abs=1e-15)
        np.testing.assert_allclose(values["tip_position"], model.tip_position(z), atol=1e-14)


def test_read_outs_refuse_a_system_that_is_not_a_chain():
    from flexarm_env.model import GROUND, Assembly, FlexibleBeam, Revolute

    lone = Assembly([FlexibleBeam("beam", 0.5, 0.1, 1.0)], [Revolute("shoulder", GROUND, "beam")]).build()
    with pytest.raises(ValueError, match="not the links of a chain"):  # its beam is "beam", not "link1"
        chain_readouts(lone)
    # a link named as a chain's but turned by a joint that is not the shoulder: the missing joint is named
    odd = Assembly([FlexibleBeam("link1", 0.5, 0.1, 1.0)], [Revolute("hub", GROUND, "link1")]).build()
    with pytest.raises(KeyError, match="shoulder"):
        chain_readouts(odd)
