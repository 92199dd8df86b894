"""The command line: runs, outputs, and a clear error (exit 2, file, key, reason) for bad input."""

import json

import pytest
import xarray as xr
from click.testing import CliRunner
from conftest import VALID

from pantosim.cli import main


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_run_writes_outputs_and_prints_statistics(tmp_case, tmp_path):
    out = tmp_path / "out"
    result = invoke("run", tmp_case(VALID), "--out", out, "--quiet")
    assert result.exit_code == 0, result.output
    assert "leading" in result.output and "trailing" in result.output
    summary = json.loads((out / "summary.json").read_text())
    assert [p["name"] for p in summary["pantographs"]] == ["leading", "trailing"]
    for key in ("mean", "std", "stat_max", "stat_min", "max", "min", "contact_loss_pct"):
        assert isinstance(summary["pantographs"][0][key], float)
    assert set(summary["run"]) >= {"steps", "dt", "simulated_time_s", "wall_time_s", "solver", "version"}
    with xr.open_dataset(out / "result.nc") as ds:
        assert ds.contact_force.dims == ("pantograph", "time")
        assert ds.contact_force.attrs["units"] == "N"
        assert list(ds.probe.values) == [16.0]
        assert ds.position.sel(pantograph="trailing")[0] == pytest.approx(0.0)
        assert json.loads(ds.attrs["case_json"])["run"]["speed_kmh"] == 100.0
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert header.startswith("time_s,position_leading_m,contact_force_leading_N")


def test_set_overrides_a_key(tmp_case, tmp_path):
    result = invoke("run", tmp_case(VALID), "--out", tmp_path / "o", "--quiet", "--set", "run.speed_kmh=60",
                    "--set", "pantographs.trailing.offset=-12")
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["run"]["speed_kmh"] == 60.0


def test_modes_json(tmp_case):
    result = invoke("modes", tmp_case(VALID), "--count", "3", "--json")
    assert result.exit_code == 0, result.output
    freqs = json.loads(result.stdout)["frequencies_hz"]
    assert len(freqs) == 3 and freqs == sorted(freqs) and freqs[0] > 0


def test_presets_list_and_show():
    listing = invoke("presets")
    assert listing.exit_code == 0 and "DSA380" in listing.output and "seed-ac-rigid" in listing.output
    shown = invoke("presets", "ocr-hu2025-1")
    assert shown.exit_code == 0 and "Engineering Structures 343" in shown.output


def replace(old, new):
    assert old in VALID
    return VALID.replace(old, new, 1)


BAD = {
    "typo": (replace("n_spans = 4", "n_span = 4"), "catenary.n_span", "unknown key"),
    "missing": (replace("speed_kmh = 100.0", ""), "run.speed_kmh", "missing"),
    "negative mass": (replace('preset = "DSA380"\nuplift', 'preset = "DSA380"\nmasses = [-7.0, 6.0, 5.8]\nuplift'),
                      "pantographs.leading.masses[0]", "greater than 0"),
    "wrong type": (replace("n_spans = 4", 'n_spans = "four"'), "catenary.n_spans", "integer"),
    "unknown preset": (replace('preset = "seed-ac-rigid"', 'preset = "nope"'), "catenary.preset", "available"),
    "element too long": (replace("element_length = 0.4", "element_length = 9.0"), "catenary.element_length",
                         "longer than the span"),
    "train longer than line": (replace("offset = -9.0", "offset = -40.0"), "pantographs.trailing.offset",
                               "more than the line"),
    "probe off the line": (replace("probes = [16.0]", "probes = [99.0]"), "run.probes[0]", "outside the line"),
    "start before line": (replace("skip_spans = 1", "skip_spans = 1\nstart = 2.0"), "run.start", "before the line"),
    "end before start": (replace("skip_spans = 1", "skip_spans = 1\nstart = 20.0\nend = 15.0"), "run.end",
                         "must lie beyond start"),
    "no window": (replace("skip_spans = 1", "skip_spans = 2"), "run.skip_spans", "no analysis window"),
    "bad end condition": (replace("n_spans = 4", 'n_spans = 4\nends = "hinged"'), "catenary.ends", "free"),
    "chain lengths": (replace('preset = "DSA380"\nuplift', 'preset = "DSA380"\ndampings = [1.0]\nuplift'),
                      "pantographs.leading", "equal"),
    "deviations count": (replace("n_spans = 4", "n_spans = 4\nsupport_height_deviations = [0.0, 0.0]"),
                         "catenary.support_height_deviations", "one value per support"),
    "duplicate names": (replace("offset = -9.0", 'offset = -9.0\nname = "leading"'), "pantographs[1].name",
                        "used twice"),
    "hht alpha": (replace("dt = 5e-4", 'dt = 5e-4\nintegrator = "hht"\nhht_alpha = -0.5'), "run.hht_alpha",
                  "greater than or equal"),
    "hht alpha with newmark": (replace("dt = 5e-4", "dt = 5e-4\nhht_alpha = -0.1"), "run.hht_alpha",
                               "integrator is 'newmark'"),
    "misspelt key": (replace("n_spans = 4", "n_spans = 4\nbending_stifness = 1e5"), "catenary.bending_stifness",
                     "did you mean bending_stiffness?"),
    "duplicate probes": (replace("probes = [16.0]", "probes = [16.0, 8.0, 16.0]"), "run.probes[2]", "given twice"),
    "heads too close": (replace("offset = -9.0", "offset = -0.3"), "pantographs.leading.offset",
                        "their heads need at least 0.6 m"),
    "negative uplift": (replace("static = 90.0 }", "static = -90.0 }"), "pantographs.trailing.uplift.static",
                        "greater than 0"),
    "negative aero": (replace("aero = 0.00097", "aero = -0.01"), "pantographs.leading.uplift.aero",
                      "greater than or equal to 0"),
    "speed and profile": (replace("speed_kmh = 100.0", "speed_kmh = 100.0\nspeed_profile = [[0.0, 80.0]]"),
                          "run.speed_kmh", "not both"),
    "profile not increasing": (replace("speed_kmh = 100.0", "speed_profile = [[10.0, 80.0], [5.0, 90.0]]"),
                               "run.speed_profile", "increase strictly"),
    "half a harmonic": (replace("offset = -9.0", "offset = -9.0\nbase_motion = { amplitude = 1e-3 }"),
                        "pantographs.trailing.base_motion", "needs both amplitude and frequency_hz"),
    "cut-off below the first mode": (VALID.replace('preset = "DSA380"', 'model = "force"').replace(
        "dt = 5e-4", "dt = 5e-4\nmode_cutoff_hz = 0.01"), "run.mode_cutoff_hz", "no catenary mode lies below"),
    "cut-off below the contact frequency": (replace("dt = 5e-4", "dt = 5e-4\nmode_cutoff_hz = 10"),
                                            "run.mode_cutoff_hz", "the modal solver cannot follow the contact"),
    "unknown catenary type": (replace('preset = "seed-ac-rigid"', 'preset = "seed-ac-rigid"\ntype = "flexi"'),
                              "catenary", "unknown type 'flexi'"),
    "not toml": (VALID + "\n[run\n", None, "not valid TOML"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_input_is_rejected_with_file_key_and_reason(name, tmp_case):
    text, key, reason = BAD[name]
    path = tmp_case(text)
    result = invoke("run", path, "--quiet", "--out", path.parent / "out")
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert str(path) in result.output
    if key:
        assert f": {key}:" in result.output
    assert reason in result.output
    assert not (path.parent / "out").exists()  # nothing half-written


def test_every_problem_is_reported_at_once(tmp_case):
    text = replace("n_spans = 4", "n_spans = 0\nbending_stifness = 1e5")
    text = text.replace("static = 90.0 }", "static = -1.0 }").replace("dt = 5e-4", "dt = -5e-4")
    path = tmp_case(text)
    result = invoke("run", path, "--quiet")
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.startswith(str(path))]
    keys = [line.removeprefix(f"{path}: ").split(":")[0] for line in lines]
    assert sorted(keys) == sorted(["catenary.n_spans", "catenary.bending_stifness",
                                   "pantographs.trailing.uplift.static", "run.dt"]), result.output
    assert "4 problems" in result.output
    assert "required key is missing" not in result.output  # the misspelt key is not also "missing"


def test_missing_file_and_bad_override(tmp_path, tmp_case):
    missing = invoke("run", tmp_path / "absent.toml", "--quiet")
    assert missing.exit_code == 2 and "absent.toml" in missing.output and "cannot read" in missing.output
    bad = invoke("modes", tmp_case(VALID), "--set", "run.speed_kmh")
    assert bad.exit_code == 2 and "--set" in bad.output
    unknown = invoke("modes", tmp_case(VALID), "--set", "catenary.spn=3")
    assert unknown.exit_code == 2 and "catenary.spn" in unknown.output and "unknown key" in unknown.output


def test_diverging_run_says_when_and_where(tmp_case):
    # suspensions of 1 N/m let the pantographs push the bar up by metres: a run away, though
    # every number stays finite; the run must stop and say so, not write absurd statistics
    soft = VALID.replace('preset = "seed-ac-rigid"', 'preset = "seed-ac-rigid"\nsuspension = { stiffness = 1.0 }')
    result = invoke("run", tmp_case(soft), "--quiet")
    assert result.exit_code == 3, result.output
    assert "diverged at t =" in result.output and "x =" in result.output
    assert "Traceback" not in result.output


def test_zones_show_in_the_table_and_the_summary(tmp_case, tmp_path):
    zone = 'zones = [{ name = "second span", start = 8.0, end = 16.0 }]'
    text = VALID.replace("probes = [16.0]", f"probes = [16.0]\n{zone}")
    out = tmp_path / "out"
    result = invoke("run", tmp_case(text), "--out", out, "--quiet")
    assert result.exit_code == 0, result.output
    assert "zone second span [8, 16] m" in result.output
    zones = json.loads((out / "summary.json").read_text())["zones"]
    assert [z["name"] for z in zones] == ["second span"]
    assert {p["name"] for p in zones[0]["pantographs"]} == {"leading", "trailing"}


def test_a_cold_eigensolution_is_announced_not_silent(tmp_case, monkeypatch):
    monkeypatch.setenv("PANTOSIM_CACHE", "off")
    from pantosim import _notes, cache

    monkeypatch.setattr(cache, "_MEMORY", {})
    monkeypatch.setattr(_notes, "SLOW_SECONDS", 0.0)  # this machine may be quicker than a second
    path = tmp_case(replace("n_spans = 4", "n_spans = 40"))  # 1 602 DOFs
    result = invoke("modes", path, "--count", "3")
    assert result.exit_code == 0, result.output
    assert "note: computed the 3 modes of a model of 1602 DOFs in" in result.stderr
    assert "(the disk cache is off)" in result.stderr
    assert "   1 " in result.stdout  # the frequencies themselves stay on stdout


def test_on_a_terminal_a_note_of_work_under_way_spins_until_the_next(capsys, monkeypatch):
    import logging
    import sys
    import time

    from pantosim.cli import _Notes

    notes = _Notes()
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    notes.emit(logging.makeLogRecord({"msg": "computing the modes ..."}))
    time.sleep(0.6)
    notes.emit(logging.makeLogRecord({"msg": "computed the modes in 0.6 s"}))
    shown = capsys.readouterr().err
    frames = shown.split("\r")
    assert len(frames) >= 3 and all(f.startswith("note: computing the modes ...") for f in frames[1:-1])
    assert shown.endswith("\nnote: computed the modes in 0.6 s\n")  # the spinning line ended first
    notes.stop_spinning()  # nothing spins now: nothing more is written
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("args", [
    ["span", "examples/paper.toml", "--speed-kmh", "nan"],
    ["span", "examples/paper.toml", "--speed-kmh", "5000"],
    ["check", "examples/paper.toml", "--tolerance", "nan"],
    ["init", "--spacing", "nan", "--pantographs", "2"],
    ["init", "--speed-kmh", "inf"],
])
def test_a_number_option_that_is_not_finite_or_out_of_range_is_refused(args):
    done = invoke(*args)
    assert done.exit_code == 2 and "Invalid value for" in done.stderr and "Traceback" not in done.output
