"""A constant force moving over a beam: Frýba's series solution and the energy balance."""

import numpy as np
import pytest
from conftest import BAR, make_case, single_span

from pantosim import Simulator, simulate
from pantosim.analytical import moving_force_deflection

P = 1000.0  # N, upward
L = 8.0


@pytest.mark.parametrize("speed_ratio", [0.3, 0.7])
def test_moving_force_matches_frybas_series(speed_ratio):
    critical = np.pi / L * np.sqrt(BAR["bending_stiffness"] / BAR["mass_per_length"])  # eq. 7, ρ per length
    speed = speed_ratio * critical
    case = make_case(single_span(), [{"name": "load", "model": "force", "uplift": {"static": P}}],
                     {"speed_kmh": speed * 3.6, "dt": 2e-5, "skip_spans": 0, "probes": [L / 2]})
    result = simulate(case)
    w = result.dataset.probe_displacement.sel(probe=L / 2).values
    exact = moving_force_deflection(L / 2, result.dataset.time.values, speed, P, L, BAR["bending_stiffness"],
                                    BAR["mass_per_length"])  # the force pushes up: w is z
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
