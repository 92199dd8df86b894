"""A study file: a base case (a path relative to the study file, or an inline ``[base]``
table), a ``[sweep]`` of quoted dotted case keys with lists of values, ``mode = "grid"`` (every
combination) or ``"zip"`` (values side by side), and ``replicates`` (each replicate sets
``catenary.seed`` to its index, so random irregularities differ between them); validated, with
every case it expands to, before any case runs."""

from __future__ import annotations

import copy
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError

from ..case import (
    Case,
    Count,
    FiniteFloat,
    NonNegativeFloat,
    PositiveFloat,
    StrictModel,
    Text,
    case_from_dict,
    read_toml,
    schema_problems,
)
from ..errors import CaseError


class Criteria(StrictModel):
    """Current-collection quality criteria (EN 50367 / TSI ENE family, AC lines)."""

    max_std_ratio: PositiveFloat = 0.3
    """A pass needs σ ≤ this × Fm (EN 50367: 0.3)."""
    min_stat_min: FiniteFloat = 0.0
    """[N] A pass needs Fm − 3σ above this: no predicted contact loss."""
    max_stat_max: PositiveFloat = 350.0
    """[N] A pass needs Fm + 3σ at most this (AC lines: 350 N)."""
    max_contact_loss_pct: NonNegativeFloat = 0.0
    """[%] A pass needs the simulated contact loss at most this."""

    def check(self, stats: dict) -> dict[str, bool]:
        """Which criteria one pantograph's statistics meet."""
        return {
            "std_ratio": stats["std"] <= self.max_std_ratio * stats["mean"],
            "stat_min": stats["stat_min"] > self.min_stat_min,
            "stat_max": stats["stat_max"] <= self.max_stat_max,
            "contact_loss": stats["contact_loss_pct"] <= self.max_contact_loss_pct,
        }


class StudySpec(StrictModel):
    """The study file, validated."""

    title: Text = ""
    """A title for the study and its report."""
    base: Text | dict[str, Any]
    """The base case: a path relative to the study file, or an inline table."""
    sweep: dict[str, list[Any]] = {}
    """Dotted case keys, each with a list of values."""
    mode: Literal["grid", "zip"] = "grid"
    """"grid" (every combination) or "zip" (the lists in step, of one length)."""
    replicates: Annotated[Count, Field(ge=1, le=100_000)] = 1
    """Runs of every sweep point, with catenary.seed = 0, 1, 2, ..."""
    workers: Annotated[Count, Field(ge=1, le=1024)] | None = None
    """Worker processes (default: the cores of the machine)."""
    scheduler: Text | None = None
    """Address of a Dask scheduler; the cases run on its cluster."""
    criteria: Criteria = Criteria()
    """The pass criteria of the report."""


@dataclass(frozen=True)
class StudyCase:
    """One case of a study: its id, its place on the sweep axes and the resolved case."""

    case_id: str
    point: int  # index of the sweep point
    axes: dict[str, Any]
    replicate: int
    case: Case


@dataclass
class Study:
    spec: StudySpec
    cases: list[StudyCase]
    source: str = ""

    @property
    def axes(self) -> list[str]:
        return list(self.spec.sweep)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file and every case it expands to.

    Parameters
    ----------
    path : str or Path
        The study file (TOML); a ``base`` path in it is relative to the file.

    Returns
    -------
    Study
        The spec and its resolved cases, each with its id.

    Raises
    ------
    CaseError
        Every problem, with the file and the key.
    """
    path = Path(path)
    raw = read_toml(path)
    try:
        return study_from_dict(raw, base_dir=path.parent, source=str(path))
    except CaseError as err:
        raise err.located(str(path)) from None


def study_from_dict(raw: dict, *, base_dir: Path = Path("."), source: str = "") -> Study:
    try:
        spec = StudySpec.model_validate(raw)
    except ValidationError as err:
        raise CaseError.of(schema_problems(StudySpec, err, raw)) from None
    base = _base_case(spec, base_dir)
    points = _sweep_points(spec)
    cases = []
    for point, axes in enumerate(points):
        for replicate in range(spec.replicates):
            overrides = dict(axes)
            if spec.replicates > 1:
                overrides["catenary.seed"] = replicate
            try:
                case = case_from_dict(base, overrides)  # its numerics too: refused before any case runs
            except CaseError as err:
                where = ", ".join(f"{k} = {v!r}" for k, v in axes.items())
                swept = any(key in axes for key, _ in err.problems)
                base_file = None if swept or isinstance(spec.base, dict) else str(base_dir / spec.base)
                raise CaseError.of([(f"sweep.{key}" if key in axes else key,
                                     f"{reason} (in the case with {where})" if where else reason)
                                    for key, reason in err.problems], file=base_file) from None
            cases.append(StudyCase(case.digest(), point, axes, replicate, case))
    return Study(spec=spec, cases=cases, source=source)


def _base_case(spec: StudySpec, base_dir: Path) -> dict:
    if isinstance(spec.base, dict):
        return copy.deepcopy(spec.base)
    return read_toml(base_dir / spec.base, key="base", what="the base case")


def _sweep_points(spec: StudySpec) -> list[dict[str, Any]]:
    keys = list(spec.sweep)
    problems = []
    for key, values in spec.sweep.items():
        if not values:
            problems.append((f"sweep.{key}", "needs at least one value"))
        for value in values:
            if not isinstance(value, int | float | str | bool):
                problems.append((f"sweep.{key}", f"value {value!r} is not a number, string or boolean; sweep a "
                                                 "key that holds one (a list-valued key cannot be an axis)"))
        scalars = [repr(v) for v in values if isinstance(v, int | float | str | bool)]
        repeated = sorted({v for v in scalars if scalars.count(v) > 1})
        if repeated:
            problems.append((f"sweep.{key}", f"value {', '.join(repeated)} is given twice; each point of an axis "
                                             "must differ"))
    if "catenary.seed" in spec.sweep and spec.replicates > 1:
        problems.append(("sweep.catenary.seed", "replicates set catenary.seed to 0, 1, ...; sweep the seed or give "
                                                "replicates, not both"))
    if problems:
        raise CaseError.of(problems)
    if spec.mode == "zip":
        lengths = {k: len(v) for k, v in spec.sweep.items()}
        if len(set(lengths.values())) > 1:
            raise CaseError(f"zip mode needs lists of one length; got {lengths}", key="sweep")
        rows = zip(*spec.sweep.values())
    else:
        rows = itertools.product(*spec.sweep.values())
    return [dict(zip(keys, row)) for row in rows] or [{}]
