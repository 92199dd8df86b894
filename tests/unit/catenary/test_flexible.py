"""The flexible catenary: form-finding, wave speed, tension-only droppers, and the model's
behaviour under the engine (solvers, errors)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.constants import g as STANDARD_GRAVITY
from scipy.sparse.linalg import spsolve

from pantosim import presets
from pantosim.case import case_from_dict
from pantosim.catenary import beam, build_catenary
from pantosim.catenary.flexible import design_height
from pantosim.errors import CaseError
from pantosim.simulator import Simulator

REFERENCE = {k: v for k, v in presets.get("catenaries", "EN50318-2002").items() if k not in ("name", "citation")}
PANTOGRAPH = {"preset": "EN50318-2002"}


def flexible(**changes) -> dict:
    catenary = copy.deepcopy(REFERENCE)
    catenary.update(changes)
    return catenary


def case(catenary: dict, run: dict | None = None, pantographs: list | None = None):
    return case_from_dict({"catenary": catenary, "pantographs": pantographs or [dict(PANTOGRAPH)],
                           "run": {"speed_kmh": 250.0, "skip_spans": 1, **(run or {})}})


def hang_independently(model, params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Both wires assembled here, held rigidly at their design heights at the supports and hung
    from each other by tension-only droppers of the model's reported lengths under gravity:
    the static shape by active-set iteration. Returns the contact wire's and messenger's heights
    at the droppers and the dropper tensions."""
    nodes = model.nodes
    n_el = len(nodes) - 1
    h = np.diff(nodes)
    n_wire = 2 * len(nodes)
    n = 2 * n_wire  # contact wire's DOFs, then the messenger's
    dofs = beam.element_dofs(n_el)
    rows, cols, values, load = [], [], [], np.zeros(n)
    for shift, wire in ((0, params.contact_wire), (n_wire, params.messenger_wire)):
        blocks = beam.stiffness(wire.bending_stiffness, h) + beam.geometric_stiffness(wire.tension, h)
        rows.append(np.repeat(dofs + shift, 4, axis=1).ravel())
        cols.append(np.tile(dofs + shift, (1, 4)).ravel())
        values.append(blocks.ravel())
        np.add.at(load, dofs + shift, beam.uniform_load(-wire.mass_per_length * STANDARD_GRAVITY, h))
    stiffness = sp.coo_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(n, n)).tocsr()
    drop = np.searchsorted(nodes, model.dropper_x)
    c_w, m_w = 2 * drop, n_wire + 2 * drop
    load[c_w] -= STANDARD_GRAVITY * params.droppers.clamp_mass_contact
    load[m_w] -= STANDARD_GRAVITY * params.droppers.clamp_mass_messenger
    supports = np.searchsorted(nodes, model.support_x)
    held = np.concatenate([2 * supports, n_wire + 2 * supports])
    heights = np.concatenate([np.zeros(len(supports)), np.full(len(supports), params.encumbrance)])
    free = np.setdiff1d(np.arange(n), held)
    k_d, length = params.droppers.stiffness, model.dropper_length
    taut = np.ones(len(drop), dtype=bool)
    for _ in range(50):
        springs = sp.coo_matrix((np.concatenate([np.full(2 * taut.sum(), k_d), np.full(2 * taut.sum(), -k_d)]),
                                 (np.concatenate([c_w[taut], m_w[taut], c_w[taut], m_w[taut]]),
                                  np.concatenate([c_w[taut], m_w[taut], m_w[taut], c_w[taut]]))), shape=(n, n))
        total = (stiffness + springs).tocsr()
        rhs = load.copy()
        np.add.at(rhs, c_w[taut], -k_d * length[taut])  # a spring of rest length L pulls the wires together
        np.add.at(rhs, m_w[taut], k_d * length[taut])
        z = np.zeros(n)
        z[held] = heights
        z[free] = spsolve(total[free][:, free].tocsc(), rhs[free] - total[free][:, held] @ z[held])
        tension = k_d * (z[m_w] - z[c_w] - length)
        if ((tension > 0) == taut).all():
            break
        taut = tension > 0
    return z[c_w], z[m_w], np.maximum(tension, 0.0)


@pytest.mark.parametrize("changes", [{}, {"presag": 0.05, "n_spans": 4}, {"presag": 0.03, "span": 50.0, "n_spans": 3,
                                                                           "droppers": {**REFERENCE["droppers"],
                                                                                        "positions": [4.0, 15.0, 25.0,
                                                                                                      35.0, 46.0]}}])
def test_form_finding_gives_the_design_heights_within_a_millimetre(changes):
    params = case(flexible(**changes)).catenary
    model = build_catenary(params)
    contact, messenger, tension = hang_independently(model, params)
    design = design_height(params, model.dropper_x)
    assert np.abs(contact - design).max() < 1e-3
    assert np.abs(contact - design).max() < 1e-8  # in fact exact, to rounding: the statics are linear
    np.testing.assert_allclose(tension, model.dropper_tension, rtol=1e-6)
    assert (tension > 0).all()
    # the model's rest shape is that one; the messenger sags between its supports
    np.testing.assert_allclose(model.static_height(model.dropper_x), design, atol=1e-9)
    assert (messenger < params.encumbrance).all() and (messenger - contact > 0.3).all()
    # the lengths reported are those installed, shorter than the wires' gap by the stretch
    np.testing.assert_allclose(messenger - contact - model.dropper_length, tension / params.droppers.stiffness,
                               rtol=1e-6)


def test_the_reference_lengths_are_those_of_a_sagging_messenger():
    # the messenger's sag between supports under its own and the contact wire's weight is about
    # w·L²/(8·T): (1.35 + 1.07 + clamps) kg/m · g · 60² / (8 · 16 kN) ≈ 0.68 m
    params = case(flexible()).catenary
    model = build_catenary(params)
    lengths = model.dropper_length[len(params.droppers.positions) * 4:len(params.droppers.positions) * 5]
    mid = lengths[len(lengths) // 2]
    weight = (params.contact_wire.mass_per_length + params.messenger_wire.mass_per_length) * STANDARD_GRAVITY
    sag = weight * params.span**2 / (8 * params.messenger_wire.tension)
    assert params.encumbrance - mid == pytest.approx(sag, rel=0.05)
    assert lengths == pytest.approx(lengths[::-1], abs=1e-4)  # an interior span is symmetric


def test_a_presag_that_needs_a_pushing_dropper_is_refused():
    params = case(flexible(presag=0.9)).catenary
    with pytest.raises(CaseError, match="push the contact wire") as err:
        build_catenary(params)
    assert err.value.key == "catenary.presag"


@pytest.mark.parametrize("changes, key", [({"droppers": {**REFERENCE["droppers"], "positions": [5.0, 70.0]}},
                                           "catenary.droppers.positions"),
                                          ({"droppers": {**REFERENCE["droppers"], "positions": [20.0, 10.0]}},
                                           "catenary.droppers.positions"),
                                          ({"presag": 1.5}, "catenary.presag"),
                                          ({"n_spans": 1}, "catenary.n_spans"),
                                          ({"wear": {"amplitude": 1e-3, "wavelength": 0.6, "random_std": 1e-4}},
                                           "catenary.wear.random_std"),
                                          ({"contact_wire": {"tension": -2.0, "bending_stiffness": 195.0,
                                                             "mass_per_length": 1.35}},
                                           "catenary.contact_wire.tension")])
def test_impossible_flexible_geometry_is_refused_with_its_key(changes, key):
    with pytest.raises(CaseError) as err:
        case(flexible(**changes))
    assert key in str(err.value)


def test_a_pulse_runs_along_the_contact_wire_at_the_wave_speed():
    # a long wire whose droppers (500 N/m, just stiff enough to hang it) and steady arms are too
    # soft to matter, with no mass on it to scatter the pulse: a bump at rest splits into two
    # pulses, each running at c = √(T/ρA)
    soft = flexible(droppers={**REFERENCE["droppers"], "stiffness": 500.0, "clamp_mass_contact": 0.0},
                    steady_arm={"stiffness": 1e-3}, rayleigh=[0.0, 0.0])
    sim = Simulator(case(soft, {"speed_kmh": 1.0, "start": 70.0, "end": 75.0, "dt": 2e-4, "solver": "direct",
                                "probes": [300.0, 350.0, 400.0]}))
    model, params = sim.system.catenary, sim.case.catenary
    full = 4 * np.arange(len(model.nodes))
    w, theta = model.dynamic_index[full], model.dynamic_index[full + 1]
    x, width, height = model.nodes, 2.0, 0.01
    bump = height * np.exp(-0.5 * ((x - 250.0) / width) ** 2)
    state = sim.get_state()
    inner = w >= 0
    state.solver_state.u[w[inner]] += bump[inner]
    state.solver_state.u[theta[inner]] += (-(x - 250.0) / width**2 * bump)[inner]
    sim.set_state(state)
    sim.advance(until=1.3)
    data = sim.result().dataset
    probes = data.probe_displacement.values
    arrival = data.time.values[np.argmax(probes, axis=1)]
    speeds = 50.0 / np.diff(arrival)
    # each half of the bump arrives (it spreads: the soft droppers and bending make the wire a
    # little dispersive), at a steady speed that is the wire's, here 0.8 % faster (bending)
    assert (probes.max(axis=1) > 0.25 * height).all()
    assert speeds[1] == pytest.approx(speeds[0], rel=5e-3)
    np.testing.assert_allclose(speeds, params.contact_wire.wave_speed, rtol=0.02)


def test_a_slack_dropper_carries_no_compression():
    # a strong static push right under a dropper lifts the contact wire against it: that dropper
    # goes slack, and the messenger then feels no force from it (a linear dropper would push)
    sim = Simulator(case(flexible(n_spans=4), {"start": 125.0, "solver": "direct"},
                         [{**PANTOGRAPH, "uplift": {"static": 300.0}}]))
    model = sim.system.catenary
    u = sim._stepper.get_state().u[:model.n_dofs]
    rows = model.fixed_rows
    messenger, contact = rows.dofs[:, 0], rows.dofs[:, 1]
    stretch = rows.offset + u[messenger] - u[contact]  # s0 + e: the dropper's elastic stretch
    slack = stretch < 0
    assert slack.sum() >= 1 and slack[np.argmin(np.abs(model.dropper_x - 125.0))]
    k_d = -rows.stiffness
    residual = model.stiffness @ u  # the linear model's forces; what is left is the droppers' correction
    on_messenger = residual[messenger]
    # at every dropper the messenger feels k·min(0, s0 + e) beyond the linear spring: zero when taut,
    # the whole compression taken back when slack
    np.testing.assert_allclose(on_messenger, k_d * np.minimum(stretch, 0.0), atol=1e-6 * k_d[0] * 1e-3)
    others = np.setdiff1d(np.arange(model.n_dofs), np.concatenate([messenger, contact]))
    assert np.abs(residual[others]).max() < 1e-6
    tension = k_d * np.maximum(stretch, 0.0)
    assert (tension >= 0).all() and (tension[slack] == 0).all()


def test_droppers_slacken_under_a_running_pantograph_and_rows_report_their_tension():
    sim = Simulator(case(flexible(n_spans=4), {"speed_kmh": 300.0, "solver": "direct", "dt": 2e-4}))
    sim.advance()
    data = sim.result().dataset
    names = list(data.row.values)
    droppers = [i for i, name in enumerate(names) if name.startswith("dropper")]
    tension = data.row_force.values[droppers]
    assert (tension >= 0).all()
    assert (tension == 0).any()  # some droppers go slack as the pantograph passes
    static = sim.system.catenary.dropper_tension
    np.testing.assert_allclose(tension[:, 0], static, rtol=1e-2)


def test_wear_and_stagger_are_geometry_only():
    model = build_catenary(case(flexible(stagger=0.2, wear={"amplitude": 1e-3, "wavelength": 0.6})).catenary)
    x = np.array([0.0, 30.0, 60.0, 90.0, 120.0])
    np.testing.assert_allclose(model.stagger(x), [-0.2, 0.0, 0.2, 0.0, -0.2], atol=1e-12)
    assert model.irregularity(np.array([0.3]))[0] == pytest.approx(1e-3)
    assert model.describe()["stagger_m"] == 0.2


def test_the_command_line_takes_a_flexible_case(tmp_path):
    from click.testing import CliRunner

    from pantosim.cli import main

    text = ('[catenary]\npreset = "EN50318-2002"\n[[pantographs]]\npreset = "EN50318-2002"\n'
            '[run]\nspeed_kmh = 300.0\nskip_spans = 4\n')
    good, bad = tmp_path / "good.toml", tmp_path / "bad.toml"
    good.write_text(text)
    bad.write_text(text.replace('preset = "EN50318-2002"\n[[', 'preset = "EN50318-2002"\nencumberance = 1.4\n[[', 1))
    runner = CliRunner()
    span = runner.invoke(main, ["span", str(good), "--speed-kmh", "300"])
    assert span.exit_code == 0 and "121.72 m/s = 438.2 km/h" in span.output
    assert "α = (c − v)/(c + v) = 0.187" in span.output
    modes = runner.invoke(main, ["modes", str(good), "--count", "3", "--json"])
    first = json.loads(modes.stdout)["frequencies_hz"][0]
    # the lowest mode: both wires swinging together over the whole 600 m, about c/2L (0.1 Hz) stiffened
    # by the steady arms and messenger supports to below 1 Hz
    assert modes.exit_code == 0 and 0.1 < first < 1.0
    refused = runner.invoke(main, ["run", str(bad)])
    assert refused.exit_code == 2 and "catenary.encumberance: unknown key; did you mean encumbrance?" in refused.output


def test_auto_takes_the_modal_solver_for_a_catenary_of_wires_it_can_solve_densely():
    from pantosim.plan import chosen_solver

    assert chosen_solver(case(flexible(), {"solver": "auto"})) == "modal"  # 4 800 DOFs, some 3 000 modes at 150 Hz
    assert chosen_solver(case(flexible(element_length=0.25), {"solver": "auto"})) == "direct"  # 9 600 DOFs
