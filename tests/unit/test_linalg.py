"""Banded Cholesky and LU solves against a dense solve."""

import numpy as np
import pytest
import scipy.sparse as sp

from pantosim.linalg import BandedCholesky, BandedLU, bandwidth


def _spd_banded(n, bandwidth, seed=0):
    rng = np.random.default_rng(seed)
    a = sp.diags([rng.standard_normal(n - abs(d)) for d in range(-bandwidth, bandwidth + 1)],
                 range(-bandwidth, bandwidth + 1))
    return (a @ a.T + sp.identity(n)).tocsr()  # symmetric positive definite, bandwidth 2·bandwidth


@pytest.mark.parametrize("shape", [(), (1,), (3,), (50,)])
def test_banded_solve_matches_dense(shape):
    matrix = _spd_banded(40, 3)
    rhs = np.random.default_rng(1).standard_normal((40, *shape))
    expected = np.linalg.solve(matrix.toarray(), rhs)
    solved = BandedCholesky(matrix).solve(rhs)
    assert solved.shape == rhs.shape
    assert np.allclose(solved, expected, rtol=1e-10, atol=1e-12)


def test_solve_leaves_the_right_hand_side_alone():
    rhs = np.ones(40)
    BandedCholesky(_spd_banded(40, 2)).solve(rhs)
    assert np.array_equal(rhs, np.ones(40))


@pytest.mark.parametrize("shape", [(), (3,)])
def test_banded_lu_solves_an_indefinite_matrix(shape):
    """K − σM between eigenvalues: symmetric, indefinite, with a zero on its diagonal, which
    only a pivoting factorisation gets past."""
    matrix = _spd_banded(40, 2) - 6.0 * sp.identity(40)
    matrix = matrix.tolil()
    matrix[0, 0] = 0.0
    matrix = matrix.tocsr()
    eigenvalues = np.linalg.eigvalsh(matrix.toarray())
    assert eigenvalues.min() < 0 < eigenvalues.max() and bandwidth(matrix) == 4
    rhs = np.random.default_rng(2).standard_normal((40, *shape))
    solved = BandedLU(matrix).solve(rhs)
    assert solved.shape == rhs.shape
    assert np.allclose(solved, np.linalg.solve(matrix.toarray(), rhs), rtol=1e-10, atol=1e-12)


def test_banded_lu_refuses_a_singular_matrix():
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        BandedLU(sp.diags([1.0, 0.0, 2.0]).tocsr())
