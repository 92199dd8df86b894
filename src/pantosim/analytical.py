"""Closed-form solutions that the models are checked against (the tests and the verification
figures use them; the engine never does). SI units."""

from __future__ import annotations

import numpy as np


def moving_force_deflection(x: float, time: np.ndarray, speed: float, force: float, span: float,
                            bending_stiffness: float, mass_per_length: float, terms: int = 400) -> np.ndarray:
    """Deflection w(x, t) (m, in the force's direction) of an undamped simply supported beam,
    at rest at t = 0, under a constant ``force`` (N) entering at x = 0 with ``speed`` (m/s):
    Frýba's series (Vibration of Solids and Structures under Moving Loads, 1972, §1.2),

        w = Σ_j 2F/(μL) · [sin Ω_j t − (Ω_j/ω_j) sin ω_j t] / (ω_j² − Ω_j²) · sin(jπx/L),

    with ω_j = (jπ/L)²·√(EI/μ) and Ω_j = jπc/L, while the force is on the span."""
    j = np.arange(1, terms + 1)[:, None]
    omega = (j * np.pi / span) ** 2 * np.sqrt(bending_stiffness / mass_per_length)
    passing = j * np.pi * speed / span
    t = np.asarray(time, dtype=float)[None, :]
    modal = (2 * force / (mass_per_length * span) * (np.sin(passing * t) - passing / omega * np.sin(omega * t))
             / (omega**2 - passing**2))
    return (modal * np.sin(j * np.pi * x / span)).sum(axis=0)
