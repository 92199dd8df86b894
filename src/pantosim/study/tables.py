"""A study's tables: a row per finished case and pantograph (study.csv), the statistics over
the sweep axes (study.nc), with percentiles over the replicates; and the rows read back."""

from __future__ import annotations

from pathlib import Path

from .._reading import is_regular
from ..errors import CaseError
from ..saved import read_summary
from ..statistics import STAT_KEYS
from .runner import StudyOutcome

PERCENTILES = (5, 50, 95)  # of each statistic over a study's replicates, in study.csv and study.nc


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

    from .._atomic import write_atomic

    rows = table_rows(outcome)
    frame = pd.DataFrame(rows)
    paths = {"csv": outcome.out_dir / "study.csv", "netcdf": outcome.out_dir / "study.nc"}
    axes = outcome.study.axes
    grid = outcome.study.spec.mode == "grid"
    columns = [*STAT_KEYS, "support_uplift_max"]
    spread = None
    if rows and outcome.study.spec.replicates > 1:  # the distribution over replicates, per point and pantograph
        spread = (frame.groupby(["point", "pantograph"], sort=False)[columns]
                  .quantile([q / 100 for q in PERCENTILES]).rename_axis(["point", "pantograph", "percentile"])
                  .reset_index())
        spread["percentile"] = (100 * spread["percentile"]).round().astype(int)
        firsts = frame.drop_duplicates("point").set_index("point")[axes]
        spread = spread.join(firsts, on="point")
    table = frame if spread is None else pd.concat(
        [frame, spread.assign(replicate="p" + spread["percentile"].astype(str), case_id="").drop(columns="percentile")],
        ignore_index=True)
    write_atomic(paths["csv"], lambda tmp: table[list(frame.columns)].to_csv(tmp, index=False))
    if not rows:
        return {"csv": paths["csv"]}
    index = (axes if grid else ["point"]) + ["replicate", "pantograph"]
    values = frame.set_index(index)[columns]
    dataset = values.to_xarray()
    if spread is not None:
        by = (axes if grid else ["point"]) + ["percentile", "pantograph"]
        percentiles = spread.set_index(by)[columns].to_xarray()
        dataset = dataset.merge(percentiles.rename({name: f"{name}_percentile" for name in columns}))
    if not grid:  # zip: the axes are coordinates along the sweep point
        points = frame.drop_duplicates("point").sort_values("point")
        dataset = dataset.assign_coords({axis: ("point", points[axis].to_numpy()) for axis in axes})
    for name in [*STAT_KEYS, "support_uplift_max"]:
        unit = "m" if name == "support_uplift_max" else "%" if name == "contact_loss_pct" else "N"
        for variable in (name, f"{name}_percentile"):
            if variable in dataset:
                dataset[variable].attrs["units"] = unit
    dataset.attrs.update(title=outcome.study.spec.title, source="pantosim study",
                         description="contact-force statistics over the sweep axes (filtered, per EN 50317)")
    write_atomic(paths["netcdf"], lambda tmp: dataset.to_netcdf(tmp))
    return paths


def study_summary(out_dir: str | Path) -> list[dict]:
    """The statistics of a study folder, a row per case and pantograph: study.csv as written
    by the last run, or (before any run ended) the summaries of the finished cases."""
    out = Path(out_dir)
    table = out / "study.csv"
    if table.exists():
        import pandas as pd

        if not is_regular(table):
            raise CaseError("study.csv is not a regular file", file=str(out))
        try:
            frame = pd.read_csv(table)
        except Exception as err:  # noqa: BLE001 - whatever pandas makes of a damaged table
            raise CaseError(f"study.csv cannot be read ({type(err).__name__}: {err})", file=str(out)) from None
        return frame.astype(object).where(frame.notna(), None).to_dict("records")
    rows = []
    for path in sorted((out / "cases").glob("*/summary.json")):
        try:
            summary = read_summary(path)
        except CaseError:
            continue
        for panto in summary.get("pantographs", []):
            rows.append({"case_id": path.parent.name, "pantograph": panto["name"],
                         **{k: panto.get(k) for k in STAT_KEYS}})
    return rows
