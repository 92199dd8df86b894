"""A constant force moving over a beam: Frýba's series solution and the energy balance."""

import numpy as np
import pytest
from conftest import BAR, make_case, single_span

from pantosim import Simulator, simulate

P = 1000.0  # N, upward
L = 8.0


def fryba_midspan(t, speed, terms=400):
    """Frýba (Vibration of Solids and Structures under Moving Loads, 1972, §1.2): undamped
    simply supported beam from rest, force P entering at x = 0 with speed c:
    w(x,t) = Σ_j 2P/(μL) · [sin Ω_j t − (Ω_j/ω_j) sin ω_j t] / (ω_j² − Ω_j²) · sin(jπx/L),
    with ω_j = (jπ/L)² √(EI/μ) and Ω_j = jπc/L."""
    mu, ei = BAR["mass_per_length"], BAR["bending_stiffness"]
    j = np.arange(1, terms + 1)[:, None]
    omega = (j * np.pi / L) ** 2 * np.sqrt(ei / mu)
    big = j * np.pi * speed / L
    q = 2 * P / (mu * L) * (np.sin(big * t) - big / omega * np.sin(omega * t)) / (omega**2 - big**2)
    return (q * np.sin(j * np.pi / 2)).sum(axis=0)


@pytest.mark.parametrize("speed_ratio", [0.3, 0.7])
def test_moving_force_matches_frybas_series(speed_ratio):
    critical = np.pi / L * np.sqrt(BAR["bending_stiffness"] / BAR["mass_per_length"])  # eq. 7, ρ per length
    speed = speed_ratio * critical
    case = make_case(single_span(), [{"name": "load", "model": "force", "uplift": {"static": P}}],
                     {"speed_kmh": speed * 3.6, "dt": 2e-5, "skip_spans": 0, "probes": [L / 2]})
    result = simulate(case)
    w = result.dataset.probe_displacement.sel(probe=L / 2).values
    exact = fryba_midspan(result.dataset.time.values, speed)
    peak = np.abs(exact).max()
    assert np.abs(w - exact).max() < 0.01 * peak


@pytest.mark.slow
def test_undamped_moving_force_energy_equals_work_done():
    """Average acceleration conserves energy: E_N − E_0 = Σ ½(F_{n+1} + F_n)·(u_{n+1} − u_n)."""
    catenary = {"type": "rigid", "span": 8.0, "n_spans": 3, **BAR, "element_length": 0.2, "ends": "free",
                "gravity": False, "suspension": {"mass": 25.68, "stiffness": 3.78e7}}
    case = make_case(catenary, [{"name": "load", "model": "force", "uplift": {"static": P}}],
                     {"speed_kmh": 150.0, "dt": 1e-4, "skip_spans": 0})
    sim = Simulator(case, solver="direct")
    stepper = sim._stepper  # the full-system state, step by step
    m, k = stepper.mass, stepper.stiffness
    energy, work, previous = [], [0.0], {}
    while True:
        state = sim.get_state().solver_state
        u, v = state.u, state.v
        energy.append(0.5 * v @ (m @ v) + 0.5 * u @ (k @ u))
        force = stepper._load(sim._chunk(sim.step, sim.step + 1), 0)
        if previous:
            work.append(work[-1] + 0.5 * (force + previous["f"]) @ (u - previous["u"]))
        previous.update(u=u.copy(), f=force)
        if sim.done:
            break
        sim.advance(steps=1)
    balance = np.array(energy) - energy[0] - np.array(work)
    assert max(energy) > 10 * energy[0]  # the force did real work on the bar
    assert np.abs(balance).max() < 1e-9 * max(energy)
