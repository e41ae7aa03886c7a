"""The chain's rigid reduced terms projected from the multibody model equal the reduced Lagrange model's."""

import numpy as np
import pytest

from flexarm_env.model.arms import THREE_LINK, TwoLinkParameters
from flexarm_env.model.chain_lagrange import ChainLagrangeModel
from flexarm_env.model.chain_projection import RigidChainSeries, RigidChainTerms


@pytest.mark.parametrize("params", [TwoLinkParameters(stator_inertia=1e-2).chain(), THREE_LINK,
                                    TwoLinkParameters(stator_inertia=1e-2, n_modes=(3, 1),
                                                      geometric_stiffening=False).chain()],
                         ids=["two-link", "three-link", "two-link-3+1-linear"])
def test_projected_terms_equal_the_lagrange_models(params, rng):
    """Two formulations that share only the mode shapes: the multibody kernel's M, Q_v, phi_q and gamma
    projected on the reduced coordinates, and the reduced model's complex-step derivatives. Measured:
    M within 1.1e-14, h within 2.9e-15 (|h| up to 1.6)."""
    projected, lagrange = RigidChainTerms(params), ChainLagrangeModel(params)
    nj, nf = params.n_links, lagrange.n - params.n_links
    for _ in range(5):
        angles, rates = rng.uniform(-3, 3, nj), rng.normal(size=nj) * 2
        M, h = projected.terms(angles, rates)
        M_ref, h_ref = lagrange.mass_matrix_and_velocity_terms(np.r_[angles, np.zeros(nf), rates, np.zeros(nf)])
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(h, h_ref, rtol=0, atol=1e-12 * max(1.0, np.abs(h_ref).max()))
        assert np.abs(h_ref).max() > 1e-3  # velocity terms present, not a comparison of zeros


@pytest.mark.parametrize("params", [TwoLinkParameters(stator_inertia=1e-2, n_modes=(2, 2)).chain(), THREE_LINK,
                                    TwoLinkParameters(stator_inertia=1e-2, n_modes=(3, 1),
                                                      geometric_stiffening=False).chain()],
                         ids=["two-link", "three-link", "two-link-3+1-linear"])
def test_the_trigonometric_series_are_the_projected_terms(params, rng):
    """The series (1, cos, sin of the angles between the links) fitted to the projection reproduce it at other
    configurations, rates and shoulder angles: it is exact, not an approximation. Measured: M within 2e-15,
    h within 1.5e-14 of the largest entry."""
    projected = RigidChainTerms(params)
    series = RigidChainSeries(projected)
    nj = params.n_links
    assert series.C.shape[0] == 1 + nj * (nj - 1)
    for _ in range(10):
        angles, rates = rng.uniform(-6, 6, nj), rng.normal(size=nj) * 3
        M, h = series.terms(angles, rates)
        M_ref, h_ref = projected.terms(angles, rates)
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-13 * np.abs(M_ref).max())
        np.testing.assert_allclose(h, h_ref, rtol=0, atol=1e-13 * np.abs(h_ref).max())
