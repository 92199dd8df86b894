"""Penalty contact: the active-set rule, the mean force in slow steady running, and the working
height that sets it."""

import itertools

import numpy as np
import pytest
from conftest import BAR, make_case

import pantosim.statics as system_module
from pantosim import Simulator, simulate
from pantosim.contact import resolve_active_set


def brute_force(h, d0, kappa):
    """Enumerate every active set; return the consistent one's gaps."""
    n = len(d0)
    for mask in itertools.product([False, True], repeat=n):
        active = np.array(mask)
        c = np.zeros(n)
        if active.any():
            a = h[np.ix_(active, active)] + np.eye(active.sum()) / kappa
            c[active] = np.linalg.solve(a, -d0[active])
        gap = d0 + h @ c
        if np.all((gap > 0) == active):
            return active, gap
    raise AssertionError("no consistent set")


@pytest.mark.parametrize("n", [1, 2, 3, 4])
@pytest.mark.parametrize("seed", range(20))
def test_active_set_matches_enumeration(seed, n):
    rng = np.random.default_rng(seed)
    b = rng.normal(size=(n, n))
    h = b @ b.T * 1e-5  # positive semi-definite sensitivities, m/N
    d0 = rng.normal(scale=1e-3, size=n)
    kappa = 8e4
    active = rng.random(n) < 0.5  # arbitrary start
    c, gap = np.zeros(n), np.zeros(n)
    assert resolve_active_set(h, d0, np.full(n, kappa), active, c, gap, np.zeros((n, n + 1))) > 0
    expected_active, expected_gap = brute_force(h, d0, kappa)
    assert np.array_equal(active, expected_active)
    assert np.allclose(gap, expected_gap, rtol=1e-10, atol=1e-15)
    assert np.allclose(c[active], -kappa * gap[active])  # multiplier is the weighted force


LINE = {"type": "rigid", "span": 8.0, "n_spans": 6, **BAR, "element_length": 0.2, "gravity": True,
        "rayleigh": [0.0125, 1e-4], "suspension": {"mass": 25.68, "stiffness": 3.78e7},
        "support_height_deviations": [0, 1e-3, -1e-3, 2e-3, 0, -1e-3, 0],
        "wear": {"amplitude": 1e-3, "wavelength": 0.6}}


@pytest.mark.parametrize("preset", ["DSA380", "TSG18F", "EN50318-2002"])
def test_mean_contact_force_is_uplift_in_slow_running(preset):
    # TSG18F's car-body spring is stiff (40.7 kN/m): its rest position must be set right
    uplift = {"static": 100.0, "aero": 0.002}
    pantos = [{"name": "leading", "preset": preset, "uplift": uplift},
              {"name": "trailing", "preset": preset, "offset": -12.0, "uplift": uplift}]
    case = make_case(LINE, pantos, {"speed_kmh": 5.0, "dt": 2e-3, "skip_spans": 1})
    f0 = 100.0 + 0.002 * 5.0**2
    summary = simulate(case).summary
    for p in summary["pantographs"]:
        assert p["contact_loss_pct"] == 0.0
        assert p["mean"] == pytest.approx(f0, rel=0.01)
    # the sag and the support deviations do load a stiff pantograph unevenly
    if preset == "TSG18F":
        assert summary["pantographs"][0]["std"] > 0.5


@pytest.mark.parametrize("solver", ["direct", "modal"])
def test_working_height_from_samples_matches_every_step(monkeypatch, solver):
    # the static rise is sampled; its mean over the window must match the mean over every step
    pantos = [{"name": "leading", "preset": "DSA380", "uplift": {"static": 120.0}},
              {"name": "trailing", "preset": "DSA380", "offset": -13.0, "uplift": {"static": 120.0}}]
    case = make_case(LINE, pantos, {"speed_kmh": 20.0, "dt": 1e-3, "skip_spans": 1})
    sampled = Simulator(case, solver=solver)  # the default sample count
    default = system_module.COMPLIANCE_SAMPLES
    monkeypatch.setattr(system_module, "COMPLIANCE_SAMPLES", 10**7)  # every step in the window
    exact = Simulator(case, solver=solver)
    assert 5 * default < exact.n_steps < 10**7 / 2  # the default really samples, the reference does not
    # 2.5e-8 m is at most 0.002 N of mean force (k_c = 82 300 N/m); a plain mean of the samples was 1.5e-5 m off
    error = np.abs(sampled.system.working_height - exact.system.working_height).max()
    assert error < 2.5e-8


def test_modal_working_height_is_the_modal_static_solution():
    # the modal solver sets the working height from its own statics (modes + residual band);
    # it must agree with the exact banded solve of the direct solver
    pantos = [{"name": "leading", "preset": "DSA380", "uplift": {"static": 120.0}},
              {"name": "trailing", "preset": "DSA380", "offset": -2.0, "uplift": {"static": 120.0}}]
    case = make_case(LINE, pantos, {"speed_kmh": 20.0, "dt": 1e-3, "skip_spans": 1})
    direct = Simulator(case, solver="direct").system.working_height
    modal = Simulator(case, solver="modal").system.working_height
    assert np.abs(direct - modal).max() < 2.5e-8


@pytest.mark.parametrize("n", [12, 30])
def test_active_set_settles_for_tens_of_rows(n):
    # too many rows to enumerate: the set found must be consistent (unique for a P-matrix)
    rng = np.random.default_rng(n)
    b = rng.normal(size=(n, n))
    h = b @ b.T * 1e-5
    d0 = rng.normal(scale=1e-3, size=n)
    kappa = rng.uniform(2e4, 2e5, size=n)  # rows of different stiffness
    active = rng.random(n) < 0.5
    c, gap = np.zeros(n), np.zeros(n)
    assert resolve_active_set(h, d0, kappa, active, c, gap, np.zeros((n, n + 1))) > 0
    assert np.array_equal(active, gap > 0)
    assert np.allclose(gap, d0 + h @ c, rtol=1e-9, atol=1e-15)
    assert np.allclose(c[active], -kappa[active] * gap[active]) and not c[~active].any()
