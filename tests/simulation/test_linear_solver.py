"""The integrators' small dense solver against numpy, with pivoting exercised."""

import numpy as np
import pytest

from flexarm_env.simulation.integrators.generalized_alpha import lu_factor_inplace, lu_solve_factored, lu_solve_inplace


@pytest.mark.parametrize("n", [1, 2, 5, 7, 12])
def test_lu_matches_numpy_including_saddle_point_systems(n, rng):
    for trial in range(20):
        A = rng.normal(size=(n, n))
        if trial % 2 and n > 2:  # KKT-like: zero block, forces row interchanges
            m = n // 3 + 1
            A[n - m :, n - m :] = 0.0
        b = rng.normal(size=n)
        x = b.copy()
        assert lu_solve_inplace(A.copy(), x, np.zeros(n, dtype=np.int64))
        np.testing.assert_allclose(A @ x, b, rtol=0, atol=1e-9 * np.abs(A).max() * max(1, np.abs(x).max()))
        # factor once, solve twice (the modified Newton iteration)
        F = A.copy()
        piv = np.zeros(n, dtype=np.int64)
        assert lu_factor_inplace(F, piv)
        for rhs in (b, rng.normal(size=n)):
            y = rhs.copy()
            lu_solve_factored(F, piv, y)
            np.testing.assert_allclose(y, np.linalg.solve(A, rhs), rtol=1e-8, atol=1e-10)


def test_singular_matrix_is_reported():
    A = np.array([[1.0, 2.0], [2.0, 4.0]])
    assert not lu_factor_inplace(A, np.zeros(2, dtype=np.int64))
