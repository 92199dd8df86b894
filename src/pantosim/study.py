"""Studies: sweeps over case keys, run on local processes or a Dask cluster, losing nothing.

A study file names a base case (a path relative to the study file, or an inline ``[base]``
table), a ``[sweep]`` of quoted dotted case keys with lists of values, ``mode = "grid"`` (every
combination) or ``"zip"`` (values side by side), and ``replicates`` (each replicate sets
``catenary.seed`` to its index, so random irregularities differ between them).

Every finished case is written at once under ``DIR/cases/<case id>/`` by renaming a complete
folder into place; the id is a hash of the resolved case, so a rerun skips finished cases and
runs a changed case again. A case that raises is recorded under ``DIR/failed/<case id>.json``.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import os
import shutil
import tempfile
import traceback
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ._atomic import current_umask, write_text_atomic
from .case import (
    Case,
    Count,
    FiniteFloat,
    NonNegativeFloat,
    PositiveFloat,
    Text,
    case_from_dict,
    read_toml,
    schema_problems,
)
from .errors import CaseError
from .sanity import sanity

STAT_KEYS = ("mean", "std", "stat_max", "stat_min", "max", "min", "contact_loss_pct")
WORKER_RETRIES = 1  # resubmissions after a worker process died


class Criteria(BaseModel):
    """Current-collection quality criteria (EN 50367 / TSI ENE family, AC lines)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    max_std_ratio: PositiveFloat = 0.3  # σ ≤ 0.3·Fm
    min_stat_min: FiniteFloat = 0.0  # Fm − 3σ > this (N): no predicted contact loss
    max_stat_max: PositiveFloat = 350.0  # Fm + 3σ ≤ this (N), AC
    max_contact_loss_pct: NonNegativeFloat = 0.0  # simulated contact loss, %

    def check(self, stats: dict) -> dict[str, bool]:
        """Which criteria one pantograph's statistics meet."""
        return {
            "std_ratio": stats["std"] <= self.max_std_ratio * stats["mean"],
            "stat_min": stats["stat_min"] > self.min_stat_min,
            "stat_max": stats["stat_max"] <= self.max_stat_max,
            "contact_loss": stats["contact_loss_pct"] <= self.max_contact_loss_pct,
        }


class StudySpec(BaseModel):
    """The study file, validated."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    title: Text = ""
    base: Text | dict[str, Any]
    sweep: dict[str, list[Any]] = {}
    mode: Literal["grid", "zip"] = "grid"
    replicates: Annotated[Count, Field(ge=1, le=100_000)] = 1
    workers: Annotated[Count, Field(ge=1, le=1024)] | None = None
    scheduler: Text | None = None  # Dask scheduler address
    criteria: Criteria = Criteria()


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


@dataclass
class StudyOutcome:
    """What a study run produced: summaries of finished cases, errors of failed ones."""

    study: Study
    out_dir: Path
    summaries: dict[str, dict] = field(default_factory=dict)
    failures: dict[str, str] = field(default_factory=dict)
    skipped: int = 0
    interrupted: bool = False


def load_study(path: str | Path) -> Study:
    """Read and validate a study file and every case it expands to (errors name the key)."""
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
                case = case_from_dict(base, overrides)
                refused, _ = sanity(case)  # refused before any case of the study runs
                if refused:
                    raise CaseError.of(refused)
            except CaseError as err:
                where = ", ".join(f"{k} = {v!r}" for k, v in axes.items())
                swept = any(key in axes for key, _ in err.problems)
                base_file = None if swept or isinstance(spec.base, dict) else str(base_dir / spec.base)
                raise CaseError.of([(f"sweep.{key}" if key in axes else key,
                                     f"{reason} (in the case with {where})" if where else reason)
                                    for key, reason in err.problems], file=base_file) from None
            cases.append(StudyCase(case_id(case), point, axes, replicate, case))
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


def case_id(case: Case) -> str:
    """A short hash of the resolved case's content."""
    text = json.dumps(case.to_toml_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------- running


def run_case(case_data: dict, case_dir: str) -> dict:
    """Run one case and write its outputs into ``case_dir`` in one rename. Returns the summary.

    Runs in a worker process: takes plain data so that any executor can ship it.
    """
    from .simulation import simulate

    case = case_from_dict(case_data)
    result = simulate(case)
    target = Path(case_dir)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        result.save(staging, csv=False)
        (staging / "case.json").write_text(json.dumps(case.to_toml_dict(), indent=2), encoding="utf-8")
        os.chmod(staging, 0o777 & ~current_umask())  # mkdtemp makes 0700
        if target.exists():
            shutil.rmtree(target)
        os.replace(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return result.summary


def _guarded_run(case_data: dict, case_dir: str) -> dict:
    """run_case, with any error returned as data so that it reaches the study intact.

    BLAS runs on one thread in every worker: workers already fill the cores, and the same
    thread count on every executor gives bit-identical results."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)
    try:
        return {"summary": run_case(case_data, case_dir)}
    except Exception as err:  # noqa: BLE001 - a failed case must not stop the study
        return {"error": f"{type(err).__name__}: {err}", "traceback": traceback.format_exc()}


def finished_summary(out_dir: Path, cid: str) -> dict | None:
    """The summary of a case finished in an earlier run, if there is one."""
    path = out_dir / "cases" / cid / "summary.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


def run_study(study: Study, out_dir: str | Path, *, workers: int | None = None, scheduler: str | None = None,
              progress: Callable[[int, int], None] | None = None) -> StudyOutcome:
    """Run every case not yet finished under ``out_dir``; returns the outcome.

    ``workers``: local processes (default: the study's setting, else one per core).
    ``scheduler``: a Dask distributed scheduler address (or the study's ``scheduler``).
    Ctrl-C stops the study; every case finished by then stays on disk.
    """
    out = Path(out_dir)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    for stale in (out / "cases").glob(".*"):  # staging folders of cases whose worker died
        shutil.rmtree(stale, ignore_errors=True)
    outcome = StudyOutcome(study=study, out_dir=out)
    todo = []
    for item in study.cases:
        summary = finished_summary(out, item.case_id)
        if summary is None:
            todo.append(item)
        else:
            outcome.summaries[item.case_id] = summary
            outcome.skipped += 1
    total = len(study.cases)

    def record(item: StudyCase, answer: dict) -> None:
        failed = out / "failed" / f"{item.case_id}.json"
        if "summary" in answer:
            outcome.summaries[item.case_id] = answer["summary"]
            failed.unlink(missing_ok=True)
        else:
            outcome.failures[item.case_id] = answer["error"]
            write_text_atomic(failed, json.dumps({"case_id": item.case_id, "axes": item.axes,
                                                  "replicate": item.replicate, **answer}, indent=2))
        if progress is not None:
            progress(len(outcome.summaries) + len(outcome.failures), total)

    if progress is not None:
        progress(len(outcome.summaries), total)
    address = scheduler or study.spec.scheduler
    try:
        if address:
            _run_on_dask(address, todo, out, record)
        else:
            _run_local(workers or study.spec.workers or os.cpu_count() or 1, todo, out, record)
    except KeyboardInterrupt:
        outcome.interrupted = True
    return outcome


def _payload(item: StudyCase, out: Path) -> tuple[dict, str]:
    return item.case.to_toml_dict(), str(out / "cases" / item.case_id)


def _run_local(workers: int, todo: list[StudyCase], out: Path, record) -> None:
    attempts = {item.case_id: 0 for item in todo}
    pending = list(todo)
    while pending:
        with ProcessPoolExecutor(max_workers=min(workers, len(pending))) as pool:
            futures = {pool.submit(_guarded_run, *_payload(item, out)): item for item in pending}
            pending = []
            remaining = set(futures)
            try:
                while remaining:
                    done, remaining = wait(remaining, return_when=FIRST_COMPLETED)
                    for future in done:
                        item = futures[future]
                        try:
                            record(item, future.result())
                        except BrokenProcessPool:
                            attempts[item.case_id] += 1
                            if attempts[item.case_id] > WORKER_RETRIES:
                                record(item, {"error": "its worker process died (killed or out of memory)"})
                            else:
                                pending.append(item)
            except KeyboardInterrupt:
                for future in remaining:
                    future.cancel()
                raise


def _run_on_dask(address: str, todo: list[StudyCase], out: Path, record) -> None:
    from distributed import Client, as_completed

    try:
        client = Client(address, timeout="20s")
    except (OSError, TimeoutError) as err:
        raise CaseError(f"cannot reach the Dask scheduler at {address!r}: {err}", key="scheduler") from None
    with client:
        futures = {client.submit(_guarded_run, *_payload(item, out), pure=False): item for item in todo}
        for future in as_completed(futures):
            item = futures[future]
            try:
                record(item, future.result())
            except Exception as err:  # noqa: BLE001 - the cluster lost the task (a worker died repeatedly)
                record(item, {"error": f"{type(err).__name__}: {err}"})


# --------------------------------------------------------------------------- tables


def table_rows(outcome: StudyOutcome) -> list[dict]:
    """One row per finished case and pantograph: sweep axes, replicate, id, statistics."""
    rows = []
    for item in outcome.study.cases:
        summary = outcome.summaries.get(item.case_id)
        if summary is None:
            continue
        for panto in summary["pantographs"]:
            rows.append({**item.axes, "point": item.point, "replicate": item.replicate, "case_id": item.case_id,
                         "pantograph": panto["name"], **{k: panto[k] for k in STAT_KEYS},
                         "support_uplift_max": summary["support_uplift_max"]})
    return rows


def write_tables(outcome: StudyOutcome) -> dict[str, Path]:
    """study.csv (a row per case and pantograph) and study.nc (statistics over the axes)."""
    import pandas as pd

    from ._atomic import write_atomic

    rows = table_rows(outcome)
    frame = pd.DataFrame(rows)
    paths = {"csv": outcome.out_dir / "study.csv", "netcdf": outcome.out_dir / "study.nc"}
    write_atomic(paths["csv"], lambda tmp: frame.to_csv(tmp, index=False))
    if not rows:
        return {"csv": paths["csv"]}
    axes = outcome.study.axes
    grid = outcome.study.spec.mode == "grid"
    index = (axes if grid else ["point"]) + ["replicate", "pantograph"]
    values = frame.set_index(index)[[*STAT_KEYS, "support_uplift_max"]]
    dataset = values.to_xarray()
    if not grid:  # zip: the axes are coordinates along the sweep point
        points = frame.drop_duplicates("point").sort_values("point")
        dataset = dataset.assign_coords({axis: ("point", points[axis].to_numpy()) for axis in axes})
    for name in STAT_KEYS:
        dataset[name].attrs["units"] = "%" if name == "contact_loss_pct" else "N"
    dataset["support_uplift_max"].attrs["units"] = "m"
    dataset.attrs.update(title=outcome.study.spec.title, source="pantosim study",
                         description="contact-force statistics over the sweep axes (filtered, per EN 50317)")
    write_atomic(paths["netcdf"], lambda tmp: dataset.to_netcdf(tmp))
    return paths

