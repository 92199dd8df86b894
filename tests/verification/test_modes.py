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


def flexible_model(n_spans: int, element_length: float):
    from pantosim import presets
    from pantosim.case import case_from_dict

    catenary = {k: v for k, v in presets.get("catenaries", "EN50318-2002").items() if k not in ("name", "citation")}
    catenary.update(n_spans=n_spans, element_length=element_length)
    run = {"speed_kmh": 250.0, "skip_spans": 0}
    data = {"catenary": catenary, "pantographs": [{"preset": "EN50318-2002"}], "run": run}
    return build_catenary(case_from_dict(data).catenary)


def dense_modes_to(model, cutoff_hz):
    top = (2 * np.pi * cutoff_hz) ** 2
    values, shapes = scipy.linalg.eigh(model.stiffness.toarray(), model.mass.toarray(), subset_by_value=(-np.inf, top))
    return np.sqrt(values) / (2 * np.pi), shapes


def test_spectrum_slices_give_every_mode_of_a_catenary_of_wires(monkeypatch):
    """Slicing (several slices, one of them split for holding too many) against one dense
    generalised eigensolution: the same frequencies, and the same modes, each dense shape
    inside the span of the sliced ones."""
    from pantosim import modes

    model = flexible_model(4, 0.5)
    assert model.n_dofs > modes.DENSE_LIMIT and model.dense_modes
    monkeypatch.setattr(modes, "SLICE_MODES", 60)
    monkeypatch.setattr(modes, "SLICE_MAX", 1.1)  # the string-like guess leaves some slices of 65–72 modes
    monkeypatch.setattr(modes, "_dense_to", None)  # the slices, not the dense fallback, must answer
    monkeypatch.setenv("PANTOSIM_CACHE", "off")
    slices = []
    solve_slice = modes._slice
    monkeypatch.setattr(modes, "_slice", lambda *args: slices.append(args[-1]) or solve_slice(*args))
    freqs, shapes = catenary_modes(model, cutoff_hz=100.0)
    exact, exact_shapes = dense_modes_to(model, 100.0)
    assert len(freqs) == len(exact) > 5 * modes.SLICE_MODES
    assert len(slices) > np.ceil(len(exact) / modes.SLICE_MODES) and max(slices) <= 1.1 * modes.SLICE_MODES
    assert freqs == pytest.approx(exact, rel=1e-9)
    assert np.abs(shapes.T @ (model.mass @ shapes) - np.eye(len(freqs))).max() < 1e-9
    projection = exact_shapes.T @ (model.mass @ shapes)  # dense shapes in the sliced basis (M-orthonormal)
    assert np.linalg.norm(projection, axis=1) == pytest.approx(1.0, abs=1e-9)


def test_inertia_counts_the_eigenvalues_below_a_shift():
    from pantosim.modes import count_below

    model = flexible_model(2, 1.0)
    exact, _ = dense_modes_to(model, 400.0)
    lam = (2 * np.pi * exact) ** 2
    for shift in (0.5 * lam[0], 0.5 * (lam[10] + lam[11]), 0.5 * (lam[-2] + lam[-1]), -1.0):
        assert count_below(model.stiffness, model.mass, shift) == np.count_nonzero(lam < shift)


def test_a_failed_count_falls_back_on_the_dense_solver(monkeypatch):
    from pantosim import modes

    model = flexible_model(4, 0.5)
    monkeypatch.setattr(modes, "count_below", lambda *args: None)
    monkeypatch.setenv("PANTOSIM_CACHE", "off")
    freqs, _ = catenary_modes(model, cutoff_hz=60.0)
    assert freqs == pytest.approx(dense_modes_to(model, 60.0)[0], rel=1e-12)


def test_close_eigenvalues_split_by_a_slice_edge_come_out_orthogonal(monkeypatch):
    """Two copies of a catenary, one stiffer by 1e-9: every eigenvalue has a twin that close.
    An edge placed between a pair leaves two Lanczos runs each with a shape mixed with its
    twin's; the Rayleigh–Ritz step over all the shapes must undo that."""
    import scipy.sparse as sp

    from pantosim import modes

    model = flexible_model(2, 1.0)
    k = sp.block_diag([model.stiffness, model.stiffness * (1 + 1e-9)]).tocsr()
    m = sp.block_diag([model.mass, model.mass]).tocsr()
    lam = (2 * np.pi * dense_modes_to(model, 50.0)[0]) ** 2
    top = 0.5 * (lam[-1] + (2 * np.pi * 50.0) ** 2)
    pair = len(lam) // 2
    between = lam[pair] * (1 + 0.5e-9)
    cut = [(-1.0, 0), (between, 2 * pair + 1), (top, 2 * len(lam))]
    monkeypatch.setattr(modes, "_slice_edges", lambda *args: cut)
    rotated = []
    monkeypatch.setattr(scipy.linalg, "eigh", lambda *args, **kw: rotated.append(1) or EIGH(*args, **kw))
    freqs, shapes = modes._sliced_to(k, m, top)
    assert rotated  # the shapes needed the Rayleigh–Ritz step
    assert len(freqs) == 2 * len(lam)
    assert np.abs(shapes.T @ (m @ shapes) - np.eye(len(freqs))).max() < 1e-10
    assert freqs == pytest.approx(np.repeat(np.sqrt(lam), 2) / (2 * np.pi), rel=1e-8)


EIGH = scipy.linalg.eigh


def test_spectrum_slices_answer_for_a_stiff_structure():
    """A rigid bar on its suspensions (k_s ≫ EI/h³): its lowest modes' residuals, relative to
    ‖Kφ‖, are 5e-8 from the slices and 3e-7 from a dense solve, so the slices are judged by the
    backward error, relative to the matrices' norms, and must answer (not fall back)."""
    from pantosim.modes import _sliced_to

    params = RigidCatenary(type="rigid", span=8.0, n_spans=12, **BAR, suspension={"mass": 25.68, "stiffness": 3.78e7})
    model = build_catenary(params)
    top = (2 * np.pi * 400.0) ** 2
    freqs, shapes = _sliced_to(model.stiffness.tocsr(), model.mass.tocsr(), top)
    values = scipy.linalg.eigh(model.stiffness.toarray(), model.mass.toarray(), eigvals_only=True,
                               subset_by_value=(-np.inf, top))
    assert len(freqs) == len(values) > 100
    assert freqs == pytest.approx(np.sqrt(values) / (2 * np.pi), rel=1e-6)  # the dense solve loses ~1e-8 here
    assert np.abs(shapes.T @ (model.mass @ shapes) - np.eye(len(freqs))).max() < 1e-9
