"""Natural frequencies against closed forms (Blevins, Formulas for natural frequency and mode
shape: Euler–Bernoulli beams) and the pantograph chain against its own eigenproblem."""

import numpy as np
import pytest
import scipy.linalg
from conftest import BAR, single_span

from pantosim import pantograph
from pantosim.catenary import build_catenary
from pantosim.catenary.rigid import RigidCatenary
from pantosim.modes import catenary_modes

L = 8.0
ROOT = np.sqrt(BAR["bending_stiffness"] / BAR["mass_per_length"])


def test_simply_supported_frequencies():
    model = build_catenary(RigidCatenary(**single_span(element_length=0.1)))
    freqs, shapes = catenary_modes(model, count=4)
    exact = [(n * np.pi) ** 2 / (2 * np.pi * L**2) * ROOT for n in range(1, 5)]
    assert freqs == pytest.approx(exact, rel=1e-6)
    assert np.allclose(shapes.T @ (model.mass @ shapes), np.eye(4), atol=1e-10)


def test_clamped_clamped_frequencies():
    model = build_catenary(RigidCatenary(**single_span(ends="clamped", element_length=0.1)))
    freqs, _ = catenary_modes(model, count=3)
    roots = [4.730040744862704, 7.853204624095838, 10.995607838001671]  # cos βL cosh βL = 1
    exact = [r**2 / (2 * np.pi * L**2) * ROOT for r in roots]
    assert freqs == pytest.approx(exact, rel=1e-6)


def test_frequency_error_falls_as_h_to_the_fourth():
    exact = np.pi / (2 * L**2) * ROOT * 9  # third mode, resolved by few elements
    errors = []
    for h in (2.0, 1.0, 0.5):
        model = build_catenary(RigidCatenary(**single_span(element_length=h)))
        errors.append(catenary_modes(model, count=3)[0][2] - exact)
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > 3.8)  # Hermite cubics: frequency error O(h⁴)


def test_sparse_and_dense_eigensolvers_agree():
    params = RigidCatenary(type="rigid", span=8.0, n_spans=12, **BAR, suspension={"mass": 25.68, "stiffness": 3.78e7})
    model = build_catenary(params)
    assert model.n_dofs > 800  # takes the sparse path
    sparse, _ = catenary_modes(model, count=20)
    dense = np.sqrt(np.abs(scipy.linalg.eigh(
        model.stiffness.toarray(), model.mass.toarray(), eigvals_only=True, subset_by_index=(0, 19)))) / (2 * np.pi)
    # the dense solver loses ~1e-8 relative on this stiff (k_s ≫ EI/h³) problem
    assert sparse == pytest.approx(dense, rel=1e-6)


def test_two_mass_pantograph_frequencies_match_closed_form():
    m1, m2, k1, k2 = 7.2, 15.0, 4200.0, 50.0  # EN50318-2002 preset
    freqs = pantograph.natural_frequencies([m1, m2], [k1, k2])
    # det(K − ω²M) = 0 for the chain: m1 m2 ω⁴ − (k1 m2 + (k1 + k2) m1) ω² + k1 k2 = 0
    a, b, c = m1 * m2, -(k1 * m2 + (k1 + k2) * m1), k1 * k2
    omega2 = np.sort(np.roots([a, b, c]).real)
    assert freqs == pytest.approx(np.sqrt(omega2) / (2 * np.pi), rel=1e-12)


def test_chain_matrices_are_the_papers_eq_1():
    m, c, k = pantograph.chain_matrices([1.0, 2.0, 3.0], [10.0, 20.0, 30.0], [4.0, 5.0, 6.0])
    assert np.array_equal(m, np.diag([1.0, 2.0, 3.0]))
    assert np.array_equal(k, [[10, -10, 0], [-10, 30, -20], [0, -20, 50]])
    assert np.array_equal(c, [[4, -4, 0], [-4, 9, -5], [0, -5, 11]])
