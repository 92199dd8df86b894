"""A study's histories in one chunked NetCDF store: case × pantograph × sample.

Every finished case with histories is copied, one case at a time (memory stays that of one
case), into ``histories.nc`` beside ``study.csv``: each history variable the cases kept, over
(case, pantograph, sample) and padded with NaN past a case's last sample, with the time of
each sample, the case ids and the sweep axes as coordinates along ``case``. Chunks are one case
by all pantographs by up to 2¹⁶ samples, so that ``open_study_histories`` reads lazily with
Dask whatever the size of the study. The per-case ``result.nc`` files stay the reference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._atomic import write_atomic

VARIABLES = ("contact_force", "contact_force_filtered", "position", "head_displacement", "wire_height")
SAMPLE_CHUNK = 2**16
FILE = "histories.nc"


def write_study_histories(out_dir: Path, cases: list, summaries: dict) -> Path | None:
    """Write ``histories.nc`` from the finished cases (StudyCase items) that kept histories;
    None if there are none, or if their pantographs differ (no common axis)."""
    import netCDF4

    kept = [item for item in cases
            if item.case_id in summaries and "result.nc" in summaries[item.case_id].get("files", {})]
    if not kept:
        return None
    names = [[p["name"] for p in summaries[item.case_id]["pantographs"]] for item in kept]
    if any(n != names[0] for n in names):
        return None
    with netCDF4.Dataset(out_dir / "cases" / kept[0].case_id / "result.nc") as first:
        present = [v for v in VARIABLES if v in first.variables]
        units = {v: getattr(first.variables[v], "units", "") for v in [*present, "time"]}
    lengths = []
    for item in kept:
        with netCDF4.Dataset(out_dir / "cases" / item.case_id / "result.nc") as nc:
            lengths.append(len(nc.dimensions["time"]))
    samples = max(lengths)
    axes = list(kept[0].axes)

    def write(path: Path) -> None:
        with netCDF4.Dataset(path, "w") as store:
            store.createDimension("case", len(kept))
            store.createDimension("pantograph", len(names[0]))
            store.createDimension("sample", samples)
            chunks = (1, len(names[0]), min(samples, SAMPLE_CHUNK))
            store.createVariable("case", str, ("case",))[:] = np.array([item.case_id for item in kept], dtype=object)
            store.createVariable("pantograph", str, ("pantograph",))[:] = np.array(names[0], dtype=object)
            store.createVariable("replicate", "i8", ("case",))[:] = [item.replicate for item in kept]
            for axis in axes:
                values = [item.axes[axis] for item in kept]
                text = any(isinstance(v, str) for v in values)
                store.createVariable(axis, str if text else "f8", ("case",))[:] = (
                    np.array([str(v) for v in values], dtype=object) if text else np.array(values, dtype=float))
            time = store.createVariable("time", "f8", ("case", "sample"), chunksizes=chunks[::2], fill_value=np.nan)
            time.units = units["time"]
            targets = {}
            for name in present:
                targets[name] = store.createVariable(name, "f8", ("case", "pantograph", "sample"), chunksizes=chunks,
                                                     fill_value=np.nan)
                targets[name].units = units[name]
            for index, item in enumerate(kept):
                with netCDF4.Dataset(out_dir / "cases" / item.case_id / "result.nc") as nc:
                    n = len(nc.dimensions["time"])
                    time[index, :n] = nc.variables["time"][:]
                    for name in present:
                        targets[name][index, :, :n] = nc.variables[name][:]
            store.title = "pantosim study histories"
            store.source = "pantosim study"
            store.conventions = "SI units; z upward; NaN past a case's last sample"

    path = out_dir / FILE
    write_atomic(path, write)
    return path


def open_study_histories(out_dir: str | Path):
    """The study's histories as a lazily loaded xarray Dataset (Dask arrays, chunk = a case)."""
    import xarray as xr

    from ..errors import CaseError

    path = Path(out_dir) / FILE
    if not path.exists():
        raise CaseError(f"no {FILE}: the study kept no histories, or has not finished a run", file=str(out_dir))
    return xr.open_dataset(path, chunks={"case": 1})
