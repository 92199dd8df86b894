"""Conformance, scipy-style: every registered catenary type and every registered solver fulfil
their contracts, checked in a loop over the registries (``catenary.TYPES``, ``plan.SOLVERS``),
so that a new type or solver is checked the day it is registered."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import BAR

from pantosim import Simulator, case_from_dict, simulate
from pantosim.catenary import TYPES, Catenary, CatenaryParams, OutsideStructure, build_catenary
from pantosim.plan import SOLVERS, chosen_solver
from pantosim.solvers import get_solver
from pantosim.solvers.base import Stepper
from pantosim.statistics import STAT_KEYS

RAIL = {"span": 8.0, **BAR, "suspension": {"mass": 7.0, "stiffness": 6.7e7}}
WIRES = {"preset": "EN50318-2002", "n_spans": 3, "span": 30.0, "element_length": 1.0,
         "droppers": {"positions": [5.0, 15.0, 25.0], "stiffness": 1e5}}
# one small section per registered type: a new type adds its own here, or this test fails
SECTIONS = {
    "rigid": {"type": "rigid", **RAIL, "n_spans": 4, "element_length": 0.4},
    "flexible": {"type": "flexible", **WIRES},
    "portal": {"type": "portal", "flexible": WIRES, "rigid": {**RAIL, "n_spans": 3, "element_length": 0.4},
               "transition": {"length": 8.0, "suspensions": 2, "element_length": 0.4}},
}


def small_case(kind: str, solver: str = "auto"):
    return case_from_dict({"catenary": SECTIONS[kind], "pantographs": [{"preset": "DSA250"}],
                           "run": {"speed_kmh": 120.0, "dt": 5e-4, "skip_spans": 1, "solver": solver,
                                   "mode_cutoff_hz": 100.0}, "output": {"histories": "full"}})


def test_every_registered_type_has_a_conformance_case():
    assert set(SECTIONS) == set(TYPES)


@pytest.mark.parametrize("kind", sorted(TYPES))
def test_a_types_section_and_model_fulfil_their_protocols(kind):
    case = small_case(kind)
    params = case.catenary
    assert isinstance(params, TYPES[kind].schema) and isinstance(params, CatenaryParams)
    model = build_catenary(params)
    assert isinstance(model, Catenary)
    assert model.mass.shape == model.stiffness.shape == model.damping.shape == (model.n_dofs, model.n_dofs)
    assert all(isinstance(part.model, Catenary) for part in model.parts)
    x0, x1 = model.extent
    assert (x0, x1) == pytest.approx(params.extent)
    x = np.linspace(x0, x1, 37).reshape(37, 1)
    dofs, weights = model.locate(x)
    assert dofs.shape == weights.shape == (37, 1, 4) and dofs.dtype.kind == "i"
    assert ((dofs >= 0) & (dofs < model.n_dofs)).all()
    g_dofs, g_weights, height = model.geometry(x)
    assert np.array_equal(g_dofs, dofs) and np.array_equal(g_weights, weights) and height.shape == (37, 1)
    np.testing.assert_allclose(height, model.surface_height(x), atol=1e-12)
    for off in (x0 - 1.0, x1 + 1.0):
        with pytest.raises(OutsideStructure):
            model.locate(np.array([off]))
    assert model.describe()["type"] == kind
    lo, hi = params.window(1)
    assert x0 <= lo < hi <= x1


@pytest.mark.parametrize("solver", sorted(SOLVERS))
@pytest.mark.parametrize("kind", sorted(TYPES))
def test_a_solvers_stepper_fulfils_its_protocol_and_steps_as_one_call(kind, solver):
    case = small_case(kind, solver)
    assert chosen_solver(case) == solver
    one = simulate(case)
    sim = Simulator(case)
    assert isinstance(sim._stepper, Stepper) and isinstance(sim._stepper, get_solver(solver).Stepper)
    sim.advance(steps=97)
    saved = sim.get_state()
    sim.advance(steps=211)
    sim.set_state(saved)  # back, then on to the end in pieces
    while not sim.done:
        sim.advance(steps=389)
    stepped = sim.result()
    for name in ("contact_force", "wire_height", "head_displacement"):
        np.testing.assert_allclose(stepped.dataset[name].values, one.dataset[name].values, rtol=0, atol=1e-9)
    for mine, theirs in zip(stepped.summary["pantographs"], one.summary["pantographs"]):
        assert mine["name"] == theirs["name"]
        assert {k: mine[k] for k in STAT_KEYS} == pytest.approx({k: theirs[k] for k in STAT_KEYS}, rel=1e-9)
