"""Beam modes against closed forms, published values and an independent finite-element model."""

import numpy as np
import pytest
import scipy.linalg

from flexarm_env.model import ArmParameters, clamped_mass_modes
from flexarm_env.model.beam import frequency_equation, span_quadrature
from flexarm_env.model.bodies import BodyInvariants, FlexibleBeam, Lumped
from flexarm_env.model.lagrange import LagrangeModel

HZ = 1 / (2 * np.pi)


def paper_beam(n_modes=2, tip_inertia=0.001):
    return clamped_mass_modes(1.2, 0.2 / 1.2, 60.0, n_modes, 0.1, tip_inertia)


def test_clamped_free_eigenvalues_match_the_textbook():
    # Blevins, Formulas for natural frequency and mode shape, table 8-1: 1.87510407, 4.69409113, 7.85475744
    modes = clamped_mass_modes(1.0, 1.0, 1.0, 3)
    np.testing.assert_allclose(modes.eigenvalues, [1.87510407, 4.69409113, 7.85475744], atol=5e-9)


def test_tip_mass_eigenvalue_matches_the_textbook():
    # Blevins table 8-8 (cantilever with tip mass, M_p / (rho A L) = 1): lambda_1 = 1.24792
    modes = clamped_mass_modes(1.0, 1.0, 1.0, 1, tip_mass=1.0)
    assert modes.eigenvalues[0] == pytest.approx(1.24792, abs=2e-5)


@pytest.mark.parametrize("mu, j", [(0.0, 0.0), (0.5, 0.003472), (2.0, 0.1), (0.1, 1.0)])
def test_roots_satisfy_the_closed_form_frequency_equation(mu, j):
    modes = clamped_mass_modes(1.0, 1.0, 1.0, 8, tip_mass=mu, tip_inertia=j)
    lam = modes.eigenvalues
    # The closed form grows like lambda^4 cosh(lambda): compare relative to that scale.
    scale = (1 + lam**4 * mu * j + lam**3 * j + lam * mu) * np.cosh(lam)
    assert np.all(np.abs(frequency_equation(lam, mu, j)) / scale < 1e-12)
    assert np.all(np.diff(lam) > 1.0)


def _fe_frequencies(n_el=50, hub=None):
    """Independent Hermite-cubic finite-element beam with the tip body.

    50 elements: converged to 1e-9 for the first two modes; with 200 the stiffness
    matrix's conditioning (EI / l_e^3 ~ 3e8) pollutes the lowest eigenvalue at 1e-6.
    """
    L, rhoA, EI, Mp, Jp = 1.2, 0.2 / 1.2, 60.0, 0.1, 0.001
    le = L / n_el
    ke = EI / le**3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                                [-12, -6 * le, 12, -6 * le], [6 * le, 2 * le**2, -6 * le, 4 * le**2]])
    me = rhoA * le / 420 * np.array([[156, 22 * le, 54, -13 * le], [22 * le, 4 * le**2, 13 * le, -3 * le**2],
                                     [54, 13 * le, 156, -22 * le], [-13 * le, -3 * le**2, -22 * le, 4 * le**2]])
    nd = 2 * (n_el + 1)
    K = np.zeros((nd, nd))
    M = np.zeros((nd, nd))
    for e in range(n_el):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    M[-2, -2] += Mp
    M[-1, -1] += Jp
    if hub is None:  # clamped: drop root displacement and slope
        K, M = K[2:, 2:], M[2:, 2:]
    else:  # pinned hub: root displacement zero, root slope = hub rotation with inertia
        M[1, 1] += hub
        K, M = K[1:, 1:], M[1:, 1:]
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.abs(w2)) * HZ


def test_clamped_frequencies_reference_and_fe():
    f = paper_beam(2).natural_frequencies * HZ
    assert f[0] == pytest.approx(4.207, rel=5e-3)
    assert f[1] == pytest.approx(32.61, rel=1e-2)
    fe = _fe_frequencies()
    np.testing.assert_allclose(f, fe[:2], rtol=1e-6)  # exact modes vs converged FE
    # Leaving out the tip inertia moves the second to about 35.4 Hz.
    assert paper_beam(2, tip_inertia=0.0).natural_frequencies[1] * HZ == pytest.approx(35.4, rel=2e-3)


def _pinned_hub_frequencies(n_modes):
    lag = LagrangeModel(ArmParameters(n_modes=n_modes))
    M = lag.mass_matrix(np.zeros(n_modes))
    K = scipy.linalg.block_diag(0.0, lag.K)
    w2 = np.sort(scipy.linalg.eigh(K, M, eigvals_only=True))
    return np.sqrt(np.abs(w2[1:])) * HZ


def test_pinned_hub_frequencies_reference_and_convergence():
    f2 = _pinned_hub_frequencies(2)
    assert f2[0] == pytest.approx(5.097, rel=5e-3)
    assert f2[1] == pytest.approx(32.75, rel=1e-2)
    fe = _fe_frequencies(hub=0.5)
    fe = fe[fe > 0.5][:2]  # drop the rigid-body mode
    # Rayleigh-Ritz: every added mode lowers the estimates, converging to the FE values.
    history = np.array([_pinned_hub_frequencies(n)[:2] for n in (2, 3, 4, 6, 8)])
    assert np.all(np.diff(history, axis=0) <= 1e-12)
    np.testing.assert_allclose(history[-1], fe, rtol=1e-7)


def test_modes_are_orthogonal_and_rayleigh_quotients_are_the_eigenvalues():
    """With the tip body, clamped-mass modes diagonalize M_ff and K; K_ii / M_ii = omega_i^2."""
    beam = FlexibleBeam("b", 1.2, 0.2, 60.0, n_modes=8, mode_tip_mass=0.1, mode_tip_inertia=0.001)
    inv = BodyInvariants.beam(beam, [Lumped(1.2, 0.1, 0.001)])
    w = beam.modes.natural_frequencies
    Mn = inv.M_ff / np.sqrt(np.outer(np.diag(inv.M_ff), np.diag(inv.M_ff)))
    Kn = inv.K / np.sqrt(np.outer(np.diag(inv.K), np.diag(inv.K)))
    np.testing.assert_allclose(Mn, np.eye(8), atol=1e-11)
    np.testing.assert_allclose(Kn, np.eye(8), atol=1e-11)
    np.testing.assert_allclose(np.diag(inv.K) / np.diag(inv.M_ff), w**2, rtol=1e-11)


def test_mode_scaling_and_boundary_conditions():
    modes = paper_beam(8)
    x = np.linspace(0, 1.2, 20001)
    np.testing.assert_allclose(np.abs(modes.shape(x)).max(axis=1), 1.0, atol=1e-7)
    assert np.all(modes.shape(1.2)[:, 0] > 0)
    np.testing.assert_allclose(modes.shape(0.0, 0)[:, 0], 0.0, atol=1e-13)
    np.testing.assert_allclose(modes.shape(0.0, 1)[:, 0], 0.0, atol=1e-12)
    # Tip conditions: EI phi'' = w^2 J_p phi', EI phi''' = -w^2 M_p phi
    w2 = modes.natural_frequencies**2
    d0, d1, d2, d3 = (modes.shape(1.2, k)[:, 0] for k in range(4))
    np.testing.assert_allclose(60.0 * d2, w2 * 0.001 * d1, rtol=1e-9, atol=1e-9 * np.abs(60 * d2).max())
    np.testing.assert_allclose(60.0 * d3, -w2 * 0.1 * d0, rtol=1e-9)
    # The ODE itself, at an interior point: EI phi'''' = rho A w^2 phi
    d4 = modes.shape(0.37, 4)[:, 0]
    np.testing.assert_allclose(60.0 * d4, 0.2 / 1.2 * w2 * modes.shape(0.37)[:, 0], rtol=1e-9)


def test_quadrature_is_converged_to_rounding():
    beam = FlexibleBeam("b", 1.2, 0.2, 60.0, n_modes=8, mode_tip_mass=0.1, mode_tip_inertia=0.001)
    x, w = span_quadrature(0.0, 1.2)
    x2, w2 = span_quadrature(0.0, 1.2, n_panels=48, order=24)
    for k in (0, 1, 2):
        a = (beam.modes.shape(x, k) * w) @ beam.modes.shape(x, k).T
        b = (beam.modes.shape(x2, k) * w2) @ beam.modes.shape(x2, k).T
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())


def test_geometric_stiffening_integral_is_the_centrifugal_tension():
    """G = int phi' phi'^T P(s) ds with the tension P(s) = int_s^L x dm (closed form for mode shapes)."""
    beam = FlexibleBeam("b", 1.2, 0.2, 60.0, n_modes=3)
    inv = BodyInvariants.beam(beam, [])
    # Direct double integral int_0^L rho x H(x) dx by brute force trapezoid as an independent check
    xs = np.linspace(0, 1.2, 4001)
    d1 = beam.modes.shape(xs, 1)
    prod = np.einsum("ik,jk->ijk", d1, d1)
    steps = np.cumsum((prod[:, :, 1:] + prod[:, :, :-1]) / 2 * np.diff(xs), axis=2)
    H = np.concatenate([np.zeros((3, 3, 1)), steps], axis=2)
    G = np.trapezoid(H * (0.2 / 1.2) * xs, xs, axis=2)
    np.testing.assert_allclose(inv.G, G, rtol=1e-5)


@pytest.mark.parametrize("tip_mass, tip_inertia", [(800.0, 0.0), (1e4, 0.0), (0.0, 300.0), (500.0, 200.0)])
def test_a_tip_body_too_heavy_for_the_mode_solver_is_refused_not_skipped(tip_mass, tip_inertia):
    """Its first eigenvalue would lie below the solver's grid (0.25): the modes returned
    were silently those of the next roots."""
    with pytest.raises(ValueError, match="tip body") as err:
        clamped_mass_modes(1.0, 1.0, 1.0, 2, tip_mass, tip_inertia)
    assert repr(tip_mass) in str(err.value)
    lam = clamped_mass_modes(1.0, 1.0, 1.0, 2, 700.0).eigenvalues[0]  # just inside: mu = 700
    assert abs(frequency_equation(lam, 700.0, 0.0)) < 1e-9 and 0.25 < lam < 0.26
