"""The two-link arm of De Luca and Siciliano, assembled from the existing bodies and joints."""

import numpy as np
import pytest

from flexarm_env.model.arms import TwoLinkParameters
from flexarm_env.model.chain import chain_arm, joint_names, link_mode_bases, link_names, link_tip_bodies

SHOULDER, ELBOW = joint_names(2)
LINKS = link_names(2)

# the paper's arm has no stator inertia: its basis warning is tested once, in test_two_link.py
pytestmark = pytest.mark.filterwarnings("ignore::flexarm_env.errors.ModeBasisWarning")


def test_the_link_bases_give_the_papers_frequencies():
    (M1, J1), (M2, J2) = link_tip_bodies(TwoLinkParameters())
    assert (M1, J1) == pytest.approx((1.2, 0.133833), abs=5e-7)  # the distal arm lumped at link 1's tip
    assert (M2, J2) == (0.1, 0.0005)
    link1, link2 = link_mode_bases(TwoLinkParameters())
    hz = lambda modes: np.round(modes.natural_frequencies / (2 * np.pi), 2)  # noqa: E731
    assert list(hz(link1)) == [0.48, 1.80] and list(hz(link2)) == [2.18, 15.91]
    # a stator inertia sits beyond link 1 too
    (_, J1s), _ = link_tip_bodies(TwoLinkParameters(stator_inertia=1e-3))
    assert J1s == pytest.approx(J1 + 1e-3)


@pytest.mark.parametrize("stator", [0.0, 1e-2])
def test_the_assembled_arm_turns_rigidly_with_the_hand_computed_inertia(stator):
    p = TwoLinkParameters(stator_inertia=stator)
    system = chain_arm(p)
    assert system.n_constraints == 4  # shoulder and elbow pins: two each
    names = system.coordinate_names
    independent = ["link1.theta", "link2.theta"] + [c for c in names if ".q" in c]
    q0, qd0 = np.zeros(system.n_coordinates), np.zeros(system.n_coordinates)
    omega = 1.7
    qd0[system.coordinate_index("link1.theta")] = qd0[system.coordinate_index("link2.theta")] = omega
    q, qd = system.assemble(q0, qd0, independent)
    L1, L2 = p.link1_length, p.link2_length
    m1, m2 = p.link_masses
    J = (p.hub_inertia + m1 * L1**2 / 3 + p.joint2_mass * L1**2 + p.stator_inertia + p.rotor2_inertia
         + m2 * (L2**2 / 3 + L1 * L2 + L1**2) + p.payload_mass * (L1 + L2) ** 2 + p.payload_inertia)
    momentum, kinetic, strain = system.momentum_and_energy(q, qd)
    assert momentum == pytest.approx(J * omega, rel=1e-12)
    assert kinetic == pytest.approx(0.5 * J * omega**2, rel=1e-12) and strain == 0.0
    M = system.mass_matrix(q)
    assert np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)
    assert system.joint_angle(SHOULDER, q, qd) == pytest.approx((0.0, omega))
    assert system.joint_angle(ELBOW, q, qd) == pytest.approx((0.0, 0.0), abs=1e-12)  # no relative turn
    assert {n.split(".")[0] for n in names} == set(LINKS)  # hub, stator, rotor, payload merged into the links


@pytest.mark.parametrize("kwargs, message", [
    ({"link1_length": 0.0}, "link1_length"),
    ({"stator_inertia": -1e-3}, "stator_inertia"),
    ({"payload_mass": float("nan")}, "payload_mass"),
    ({"n_modes": (2,)}, "n_modes"),
    ({"n_modes": (0, 2)}, "n_modes"),
    ({"geometric_stiffening": 1}, "geometric_stiffening"),
])
def test_bad_parameters_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TwoLinkParameters(**kwargs)


@pytest.mark.filterwarnings("error::flexarm_env.errors.ModeBasisWarning")
def test_a_basis_without_a_stator_inertia_is_warned_about_and_one_with_it_is_not():
    from flexarm_env.errors import ModeBasisWarning

    with pytest.warns(ModeBasisWarning, match=r"stator_inertias\[0\] is 0"):
        chain_arm(TwoLinkParameters())
    with pytest.warns(ModeBasisWarning, match="docs/two_link_stator.md"):
        link_mode_bases(TwoLinkParameters())
    chain_arm(TwoLinkParameters(stator_inertia=1e-3))  # an error here if it warned
