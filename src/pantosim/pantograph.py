"""Pantographs as lumped-mass chains (head first) and as moving constant forces.

Spring and dashpot i join mass i to mass i+1; the last ones join the lowest mass to the car
body. The uplift F0 acts upward on the lowest mass; the contact force acts downward on the head.
Coordinates are absolute heights z (m, up).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg


def chain_matrices(masses, stiffnesses, dampings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping and stiffness matrices (n×n) of the chain (paper eq. 1 for n = 3)."""
    m = np.diag(np.asarray(masses, dtype=float))
    return m, _chain(dampings), _chain(stiffnesses)


def _chain(links) -> np.ndarray:
    links = np.asarray(links, dtype=float)
    n = len(links)
    matrix = np.diag(links.copy())
    matrix[1:, 1:] += np.diag(links[:-1])
    idx = np.arange(n - 1)
    matrix[idx, idx + 1] = matrix[idx + 1, idx] = -links[:-1]
    return matrix


def rest_position(stiffnesses, uplift: float, head_height: float) -> float:
    """Rest position (m) of the lowest spring's car-body end such that the chain, pushed by
    ``uplift`` (N) and held at ``head_height`` (m), carries exactly ``uplift`` at the head.

    In that state the lowest mass sits at the rest position and each link i < n is
    compressed by F0/k_i, so the head sits F0·Σ 1/k_i below it.
    """
    k = np.asarray(stiffnesses, dtype=float)
    return head_height + uplift * float(np.sum(1.0 / k[:-1]))


def constant_load(stiffnesses, uplift: float, rest: float) -> np.ndarray:
    """Constant load vector (N): uplift plus the car-body spring's preload on the lowest mass."""
    k = np.asarray(stiffnesses, dtype=float)
    load = np.zeros(len(k))
    load[-1] = uplift + k[-1] * rest
    return load


def natural_frequencies(masses, stiffnesses) -> np.ndarray:
    """Undamped natural frequencies (Hz) of the chain on a fixed car body, head free."""
    m, _, k = chain_matrices(masses, stiffnesses, np.zeros(len(masses)))
    eigenvalues = scipy.linalg.eigh(k, m, eigvals_only=True)
    return np.sqrt(np.maximum(eigenvalues, 0.0)) / (2 * np.pi)
