"""Finishing a study: its tables, its histories store, its figures and its report, with the
span recommendation (and, for the founding paper's study, the paper's verdict beside it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import plots
from ..catenary import TYPES
from ..paper import paper_agreement, paper_verdict
from ..report import format_rows, html_table, write_report
from ..span import DESIGN_QUANTILE, recommend
from .store import write_study_histories
from .tables import table_rows, write_tables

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


def finish_study(outcome, *, with_paper: bool = False) -> dict:
    """Write tables, figures and report.html of a finished (or partly finished) study."""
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
    for name in TYPES[first.catenary.type].report_figures:  # what this catenary type asks to be drawn
        title, draw = plots.FIGURES[name]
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
    verdict_html = html_table(table, list(table[0])) if table else "<p>No recommendation.</p>"
    paths["report"] = write_report(out / "report.html", title=study.spec.title or "pantosim study", rows=rows,
                                   axes=study.axes, figures=figures, recommendation_html=verdict_html,
                                   notes=notes, failures=outcome.failures, zones=zone_worst(outcome.summaries))
    paths.update({name: p for name, p in figures.items()})
    return {"paths": paths, "recommendation": recommendation, "table": format_rows(table), "notes": notes}
