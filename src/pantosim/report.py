"""The study report: one self-contained HTML page (figures embedded), readable offline."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from ._atomic import write_text_atomic
from .statistics import STAT_KEYS

STYLE = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}td,th{border:1px solid #bbb;padding:3px 8px;
text-align:right}th{background:#eee}img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}
.fail{color:#b00}.note{background:#f6f6f6;padding:0.6em 1em;border-left:4px solid #888}"""


def _image(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}"></figure>'


def html_table(rows: list[dict], columns: list[str]) -> str:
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
    parts.append(cut + html_table(shown, [*axes, "replicate", "pantograph", *STAT_KEYS]))
    if zones:
        parts.append("<h2>Zones</h2><p>The worst of each statistic over the finished cases, per zone and "
                     "pantograph (N, %).</p>")
        parts.append(html_table(zones, ["zone", "from_m", "to_m", "pantograph", "cases", "std", "stat_max", "stat_min",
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


def format_rows(rows: list[dict]) -> str:
    """Plain-text table of string-valued rows."""
    if not rows:
        return ""
    columns = list(rows[0])
    widths = [max(len(c), *(len(r[c]) for r in rows)) for c in columns]
    line = "  ".join(c.ljust(w) for c, w in zip(columns, widths))
    return "\n".join([line, "-" * len(line)] + ["  ".join(r[c].ljust(w) for c, w in zip(columns, widths))
                                                for r in rows])
