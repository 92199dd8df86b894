"""Shared helpers: small cases built in code, so that each test states its setting."""

from __future__ import annotations

import atexit
import copy
import os
import shutil
import tempfile
from pathlib import Path

import pytest

from pantosim import case_from_dict

# the disk cache of modes goes to a folder of this test session, never the user's; the
# session's subprocesses (which import this file too) inherit the folder
if "PANTOSIM_TEST_SESSION_CACHE" not in os.environ:
    _folder = tempfile.mkdtemp(prefix="pantosim-cache-")
    os.environ["PANTOSIM_CACHE"] = os.environ["PANTOSIM_TEST_SESSION_CACHE"] = _folder
    atexit.register(shutil.rmtree, _folder, ignore_errors=True)

TESTS = Path(__file__).resolve().parent  # this folder, importable as the tests' helpers
ROOT = TESTS.parent  # the repository
EXAMPLES = ROOT / "examples"

# a small valid case file: two DSA380 on four spans of the seed-ac-rigid bar, one probe
VALID = """
title = "small"
[catenary]
preset = "seed-ac-rigid"
n_spans = 4
element_length = 0.4

[[pantographs]]
preset = "DSA380"
uplift = { static = 90.0, aero = 0.00097 }

[[pantographs]]
preset = "DSA380"
offset = -9.0
uplift = { static = 90.0 }

[run]
speed_kmh = 100.0
dt = 5e-4
skip_spans = 1
probes = [16.0]
"""


BAR = {"bending_stiffness": 1.7e5, "mass_per_length": 8.1}  # ocr-hu2025-1 bar


def beside(path) -> Path:
    """A new folder next to a file (an FMU in a test's own temporary folder) to unzip it into:
    fmpy's extract() without one makes a folder in the system's temp and leaves it there."""
    return Path(tempfile.mkdtemp(prefix="unzipped-", dir=Path(path).parent))


def single_span(**catenary):
    """One simply supported (pinned–pinned) span of the ocr-hu2025-1 bar, no gravity or damping."""
    base = {"type": "rigid", "span": 8.0, "n_spans": 1, **BAR, "element_length": 0.1, "ends": "pinned",
            "gravity": False, "suspension": {"mass": 0.0, "stiffness": 1e7}}
    base.update(catenary)
    return base


def make_case(catenary: dict, pantographs: list[dict], run: dict, contact: dict | None = None):
    data = {"catenary": copy.deepcopy(catenary), "pantographs": copy.deepcopy(pantographs),
            "run": copy.deepcopy(run)}
    if contact is not None:
        data["contact"] = contact
    return case_from_dict(data)


@pytest.fixture
def tmp_case(tmp_path):
    """Write TOML text to a case file and return its path."""

    def write(text: str, name: str = "case.toml"):
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return write
