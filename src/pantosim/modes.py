"""Natural frequencies and mass-normalised mode shapes of a catenary model."""

from __future__ import annotations

import numpy as np
import scipy.linalg
from scipy.sparse.linalg import eigsh

DENSE_LIMIT = 800  # below this many DOFs a dense eigensolver is quicker and exact


def catenary_modes(catenary, *, count: int | None = None, cutoff_hz: float | None = None):
    """Lowest modes of ``catenary``: (frequencies Hz (m,), shapes (n_dofs, m), Φᵀ M Φ = I).

    Give ``count`` for a fixed number of modes or ``cutoff_hz`` for every mode up to it.
    Large models use sparse shift-invert Lanczos around zero.
    """
    k, m = catenary.stiffness, catenary.mass
    n = k.shape[0]
    if count is not None:
        return _lowest(k, m, min(count, n))
    if cutoff_hz is None:
        raise ValueError("give count or cutoff_hz")
    wanted = min(n, 32)
    while True:
        freqs, shapes = _lowest(k, m, wanted)
        if freqs[-1] > cutoff_hz or wanted == n:
            keep = freqs <= cutoff_hz
            return freqs[keep], shapes[:, keep]
        wanted = min(n, 2 * wanted)


def _lowest(k, m, count: int):
    n = k.shape[0]
    if n <= DENSE_LIMIT or count >= n - 1:
        values, vectors = scipy.linalg.eigh(k.toarray(), m.toarray(), subset_by_index=(0, count - 1))
    else:
        values, vectors = eigsh(k.tocsc(), k=count, M=m.tocsc(), sigma=0.0, which="LM")
        order = np.argsort(values)
        values, vectors = values[order], vectors[:, order]
        # eigsh normalises in M already; renormalise to be exact to rounding
        vectors = vectors / np.sqrt(np.einsum("ij,ij->j", vectors, m @ vectors))
    return np.sqrt(np.maximum(values, 0.0)) / (2 * np.pi), vectors
