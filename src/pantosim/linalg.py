"""Banded matrices: symmetric positive-definite ones factored by Cholesky, indefinite ones by LU.

With DOFs numbered along the line, the catenary's stiffness and the direct solver's effective
matrix are banded (bandwidth 3 for the rigid bar), so LAPACK's banded Cholesky factors them in
O(n). LAPACK's banded solve then takes the right-hand sides one column at a time, at about
0.1 ms per column here; the static rise of the working height needs a thousand columns and
the direct solver a few at every step, so the substitutions run compiled, along the rows of a
row-major block (all columns of one row together).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.linalg.lapack
import scipy.sparse as sp
from numba import njit


def bandwidth(matrix: sp.spmatrix) -> int:
    """The largest |i − j| of a stored entry."""
    coo = matrix.tocoo()
    return int(np.abs(coo.row - coo.col).max(initial=0))


def banded_upper(matrix: sp.spmatrix) -> np.ndarray:
    """Upper banded storage of a symmetric sparse matrix, as scipy.linalg.cholesky_banded wants."""
    coo = sp.triu(matrix).tocoo()
    width = bandwidth(coo)
    bands = np.zeros((width + 1, matrix.shape[0]))
    np.add.at(bands, (width + coo.row - coo.col, coo.col), coo.data)
    return bands


class BandedLU:
    """LU factor with partial pivoting of a square sparse banded matrix (LAPACK gbtrf), for
    matrices that are symmetric but indefinite, such as K − σM between eigenvalues."""

    def __init__(self, matrix: sp.spmatrix):
        coo = matrix.tocoo()
        self.width = bandwidth(coo)
        w = self.width
        bands = np.zeros((3 * w + 1, matrix.shape[0]))  # gbtrf's storage: w extra rows for the fill of pivoting
        np.add.at(bands, (2 * w + coo.row - coo.col, coo.col), coo.data)
        self._factor, self._pivots, info = scipy.linalg.lapack.dgbtrf(bands, w, w)
        if info != 0:
            raise np.linalg.LinAlgError(f"the matrix is singular (zero pivot {info})")

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """matrix⁻¹ · rhs for a vector (n,) or a block (n, k)."""
        x, info = scipy.linalg.lapack.dgbtrs(self._factor, self.width, self.width, rhs, self._pivots)
        if info != 0:
            raise ValueError(f"gbtrs refused argument {-info}")
        return x


class BandedCholesky:
    """Cholesky factor UᵀU of a symmetric positive-definite sparse matrix, in banded storage."""

    def __init__(self, matrix: sp.spmatrix):
        self.factor = scipy.linalg.cholesky_banded(banded_upper(matrix), lower=False)
        self._rows = np.ascontiguousarray(self.factor.T)  # the substitutions read a column's band at a time
        self._rows[:, -1] = 1.0 / self._rows[:, -1]  # and multiply by the inverse diagonal (a division is slow)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """matrix⁻¹ · rhs for a vector (n,) or a block (n, k) of right-hand sides."""
        block = np.array(rhs, dtype=float, order="C", ndmin=2)
        if block.shape[0] != self.factor.shape[1]:
            block = block.reshape(self.factor.shape[1], -1)
        _substitute(self._rows, block)
        return block.reshape(np.shape(rhs))


@njit(cache=True)
def _substitute(rows, x):
    """x ← (UᵀU)⁻¹ x in place: forward with Uᵀ, then back with U. rows[j, u + i − j] = U[i, j]
    (the banded factor transposed, so that column j's band is contiguous), except that
    rows[j, u] holds 1/U[j, j] (a multiplication in the chain of dependent updates, not a
    division). Each update runs along a row of x, all its columns at once: with a thousand
    columns a loop per column, summing in a register, was seven times slower."""
    u = rows.shape[1] - 1
    n = x.shape[0]
    for j in range(n):  # Uᵀ y = b
        for i in range(max(0, j - u), j):
            _subtract_row(x, j, i, rows[j, u + i - j])
        _scale_row(x, j, rows[j, u])
    for i in range(n - 1, -1, -1):  # U x = y
        for j in range(i + 1, min(n, i + u + 1)):
            _subtract_row(x, i, j, rows[j, u + i - j])
        _scale_row(x, i, rows[i, u])


@njit(cache=True, inline="always")
def _subtract_row(x, row, other, factor):
    for col in range(x.shape[1]):
        x[row, col] -= factor * x[other, col]


@njit(cache=True, inline="always")
def _scale_row(x, row, factor):
    for col in range(x.shape[1]):
        x[row, col] *= factor
