"""Our own output files read back: ``summary.json`` validated by a schema (its types, and file
names that stay inside their folder), read with a bound, so that a damaged, foreign or planted
summary gives a clear error and never a traceback or a read of a device."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, ValidationError

from ._reading import read_regular
from .errors import CaseError

SUMMARY_BYTES = 64 * 2**20  # a summary of 1e4 sections' zones is a few MB
Stat = float | None
# a file beside summary.json: a plain name, no folder part, not hidden
FileName = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,127}$")]
Digest = Annotated[str, StringConstraints(pattern=r"^[0-9a-f]{64}$")]


class _Loose(BaseModel):
    model_config = ConfigDict(extra="allow", strict=True)  # what we wrote may hold more; what we read is typed


class SavedStatistics(_Loose):
    name: str = Field(min_length=1)
    mean: Stat
    std: Stat
    stat_max: Stat
    stat_min: Stat
    max: Stat
    min: Stat
    contact_loss_pct: Stat


class SavedZone(_Loose):
    name: str
    start: float
    end: float
    pantographs: list[SavedStatistics]


class SavedRun(_Loose):
    steps: int
    dt: float
    simulated_time_s: float
    wall_time_s: float
    solver: str


class SavedSummary(_Loose):
    title: str = ""
    case_id: str = ""
    pantographs: list[SavedStatistics] = Field(min_length=1)
    zones: list[SavedZone] = []
    support_uplift_max: float | None
    run: SavedRun
    files: dict[FileName, Digest] = {}


def read_summary(path: Path) -> dict:
    """The summary.json at ``path``, checked against the schema (CaseError naming its folder)."""
    folder = str(path.parent)
    try:
        data = json.loads(read_regular(path, SUMMARY_BYTES))
    except FileNotFoundError:
        raise CaseError("not a pantosim run folder (no summary.json)", file=folder) from None
    except OSError as err:
        raise CaseError(f"summary.json cannot be read ({err.strerror or err})", file=folder) from None
    except ValueError as err:
        raise CaseError(f"summary.json is damaged ({err})", file=folder) from None
    return check_summary(data, folder)


def check_summary(data, where: str) -> dict:
    """``data`` if it has the shape of our summary.json, else CaseError naming ``where``."""
    try:
        SavedSummary.model_validate(data)
    except ValidationError as err:
        first = err.errors()[0]
        key = ".".join(str(part) for part in first["loc"]) or "summary"
        raise CaseError(f"summary.json is not a pantosim summary ({key}: {first['msg']})", file=where) from None
    return data
