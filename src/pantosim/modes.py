"""Natural frequencies and mass-normalised mode shapes of a catenary model."""

from __future__ import annotations

import numpy as np
import scipy.linalg
from scipy.sparse.linalg import eigsh

from .cache import cached, fingerprint
from .linalg import BandedCholesky

DENSE_LIMIT = 800  # below this many DOFs a dense eigensolver is quicker and exact
DENSE_CUTOFF_LIMIT = 6000  # up to this many DOFs, a catenary of wires gets its modes from one dense solve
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
    wanted = f"{count} modes" if count is not None else f"modes up to {cutoff_hz:g} Hz"
    return cached(key, lambda: _compute(catenary, count, cutoff_hz), what=f"the {wanted} of a model of "
                  f"{catenary.stiffness.shape[0]} DOFs",
                  check=lambda value: modes_hold(catenary, *value, count=count, cutoff_hz=cutoff_hz))


EIGEN_TOLERANCE = 1e-6  # relative residual of an eigenpair read back; solvers reach 1e-10 and better
CHECKED_MODES = 3  # the first, a middle and the last mode


def modes_hold(catenary, freqs, shapes, *, count=None, cutoff_hz=None) -> bool:
    """Whether modes read back from the cache are this catenary's: shapes of the model's size,
    ascending frequencies within the request, and a few eigenpairs that satisfy
    K·φ = ω²·M·φ with φᵀ·M·φ = 1 (a planted or damaged file fails this)."""
    k, m = catenary.stiffness, catenary.mass
    n = k.shape[0]
    if freqs.ndim != 1 or shapes.shape != (n, len(freqs)) or not np.all(np.diff(freqs) >= 0) or freqs[0] < 0:
        return False
    if count is not None and len(freqs) != min(count, n):
        return False
    if cutoff_hz is not None and len(freqs) and freqs[-1] > cutoff_hz:
        return False
    for j in sorted({0, len(freqs) // 2, len(freqs) - 1} if len(freqs) else ()):
        phi = shapes[:, j]
        k_phi, m_phi = k @ phi, m @ phi
        omega2 = (2 * np.pi * freqs[j]) ** 2
        scale = np.linalg.norm(k_phi) + omega2 * np.linalg.norm(m_phi)
        if not np.linalg.norm(k_phi - omega2 * m_phi) <= EIGEN_TOLERANCE * scale:
            return False
        if not abs(phi @ m_phi - 1.0) <= EIGEN_TOLERANCE:
            return False
    return True


def _compute(catenary, count, cutoff_hz):
    return _solve(catenary, count, cutoff_hz)


def _solve(catenary, count, cutoff_hz):
    k, m = catenary.stiffness, catenary.mass
    n = k.shape[0]
    if count is not None:
        return _lowest(k, m, min(count, n))
    if catenary.dense_modes and n <= DENSE_CUTOFF_LIMIT:
        # a catenary of wires has as many modes as strings, in proportion to f: to a cut-off,
        # a good share of its DOFs. One dense solve for all of them takes seconds where growing
        # Lanczos batches took minutes
        return _dense_to(k, m, cutoff_hz)
    wanted = min(n, FIRST_BATCH)
    while True:
        freqs, shapes = _lowest(k, m, wanted)
        if freqs[-1] > cutoff_hz or wanted == n:
            keep = freqs <= cutoff_hz
            return freqs[keep], np.ascontiguousarray(shapes[:, keep])  # a column mask leaves F order
        # beam modes crowd as √f: extrapolate the count from this batch, with a margin
        estimate = int(1.15 * wanted * np.sqrt(cutoff_hz / max(freqs[-1], 1e-9))) + 16
        wanted = min(n, max(estimate, wanted + 16))


def _dense_to(k, m, cutoff_hz: float):
    top = (2 * np.pi * cutoff_hz) ** 2
    values, vectors = scipy.linalg.eigh(k.toarray(), m.toarray(), subset_by_value=(-np.inf, top))
    return np.sqrt(np.maximum(values, 0.0)) / (2 * np.pi), np.ascontiguousarray(vectors)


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
    return np.sqrt(np.maximum(values, 0.0)) / (2 * np.pi), np.ascontiguousarray(vectors)  # rows: DOFs


BAND_TOLERANCE = 1e-4  # residual flexibility dropped beyond the band, relative to the largest compliance
BAND_ENTRIES = 2**23  # at most this many stored entries (64 MB)


def residual_band(catenary, freqs, shapes, *, chunk: int = 256) -> np.ndarray:
    """Static flexibility of the modes left out, G = K⁻¹ − Φ Λ⁻¹ Φᵀ, near its diagonal.

    Returns band (n_dofs, 2b + 1) with band[i, b + k] = G[i, i + k]. G is local but not
    compact: the support springs' static compliance spreads over a few spans. The half-width b
    (≥ 3, so that every element's own block is exact) is the reach, over sample columns,
    beyond which |G| stays below BAND_TOLERANCE times the largest static compliance
    max K⁻¹_jj, capped so that the band holds at most BAND_ENTRIES values. Residual coupling
    between points farther apart than b DOFs is neglected.
    """
    n = catenary.n_dofs
    factor = BandedCholesky(catenary.stiffness)
    scaled = shapes / (2 * np.pi * freqs) ** 2  # Φ Λ⁻¹

    def columns(index):
        unit = np.zeros((n, len(index)))
        unit[index, np.arange(len(index))] = 1.0
        full = factor.solve(unit)
        return full, full - scaled @ shapes[index].T

    probes = np.unique(np.linspace(0, n - 1, 17).astype(np.int64))
    full, residual = columns(probes)
    scale = np.abs(full[probes, np.arange(len(probes))]).max()
    reach = 3
    for c, j in enumerate(probes):
        far = np.flatnonzero(np.abs(residual[:, c]) > BAND_TOLERANCE * scale)
        if len(far):
            reach = max(reach, int(np.abs(far - j).max()))
    half = int(min(reach, n - 1, max(3, (BAND_ENTRIES // n - 1) // 2)))
    band = np.zeros((n, 2 * half + 1))
    for start in range(0, n, chunk):
        index = np.arange(start, min(n, start + chunk))
        _, residual = columns(index)
        for offset in range(-half, half + 1):  # G[i, j] with j − i = offset
            i = index - offset
            valid = (i >= 0) & (i < n)
            band[i[valid], offset + half] = residual[i[valid], np.flatnonzero(valid)]
    return band


def residual_columns(catenary, freqs, shapes, loads: np.ndarray) -> np.ndarray:
    """G·f for each row f of ``loads`` (n_fixed, n_dofs): the left-out modes' static deflection
    everywhere under a unit load at a fixed point. Returns (n_fixed, n_dofs)."""
    if len(loads) == 0:
        return np.zeros((0, catenary.n_dofs))
    scaled = shapes / (2 * np.pi * freqs) ** 2
    full = BandedCholesky(catenary.stiffness).solve(np.ascontiguousarray(loads.T)).T
    return full - (loads @ scaled) @ shapes.T
