"""Nothing outside our own files is ever touched: a folder, a lock, a staging entry or a cache
file is ours only by its marker or tag, never by its name (issue 18, part 1)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from test_cli import VALID, invoke
from test_faults import write_study

from pantosim import cache
from pantosim._ownership import MARKER, claim, is_ours, write_marker

SPAN_CASE = """
[catenary]
preset = "seed-ac-rigid"
n_spans = 6
[[pantographs]]
preset = "DSA380"
[run]
speed_kmh = 100.0
"""


def snapshot(folder: Path) -> dict[str, bytes | str]:
    """Every entry below ``folder`` (links by their target), to compare before and after."""
    found = {}
    for path in sorted(folder.rglob("*")):
        rel = str(path.relative_to(folder))
        found[rel] = f"-> {os.readlink(path)}" if path.is_symlink() else path.read_bytes() if path.is_file() else "/"
    return found


@pytest.mark.parametrize("ours", [False, True], ids=["new folder", "a study of ours"])
def test_a_planted_lock_link_is_never_followed(tmp_path, ours):
    path = write_study(tmp_path, [40])
    victim = tmp_path / "victim.txt"
    victim.write_text("an engineer's own file")
    out = tmp_path / "s"
    if ours:
        claim(out, "study")
    else:
        out.mkdir()
    (out / ".lock").symlink_to(victim)
    result = invoke("study", path, "--out", out, "--quiet")
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output
    assert victim.read_text() == "an engineer's own file"
    assert (out / ".lock").is_symlink()


def test_a_lock_that_is_a_hard_link_to_another_file_is_refused(tmp_path):
    path = write_study(tmp_path, [40])
    victim = tmp_path / "victim.txt"
    victim.write_text("an engineer's own file")
    out = tmp_path / "s"
    claim(out, "study")
    os.link(victim, out / ".lock")
    result = invoke("study", path, "--out", out, "--quiet")
    assert result.exit_code == 2 and "hard link" in result.output, result.output
    assert victim.read_text() == "an engineer's own file"


def test_study_refuses_a_folder_that_is_not_a_study(tmp_path):
    path = write_study(tmp_path, [40])
    out = tmp_path / "mine"
    out.mkdir()
    (out / "report.html").write_text("my report")
    (out / "study.csv").write_text("a,b\n1,2\n")
    (out / ".notes.999999999.x.part").write_text("hidden, with a dead pid in its name")
    (out / ".data.999999999.y.part").mkdir()
    before = snapshot(out)
    result = invoke("study", path, "--out", out, "--quiet")
    assert result.exit_code == 2 and "not a pantosim study folder" in result.output, result.output
    assert snapshot(out) == before


def test_a_study_of_ours_is_resumed_and_an_empty_folder_taken(tmp_path):
    path = write_study(tmp_path, [40])
    out = tmp_path / "empty"
    out.mkdir()
    assert invoke("study", path, "--out", out, "--quiet").exit_code == 0
    assert is_ours(out, "study")
    again = invoke("study", path, "--out", out, "--quiet")
    assert again.exit_code == 0 and "(1 from an earlier run)" in again.output


def test_the_run_sweep_removes_only_its_own_staging(tmp_case, tmp_path):
    path, out = tmp_case(VALID), tmp_path / "out"
    foreign_file = tmp_path / ".thesis.999999999.draft.part"
    foreign_file.write_text("someone else's file, named like staging")
    foreign_dir = tmp_path / ".out.999999999.mine.part"
    foreign_dir.mkdir()
    (foreign_dir / "data.txt").write_text("not ours: no marker")
    ours = tmp_path / ".out.999999999.dead.part"
    ours.mkdir()
    write_marker(ours, "staging")
    assert invoke("run", path, "--out", out, "--quiet").exit_code == 0
    assert foreign_file.read_text().startswith("someone else's")
    assert (foreign_dir / "data.txt").exists()
    assert not ours.exists()


@pytest.mark.parametrize("marker", [None, "study", "forged"])
def test_a_foreign_summary_does_not_make_a_folder_a_run(tmp_case, tmp_path, marker):
    path, out = tmp_case(VALID), tmp_path / "theirs"
    out.mkdir()
    (out / "summary.json").write_text(json.dumps({"pantographs": [], "run": {}}))
    if marker == "study":
        write_marker(out, "study")
    elif marker == "forged":
        (out / MARKER).write_text(json.dumps({"format": "something-else", "kind": "run", "id": "x"}))
    before = snapshot(out)
    result = invoke("run", path, "--out", out, "--quiet")
    assert result.exit_code == 2 and "not a pantosim run folder" in result.output, result.output
    assert snapshot(out) == before


def test_a_run_folder_of_ours_is_replaced(tmp_case, tmp_path):
    path, out = tmp_case(VALID), tmp_path / "out"
    assert invoke("run", path, "--out", out, "--quiet").exit_code == 0
    assert is_ours(out, "run")
    assert invoke("run", path, "--out", out, "--quiet", "--set", "run.speed_kmh=60").exit_code == 0
    assert json.loads((out / "summary.json").read_text())["run"]["speed_kmh"] == 60


def test_the_cache_prunes_only_its_own_files(tmp_path, monkeypatch):
    monkeypatch.setenv("PANTOSIM_CACHE", str(tmp_path))
    monkeypatch.setattr(cache, "_MEMORY", {})
    mine = tmp_path / "modes-0123456789abcdef0123456789abcdef.npz"  # a name like ours, the user's content
    np.savez(mine, np.ones(10))
    other = tmp_path / "measurements.npz"
    np.savez(other, np.ones(10))
    monkeypatch.setattr(cache, "DISK_LIMIT", 1)  # every file over the limit: prune all it may
    for i in range(3):
        cache.cached(("modes", f"key {i}"), lambda: (np.zeros(1000),))
    assert mine.exists() and other.exists()
    ours = [p for p in tmp_path.glob("*.npz") if p not in (mine, other)]
    assert len(ours) <= 1  # the newest may stay (it is written, then the rest pruned)


def test_a_foreign_file_in_the_cache_is_never_read_as_ours(tmp_path, monkeypatch):
    monkeypatch.setenv("PANTOSIM_CACHE", str(tmp_path))
    monkeypatch.setattr(cache, "_MEMORY", {})
    key = ("modes", "a key")
    computed = cache.cached(key, lambda: (np.arange(3.0),))
    target = cache._path(key)
    np.savez(target, np.full(3, 7.0))  # the same name, no tag: planted
    monkeypatch.setattr(cache, "_MEMORY", {})
    assert np.array_equal(cache.cached(key, lambda: (np.arange(3.0),))[0], computed[0])


def test_span_never_overwrites_a_users_figure(tmp_case, tmp_path):
    path, out = tmp_case(SPAN_CASE), tmp_path / "figures"
    out.mkdir()
    (out / "span_curves.png").write_bytes(b"my own figure")
    result = invoke("span", path, "--speed-kmh", 120, "--out", out)
    assert result.exit_code == 2 and "not a pantosim span folder" in result.output, result.output
    assert (out / "span_curves.png").read_bytes() == b"my own figure"
    fresh = tmp_path / "new"
    assert invoke("span", path, "--speed-kmh", 120, "--out", fresh).exit_code == 0
    assert (fresh / "span_curves.png").stat().st_size > 1000
    assert invoke("span", path, "--speed-kmh", 140, "--out", fresh).exit_code == 0  # ours: replaced


def test_an_output_path_that_is_a_link_is_refused(tmp_case, tmp_path):
    path = tmp_case(VALID)
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    result = invoke("run", path, "--out", link, "--quiet")
    assert result.exit_code == 2 and "symbolic link" in result.output
    assert list(real.iterdir()) == []
