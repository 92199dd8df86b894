"""Banded Cholesky solves against a dense solve."""

import numpy as np
import pytest
import scipy.sparse as sp

from pantosim.linalg import BandedCholesky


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
