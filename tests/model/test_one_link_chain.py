"""The paper's one-link arm is the one-link instance of the chain description.

Checked against what is independent of the chain code: the arm assembled by hand from its
parts (the hub, the beam and the payload, as the paper describes it), and the one-link
Lagrange model written in closed form (:class:`~flexarm_env.model.lagrange.LagrangeModel`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexarm_env.model import GROUND, ArmParameters, Assembly, FlexibleBeam, Revolute, RigidBody, Weld, chain_arm
from flexarm_env.model.chain import ChainParameters, as_chain
from flexarm_env.model.chain_lagrange import ChainLagrangeModel
from flexarm_env.model.lagrange import LagrangeModel

ARMS = {
    "paper": (ArmParameters(), None),
    "four damped modes": (ArmParameters(n_modes=4, damping_ratio=0.02), None),
    "linear elastic": (ArmParameters(geometric_stiffening=False), None),
    "heavy payload, nominal basis": (dataclasses.replace(ArmParameters(), payload_mass=0.3, payload_inertia=0.004),
                                     ArmParameters()),
}


def by_hand(p: ArmParameters, basis: ArmParameters, merge_welds: bool):
    """Hub pinned to the ground, beam clamped to it, payload welded to the tip; the beam's modes
    clamped-mass with the basis's payload as tip body."""
    hub = RigidBody("hub1", mass=0.0, inertia=p.hub_inertia)
    beam = FlexibleBeam("link1", p.length, p.beam_mass, p.flexural_rigidity, p.n_modes, p.damping_ratio,
                        basis.payload_mass, basis.payload_inertia)
    payload = RigidBody("payload", p.payload_mass, p.payload_inertia)
    joints = [Revolute("shoulder", GROUND, "hub1"), Weld("clamp1", "hub1", "link1", (0.0, 0.0), 0.0),
              Weld("tip", "link1", "payload", p.length, (0.0, 0.0))]
    return Assembly([hub, beam, payload], joints).build(p.geometric_stiffening, merge_welds)


@pytest.mark.parametrize("merge_welds", [True, False], ids=["merged", "constrained"])
@pytest.mark.parametrize("arm", list(ARMS))
def test_the_chain_of_one_link_is_the_paper_arm_to_the_last_bit(arm, merge_welds):
    params, basis = ARMS[arm]
    built = chain_arm(params, merge_welds=merge_welds, basis=basis)
    reference = by_hand(params, basis or params, merge_welds)
    for field, value in reference.model._asdict().items():
        assert np.array_equal(np.asarray(getattr(built.model, field)), np.asarray(value)), field
    assert built.coordinate_names == reference.coordinate_names


def test_the_one_link_description_converts_to_its_chain():
    p = ArmParameters(n_modes=3, damping_ratio=0.01, geometric_stiffening=False)
    c = as_chain(p)
    assert isinstance(c, ChainParameters) and c.n_links == 1 and c.joints == ("shoulder",)
    assert c.link_masses == (p.beam_mass,) and c.n_modes == (3,) and c.damping_ratios == (0.01,)
    assert not c.geometric_stiffening and c.joint_masses == ()
    with pytest.raises(ValueError, match="basis has 2 links"):
        chain_arm(p, basis=dataclasses.replace(ChainParameters(
            (0.5, 0.5), (0.2, 0.2), (1.0, 1.0), 0.1, (1.0,), (0.1,), (1e-2,), 0.1, 5e-4, (2, 2))))
    with pytest.raises(ValueError, match="damping_ratios"):
        dataclasses.replace(c, damping_ratios=(-0.1,))


@pytest.mark.parametrize("stiffening", [True, False])
def test_the_chain_reduced_model_of_one_link_is_the_closed_form(stiffening):
    """ChainLagrangeModel (n links, complex-step derivatives) against the one-link closed form."""
    params = ArmParameters(n_modes=3, geometric_stiffening=stiffening)
    chain, closed = ChainLagrangeModel(params), LagrangeModel(params)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = np.r_[rng.uniform(-3, 3), rng.normal(0, 0.05, 3), rng.uniform(-5, 5), rng.normal(0, 0.5, 3)]
        tau = rng.uniform(-20, 20)
        expected = closed.accelerations(x, tau)
        np.testing.assert_allclose(chain.accelerations(x, np.array([tau])), expected, rtol=1e-11,
                                   atol=1e-11 * np.abs(expected).max())
