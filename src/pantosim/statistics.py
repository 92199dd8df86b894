"""Contact-force statistics as EN 50317 / EN 50318 define them."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

FILTER_ORDER = 4
# the statistics of a pantograph's contact force, in the order every table gives them (N, and %)
STAT_KEYS = ("mean", "std", "stat_max", "stat_min", "max", "min", "contact_loss_pct")


def lowpass(signal: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """Zero-phase Butterworth low-pass along axis 0 (order 4, run forward and backward)."""
    # imported on use: scipy.signal takes most of a second to import and a run starts without it
    from scipy.signal import sosfiltfilt

    return sosfiltfilt(_butterworth(dt, cutoff_hz), signal, axis=0)


@lru_cache(maxsize=8)
def _butterworth(dt: float, cutoff_hz: float) -> np.ndarray:
    """The filter's second-order sections (designed once per step and cut-off)."""
    from scipy.signal import butter

    return butter(FILTER_ORDER, cutoff_hz, btype="low", fs=1.0 / dt, output="sos")


def force_statistics(raw: np.ndarray, filtered: np.ndarray) -> dict[str, float]:
    """Statistics of one pantograph's contact force over the analysis window, N.

    ``filtered`` is the low-passed force; the contact-loss percentage is counted on ``raw``
    (the share of steps with no contact force).
    """
    mean = float(filtered.mean())
    std = float(filtered.std())
    return {
        "mean": mean,
        "std": std,
        "stat_max": mean + 3 * std,
        "stat_min": mean - 3 * std,
        "max": float(filtered.max()),
        "min": float(filtered.min()),
        "contact_loss_pct": float(100.0 * np.mean(raw <= 0.0)),
    }
