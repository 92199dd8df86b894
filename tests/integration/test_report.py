"""A study's figures and report: self-contained HTML that a headless browser renders with figures."""

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from test_study import _base_dict

from pantosim.paper import paper_agreement, paper_verdict
from pantosim.study import run_study, study_from_dict
from pantosim.study.finish import finish_study

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    study = study_from_dict({"title": "report test", "base": _base_dict(),
                             "sweep": {"run.speed_kmh": [60, 140], "catenary.span": [6.0, 8.0]}})
    outcome = run_study(study, out, workers=2)
    return out, finish_study(outcome, with_paper=True)


def test_outputs_are_written(finished):
    out, result = finished
    for name in ("histories", "boxplots", "quality_map", "span_curves"):
        assert (out / f"{name}.png").stat().st_size > 5000 and (out / f"{name}.svg").exists()
    assert set(result["recommendation"]) == {60.0, 140.0}
    assert "founding paper" in result["table"]


def test_report_is_self_contained(finished):
    out, _ = finished
    text = (out / "report.html").read_text(encoding="utf-8")
    assert len(re.findall(r'<img [^>]*src="data:image/png;base64,', text)) == 4
    assert not re.search(r'(src|href)="(?!data:)', text)  # nothing fetched from elsewhere
    assert "Span recommendation" in text and "leading" in text


def test_paper_agreement():
    def verdict(spans):
        return {"acceptable_spans": spans, "longest_span": max(spans) if spans else None}

    assert paper_agreement(60, verdict([6.0, 8.0, 10.0])) == "yes"
    assert paper_agreement(120, verdict([6.0, 8.0])) == "yes"
    assert paper_agreement(120, verdict([6.0, 8.0, 10.0])) == "NO"  # the paper excludes 10 m here
    assert paper_agreement(120, verdict([6.0])) == "NO"  # and recommends 8 m
    assert paper_agreement(200, verdict([])) == "—"


def test_paper_bands():
    assert paper_verdict(60) == "8 or 10 m below 80 km/h"
    assert paper_verdict(120) == "6 or 8 m for 80–140 km/h"
    assert "no recommendation" in paper_verdict(200)


@pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"), reason="chromium is not installed here")
def test_report_renders_with_figures_in_headless_chromium(finished, tmp_path):
    assert CHROMIUM, "CI must install Debian's chromium (see .ci/run)"
    out, _ = finished
    shot = tmp_path / "report.png"
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--hide-scrollbars", "--window-size=1200,4000"]
    subprocess.run([CHROMIUM, *flags, f"--screenshot={shot}", (out / "report.html").as_uri()],
                   check=True, capture_output=True, timeout=120)
    dom = subprocess.run([CHROMIUM, *flags, "--dump-dom", (out / "report.html").as_uri()],
                         check=True, capture_output=True, text=True, timeout=120).stdout
    assert dom.count("<img") == 4
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)[..., :3]
    blue = np.array([0x1F, 0x77, 0xB4]) / 255  # matplotlib's first line colour: the plotted forces
    assert (np.abs(pixels - blue).max(axis=-1) < 0.08).sum() > 500
    assert Path(shot).stat().st_size > 50_000


def test_packaged_paper_case_is_the_example():
    root = ROOT
    packaged = root / "src" / "pantosim" / "data"
    assert (packaged / "paper_case.toml").read_text() == (root / "examples" / "paper.toml").read_text()
    study = (root / "examples" / "paper_study.toml").read_text().replace('"paper.toml"', '"paper_case.toml"')
    assert study == (packaged / "paper_study.toml").read_text()
