"""Natural frequencies and mass-normalised mode shapes of a catenary model."""

from __future__ import annotations

import numpy as np
import scipy.linalg
from scipy.sparse.linalg import LinearOperator, eigsh, splu
from scipy.sparse.linalg import norm as sp_norm

from .cache import cached, fingerprint
from .linalg import BandedCholesky, BandedLU, bandwidth

DENSE_LIMIT = 800  # below this many DOFs a dense eigensolver is quicker and exact
DENSE_CUTOFF_LIMIT = 6000  # up to this many DOFs a catenary of wires may fall back on one dense solve
SLICED_LIMIT = 20000  # DOFs of a catenary of wires whose modes slicing finds in a minute or two (1.25 km at 0.25 m)
FIRST_BATCH = 32
SLICE_MODES = 100  # modes sought per slice of the spectrum (measured flat from 60 to 150 on EN 50318's model)
SLICE_MAX = 1.5  # a slice with more than this times SLICE_MODES is split
SLICE_SPARE = 0.3  # Ritz pairs sought beyond a slice's count, as a share of it (and 10 more)
SLICE_TOLERANCE = 1e-8  # M-orthogonality a sliced solution must reach
SLICE_BACKWARD_ERROR = 1e-10  # and each pair's backward error (a dense solve reaches 1e-14)
SLICE_BASIS = 400  # Lanczos vectors held for a slice, about (twice its sought pairs and more)
BANDED_LU_WIDTH = 64  # half-bandwidths up to this take LAPACK's banded LU (3× quicker solves than SuperLU)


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
    top = (2 * np.pi * cutoff_hz) ** 2
    if catenary.dense_modes and n > DENSE_LIMIT:
        # a catenary of wires has as many modes as strings, in proportion to f: to a cut-off,
        # a good share of its DOFs. Growing Lanczos batches around zero take minutes for them,
        # one dense solve tens of seconds and n² memory; slices of the spectrum take seconds
        sliced = _sliced_to(k, m, top)
        if sliced is not None:
            return sliced
    if catenary.dense_modes and n <= DENSE_CUTOFF_LIMIT:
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


def count_below(k, m, shift: float) -> int | None:
    """How many eigenvalues of K φ = λ M φ lie below ``shift``: by Sylvester's law of inertia,
    the negative pivots of K − shift·M factored as LDLᵀ (LU without pivoting, whose U has D on
    its diagonal). None if the factorisation had to pivot or broke down."""
    try:
        lu = splu((k - shift * m).tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                  options={"SymmetricMode": True})
    except RuntimeError:  # an exactly zero pivot
        return None
    identity = np.arange(k.shape[0])
    pivots = lu.U.diagonal()
    if not (np.array_equal(lu.perm_r, identity) and np.array_equal(lu.perm_c, identity)
            and np.all(np.isfinite(pivots)) and np.all(pivots != 0)):
        return None
    return int(np.count_nonzero(pivots < 0))


def _slice_edges(k, m, top: float, total: int) -> list[tuple[float, int]] | None:
    """Edges (λ, eigenvalues below λ) that cut [0, top] into slices of about SLICE_MODES each:
    first guessed as for strings (the count grows as ω), then halved where a slice holds more
    than SLICE_MAX times that. The lowest edge lies below zero, where nothing should be."""
    pieces = max(1, int(np.ceil(total / SLICE_MODES)))
    floor = -1e-3 * top
    edges = [(floor, count_below(k, m, floor))]
    edges += [(top * (i / pieces) ** 2, count_below(k, m, top * (i / pieces) ** 2)) for i in range(1, pieces)]
    edges.append((top, total))
    if edges[0][1] != 0:
        return None  # a negative eigenvalue: not a stable structure, or the count failed
    i = 0
    while i < len(edges) - 1:
        (a, below_a), (b, below_b) = edges[i], edges[i + 1]
        if below_a is None or below_b is None or below_b < below_a:
            return None
        if below_b - below_a > SLICE_MAX * SLICE_MODES and b - a > 1e-9 * top:
            middle = 0.5 * (a + b)
            edges.insert(i + 1, (middle, count_below(k, m, middle)))
        else:
            i += 1
    return edges


def _slice(k, m, a: float, b: float, want: int):
    """The ``want`` eigenpairs with a ≤ λ < b, by shift-invert Lanczos about the slice's middle
    (a banded LU of K − σM); None if they are not found."""
    n = k.shape[0]
    shift = 0.5 * (a + b)
    shifted = (k - shift * m).tocsc()
    try:  # a catenary's DOFs run along the line, so K − σM is banded; a wide band takes a sparse LU
        solve = (BandedLU(shifted) if bandwidth(shifted) <= BANDED_LU_WIDTH else splu(shifted)).solve
    except (np.linalg.LinAlgError, RuntimeError):  # the shift hit an eigenvalue
        return None
    inverse = LinearOperator((n, n), matvec=solve, dtype=float)
    start = np.random.default_rng(0).random(n)  # reproducible to the last bit (ARPACK starts at random)
    sought = min(n - 1, want + int(SLICE_SPARE * want) + 10)
    while True:
        values, vectors = eigsh(k, k=sought, M=m, sigma=shift, OPinv=inverse, which="LM", v0=start)
        inside = (values >= a) & (values < b)
        found = int(np.count_nonzero(inside))
        if found == want:
            return values[inside], vectors[:, inside]
        if found > want or sought == n - 1:
            return None  # the count and the Lanczos disagree
        sought = min(n - 1, 2 * sought)  # the slice's eigenvalues lie lopsided about the shift


def _sliced_to(k, m, top: float):
    """Every mode with ω² < top by spectrum slicing: the inertia of K − λM counts the eigenvalues
    below each edge λ, and shift-invert Lanczos finds each slice's own, so that the counts check
    that none is missed. Pairs of close eigenvalues split by an edge are made M-orthogonal by a
    Rayleigh–Ritz step. None if a check fails (the caller falls back on a slower solver)."""
    total = count_below(k, m, top)
    if total == 0:
        return np.zeros(0), np.zeros((k.shape[0], 0))
    edges = None if total is None else _slice_edges(k, m, top, total)
    if edges is None:
        return None
    values, shapes = np.empty(total), np.empty((k.shape[0], total))  # filled slice by slice, in ascending order
    for (a, below_a), (b, below_b) in zip(edges[:-1], edges[1:]):
        if below_b > below_a:
            found = _slice(k, m, a, b, below_b - below_a)
            if found is None:
                return None
            order = np.argsort(found[0], kind="stable")
            values[below_a:below_b], shapes[:, below_a:below_b] = found[0][order], found[1][:, order]
    m_phi = m @ shapes
    gram = shapes.T @ m_phi
    if np.abs(gram - np.eye(total)).max() > SLICE_TOLERANCE:
        try:
            shapes = shapes @ scipy.linalg.solve_triangular(scipy.linalg.cholesky(gram), np.eye(total))
        except np.linalg.LinAlgError:  # two slices found one shape twice
            return None
        values, rotation = scipy.linalg.eigh(shapes.T @ (k @ shapes))
        shapes = shapes @ rotation
        m_phi = m @ shapes
    norms = np.sqrt(np.einsum("ij,ij->j", shapes, m_phi))
    shapes /= norms
    m_phi /= norms
    if not _residuals_hold(k, m, shapes, m_phi, values):
        return None
    return np.sqrt(np.maximum(values, 0.0)) / (2 * np.pi), shapes


def _residuals_hold(k, m, shapes, m_phi, values, block: int = 256) -> bool:
    """Whether every pair's backward error ‖Kφ − λMφ‖ / ((‖K‖₁ + |λ| ‖M‖₁) ‖φ‖) is within
    SLICE_BACKWARD_ERROR, a block of columns at a time (to hold one block of Kφ, not all). The
    norms are the matrices': scaled by ‖Kφ‖ instead, a stiff structure's lowest modes show
    residuals of 1e-7 even from a dense solve."""
    k_norm, m_norm = sp_norm(k, 1), sp_norm(m, 1)
    for start in range(0, len(values), block):
        part = slice(start, start + block)
        lam, m_part = values[part], m_phi[:, part]
        residual = np.linalg.norm(k @ shapes[:, part] - m_part * lam, axis=0)
        if not np.all(residual <= SLICE_BACKWARD_ERROR * (k_norm + np.abs(lam) * m_norm)
                      * np.linalg.norm(shapes[:, part], axis=0)):
            return False
    return True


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

    def columns(index, rows=slice(None)):
        unit = np.zeros((n, len(index)))
        unit[index, np.arange(len(index))] = 1.0
        full = factor.solve(unit)[rows]
        return full, full - scaled[rows] @ shapes[index].T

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
        first = max(0, start - half)  # only the rows the band keeps
        _, residual = columns(index, slice(first, min(n, index[-1] + half + 1)))
        for offset in range(-half, half + 1):  # G[i, j] with j − i = offset
            i = index - offset
            valid = (i >= 0) & (i < n)
            band[i[valid], offset + half] = residual[i[valid] - first, np.flatnonzero(valid)]
    return band


def residual_columns(catenary, freqs, shapes, loads: np.ndarray) -> np.ndarray:
    """G·f for each row f of ``loads`` (n_fixed, n_dofs): the left-out modes' static deflection
    everywhere under a unit load at a fixed point. Returns (n_fixed, n_dofs)."""
    if len(loads) == 0:
        return np.zeros((0, catenary.n_dofs))
    scaled = shapes / (2 * np.pi * freqs) ** 2
    full = BandedCholesky(catenary.stiffness).solve(np.ascontiguousarray(loads.T)).T
    return full - (loads @ scaled) @ shapes.T
