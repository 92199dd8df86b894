"""Euler–Bernoulli beam element with cubic Hermite shape functions (two DOFs per node: w, θ),
bending and, for a tensioned wire, axial tension; the shape functions themselves are
evaluated, compiled, in ``_mesh.hermite_locate``.

All functions are vectorised over elements or evaluation points.
"""

from __future__ import annotations

import numpy as np


def stiffness(bending_stiffness, h) -> np.ndarray:
    """Element bending stiffness matrices (..., 4, 4) for element lengths ``h`` (m) and bending
    stiffness EI (N·m², one value or one per element)."""
    h = np.asarray(h, dtype=float)[..., None, None]
    one = np.ones_like(h)
    return np.asarray(bending_stiffness, dtype=float)[..., None, None] / h**3 * np.block([
        [12 * one, 6 * h, -12 * one, 6 * h],
        [6 * h, 4 * h * h, -6 * h, 2 * h * h],
        [-12 * one, -6 * h, 12 * one, -6 * h],
        [6 * h, 2 * h * h, -6 * h, 4 * h * h],
    ])


def geometric_stiffness(tension, h) -> np.ndarray:
    """Element stiffness matrices (..., 4, 4) of an axial tension T (N, one value or one per
    element; positive pulls) over element lengths ``h`` (m): the consistent geometric stiffness
    of the cubic Hermite element, the work T/2·∫w'² dx of the transverse deflection. A taut
    wire is its bending stiffness plus this."""
    h = np.asarray(h, dtype=float)[..., None, None]
    one = np.ones_like(h)
    return np.asarray(tension, dtype=float)[..., None, None] / (30 * h) * np.block([
        [36 * one, 3 * h, -36 * one, 3 * h],
        [3 * h, 4 * h * h, -3 * h, -h * h],
        [-36 * one, -3 * h, 36 * one, -3 * h],
        [3 * h, -h * h, -3 * h, 4 * h * h],
    ])


def consistent_mass(mass_per_length: float, h) -> np.ndarray:
    """Element consistent mass matrices (..., 4, 4) for element lengths ``h`` (m)."""
    h = np.asarray(h, dtype=float)[..., None, None]
    one = np.ones_like(h)
    return mass_per_length * h / 420 * np.block([
        [156 * one, 22 * h, 54 * one, -13 * h],
        [22 * h, 4 * h * h, 13 * h, -3 * h * h],
        [54 * one, 13 * h, 156 * one, -22 * h],
        [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
    ])


def uniform_load(q: float, h) -> np.ndarray:
    """Consistent nodal loads (..., 4) of a uniform distributed load q (N/m, z up)."""
    h = np.asarray(h, dtype=float)[..., None]
    return q * h / 12 * np.concatenate([6 + 0 * h, h, 6 + 0 * h, -h], axis=-1)


def element_dofs(n_elements: int) -> np.ndarray:
    """Global DOF numbers (n_elements, 4) for nodes numbered along x, DOFs [w, θ] per node."""
    first = 2 * np.arange(n_elements)
    return first[:, None] + np.arange(4)[None, :]
