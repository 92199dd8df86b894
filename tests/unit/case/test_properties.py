"""Property-based tests (hypothesis) of case and study parsing: whatever the input, the answer
is a valid case or a CaseError naming the key, never another exception or a hang; and a case
that is accepted runs to finite statistics (or stops with a clear error) within its estimate."""

import contextlib
import math
import tomllib
import tracemalloc

import numpy as np
import pytest
from conftest import VALID
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pantosim import CaseError, SimulationDiverged, case_from_dict, load_case, simulate
from pantosim.plan import footprint
from pantosim.study import study_from_dict

BASE = tomllib.loads(VALID)
SETTINGS = {"deadline": None, "derandomize": True, "suppress_health_check": [HealthCheck.too_slow]}

# every numeric key a case can hold (presets fill the pantographs' chains and the suspension)
NUMERIC_KEYS = [
    "catenary.span", "catenary.n_spans", "catenary.bending_stiffness", "catenary.mass_per_length",
    "catenary.element_length", "catenary.suspension.mass", "catenary.suspension.stiffness",
    "catenary.suspension.damping", "catenary.support_height_std", "catenary.seed", "catenary.rayleigh",
    "catenary.wear.amplitude", "catenary.wear.wavelength", "catenary.point_masses.0.mass",
    "catenary.point_masses.0.every", "catenary.point_masses.0.offset",
    "pantographs.leading.offset", "pantographs.trailing.offset", "pantographs.leading.masses",
    "pantographs.leading.stiffnesses", "pantographs.leading.dampings", "pantographs.leading.uplift.static",
    "pantographs.leading.uplift.aero", "pantographs.leading.strips", "pantographs.leading.head_length",
    "pantographs.leading.base_motion.amplitude", "pantographs.leading.base_motion.frequency_hz",
    "contact.stiffness", "run.speed_kmh", "run.dt", "run.hht_alpha", "run.start", "run.end", "run.skip_spans",
    "run.probes", "run.filter_hz", "run.mode_cutoff_hz", "run.speed_profile", "output.decimate",
    # the keys added since: joints, sections, end ramps, base-motion tables, zones, [output], names
    "catenary.joints.0.every", "catenary.joints.0.length", "catenary.joints.0.mass", "catenary.joints.0.offset",
    "catenary.joints.0.misalignment_std", "catenary.joints.0.stiffness_factor",
    "catenary.joints.0.rotational_stiffness",
    "catenary.sections.1.start", "catenary.sections.1.n_spans", "catenary.sections.0.element_length",
    "catenary.sections.1.span", "catenary.sections.1.seed", "catenary.end_ramps.length", "catenary.end_ramps.rise",
    "catenary.wear.random_std", "pantographs.leading.base_motion.table", "pantographs.leading.name", "run.zones",
    "output.variables", "output.histories",
]
# a catenary of wires, and a portal line: their own keys
FLEXIBLE = {"catenary": {"preset": "EN50318-2002", "n_spans": 3}, "pantographs": [{"preset": "EN50318-2002"}],
            "run": {"speed_kmh": 250.0, "dt": 2e-4, "skip_spans": 1}}
PORTAL = {"catenary": {"type": "portal", "flexible": {"preset": "EN50318-2002", "n_spans": 2},
                       "rigid": {"span": 8.0, "n_spans": 4, "bending_stiffness": 1.7e5, "mass_per_length": 8.1,
                                 "suspension": {"mass": 7.0, "stiffness": 6.7e7}}},
          "pantographs": [{"preset": "DSA250"}], "run": {"speed_kmh": 160.0, "dt": 2e-4, "skip_spans": 1}}
WIRE_KEYS = ["catenary.span", "catenary.n_spans", "catenary.contact_wire.tension",
             "catenary.contact_wire.mass_per_length", "catenary.messenger_wire.tension", "catenary.droppers.positions",
             "catenary.droppers.stiffness", "catenary.droppers.clamp_mass_contact", "catenary.steady_arm.stiffness",
             "catenary.steady_arm.mass", "catenary.messenger_support.stiffness", "catenary.encumbrance",
             "catenary.presag", "catenary.stagger", "catenary.element_length", "catenary.rayleigh"]
PORTAL_KEYS = ["catenary.transition.length", "catenary.transition.suspensions", "catenary.transition.element_length",
               "catenary.rigid.span", "catenary.rigid.n_spans", "catenary.rigid.bending_stiffness",
               "catenary.flexible.n_spans", "catenary.flexible.contact_wire.tension", "catenary.tunnel",
               "catenary.transition.grading", "catenary.transition.anchor"]
ODD_NUMBERS = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e300, -1e300, 1e-300, 5e-324, 2**63, -(2**63),
               1e6, 1e-6]
WRONG_TYPES = [True, False, "1", "", "nan", [], {}, [1.0, "a"], {"a": 1}, [[1.0, 2.0]], [math.nan]]

values = st.one_of(st.sampled_from(ODD_NUMBERS + WRONG_TYPES), st.floats(allow_nan=True, allow_infinity=True),
                   st.integers(min_value=-(2**70), max_value=2**70),
                   st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4))


def _with(key: str, value):
    """The base case with ``key`` set (a list key gets the value as its whole list, or as a
    list around a scalar; tables are created where missing)."""
    data = tomllib.loads(VALID)
    if key.startswith("catenary.point_masses.0."):
        data["catenary"]["point_masses"] = [{"mass": 1.0, "every": 2.0}]
    if key.startswith("catenary.wear."):
        data["catenary"]["wear"] = {"amplitude": 1e-3, "wavelength": 0.6}
    if key.startswith("pantographs.leading.base_motion."):
        data["pantographs"][0]["base_motion"] = ({"table": [[0.0, 0.0], [1.0, 1e-3]]} if key.endswith("table")
                                                 else {"amplitude": 1e-3, "frequency_hz": 2.0})
    if key.startswith("catenary.joints.0."):
        data["catenary"]["joints"] = [{"every": 4.0, "length": 0.5}]
    if key.startswith("catenary.sections."):
        data["catenary"]["sections"] = [{"start": 0.0, "n_spans": 2}, {"start": 8.0, "n_spans": 2}]
    if key.startswith("catenary.end_ramps."):
        data["catenary"]["end_ramps"] = {"length": 2.0, "rise": 0.01}
    return data, {key: value}


@pytest.mark.slow  # thousands of examples: in the default suite, not the quick one
@settings(max_examples=3000, **SETTINGS)
@given(key=st.sampled_from(NUMERIC_KEYS), value=values)
def test_any_value_of_any_key_is_a_case_or_a_case_error(key, value):
    data, override = _with(key, value)
    try:
        case = case_from_dict(data, override)
    except CaseError as err:
        assert err.problems and all(isinstance(reason, str) and reason for _, reason in err.problems)
        return
    # accepted: then everything the run will use is finite and the estimate is computable
    assert math.isfinite(case.run.dt) and case.run.dt > 0
    assert footprint(case).bytes > 0


@pytest.mark.slow  # thousands of examples: in the default suite, not the quick one
@settings(max_examples=1500, **SETTINGS)
@given(which=st.sampled_from(["flexible", "portal"]), data=st.data())
def test_any_value_of_a_wire_or_portal_key_is_a_case_or_a_case_error(which, data):
    import copy

    base, keys = (FLEXIBLE, WIRE_KEYS) if which == "flexible" else (PORTAL, PORTAL_KEYS)
    key, value = data.draw(st.sampled_from(keys)), data.draw(values | st.sampled_from(["start", "end", "linear"]))
    try:
        case = case_from_dict(copy.deepcopy(base), {key: value})
    except CaseError as err:
        assert err.problems and all(isinstance(reason, str) and reason for _, reason in err.problems)
        return
    assert footprint(case).bytes > 0


@pytest.mark.slow  # thousands of examples: in the default suite, not the quick one
@settings(max_examples=1500, **SETTINGS)
@given(data=st.data())
def test_mutated_toml_text_is_a_case_or_a_case_error(tmp_path_factory, data):
    text = VALID
    for _ in range(data.draw(st.integers(1, 4))):
        where = data.draw(st.integers(0, len(text)))
        kind = data.draw(st.sampled_from(["insert", "delete", "replace"]))
        piece = data.draw(st.text(alphabet=st.characters(codec="utf-8"), max_size=5)
                          | st.sampled_from(["[", "]", "=", '"', "\n", ".", "{", "}", "nan", "inf", "-", "e9", "#"]))
        if kind == "insert":
            text = text[:where] + piece + text[where:]
        elif kind == "delete":
            text = text[:where] + text[where + len(piece):]
        else:
            text = text[:where] + piece + text[where + len(piece):]
    path = tmp_path_factory.mktemp("toml") / "case.toml"
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))  # lone surrogates: bytes that are not UTF-8
    with contextlib.suppress(CaseError):
        load_case(path)


@settings(max_examples=500, **SETTINGS)
@given(raw=st.binary(max_size=200))
def test_random_bytes_are_a_case_error(tmp_path_factory, raw):
    path = tmp_path_factory.mktemp("bytes") / "case.toml"
    path.write_bytes(raw)
    with contextlib.suppress(CaseError):
        load_case(path)


SWEEP_KEYS = ["run.speed_kmh", "catenary.span", "catenary.seed", "run.dt", "nope.key", "pantographs.trailing.offset",
              "run.solver", "catenary"]


@pytest.mark.slow  # thousands of examples: in the default suite, not the quick one
@settings(max_examples=1000, **SETTINGS)
@given(sweep=st.dictionaries(st.sampled_from(SWEEP_KEYS), st.lists(values | st.sampled_from([80.0, 120.0]),
                                                                    max_size=3), max_size=3),
       mode=st.sampled_from(["grid", "zip", "both", 3]), replicates=st.sampled_from([1, 2, 0, -1, True, 2.5, "2"]))
def test_any_study_is_a_study_or_a_case_error(sweep, mode, replicates):
    try:
        study = study_from_dict({"base": BASE, "sweep": sweep, "mode": mode, "replicates": replicates})
    except CaseError as err:
        assert err.problems
        return
    assert study.cases and len({item.case_id for item in study.cases}) == len(study.cases)


# a few accepted mutations are run: short line, coarse mesh, coarse step
SHORT = VALID.replace("speed_kmh = 100.0", "speed_kmh = 150.0")


@pytest.mark.slow  # thousands of examples: in the default suite, not the quick one
@settings(max_examples=60, **SETTINGS)
@given(key=st.sampled_from([k for k in NUMERIC_KEYS if not k.startswith(("catenary.point", "run.speed_profile"))]),
       value=st.sampled_from([0.0, 1e-3, 0.5, 2.0, 10.0, 1e3, 1e6, -5.0, 30.0]))
def test_accepted_cases_run_to_finite_statistics_or_a_clear_error(key, value):
    data, override = _with(key, value)
    data["run"]["speed_kmh"] = 150.0
    try:
        case = case_from_dict(data, override)
    except CaseError:
        return
    _ = simulate(case_from_dict(tomllib.loads(VALID))).dataset  # compiled and imported outside the trace
    tracemalloc.start()
    try:
        result = simulate(case)
        _ = result.dataset
    except (CaseError, SimulationDiverged):
        return
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peak <= footprint(case).bytes, (key, value, peak, footprint(case))
    for panto in result.summary["pantographs"]:
        for name in ("mean", "std", "max", "min"):
            assert panto[name] is not None and np.isfinite(panto[name]), (key, value, panto)
        assert abs(panto["mean"]) < 1e6 and 0 <= panto["contact_loss_pct"] <= 100


# --------------------------------------------------------------------------- the Simulator API

CALLS = st.one_of(
    st.tuples(st.just("advance"), st.integers(-3, 400)),
    st.tuples(st.just("until"), st.floats(-1.0, 2.0)),
    st.tuples(st.just("get_state"), st.none()),
    st.tuples(st.just("set_state"), st.sampled_from(["saved", "foreign", "junk"])),
    st.tuples(st.just("set_speed"), values | st.floats(1.0, 80.0)),
    st.tuples(st.just("set_base"), st.tuples(st.sampled_from(["leading", "trailing", "nobody", 3]),
                                             values | st.floats(-0.05, 0.05), st.floats(-0.5, 0.5))),
    st.tuples(st.just("result"), st.none()),
)


@pytest.mark.slow
@settings(max_examples=60, **SETTINGS)
@given(calls=st.lists(CALLS, min_size=1, max_size=12), solver=st.sampled_from(["modal", "direct"]))
def test_any_sequence_of_simulator_calls_is_answered_or_refused_cleanly(calls, solver):
    """Whatever a driving program calls, in whatever order: it is done, or refused with
    TypeError, ValueError or KeyError before anything changes, or the run stops with
    SimulationDiverged; the step stays within the run and the statistics stay finite."""
    from pantosim import Simulator

    case = case_from_dict(tomllib.loads(SHORT), {"run.dt": 1e-3})
    sim, other = Simulator(case, solver=solver), Simulator(case, solver=solver)
    saved = sim.get_state()
    states = {"foreign": other.get_state(), "junk": object()}
    for name, argument in calls:
        before = sim.step
        try:
            if name == "advance":
                sim.advance(steps=argument)
            elif name == "until":
                sim.advance(until=argument)
            elif name == "get_state":
                saved = sim.get_state()
            elif name == "set_state":
                sim.set_state(saved if argument == "saved" else states[argument])
            elif name == "set_speed":
                sim.set_speed(argument)
            elif name == "set_base":
                sim.set_base(*argument)
            else:
                summary = sim.result().summary
                for panto in summary["pantographs"]:
                    assert all(panto[k] is None or np.isfinite(panto[k]) for k in ("mean", "std", "max", "min"))
        except (TypeError, ValueError, KeyError):
            assert sim.step == before  # refused: nothing moved
        except SimulationDiverged:
            return
        assert 0 <= sim.step <= sim.n_steps - 1
