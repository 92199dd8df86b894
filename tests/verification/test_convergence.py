"""Observed orders of convergence of the coupled run as dt and the element length are halved."""

import numpy as np
from conftest import BAR, make_case

from pantosim import simulate

LINE = {"type": "rigid", "span": 8.0, "n_spans": 5, **BAR, "element_length": 0.2, "gravity": True,
        "rayleigh": [0.0125, 1e-4], "suspension": {"mass": 25.68, "stiffness": 3.78e7}}
PANTOS = [{"name": "leading", "preset": "DSA380", "uplift": {"static": 90.0, "aero": 0.00097}},
          {"name": "trailing", "preset": "DSA380", "offset": -10.0, "uplift": {"static": 90.0, "aero": 0.00097}}]


def contact_force(dt=None, element_length=None, end=30.0):
    catenary = dict(LINE, element_length=element_length or LINE["element_length"])
    case = make_case(catenary, PANTOS, {"speed_kmh": 120.0, "dt": dt or 2e-4, "skip_spans": 1, "end": end})
    ds = simulate(case).dataset
    return ds.time.values, ds.contact_force.values


def test_time_step_convergence_is_second_order():
    dts = [8e-4, 4e-4, 2e-4]
    reference_dt = 2.5e-5  # 8x finer than the finest: its own error is negligible here
    _, f_ref = contact_force(dt=reference_dt)
    errors = []
    for dt in dts:
        _, f = contact_force(dt=dt)
        errors.append(np.abs(f - f_ref[:, :: round(dt / reference_dt)][:, : f.shape[1]]).max())
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > 1.9), (errors, rates)  # Newmark average acceleration: second order


def test_mesh_convergence():
    lengths = [0.8, 0.4, 0.2, 0.1]
    stds = []
    for h in lengths:
        _, f = contact_force(element_length=h, dt=2e-4)
        stds.append(f.std(axis=1))
    stds = np.array(stds)
    changes = np.abs(np.diff(stds, axis=0)).max(axis=1)
    # successive changes shrink at least fourfold: at least second order in h
    assert np.all(changes[1:] < changes[:-1] / 4), changes
