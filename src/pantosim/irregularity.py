"""Contact-surface irregularities that add to the wire's height as the pantograph sees it."""

from __future__ import annotations

import numpy as np


def wear_profile(x: np.ndarray, amplitude: float, wavelength: float) -> np.ndarray:
    """Wear W(x) = (A/2)(1 − cos 2πx/λ), m.

    Wear removes material from the underside of the wire, so the contact surface rises by W.
    """
    return 0.5 * amplitude * (1.0 - np.cos(2.0 * np.pi * np.asarray(x) / wavelength))
