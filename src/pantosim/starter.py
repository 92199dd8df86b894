"""A commented starting case (``pantosim init``): a catenary and pantographs from named presets,
their values written out so that they can be edited, every key followed by its unit and
meaning from the schema (the same records as the generated reference). The file validates as
written."""

from __future__ import annotations

import math
import textwrap
import tomllib
from typing import Any

from . import presets
from .case import case_from_dict
from .errors import CaseError
from .reference import case_keys, toml_value

# what a first run of each kind of line usually looks like, where the presets say nothing
# (docs/explanation/choices.md lists them)
DEFAULTS = {
    # the founding paper's setting: 140 km/h, DSA380s 31 m apart
    "rigid": {"pantograph": "DSA380", "speed_kmh": 140.0, "spacing": 31.0,
              "run": {"dt": 1e-4, "skip_spans": 2, "mode_cutoff_hz": 150.0}, "contact": {"stiffness": 82300.0}},
    # EN 50318:2002's reference runs (pantosim validate en50318): 300 km/h, modes to 100 Hz,
    # statistics over the central spans, a 50 kN/m contact; pantographs 200 m apart
    "flexible": {"pantograph": "EN50318-2002", "speed_kmh": 300.0, "spacing": 200.0,
                 "run": {"dt": 2e-4, "skip_spans": 4, "mode_cutoff_hz": 100.0}, "contact": {"stiffness": 50000.0}},
}
MAX_PANTOGRAPHS = 8


def _preset(kind: str, name: str, option: str) -> dict:
    try:
        return presets.get(kind, name)
    except KeyError as err:
        raise CaseError(err.args[0], key=option) from None


def starting_case(catenary: str, pantograph: str | None = None, count: int = 1,
                  speed_kmh: float | None = None, spacing: float | None = None) -> str:
    """The TOML text of a case: the ``catenary`` preset, ``count`` pantographs of the
    ``pantograph`` preset ``spacing`` metres apart (defaults by the line's type), at
    ``speed_kmh``. Raises CaseError, keyed by the command's option, for an unknown preset or a
    count out of range."""
    line = _preset("catenaries", catenary, "--catenary")
    kind = line["type"]
    if kind not in DEFAULTS:
        raise CaseError(f"preset {catenary!r} is a {kind!r} line; init writes rigid and flexible lines",
                        key="--catenary")
    if not 1 <= count <= MAX_PANTOGRAPHS:
        raise CaseError(f"between 1 and {MAX_PANTOGRAPHS} pantographs, not {count}", key="--pantographs")
    defaults = DEFAULTS[kind]
    head = _preset("pantographs", pantograph or defaults["pantograph"], "--pantograph")
    speed_kmh = defaults["speed_kmh"] if speed_kmh is None else speed_kmh
    spacing = defaults["spacing"] if spacing is None else spacing
    notes = {key.key: key for key in case_keys(kind)}

    def entry(prefix: str, name: str, value: Any, width: int = 28) -> str:
        key = notes[f"{prefix}{name}"]
        text = f"{name} = {toml_value(value)}"
        unit = f"[{key.unit}] " if key.unit else ""
        return f"{text:<{width}} # {unit}{key.text}"

    def table(header: str, prefix: str, values: dict) -> list[str]:
        plain = {k: v for k, v in values.items() if not isinstance(v, dict)}
        nested = {k: v for k, v in values.items() if isinstance(v, dict)}
        lines = [header, *(entry(prefix, k, v) for k, v in plain.items())]
        for name, inner in nested.items():
            lines += ["", f"[{header.strip('[]')}.{name}]".replace("[[", "["),
                      *(entry(f"{prefix}{name}.", k, v) for k, v in inner.items())]
        return lines

    # a train longer than the line allows would never bring every pantograph into the window
    needed = math.ceil(spacing * (count - 1) / line["span"]) + 2 * defaults["run"]["skip_spans"] + 2
    lengthened = needed > line["n_spans"]
    if lengthened:
        line["n_spans"] = needed
    citation = " ".join(line.pop("citation").split())
    line.pop("name")
    out = [f"# A {kind} line from the {catenary!r} preset, run by {count} {head['name']} pantograph"
           f"{'s' if count > 1 else ''}; written by `pantosim init`.",
           "# Every value below may be edited; a key left out takes its default (the case-file reference).",
           *([f"# n_spans is {line['n_spans']}, more than the preset's, so that every pantograph runs through "
              "the analysis window."] if lengthened else []),
           *textwrap.wrap(f"{catenary}: {citation}", 96, initial_indent="# ", subsequent_indent="#   "),
           *textwrap.wrap(f"{head['name']}: {' '.join(head['citation'].split())}", 96, initial_indent="# ",
                          subsequent_indent="#   "),
           f'title = "{kind} line: {catenary}, {count} × {head["name"]}, {speed_kmh:g} km/h"', ""]
    out += table("[catenary]", "catenary.", {"preset": catenary, **line})
    for index in range(count):
        name = "leading" if index == 0 else ("trailing" if count == 2 else f"pantograph{index + 1}")
        out += ["", *table("[[pantographs]]", "pantographs.",
                           {"name": name, "offset": -spacing * index if index else 0.0,
                            **{k: v for k, v in head.items() if k not in ("name", "citation")},
                            "preset": head["name"]})]
    out += ["", *table("[contact]", "contact.", defaults["contact"])]
    out += ["", *table("[run]", "run.", {"speed_kmh": speed_kmh, **defaults["run"], "filter_hz": 20.0,
                                         "solver": "auto"})]
    text = "\n".join(out) + "\n"
    _validates(text)
    return text


OPTIONS = {"run.speed_kmh": "--speed-kmh", "pantographs": "--spacing", "catenary.n_spans": "--spacing"}


def _validates(text: str) -> None:
    """The case as written must load: a speed or a spacing the schema refuses is the option's
    error, not a file that fails later."""
    try:
        case_from_dict(tomllib.loads(text))
    except CaseError as err:
        key = err.key or ""
        option = next((flag for prefix, flag in OPTIONS.items() if key.startswith(prefix)), "--catenary")
        raise CaseError(f"the case it would write is refused: {key}: {err.reason}", key=option) from None
