"""``pantosim check``: the case rerun with half the element length, half dt and twice the
cut-off, each statistic's change against the run's own, and a verdict (issue 18, part 7)."""

from __future__ import annotations

import json

import pytest
from conftest import EXAMPLES
from test_cli import VALID, invoke, replace

from pantosim import load_case, simulate
from pantosim.convergence import COMPARED, refinements, relative_change


def test_check_reports_each_refinements_changes_as_the_runs_themselves_give_them(tmp_case):
    path = tmp_case(VALID)
    result = invoke("check", path, "--json", "--tolerance", "0.05")
    report = json.loads(result.stdout)
    assert set(report) == {"converged", "tolerance", "variations"} and report["tolerance"] == 0.05
    assert [v["what"] for v in report["variations"]] == ["element_length", "dt", "mode_cutoff_hz"]
    case = load_case(path)
    base = simulate(case).summary["pantographs"]
    for variation in report["variations"]:
        overrides = {"element_length": {"catenary.element_length": variation["to"]}, "dt": {"run.dt": variation["to"]},
                     "mode_cutoff_hz": {"run.mode_cutoff_hz": variation["to"]}}[variation["what"]]
        assert variation["to"] == pytest.approx(variation["from"] * (2.0 if variation["what"] == "mode_cutoff_hz"
                                                                     else 0.5))
        refined = simulate(load_case(path, overrides), solver="modal").summary["pantographs"]
        for panto, old, new in zip(variation["pantographs"], base, refined):
            assert panto["name"] == old["name"]
            for key in COMPARED:
                assert panto[key] == pytest.approx((new[key] - old[key]) / old[key], abs=1e-12)
    changes = [abs(p[k]) for v in report["variations"] for p in v["pantographs"] for k in COMPARED]
    assert report["converged"] == (max(changes) <= 0.05)
    assert result.exit_code == (0 if report["converged"] else 1)


def test_check_says_not_converged_with_exit_1_and_a_table(tmp_case):
    path = tmp_case(replace("dt = 5e-4", "dt = 2e-3"))  # coarse: dt changes the statistics by more than 1e-6
    result = invoke("check", path, "--tolerance", "1e-6")
    assert result.exit_code == 1, result.output
    assert "NOT converged" in result.stdout and "the run is NOT converged" in result.stdout


def test_every_element_length_of_a_line_is_refined():
    from conftest import BAR, make_case

    sections = {"type": "rigid", "span": 8.0, **BAR, "element_length": 0.4, "suspension": {"stiffness": 1e7},
                "sections": [{"start": 0.0, "n_spans": 3}, {"start": 16.0, "n_spans": 3, "element_length": 0.2}]}
    case = make_case(sections, [{"name": "p", "model": "force", "uplift": {"static": 100.0}}],
                     {"speed_kmh": 80.0, "dt": 1e-3, "skip_spans": 0})
    (what, old, new, overrides), *_ = refinements(case, "direct")
    assert (what, old, new) == ("element_length", 0.4, 0.2)
    assert overrides == {"catenary.element_length": 0.2, "catenary.sections.1.element_length": 0.1}
    assert [r[0] for r in refinements(case, "direct")] == ["element_length", "dt"]  # no cut-off: direct


def test_portal_refines_each_stretch():
    import tomllib

    from pantosim import case_from_dict

    data = tomllib.loads((EXAMPLES / "portal.toml").read_text())
    overrides = refinements(case_from_dict(data), "direct")[0][3]
    assert set(overrides) == {"catenary.flexible.element_length", "catenary.rigid.element_length",
                              "catenary.transition.element_length"}


@pytest.mark.parametrize(("old", "new", "change"), [(100.0, 101.0, 0.01), (0.0, 0.0, 0.0), (0.0, 1.0, None),
                                                    (None, 1.0, None), (-20.0, -10.0, -0.5)])
def test_relative_change(old, new, change):
    assert relative_change(old, new) == (pytest.approx(change) if change is not None else None)
