"""Natural frequencies and mass-normalised mode shapes of a catenary model."""

from __future__ import annotations

import numpy as np
import scipy.linalg
from scipy.sparse.linalg import eigsh

from .cache import cached, fingerprint
from .linalg import BandedCholesky

DENSE_LIMIT = 800  # below this many DOFs a dense eigensolver is quicker and exact
FIRST_BATCH = 32


def catenary_modes(catenary, *, count: int | None = None, cutoff_hz: float | None = None):
    """Lowest modes of ``catenary``: (frequencies Hz (m,), shapes (n_dofs, m), Φᵀ M Φ = I).

    Give ``count`` for a fixed number of modes or ``cutoff_hz`` for every mode up to it.
    Large models use sparse shift-invert Lanczos around zero. Results are cached (in memory and
    on disk, see ``cache``) under a fingerprint of the matrices; treat them as read-only.
    """
    if (count is None) == (cutoff_hz is None):
        raise ValueError("give either count or cutoff_hz")
    key = ("modes", fingerprint(catenary.stiffness, catenary.mass), count, cutoff_hz)
    return cached(key, lambda: _compute(catenary, count, cutoff_hz))


def _compute(catenary, count, cutoff_hz):
    k, m = catenary.stiffness, catenary.mass
    n = k.shape[0]
    if count is not None:
        return _lowest(k, m, min(count, n))
    wanted = min(n, FIRST_BATCH)
    while True:
        freqs, shapes = _lowest(k, m, wanted)
        if freqs[-1] > cutoff_hz or wanted == n:
            keep = freqs <= cutoff_hz
            return freqs[keep], shapes[:, keep]
        # beam modes crowd as √f: extrapolate the count from this batch, with a margin
        estimate = int(1.15 * wanted * np.sqrt(cutoff_hz / max(freqs[-1], 1e-9))) + 16
        wanted = min(n, max(estimate, wanted + 16))


def _lowest(k, m, count: int):
    n = k.shape[0]
    if n <= DENSE_LIMIT or count >= n - 1:
        values, vectors = scipy.linalg.eigh(k.toarray(), m.toarray(), subset_by_index=(0, count - 1))
    else:
        # a fixed start vector makes the result reproducible to the last bit (ARPACK starts at random)
        start = np.random.default_rng(0).random(n)
        values, vectors = eigsh(k.tocsc(), k=count, M=m.tocsc(), sigma=0.0, which="LM", v0=start)
        order = np.argsort(values)
        values, vectors = values[order], vectors[:, order]
        # eigsh normalises in M already; renormalise to be exact to rounding
        vectors = vectors / np.sqrt(np.einsum("ij,ij->j", vectors, m @ vectors))
    return np.sqrt(np.maximum(values, 0.0)) / (2 * np.pi), vectors


def residual_blocks(catenary, freqs, shapes, element_dofs, *, chunk: int = 256) -> np.ndarray:
    """Static flexibility of the modes left out, G = K⁻¹ − Φ Λ⁻¹ Φᵀ, on each element's DOFs.

    element_dofs: (n_el, 4) dynamic DOFs of each element (constrained ones carry weight 0 in
    use, so their entries do not matter). Returns (n_el, 4, 4). A point's residual deflection
    under its own force F is then F·Nᵀ G_e N, exactly.
    """
    n = catenary.n_dofs
    factor = BandedCholesky(catenary.stiffness)
    scaled = shapes / (2 * np.pi * freqs) ** 2  # Φ Λ⁻¹
    blocks = np.empty((len(element_dofs), 4, 4))
    first_dof = element_dofs.min(axis=1)
    last_dof = element_dofs.max(axis=1)
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        unit = np.zeros((n, stop - start))
        unit[np.arange(start, stop), np.arange(stop - start)] = 1.0
        columns = factor.solve(unit) - scaled @ shapes[start:stop].T  # columns start..stop−1 of G
        for e in np.flatnonzero((last_dof >= start) & (first_dof < stop)):
            dofs = element_dofs[e]
            inside = (dofs >= start) & (dofs < stop)
            blocks[e][:, inside] = columns[dofs][:, dofs[inside] - start]
    return blocks


def residual_columns(catenary, freqs, shapes, loads: np.ndarray) -> np.ndarray:
    """G·f for each row f of ``loads`` (n_fixed, n_dofs): the left-out modes' static deflection
    everywhere under a unit load at a fixed point. Returns (n_fixed, n_dofs)."""
    if len(loads) == 0:
        return np.zeros((0, catenary.n_dofs))
    scaled = shapes / (2 * np.pi * freqs) ** 2
    full = BandedCholesky(catenary.stiffness).solve(np.ascontiguousarray(loads.T)).T
    return full - (loads @ scaled) @ shapes.T
