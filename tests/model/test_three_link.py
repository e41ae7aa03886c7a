"""The three-link arm THREE_LINK, as the two-link arm is validated: its parts by hand, its linearised
frequencies against the finite-element chain of our own (frame_fe), its Lagrange model state by state.

Frequencies: the multibody arm linearised about rest (joints locked by driving constraints, or free)
against frame_fe.chain_frequencies with inextensible links, 40 elements each (40 -> 80 elements
moves the lowest six by 3e-8 at most, but the folded locked arm's first by 1.9e-7, the finer
solve's rounding), at three configurations. Measured relative errors of the lowest six (the
largest over the configurations):

- 2 + 2 + 2 modes: locked, the first five within 3.3e-5 (the sixth, near 16 Hz, 2.5e-4); free,
  the first three within 2.9e-5, all six within 6.3e-4;
- 4 + 4 + 4 modes: all six within 2.8e-6;
- 8 + 8 + 8 modes (MAX_MODES): all six within 3.2e-8, the finite-element model's own accuracy.
"""

import dataclasses

import numpy as np
import pytest

from flexarm_env.model import THREE_LINK
from flexarm_env.model.chain import chain_arm, chain_readouts, joint_names, link_tip_bodies, readout_units
from flexarm_env.model.chain_lagrange import ChainLagrangeModel
from flexarm_env.model.parameters import MAX_MODES

from .chain_checks import check_accelerations_at_random_states, random_state
from .frame_fe import chain_frequencies
from .linearised import multibody_frequencies

P = THREE_LINK


def _modes(n):
    return dataclasses.replace(P, n_modes=(n, n, n))


def _hand_parts():
    """Per segment a (link a with what turns rigidly with it): (mass [kg], first moment about its root along
    the link [kg m], inertia about its root [kg m^2]), from THREE_LINK's docstring numbers."""
    L, m = 0.5, 0.2 * 0.5  # every link: 0.5 m at 0.2 kg/m
    tips = [(1.0, 1e-2), (0.5, 5e-3), (0.1, 5e-4)]  # (elbow motor, its stator), (wrist motor, stator), payload
    roots = [0.1, 0.1, 0.05]  # hub, elbow rotor, wrist rotor
    return [(m + M, m * L / 2 + M * L, m * L**2 / 12 + m * (L / 2) ** 2 + M * L**2 + J + root)
            for (M, J), root in zip(tips, roots)]


def test_the_tip_bodies_are_what_lies_beyond_each_link():
    # beyond link 1: the elbow's stator and rotor, link 2 (centre 0.25 m out), the wrist's motor (0.5 m),
    # its stator and rotor, link 3 (centre 0.75 m), the payload (1 m); by the parallel-axis theorem
    m, L = 0.1, 0.5
    J1 = (1e-2 + 0.1 + m * L**2 / 12 + m * 0.25**2 + 0.5 * 0.5**2 + 5e-3 + 0.05 + m * L**2 / 12 + m * 0.75**2
          + 0.1 * 1.0**2 + 5e-4)
    J2 = 5e-3 + 0.05 + m * L**2 / 12 + m * 0.25**2 + 0.1 * 0.5**2 + 5e-4
    expected = [(1.0 + m + 0.5 + m + 0.1, J1), (0.5 + m + 0.1, J2), (0.1, 5e-4)]
    assert J1 == pytest.approx(0.4571667, abs=5e-8)
    for got, want in zip(link_tip_bodies(P), expected, strict=True):
        assert got == pytest.approx(want, rel=1e-14)
    assert joint_names(3) == ("shoulder", "elbow", "wrist") and P.joints == joint_names(3)
    assert set(readout_units(3)) == set(chain_readouts(chain_arm(P)))


def test_the_assembled_arm_turns_rigidly_with_the_hand_computed_inertia():
    system = chain_arm(P)
    assert system.n_constraints == 6  # three pins, two rows each
    names = system.coordinate_names
    thetas = ["link1.theta", "link2.theta", "link3.theta"]
    assert {n.split(".")[0] for n in names} == {"link1", "link2", "link3"}  # every rigid part merged
    q0, qd0 = np.zeros(system.n_coordinates), np.zeros(system.n_coordinates)
    omega = -1.3
    for t in thetas:
        qd0[system.coordinate_index(t)] = omega
    q, qd = system.assemble(q0, qd0, thetas + [c for c in names if ".q" in c])
    # about the shoulder: each segment's inertia about its root, carried out to its root by its mass and first
    # moment (root at d along the straight arm: J + 2 d s + M d^2)
    J = sum(Ja + 2 * d * s + M * d**2 for (M, s, Ja), d in zip(_hand_parts(), (0.0, 0.5, 1.0)))
    momentum, kinetic, strain = system.momentum_and_energy(q, qd)
    assert momentum == pytest.approx(J * omega, rel=1e-12)
    assert kinetic == pytest.approx(0.5 * J * omega**2, rel=1e-12) and strain == 0.0
    M = system.mass_matrix(q)
    assert np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)
    assert system.joint_angle("shoulder", q, qd) == pytest.approx((0.0, omega))
    for joint in ("elbow", "wrist"):
        assert system.joint_angle(joint, q, qd) == pytest.approx((0.0, 0.0), abs=1e-12)


# The finite-element reference (Hz), inextensible links, 40 elements each: joint angles (deg), locked / free
EXPECTED_HZ = {
    ((0.0, 0.0, 0.0), True): [0.2308, 0.9403, 1.9922, 2.9670, 3.3478, 16.2946],
    ((0.0, 0.0, 0.0), False): [1.3131, 1.6841, 3.0021, 4.6677, 6.6336, 16.2991],
    ((0.0, 90.0, -45.0), True): [0.2695, 0.8401, 1.6340, 2.7308, 3.1345, 16.1825],
    ((0.0, 90.0, -45.0), False): [1.3226, 1.5012, 2.9316, 4.6178, 6.4244, 16.1875],
    ((30.0, -60.0, 120.0), True): [0.2773, 0.9340, 1.6319, 2.2113, 3.5003, 16.1195],
    ((30.0, -60.0, 120.0), False): [1.3182, 1.5358, 2.8920, 4.6290, 6.4548, 16.1250],
}


@pytest.mark.parametrize("angles_deg, locked", list(EXPECTED_HZ), ids=lambda v: str(v))
def test_linearised_frequencies_match_the_finite_element_arm(angles_deg, locked):
    angles = np.radians(angles_deg)
    fe = chain_frequencies(P, angles, locked, EA=None)[:6]
    np.testing.assert_allclose(fe / (2 * np.pi), EXPECTED_HZ[angles_deg, locked], atol=6e-5)
    # the 2 + 2 + 2 modes: the frequencies they carry within 3.5e-5 (measured 3.26e-5, the straight locked
    # arm's fifth), the rest within 7e-4 (6.31e-4, the 90/-45 free arm's fifth)
    two = multibody_frequencies(P, angles, locked)
    carried = 5 if locked else 3
    np.testing.assert_allclose(two[:carried], fe[:carried], rtol=3.5e-5)
    np.testing.assert_allclose(two, fe, rtol=7e-4)
    # 4 + 4 + 4: all six within 3e-6 (2.78e-6); 8 + 8 + 8: within 5e-8 (3.2e-8, the FE's own error);
    # nested bases, so Rayleigh-Ritz lowers each frequency as modes are added
    four = multibody_frequencies(_modes(4), angles, locked)[:6]
    np.testing.assert_allclose(four, fe, rtol=3e-6)
    eight = multibody_frequencies(_modes(MAX_MODES), angles, locked)[:6]
    np.testing.assert_allclose(eight, fe, rtol=5e-8)
    assert np.all(four <= two * (1 + 1e-9)) and np.all(eight <= four * (1 + 1e-9))


def test_the_finite_element_chain_tends_to_its_inextensible_limit():
    """frame_fe's two ways to inextensible links agree: a stiff EA, extrapolated in 1 / EA, and the constraint."""
    angles = np.radians((0.0, 90.0, -45.0))
    exact = chain_frequencies(P, angles, False, EA=None)[:6]
    soft, stiff = (chain_frequencies(P, angles, False, EA=EA)[:6] for EA in (1e5, 1e6))
    assert np.all(stiff < exact) and np.all(soft < stiff)  # the axial give lowers every frequency, like 1 / EA
    assert np.abs(stiff / exact - 1).max() > 1e-5  # measured 2.4e-5 at EA 1e6 (2.4e-4 at 1e5)
    np.testing.assert_allclose(stiff + (stiff - soft) / 9, exact, rtol=5e-7)  # measured 3.0e-7


def test_the_frequencies_do_not_depend_on_stiffening_at_rest():
    angles = np.radians((0.0, 90.0, -45.0))
    base = multibody_frequencies(P, angles, False)
    off = multibody_frequencies(dataclasses.replace(P, geometric_stiffening=False), angles, False)
    np.testing.assert_allclose(off, base, rtol=1e-12)


# ----------------------------------------------------------------- the Lagrange model, state by state
CASES = [
    THREE_LINK,
    dataclasses.replace(THREE_LINK, geometric_stiffening=False),
    dataclasses.replace(THREE_LINK, n_modes=(3, 1, 2)),
    dataclasses.replace(THREE_LINK, lengths=(0.6, 0.4, 0.3), flexural_rigidities=(2.0, 1.0, 0.5),
                        joint_masses=(0.8, 0.3), payload_mass=0.3, n_modes=(1, 3, 2)),
]


@pytest.mark.parametrize("params", CASES, ids=["three-link", "no-stiffening", "modes-3-1-2", "other-arm"])
def test_accelerations_equal_the_multibody_models_at_random_states(params, rng):
    check_accelerations_at_random_states(params, rng)


def test_the_frame_maps_their_jacobians_and_the_read_outs_agree(rng):
    model, system = ChainLagrangeModel(P), chain_arm(P)
    readouts = chain_readouts(system)
    n = model.n
    for _ in range(3):
        x = random_state(model, rng)
        z = x[:n]
        for k, J in enumerate(model.frame_jacobians(z)):
            np.testing.assert_allclose(J, model.frame_jacobian_by_complex_step(z, k), atol=1e-15)
        M = model.mass_matrix(z)
        assert np.allclose(M, M.T, rtol=0, atol=1e-15) and np.all(np.linalg.eigvalsh(M) > 0)
        q, qd = model.multibody_state(system, x)
        values = {name: f(0.0, q, qd) for name, f in readouts.items()}
        for k, joint in enumerate(P.joints):
            assert values[f"{joint}_angle"] == pytest.approx(x[k], abs=1e-13)
            assert values[f"{joint}_rate"] == pytest.approx(x[n + k], abs=1e-13)
        assert tuple(values[f"link{k + 1}_tip_deflection"] for k in range(3)) == pytest.approx(
            model.tip_deflections(z), abs=1e-15)
        np.testing.assert_allclose(values["tip_position"], model.tip_position(z), atol=1e-14)
    # undeformed, the tip is the sum of the links along their absolute angles
    z = np.r_[0.3, -1.1, 2.0, np.zeros(n - 3)]
    directions = np.cumsum(z[:3])
    expected = 0.5 * np.array([np.cos(directions).sum(), np.sin(directions).sum()])
    np.testing.assert_allclose(model.tip_position(z), expected, atol=1e-15)
