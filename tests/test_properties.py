"""Property-based tests (hypothesis) of case and study parsing: whatever the input, the answer
is a valid case or a CaseError naming the key, never another exception or a hang; and a case
that is accepted runs to finite statistics (or stops with a clear error) within its estimate."""

import contextlib
import math
import tomllib
import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_cli import VALID

from pantosim import CaseError, SimulationDiverged, case_from_dict, load_case, simulate
from pantosim.estimate import footprint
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
]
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
        data["pantographs"][0]["base_motion"] = {"amplitude": 1e-3, "frequency_hz": 2.0}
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
