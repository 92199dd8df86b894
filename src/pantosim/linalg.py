"""Banded symmetric positive-definite matrices.

With DOFs numbered along the line, the catenary's stiffness and the direct solver's effective
matrix are banded (bandwidth 3 for the rigid bar), so LAPACK's banded Cholesky factors them in
O(n) and solves many right-hand sides at a time at a fraction of a general sparse LU's cost.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse as sp


def banded_upper(matrix: sp.spmatrix) -> np.ndarray:
    """Upper banded storage of a symmetric sparse matrix, as scipy.linalg.cholesky_banded wants."""
    coo = sp.triu(matrix).tocoo()
    bandwidth = int((coo.col - coo.row).max(initial=0))
    bands = np.zeros((bandwidth + 1, matrix.shape[0]))
    np.add.at(bands, (bandwidth + coo.row - coo.col, coo.col), coo.data)
    return bands


class BandedCholesky:
    """Cholesky factor of a symmetric positive-definite sparse matrix in banded storage."""

    def __init__(self, matrix: sp.spmatrix):
        self.factor = scipy.linalg.cholesky_banded(banded_upper(matrix), lower=False)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """matrix⁻¹ · rhs for a vector or an (n, k) block of right-hand sides."""
        return scipy.linalg.cho_solve_banded((self.factor, False), rhs, check_finite=False)
