"""The first hour of a user: ``pantosim init`` writes a case that validates as written, every run
draws forces.png, ``pantosim plot`` redraws a saved run, and ``--quiet`` silences the notes."""

import tomllib

import matplotlib.image
import numpy as np
import pytest
from click.testing import CliRunner

from pantosim import _notes, cache, load_case, presets
from pantosim.cli import main

RIGID = [name for name in presets.names("catenaries") if presets.get("catenaries", name)["type"] == "rigid"]


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.mark.parametrize("catenary", [*RIGID, "EN50318-2002"])
@pytest.mark.parametrize("count", [1, 2, 3])
def test_init_writes_a_case_that_validates_as_written(catenary, count, tmp_path):
    done = invoke("init", "--catenary", catenary, "--pantographs", count)
    assert done.exit_code == 0, done.output
    path = tmp_path / "line.toml"
    path.write_text(done.stdout, encoding="utf-8")
    case = load_case(path)
    preset = presets.get("catenaries", catenary)
    assert case.catenary.type == preset["type"] and case.catenary.span == preset["span"]
    assert case.catenary.citation == preset["citation"]  # the preset's source travels with the case
    assert len(case.pantographs) == count
    offsets = [p.offset for p in case.pantographs]
    assert offsets[0] == 0.0 and all(b < a for a, b in zip(offsets, offsets[1:]))
    commented = [line for line in done.stdout.splitlines() if " = " in line and not line.startswith(("#", "title"))]
    assert commented and all(" # " in line for line in commented)  # every key says what it is
    assert "[m] Distance between" in done.stdout


def test_init_takes_the_pantograph_speed_and_spacing_it_is_given(tmp_path):
    done = invoke("init", "--catenary", "ocr-hu2025-1", "--pantograph", "TSG18F", "--pantographs", 2,
                  "--speed-kmh", 160, "--spacing", 40, "--out", tmp_path / "line.toml")
    assert done.exit_code == 0, done.output
    case = load_case(tmp_path / "line.toml")
    assert [p.preset for p in case.pantographs] == ["TSG18F", "TSG18F"]
    assert [p.offset for p in case.pantographs] == [0.0, -40.0] and case.run.speed_kmh == 160.0
    assert tomllib.loads((tmp_path / "line.toml").read_text())["catenary"]["preset"] == "ocr-hu2025-1"


@pytest.mark.parametrize("args, key", [
    (["--catenary", "no-such-line"], "--catenary"),
    (["--pantograph", "no-such-head"], "--pantograph"),
    (["--pantographs", "50"], "--pantographs"),
])
def test_init_refuses_what_it_cannot_write(args, key):
    done = invoke("init", *args)
    assert done.exit_code == 2 and f"error: {key}: " in done.stderr and "Traceback" not in done.output


def test_init_never_writes_over_a_file(tmp_path):
    target = tmp_path / "mine.toml"
    target.write_text("# the user's own notes\n")
    done = invoke("init", "--out", target)
    assert done.exit_code == 2 and "exists" in done.stderr
    assert target.read_text() == "# the user's own notes\n"


SMALL = """
title = "small"
[catenary]
preset = "seed-ac-rigid"
n_spans = 4
element_length = 0.4
[[catenary.sections]]
start = 0.0
[[catenary.sections]]
start = 24.0
[[pantographs]]
preset = "DSA380"
[run]
speed_kmh = 100.0
dt = 5e-4
skip_spans = 1
zones = [{ name = "middle", start = 20.0, end = 30.0 }]
"""


def _picture_size(path):
    """(width, height) and the number of distinct grey levels of a PNG."""
    pixels = matplotlib.image.imread(path)
    grey = np.round(pixels[..., :3].mean(axis=-1) * 255)
    return (pixels.shape[1], pixels.shape[0]), len(np.unique(grey))


def test_every_run_draws_its_forces_and_plot_redraws_them(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case.toml").write_text(SMALL)
    assert invoke("run", "case.toml", "--out", "run", "--quiet").exit_code == 0
    size, shades = _picture_size(tmp_path / "run" / "forces.png")
    assert size[0] > 500 and shades > 20  # a drawn figure, not a blank canvas
    again = invoke("plot", "run")
    assert again.exit_code == 0 and (tmp_path / "run-forces.png").stat().st_size > 10_000
    other = invoke("plot", "run", "--var", "head_displacement", "--var", "support_uplift_max", "--out", "more.png")
    assert other.exit_code == 0 and _picture_size(tmp_path / "more.png")[1] > 20
    assert invoke("plot", "run").exit_code == 2  # run-forces.png exists now
    assert invoke("plot", "run", "--overwrite").exit_code == 0
    indexed = invoke("plot", "run", "--var", "contact_force_by_section", "--var", "row_force", "--var", "speed",
                     "--out", "indexed.png")
    assert indexed.exit_code == 0, indexed.output  # a line per section, per row
    unknown = invoke("plot", "run", "--var", "no_such_variable")
    assert unknown.exit_code == 2 and "did not keep no_such_variable" in unknown.stderr


def test_no_plot_leaves_the_picture_out(tmp_path):
    (tmp_path / "case.toml").write_text(SMALL)
    done = invoke("run", tmp_path / "case.toml", "--out", tmp_path / "run", "--quiet", "--no-plot")
    assert done.exit_code == 0 and not (tmp_path / "run" / "forces.png").exists()
    assert (tmp_path / "run" / "summary.json").exists()


def test_a_slow_setup_says_what_it_computed_unless_quiet(tmp_path, monkeypatch):
    (tmp_path / "case.toml").write_text(SMALL)
    monkeypatch.setattr(_notes, "SLOW_SECONDS", -1.0)  # every computation counts as slow here
    for quiet in (False, True):
        monkeypatch.setenv("PANTOSIM_CACHE", str(tmp_path / f"cache-{quiet}"))
        cache._MEMORY.clear()
        flags = ["--quiet"] if quiet else []
        done = invoke("run", tmp_path / "case.toml", "--out", tmp_path / f"run-{quiet}", *flags)
        assert done.exit_code == 0, done.output
        said = "note: computed the modes up to 150 Hz" in done.stderr
        assert said == ("later runs read it from the cache" in done.stderr)
        assert said != quiet, done.stderr


@pytest.mark.parametrize("args, option", [
    (["--speed-kmh", "0.001"], "--speed-kmh"),  # below the slowest moving train
    (["--pantographs", "2", "--spacing", "1e9"], "--spacing"),
    (["--pantographs", "2", "--spacing", "0.1"], "--spacing"),
])
def test_init_refuses_an_option_whose_case_would_not_validate(args, option):
    done = invoke("init", *args)
    assert done.exit_code == 2 and done.stdout == ""
    assert f"error: {option}: the case it would write is refused" in done.stderr
