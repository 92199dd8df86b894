"""Compiled point location on a 1-D Hermite mesh: the hot part of every chunk's geometry."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def hermite_locate(nodes, x, element, weights, tracks):
    """Fill element (N,) and the Hermite weights (N, 4) on (w_a, θ_a, w_b, θ_b) of positions
    x (N,) on a mesh with increasing ``nodes``. Returns −1, or the index of the first position
    off the mesh (NaN included); the last node belongs to the last element. x is ``tracks``
    sequences interleaved (x[i] on track i mod tracks: the points of a flattened (n, tracks)
    array), each tried first in its last point's element and the next (a moving point crosses
    an element in many steps); only a miss searches the mesh."""
    n_el = nodes.shape[0] - 1
    tol = 1e-9 * (nodes[n_el] - nodes[0])
    last = np.zeros(tracks, dtype=np.int64)
    for i in range(x.shape[0]):
        xi = x[i]
        if not (xi >= nodes[0] - tol and xi <= nodes[n_el] + tol):
            return i
        e = last[i % tracks]
        if not (nodes[e] <= xi < nodes[e + 1]):  # as the search below decides, for interior points
            if e + 1 < n_el and nodes[e + 1] <= xi < nodes[e + 2]:
                e += 1
            else:
                e = min(max(int(np.searchsorted(nodes, xi, side="right")) - 1, 0), n_el - 1)
        last[i % tracks] = e
        h = nodes[e + 1] - nodes[e]
        s = min(max((xi - nodes[e]) / h, 0.0), 1.0)
        s2 = s * s
        s3 = s2 * s
        element[i] = e
        weights[i, 0] = 1.0 - 3.0 * s2 + 2.0 * s3
        weights[i, 1] = h * (s - 2.0 * s2 + s3)
        weights[i, 2] = 3.0 * s2 - 2.0 * s3
        weights[i, 3] = h * (s3 - s2)
    return -1


@njit(cache=True)
def hermite_points(nodes, owner, dynamic_index, profile, absent, x, tracks, dofs, weights, height, part):
    """For positions x (N,) on a mesh whose element e belongs to part owner[e] (−1: a gap, no
    structure there): the part (N,), the dynamic DOFs (N, 4) and weights (N, 4) of each point
    (a held DOF, or any on a gap, as index 0, weight 0) and the height (N,) of the nodal
    ``profile`` (full DOFs) there (``absent`` on a gap); ``tracks`` as for ``hermite_locate``.
    Returns −1, or the index of the first position off the mesh."""
    bad = hermite_locate(nodes, x, dofs[:, 0], weights, tracks)
    if bad >= 0:
        return bad
    for i in range(x.shape[0]):
        element = dofs[i, 0]
        if owner[element] < 0 and element > 0 and owner[element - 1] >= 0 and x[i] <= nodes[element]:
            element -= 1  # a part's last node is its own, as a mesh's last node is its last element's
            dofs[i, 0] = element
            weights[i, 0], weights[i, 1], weights[i, 2], weights[i, 3] = 0.0, 0.0, 1.0, 0.0
        part[i] = owner[element]
        if owner[element] < 0:
            for k in range(4):
                dofs[i, k] = 0
                weights[i, k] = 0.0
            height[i] = absent
            continue
        first = 2 * element
        total = 0.0
        for k in range(4):
            total += weights[i, k] * profile[first + k]
            dof = dynamic_index[first + k]
            if dof >= 0:
                dofs[i, k] = dof
            else:
                dofs[i, k] = 0
                weights[i, k] = 0.0
        height[i] = total
    return -1


def tracks(x: np.ndarray) -> int:
    """The sequences interleaved in ``x`` flattened, for ``hermite_locate``: its last axis (the
    contact rows of a chunk's steps), or one."""
    return x.shape[-1] if x.ndim > 1 and x.shape[-1] > 0 else 1
