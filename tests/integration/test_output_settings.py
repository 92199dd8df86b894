"""Every documented ``[output]`` setting through the command line and through a study: the run
finishes, its files are saved and read back (issue 18, part 2)."""

from __future__ import annotations

import csv
import json

import pytest
from test_cli import VALID, invoke

from pantosim.case import OUTPUT_VARIABLES

PER_PANTOGRAPH = ("position", "contact_force", "contact_force_filtered", "head_displacement", "wire_height")
SETTINGS = [
    {"histories": "none"},
    {"histories": "full"},
    {"decimate": 7},
    {"variables": ["contact_force", "position"]},  # docs/cases.md's example
    {"variables": []},
    {"histories": "full", "decimate": 3, "variables": ["probe_displacement", "speed"]},
    *({"variables": [name]} for name in OUTPUT_VARIABLES),
]


def _toml(setting: dict) -> str:
    return "\n[output]\n" + "\n".join(f"{key} = {json.dumps(value)}" for key, value in setting.items()) + "\n"


def _ids(setting):
    return ",".join(f"{k}={v}" for k, v in setting.items())


@pytest.mark.parametrize("setting", SETTINGS, ids=_ids)
def test_every_output_setting_runs_saves_and_reopens_from_the_command_line(tmp_case, tmp_path, setting):
    path, out = tmp_case(VALID + _toml(setting)), tmp_path / "out"  # VALID has a probe
    result = invoke("run", path, "--out", out, "--quiet")
    assert result.exit_code == 0 and "Traceback" not in result.output, result.output
    assert f"results written to {out}/" in result.output
    reopened = invoke("summary", out, "--json")
    assert reopened.exit_code == 0, reopened.output
    assert len(json.loads(reopened.stdout)["pantographs"]) == 2
    if setting.get("histories") == "none":
        assert not (out / "result.nc").exists() and not (out / "timeseries.csv").exists()
        return
    with open(out / "timeseries.csv", newline="") as handle:
        header = next(csv.reader(handle))
    kept = setting.get("variables", OUTPUT_VARIABLES)
    expected = ["time_s"] + [c for c in header if c != "time_s"]
    assert header == expected
    for name in PER_PANTOGRAPH:
        assert any(c.startswith(f"{name}_leading_") for c in header) == (name in kept), (name, header)
    assert any(c.startswith("probe_displacement_") for c in header) == ("probe_displacement" in kept)


@pytest.mark.parametrize("setting", [{"histories": "none"}, {"variables": ["contact_force", "position"]},
                                     {"variables": ["contact_force_filtered"], "decimate": 5}, {"variables": []}],
                         ids=_ids)
def test_every_output_setting_runs_through_a_study(tmp_path, setting):
    (tmp_path / "base.toml").write_text(VALID + _toml(setting))
    study = tmp_path / "study.toml"
    study.write_text('base = "base.toml"\n[sweep]\n"run.speed_kmh" = [60, 80]\n')
    out = tmp_path / "out"
    result = invoke("study", study, "--out", out, "--quiet")
    assert result.exit_code == 0 and "Traceback" not in result.output, result.output
    assert "2 of 2 cases finished" in result.output
    with open(out / "study.csv", newline="") as handle:
        assert len(list(csv.DictReader(handle))) == 4  # two cases, two pantographs
    assert (out / "report.html").exists()
    again = invoke("study", study, "--out", out, "--quiet")  # a resume finds both finished and intact
    assert again.exit_code == 0 and "(2 from an earlier run)" in again.output, again.output


def test_a_run_writes_its_picture_listed_and_checked_with_its_files(tmp_case, tmp_path):
    path, out = tmp_case(VALID), tmp_path / "out"
    assert invoke("run", path, "--out", out, "--quiet").exit_code == 0
    picture = out / "forces.png"
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and picture.stat().st_size > 10_000
    summary = json.loads((out / "summary.json").read_text())
    assert "forces.png" in summary["files"]
    picture.write_bytes(b"not the picture")  # damaged: the run folder no longer checks out
    assert invoke("summary", out).exit_code == 2
    thin = tmp_case(VALID + _toml({"variables": ["contact_force"]}), name="thin.toml")
    assert invoke("run", thin, "--out", tmp_path / "thin", "--quiet").exit_code == 0
    assert not (tmp_path / "thin" / "forces.png").exists()  # what it draws was not kept
