"""The tensioned Euler–Bernoulli element (bending plus axial tension) against the closed form
of a pinned–pinned taut wire with bending stiffness: the first brick of the flexible catenary."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from pantosim.catenary import beam

# EN 50318:2002 reference contact wire (the EN50318-2002 catenary preset and its citation): T, EI, ρA
TENSION, BENDING, MASS = 20e3, 195.0, 1.35
LENGTH = 60.0  # m, one span of the reference model


def taut_wire_frequencies(n_elements: int, tension: float = TENSION) -> np.ndarray:
    """Natural frequencies (Hz) of a uniform wire pinned at both ends (w = 0, θ free)."""
    h = np.full(n_elements, LENGTH / n_elements)
    dofs = beam.element_dofs(n_elements)
    n = 2 * (n_elements + 1)
    k, m = np.zeros((n, n)), np.zeros((n, n))
    blocks = beam.stiffness(BENDING, h) + beam.geometric_stiffness(tension, h)
    for element, (k_e, m_e) in enumerate(zip(blocks, beam.consistent_mass(MASS, h))):
        index = np.ix_(dofs[element], dofs[element])
        k[index] += k_e
        m[index] += m_e
    free = np.setdiff1d(np.arange(n), [0, n - 2])  # the end nodes' deflection held
    omega2 = scipy.linalg.eigh(k[np.ix_(free, free)], m[np.ix_(free, free)], eigvals_only=True)
    return np.sqrt(omega2) / (2 * np.pi)


def closed_form(mode: np.ndarray, tension: float = TENSION) -> np.ndarray:
    """f_n of a pinned–pinned taut wire: ω² = (EI·k⁴ + T·k²)/ρA with k = nπ/L."""
    wavenumber = mode * np.pi / LENGTH
    return np.sqrt((BENDING * wavenumber**4 + tension * wavenumber**2) / MASS) / (2 * np.pi)


def test_taut_wire_frequencies_match_the_closed_form():
    modes = np.arange(1, 21)
    computed = taut_wire_frequencies(240)[:20]
    np.testing.assert_allclose(computed, closed_form(modes), rtol=1e-6)
    # the tension carries the wire: the string's own f_n = n·c/2L is within 0.6 % for these
    string = modes * np.sqrt(TENSION / MASS) / (2 * LENGTH)
    assert np.abs(computed / string - 1).max() < 6e-3
    assert (computed > string).all()  # bending only stiffens


def test_frequency_error_falls_at_the_elements_rate():
    # Rayleigh–Ritz with cubic Hermite elements: the bending part's error falls as h⁴, the
    # tension part's (first derivatives only) as h⁶; a taut wire, mostly tension, lies between
    modes = np.arange(1, 11)

    def order(tension):
        errors = [np.abs(taut_wire_frequencies(n, tension)[:10] / closed_form(modes, tension) - 1).max()
                  for n in (30, 60)]
        return np.log2(errors[0] / errors[1])

    assert order(0.0) == pytest.approx(4.0, abs=0.15)
    assert 4.5 < order(TENSION) < 6.2


def test_without_tension_the_element_is_the_bending_beam():
    np.testing.assert_array_equal(beam.geometric_stiffness(0.0, np.array([0.3, 0.7])), np.zeros((2, 4, 4)))
    modes = np.arange(1, 6)
    np.testing.assert_allclose(taut_wire_frequencies(120, tension=0.0)[:5], closed_form(modes, tension=0.0),
                               rtol=1e-6)
