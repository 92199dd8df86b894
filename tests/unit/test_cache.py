"""The cache of modes: a fresh process reads them from disk, damaged files are recomputed."""

import os

import numpy as np
import pytest
from conftest import single_span

from pantosim import cache, modes
from pantosim.catenary import build_catenary
from pantosim.catenary.rigid import RigidCatenary


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setenv("PANTOSIM_CACHE", str(tmp_path))
    monkeypatch.setattr(cache, "_MEMORY", {})  # as in a fresh process
    return tmp_path


def _model(**catenary):
    return build_catenary(RigidCatenary(**single_span(n_spans=3, **catenary)))


def _no_eigensolver(*args):
    raise AssertionError("the eigensolver ran although the modes were on disk")


def test_second_process_reads_modes_from_disk(folder, monkeypatch):
    first = modes.catenary_modes(_model(), cutoff_hz=200.0)
    assert len(list(folder.glob("modes-*.npz"))) == 1
    monkeypatch.setattr(cache, "_MEMORY", {})
    monkeypatch.setattr(modes, "_compute", _no_eigensolver)
    second = modes.catenary_modes(_model(), cutoff_hz=200.0)
    assert all(np.array_equal(a, b) for a, b in zip(first, second))


def test_other_matrices_or_cutoff_are_not_confused(folder, monkeypatch):
    modes.catenary_modes(_model(), cutoff_hz=200.0)
    stiffer = modes.catenary_modes(_model(bending_stiffness=2e5), cutoff_hz=200.0)
    lower = modes.catenary_modes(_model(), cutoff_hz=100.0)
    assert len(list(folder.glob("modes-*.npz"))) == 3
    assert lower[0].max() <= 100.0 < stiffer[0].max()


def test_damaged_file_is_recomputed_and_replaced(folder, monkeypatch):
    reference = modes.catenary_modes(_model(), cutoff_hz=200.0)
    (path,) = folder.glob("modes-*.npz")
    path.write_bytes(b"not an npz file")
    monkeypatch.setattr(cache, "_MEMORY", {})
    again = modes.catenary_modes(_model(), cutoff_hz=200.0)
    assert np.array_equal(again[0], reference[0])
    with np.load(path) as data:  # rewritten, readable
        assert np.array_equal(data["arr_0"], reference[0])


def test_disk_cache_can_be_switched_off(tmp_path, monkeypatch):
    monkeypatch.setenv("PANTOSIM_CACHE", "off")
    monkeypatch.setattr(cache, "_MEMORY", {})
    monkeypatch.chdir(tmp_path)
    modes.catenary_modes(_model(), cutoff_hz=200.0)
    assert cache.cache_dir() is None
    assert not list(tmp_path.rglob("*.npz"))


def test_disk_cache_keeps_the_most_recent_files_within_its_limit(folder, monkeypatch):
    modes.catenary_modes(_model(), cutoff_hz=200.0)
    (first,) = folder.glob("modes-*.npz")
    monkeypatch.setattr(cache, "DISK_LIMIT", int(1.5 * first.stat().st_size))  # room for one file
    os.utime(first, (1.0, 1.0))  # long unused
    modes.catenary_modes(_model(bending_stiffness=2e5), cutoff_hz=200.0)
    remaining = list(folder.glob("modes-*.npz"))
    assert len(remaining) == 1 and remaining[0] != first


def _replant(path, change):
    """Rewrite one of our cache files with its arrays changed by ``change``, tag kept (a
    poisoned file that passes every check of form)."""
    with np.load(path) as data:
        arrays = [data[f"arr_{i}"] for i in range(len(data.files) - 1)]
        tag = data[cache.TAG]
    with open(path, "wb") as handle:
        np.savez(handle, *change(arrays), **{cache.TAG: tag})


@pytest.mark.parametrize("poison", ["halved frequencies", "scaled shapes", "swapped shapes"])
def test_poisoned_modes_on_disk_are_recomputed(folder, monkeypatch, poison):
    first = modes.catenary_modes(_model(), cutoff_hz=200.0)
    (path,) = folder.glob("modes-*.npz")
    changes = {"halved frequencies": lambda a: [a[0] / 2, a[1]],
               "scaled shapes": lambda a: [a[0], 1.5 * a[1]],
               "swapped shapes": lambda a: [a[0], a[1][:, ::-1]]}
    _replant(path, changes[poison])
    monkeypatch.setattr(cache, "_MEMORY", {})
    second = modes.catenary_modes(_model(), cutoff_hz=200.0)
    assert all(np.array_equal(a, b) for a, b in zip(first, second))
    monkeypatch.setattr(cache, "_MEMORY", {})
    monkeypatch.setattr(modes, "_compute", _no_eigensolver)  # the file was rewritten whole
    assert all(np.array_equal(a, b) for a, b in zip(first, modes.catenary_modes(_model(), cutoff_hz=200.0)))


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 not a zip", b"\x00" * 4096])
def test_a_malformed_cache_file_is_recomputed_on_the_next_run(folder, monkeypatch, content):
    first = modes.catenary_modes(_model(), cutoff_hz=200.0)
    (path,) = folder.glob("modes-*.npz")
    path.write_bytes(content)
    for _ in range(2):  # once recomputed, and then read as it was rewritten
        monkeypatch.setattr(cache, "_MEMORY", {})
        assert all(np.array_equal(a, b) for a, b in zip(first, modes.catenary_modes(_model(), cutoff_hz=200.0)))
