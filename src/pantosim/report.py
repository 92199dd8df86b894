"""The study report: one self-contained HTML page (figures embedded), readable offline."""

from __future__ import annotations

import base64
import html
from pathlib import Path

import numpy as np

from ._atomic import write_text_atomic
from .study import STAT_KEYS

STYLE = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}td,th{border:1px solid #bbb;padding:3px 8px;
text-align:right}th{background:#eee}img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}
.fail{color:#b00}.note{background:#f6f6f6;padding:0.6em 1em;border-left:4px solid #888}"""


def _image(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}"></figure>'


def _table(rows: list[dict], columns: list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = []
    for row in rows:
        cells = []
        for c in columns:
            value = row.get(c, "")
            cells.append(f"<td>{value:.2f}</td>" if isinstance(value, float) else f"<td>{html.escape(str(value))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


MAX_TABLE_ROWS = 200  # rows of the statistics table in the report; study.csv holds them all


def zone_worst(summaries: dict) -> list[dict]:
    """Per zone and pantograph, the worst of each statistic over the finished cases: the
    largest σ, Fm + 3σ, maximum and contact loss, the smallest Fm − 3σ and minimum."""
    worst: dict[tuple, dict] = {}
    for summary in summaries.values():
        for zone in summary.get("zones", []):
            for panto in zone["pantographs"]:
                if panto["mean"] is None:
                    continue
                entry = worst.setdefault((zone["name"], panto["name"]), {
                    "zone": zone["name"], "from_m": zone["start"], "to_m": zone["end"], "pantograph": panto["name"],
                    "cases": 0, "std": -np.inf, "stat_max": -np.inf, "max": -np.inf, "contact_loss_pct": -np.inf,
                    "stat_min": np.inf, "min": np.inf})
                entry["cases"] += 1
                for key in ("std", "stat_max", "max", "contact_loss_pct"):
                    entry[key] = max(entry[key], panto[key])
                for key in ("stat_min", "min"):
                    entry[key] = min(entry[key], panto[key])
    return list(worst.values())


def _bounded(rows: list[dict]) -> tuple[list[dict], str]:
    """At most MAX_TABLE_ROWS rows (the largest σ/Fm first when cut), and a note if cut."""
    if len(rows) <= MAX_TABLE_ROWS:
        return rows, ""
    ranked = sorted(rows, key=lambda r: -(r["std"] / r["mean"]) if r.get("mean") else 0.0)
    return ranked[:MAX_TABLE_ROWS], (f"<p>The {MAX_TABLE_ROWS} rows of largest σ/Fm of {len(rows)}; study.csv "
                                     "holds them all.</p>")


def write_report(path: Path, *, title: str, rows: list[dict], axes: list[str], figures: dict[str, Path],
                 recommendation_html: str, notes: list[str], failures: dict[str, str],
                 zones: list[dict] | None = None) -> Path:
    """Write report.html with the figures (PNG, base64), the statistics table and the verdict."""
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1>"]
    for note in notes:
        parts.append(f"<p class='note'>{html.escape(note)}</p>")
    parts.append("<h2>Span recommendation</h2>" + recommendation_html)
    parts.append("<h2>Statistics</h2><p>Contact force filtered at 20 Hz over the analysis window; "
                 "forces in N, contact loss in %.</p>")
    shown, cut = _bounded(rows)
    parts.append(cut + _table(shown, [*axes, "replicate", "pantograph", *STAT_KEYS]))
    if zones:
        parts.append("<h2>Zones</h2><p>The worst of each statistic over the finished cases, per zone and "
                     "pantograph (N, %).</p>")
        parts.append(_table(zones, ["zone", "from_m", "to_m", "pantograph", "cases", "std", "stat_max", "stat_min",
                                    "max", "min", "contact_loss_pct"]))
    if failures:
        parts.append("<h2 class='fail'>Failed cases</h2><ul>" + "".join(
            f"<li><code>{html.escape(cid)}</code>: {html.escape(err)}</li>" for cid, err in failures.items()) + "</ul>")
    parts.append("<h2>Figures</h2>")
    for name, png in figures.items():
        parts.append(f"<h3>{html.escape(name)}</h3>" + _image(png, name))
    parts.append("</body></html>")
    write_text_atomic(path, "\n".join(parts))
    return path


# the founding paper's conclusion (section 5), by speed band
PAPER_BANDS = [(0.0, 80.0, [8.0, 10.0], "8 or 10 m below 80 km/h"),
               (80.0, 140.0, [6.0, 8.0], "6 or 8 m for 80–140 km/h")]


def paper_verdict(speed_kmh: float) -> str:
    """What the founding paper recommends at ``speed_kmh`` (both bands at their shared 80 km/h)."""
    said = [text for low, high, _, text in PAPER_BANDS if low <= speed_kmh <= high]
    return "; ".join(said) if said else "no recommendation in the paper"


def paper_agreement(speed_kmh: float, verdict: dict) -> str:
    """Does the simulation agree with the paper at this speed? Yes when every span the paper
    recommends meets the criteria and no longer span does."""
    spans = {s for low, high, band, _ in PAPER_BANDS if low <= speed_kmh <= high for s in band}
    if not spans:
        return "—"
    acceptable = set(verdict["acceptable_spans"])
    longest = verdict["longest_span"]
    agrees = spans <= acceptable and longest is not None and longest <= max(spans)
    return "yes" if agrees else "NO"


def recommendation_rows(recommendation: dict, *, with_paper: bool) -> list[dict]:
    rows = []
    for speed, verdict in recommendation.items():
        row = {"speed (km/h)": f"{speed:g}",
               "spans meeting all criteria (m)": ", ".join(f"{s:g}" for s in verdict["acceptable_spans"]) or "none",
               "longest (m)": "none" if verdict["longest_span"] is None else f"{verdict['longest_span']:g}",
               "failed criteria": "; ".join(f"{s:g} m: {', '.join(c)}" for s, c in verdict["failed_criteria"].items())}
        if with_paper:
            row["founding paper"] = paper_verdict(speed)
            row["agrees"] = paper_agreement(speed, verdict)
        rows.append(row)
    return rows


def format_rows(rows: list[dict]) -> str:
    """Plain-text table of string-valued rows."""
    if not rows:
        return ""
    columns = list(rows[0])
    widths = [max(len(c), *(len(r[c]) for r in rows)) for c in columns]
    line = "  ".join(c.ljust(w) for c, w in zip(columns, widths))
    return "\n".join([line, "-" * len(line)] + ["  ".join(r[c].ljust(w) for c, w in zip(columns, widths))
                                                for r in rows])


MAX_DRAWN = 12  # cases drawn in a report: all of a small study, the worst and typical of a large one


DRAWN_VARIABLES = ("position", "contact_force_filtered")  # what the figures read of a case's result.nc


def drawn_cases(cases: list, summaries: dict) -> list:
    """The finished cases with histories that a report draws: every one if there are at most
    MAX_DRAWN, else the worst half by σ/Fm (the largest over the pantographs) and the half
    nearest its median, in study order."""
    def ratio(item) -> float:
        values = [p["std"] / p["mean"] for p in summaries[item.case_id]["pantographs"]
                  if p.get("std") is not None and p.get("mean")]
        return max(values, default=0.0)

    kept = [item for item in cases
            if item.case_id in summaries and "result.nc" in summaries[item.case_id].get("files", {})
            and all(item.case.output.keeps(name) for name in DRAWN_VARIABLES)]
    if len(kept) <= MAX_DRAWN:
        return kept
    by_ratio = sorted(kept, key=ratio)
    worst = by_ratio[-(MAX_DRAWN // 2):]
    median = ratio(by_ratio[len(by_ratio) // 2])
    rest = sorted(by_ratio[:-(MAX_DRAWN // 2)], key=lambda item: abs(ratio(item) - median))
    chosen = {item.case_id for item in worst + rest[:MAX_DRAWN - len(worst)]}
    return [item for item in kept if item.case_id in chosen]


def finish_study(outcome, *, with_paper: bool = False) -> dict:
    """Write tables, figures and report.html of a finished (or partly finished) study."""
    from . import plots
    from .span import DESIGN_QUANTILE, recommend
    from .study import table_rows, write_tables
    from .study_store import write_study_histories

    out = outcome.out_dir
    paths = write_tables(outcome)
    store = write_study_histories(out, outcome.study.cases, outcome.summaries)
    if store is not None:
        paths["histories"] = store
    rows = table_rows(outcome)
    study = outcome.study
    figures: dict[str, Path] = {}
    drawn = drawn_cases(study.cases, outcome.summaries)
    if drawn:
        forces = [(item, plots.window_forces(out / "cases" / item.case_id, item.case.window)) for item in drawn]
        figures["Contact-force histories"] = plots.histories(forces, out)["png"]
        figures["Box plots"] = plots.box_plots(forces, out)["png"]
        quality = plots.quality_map(rows, study.spec.criteria.max_std_ratio, out)
        if quality:
            figures["σ/Fm over speed and span"] = quality["png"]
    spread = plots.replicate_distributions(rows, study.spec.criteria.max_std_ratio, out)
    if spread:
        figures["Distributions over the replicates (whiskers at the 5th and 95th percentiles)"] = spread["png"]
    first = study.cases[0].case
    for title, draw in plots.CATENARY_FIGURES.get(first.catenary.type, ()):  # what this catenary type draws
        figures[title] = draw(first, out)["png"]

    notes = []
    if len(drawn) < len(outcome.summaries):
        notes.append(f"The figures draw {len(drawn)} of the {len(outcome.summaries)} finished cases: those with "
                     f"histories, at most {MAX_DRAWN} (the worst and the typical by σ/Fm).")
    quantile = DESIGN_QUANTILE if study.spec.replicates > 1 else None
    try:
        recommendation = recommend(rows, study.spec.criteria, quantile=quantile)
    except ValueError as err:
        recommendation, notes = {}, [*notes, str(err)]
    if quantile is not None:
        notes.append(f"With {study.spec.replicates} replicates, spans are judged on the {100 * quantile:g}th "
                     f"percentile of each statistic over the replicates (σ/Fm, Fm + 3σ and contact loss; the "
                     f"{100 * (1 - quantile):g}th of Fm − 3σ), not on every replicate.")
    table = recommendation_rows(recommendation, with_paper=with_paper)
    criteria = study.spec.criteria
    notes.append(f"Criteria: σ ≤ {criteria.max_std_ratio:g}·Fm, Fm − 3σ > {criteria.min_stat_min:g} N, "
                 f"Fm + 3σ ≤ {criteria.max_stat_max:g} N, contact loss ≤ {criteria.max_contact_loss_pct:g} % "
                 "(EN 50367 / TSI ENE, AC).")
    html_table = _table(table, list(table[0])) if table else "<p>No recommendation.</p>"
    paths["report"] = write_report(out / "report.html", title=study.spec.title or "pantosim study", rows=rows,
                                   axes=study.axes, figures=figures, recommendation_html=html_table,
                                   notes=notes, failures=outcome.failures, zones=zone_worst(outcome.summaries))
    paths.update({name: p for name, p in figures.items()})
    return {"paths": paths, "recommendation": recommendation, "table": format_rows(table), "notes": notes}
