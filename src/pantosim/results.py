"""Results: the xarray Dataset, summary statistics, and NetCDF / JSON / CSV output."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import __version__
from ._atomic import write_atomic, write_text_atomic
from .solvers.history import History
from .statistics import force_statistics, lowpass
from .system import System

if TYPE_CHECKING:
    import xarray as xr

UNITS = {
    "time": "s",
    "position": "m",
    "probe": "m",
    "support": "m",
    "contact_force": "N",
    "contact_force_filtered": "N",
    "head_displacement": "m",
    "wire_height": "m",
    "probe_displacement": "m",
    "support_uplift_max": "m",
}

DESCRIPTIONS = {
    "time": "time since the first step",
    "position": "x of the contact point along the track",
    "probe": "x of the displacement probe",
    "support": "x of the suspension",
    "contact_force": "penalty contact force (for a moving-force pantograph, the applied force)",
    "contact_force_filtered": "contact force low-pass filtered for the statistics",
    "head_displacement": "height z of the pantograph head (NaN for a moving force)",
    "wire_height": "height z of the contact surface at the contact point",
    "probe_displacement": "vertical displacement from the static equilibrium (z up)",
    "support_uplift_max": "largest upward displacement of the suspension point over the run",
}


@dataclass(eq=False)
class Result:
    """A finished run: ``dataset`` (xarray) and ``summary`` (the dict of summary.json)."""

    dataset: xr.Dataset
    summary: dict

    def save(self, out_dir: str | Path, *, csv: bool = True) -> dict[str, Path]:
        """Write result.nc, summary.json (and timeseries.csv) atomically under ``out_dir``."""
        out = Path(out_dir)
        paths = {"netcdf": out / "result.nc", "summary": out / "summary.json"}
        write_atomic(paths["netcdf"], lambda tmp: self.dataset.to_netcdf(tmp))
        write_text_atomic(paths["summary"], json.dumps(self.summary, indent=2) + "\n")
        if csv:
            paths["csv"] = out / "timeseries.csv"
            write_atomic(paths["csv"], self.to_csv)
        return paths

    def to_csv(self, path: str | Path) -> None:
        """Time histories as CSV: one row per step, one column per quantity and pantograph/probe."""
        ds = self.dataset
        columns = {"time_s": ds.time.values}
        for name in ds.pantograph.values:
            for var, unit in (("position", "m"), ("contact_force", "N"), ("contact_force_filtered", "N"),
                              ("head_displacement", "m"), ("wire_height", "m")):
                columns[f"{var}_{name}_{unit}"] = ds[var].sel(pantograph=name).values
        for x in ds.probe.values:
            columns[f"probe_displacement_{x:g}m_m"] = ds.probe_displacement.sel(probe=x).values
        header = ",".join(columns)
        data = np.column_stack(list(columns.values()))
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.9g")


def make_result(system: System, history: History, *, solver: str, wall_time: float,
                extra_run: dict | None = None) -> Result:
    """Assemble the Dataset and the summary of a run."""
    case = system.case
    names = [p.name for p in case.pantographs]
    n_steps = system.n_steps
    force = np.empty((len(names), n_steps))
    head = np.full((len(names), n_steps), np.nan)
    wire = np.empty((len(names), n_steps))
    position = np.empty((len(names), n_steps))
    contact_index = {n: i for i, n in enumerate(system.contacts.names)}
    force_index = {n: i for i, n in enumerate(system.forces.names)}
    for row, name in enumerate(names):
        if name in contact_index:
            i = contact_index[name]
            force[row] = history.contact_force[:, i]
            head[row] = history.head_height[:, i]
            wire[row] = history.wire_height[:, i]
            position[row] = system.contacts.x[:, i]
        else:
            i = force_index[name]
            force[row] = system.force_values[i]
            wire[row] = history.force_wire_height[:, i]
            position[row] = system.forces.x[:, i]
    filtered = lowpass(force.T, system.dt, case.run.filter_hz).T

    x0, x1 = case.window
    in_window = (position >= x0) & (position <= x1)
    pantographs = []
    for row, (name, panto) in enumerate(zip(names, case.pantographs)):
        stats = force_statistics(force[row, in_window[row]], filtered[row, in_window[row]])
        pantographs.append({"name": name, "model": panto.model, **stats})
    supports = system.catenary.support_x
    support_window = (supports >= x0) & (supports <= x1)
    support_max = history.support_uplift_max

    run = {
        "steps": int(n_steps),
        "dt": system.dt,
        "simulated_time_s": float(system.time[-1]),
        "wall_time_s": wall_time,
        "solver": solver,
        "integrator": case.run.integrator,
        "version": __version__,
        "n_dofs": int(system.n_dofs),
        "speed_kmh": case.run.speed_kmh,
        "window_m": [x0, x1],
        **(extra_run or {}),
    }
    summary = {
        "title": case.title,
        "pantographs": pantographs,
        "support_uplift_max": float(support_max[support_window].max()),
        "run": run,
        "units": {"force": "N", "length": "m", "time": "s"},
    }

    dims_pt = ("pantograph", "time")
    import xarray as xr  # on use: xarray and pandas take half a second to import

    dataset = xr.Dataset(
        {
            "contact_force": (dims_pt, force),
            "contact_force_filtered": (dims_pt, filtered),
            "head_displacement": (dims_pt, head),
            "wire_height": (dims_pt, wire),
            "position": (dims_pt, position),
            "probe_displacement": (("probe", "time"), history.probe_displacement.T.copy()),
            "support_uplift_max": (("support",), support_max.copy()),
        },
        coords={"time": system.time, "pantograph": names, "probe": system.probe_x, "support": supports},
        attrs={
            "title": case.title,
            "source": f"pantosim {__version__}",
            "solver": solver,
            "case_json": json.dumps(case.to_toml_dict()),
            "summary_json": json.dumps(summary),
            "filter_hz": case.run.filter_hz,
            "conventions": "SI units; z upward; x along the track from the first support",
        },
    )
    for name, unit in UNITS.items():
        dataset[name].attrs.update(units=unit, long_name=DESCRIPTIONS[name])
    return Result(dataset=dataset, summary=summary)
