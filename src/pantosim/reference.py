"""The reference pages, generated so that they cannot drift from the code: every case-file and
study-file key from the pydantic schemas (type, unit, default, bounds and its docstring), the
output files' variables and units, and the presets with their citations. The documentation
site's configuration (``docs/conf.py``) writes them at every build; ``pantosim init`` reads the same key
records for its comments."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

from . import presets
from ._schema import MAX_MAGNITUDE, MIN_POSITIVE
from .case import OUTPUT_VARIABLES, Case
from .results import DESCRIPTIONS, UNITS
from .study.spec import StudySpec

UNIT = re.compile(r"^\[([^\]]+)\]\s*")
BOUNDS = (("gt", ">"), ("exclusiveMinimum", ">"), ("ge", "≥"), ("minimum", "≥"),
          ("lt", "<"), ("exclusiveMaximum", "<"), ("le", "≤"), ("maximum", "≤"))


@dataclass(frozen=True)
class Key:
    """One key of an input file, as its schema declares it."""

    key: str  # dotted, as --set takes it ("run.dt", "pantographs.offset")
    kind: str  # "float", "int", "list of float", "table", ...
    unit: str
    default: str  # "required", "none", or the default in TOML
    bounds: str
    text: str  # the docstring without its unit


def split_unit(description: str) -> tuple[str, str]:
    """("m", "Distance between ...") from "[m] Distance between ..."; the unit is "" if none."""
    text = " ".join((description or "").split())
    found = UNIT.match(text)
    return (found.group(1), text[found.end():]) if found else ("", text)


def toml_value(value: Any) -> str:
    """A value as TOML writes it: inline tables for dicts, arrays for lists and tuples; None
    (no value, which TOML cannot write) as "none"."""
    if value is None:
        return "none"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return json.dumps(value, ensure_ascii=False)  # numbers, strings and booleans are JSON's too


class _Walker:
    """Turns a model's JSON schema into ``Key`` records, depth first in declaration order."""

    def __init__(self, schema: dict):
        self.defs = schema.get("$defs", {})

    def resolve(self, node: dict) -> dict:
        while "$ref" in node:
            node = self.defs[node["$ref"].rsplit("/", 1)[1]]
        return node

    def table(self, node: dict) -> dict | None:
        """The object schema a node names (through optional, list and pair wrappers), if any."""
        node = self.resolve(node)
        if node.get("type") == "object" and "properties" in node:
            return node
        for option in node.get("anyOf", []):
            found = self.table(option)
            if found is not None:
                return found
        if node.get("type") == "array":
            for item in [node.get("items", {}), *node.get("prefixItems", [])]:
                found = self.table(item)
                if found is not None:
                    return found
        return None

    def kind(self, node: dict) -> str:
        node = self.resolve(node)
        if "const" in node:
            return f"\"{node['const']}\""
        if "enum" in node:
            return " | ".join(f"\"{v}\"" for v in node["enum"])
        options = [o for o in node.get("anyOf", node.get("oneOf", [])) if o.get("type") != "null"]
        if options:
            return " or ".join(dict.fromkeys(self.kind(o) for o in options))
        kind = node.get("type")
        if kind == "array":
            if "prefixItems" in node:
                return "[" + ", ".join(self.kind(item) for item in node["prefixItems"]) + "]"
            return f"list of {self.kind(node.get('items', {}))}"
        if kind == "object":
            return "table" if "properties" in node else "table of lists"
        return {"number": "float", "integer": "int", "boolean": "bool", "string": "string"}.get(kind, "any")

    def bounds(self, node: dict) -> str:
        node = self.resolve(node)
        for option in node.get("anyOf", []):
            if option.get("type") != "null":
                return self.bounds(option)
        found = [f"{sign} {node[name]:g}" for name, sign in BOUNDS if name in node]
        if node.get("type") == "array":
            inner = self.bounds(node.get("items", {}))
            count = [f"{sign} {node[name]} items" for name, sign in (("minItems", "≥"), ("maxItems", "≤"))
                     if name in node and "prefixItems" not in node]
            found += count + ([f"each {inner}"] if inner else [])
        if node.get("type") == "string" and "minLength" in node:
            found.append("not empty")
        return ", ".join(found)

    def keys(self, node: dict, prefix: str) -> list[Key]:
        node = self.resolve(node)
        required = set(node.get("required", []))
        found = []
        for name, field in node["properties"].items():
            unit, text = split_unit(field.get("description", ""))
            default = "required" if name in required else toml_value(field.get("default"))
            key = f"{prefix}{name}"
            found.append(Key(key, self.kind(field), unit, default, self.bounds(field), text))
            inner = self.table(field)
            if inner is not None and "discriminator" not in field:
                found += self.keys(inner, f"{key}.")
        return found


def case_keys(catenary_type: str) -> list[Key]:
    """Every key of a case whose ``[catenary]`` is of ``catenary_type``."""
    schema = Case.model_json_schema()
    walker = _Walker(schema)
    mapping = schema["properties"]["catenary"]["discriminator"]["mapping"]
    catenary = walker.resolve({"$ref": mapping[catenary_type]})
    found = []
    for key in walker.keys(schema, ""):
        if key.key == "catenary":
            found.append(key)
            found += walker.keys(catenary, "catenary.")
        elif not key.key.startswith("catenary."):
            found.append(key)
    return found


def study_keys() -> list[Key]:
    """Every key of a study file (its ``[base]`` is a case)."""
    schema = StudySpec.model_json_schema()
    return _Walker(schema).keys(schema, "")


def _entries(keys: list[Key]) -> list[str]:
    """A definition list: the key with its type, unit, default and bounds, then its meaning."""
    lines = []
    for key in keys:
        facts = [f"*{key.kind}*", key.unit and f"{key.unit}",
                 "required" if key.default == "required" else f"default `{key.default}`", key.bounds]
        lines += [f"`{key.key}` · " + " · ".join(fact for fact in facts if fact), f": {key.text or '—'}", ""]
    return lines


def case_file_page() -> str:
    """The case-file reference, one table per catenary type and one for the rest."""
    from .catenary import TYPES

    lines = [
        "# Case-file keys",
        "",
        "Generated from the schema at build time (`pantosim.reference`); a key's meaning is its",
        "docstring in the source. Keys are written dotted as `--set` takes them; a list of tables",
        "(`[[pantographs]]`, `[[catenary.sections]]`) shows its keys under its own name.",
        "",
        "Every number is finite and at most "
        f"{MAX_MAGNITUDE:g} in magnitude; a positive quantity is at least {MIN_POSITIVE:g}; an integer",
        "is a valid float, but a boolean or a string is never a number. Units are SI, except where a",
        "key's name says otherwise (`speed_kmh`, `frequency_hz`, `phase_deg`).",
        "",
    ]
    shared = [key for key in case_keys("rigid") if not key.key.startswith("catenary.")]
    lines += ["## The pantographs, the contact, the run and the outputs", "", *_entries(shared), ""]
    for name in TYPES:
        keys = [key for key in case_keys(name) if key.key.startswith("catenary.")]
        lines += [f"## `[catenary]` with `type = \"{name}\"`", "", *_entries(keys), ""]
    lines += ["## Study files", "", "A study file's `base` is a case (a path, or an inline table with",
              "the keys above); `sweep` keys are dotted case keys.", "", *_entries(study_keys()), ""]
    return "\n".join(lines)


def output_page() -> str:
    """The variables of result.nc and timeseries.csv, with their units."""
    lines = ["# Output files", "",
             "A run folder holds `result.nc` (NetCDF, the histories), `timeseries.csv` (the same per",
             "pantograph, one column per variable and pantograph), `summary.json` (the statistics, the",
             "resolved case, the run's facts and the citations of the presets used), `forces.png` (the",
             "picture of the run) and `.pantosim.json` (the marker that makes the folder pantosim's).",
             "Generated from `pantosim.results` at build time.", "",
             "| variable | unit | meaning | kept by `output.variables` |", "|---|---|---|---|"]
    for name, meaning in DESCRIPTIONS.items():
        optional = "yes" if name in OUTPUT_VARIABLES else "coordinate"
        lines.append(f"| `{name}` | {UNITS[name] or '—'} | {meaning} | {optional} |")
    lines += ["", "## summary.json", "",
              "| key | what it holds |", "|---|---|",
              *(f"| `{key}` | {text} |" for key, text in SUMMARY_KEYS.items())]
    return "\n".join(lines) + "\n"


SUMMARY_KEYS = {
    "pantographs": "per pantograph, over the analysis window: `mean`, `std`, `stat_max` (Fm + 3σ), `stat_min` "
                   "(Fm − 3σ), `max`, `min` (N, filtered) and `contact_loss_pct` (%, unfiltered)",
    "zones": "the same statistics per zone (the line's overlaps, joints and portal stretches, then `run.zones`)",
    "support_uplift_max": "the largest upward displacement of a support in the window, m",
    "run": "the run's facts: `steps`, `dt` (s), `simulated_time_s`, `wall_time_s`, `solver`, `window_m`, "
           "`speed_kmh_range`, `complete` (whether it reached run.end), the catenary's description, and "
           "`counters`: `active_set_solves`, `max_rows_in_contact` and `contact_losses` per pantograph",
    "citations": "the source of every preset used, by the key it fills (`catenary`, `pantographs.<name>`)",
    "warnings": "what the checks before the run warned about",
    "case_id": "a hash of the resolved case (a study names its cases by it)",
    "units": "the units of the numbers above",
}


def presets_page() -> str:
    """Every named preset with its values and its citation."""
    lines = ["# Presets", "",
             "Named parameter sets, stored as TOML files in `pantosim/presets/`; a case names one with",
             "`preset = \"...\"` in `[catenary]` or a `[[pantographs]]` table, and any key given beside it",
             "overrides it. A run's `summary.json` (and `Result.citations`) keeps the citation of every",
             "preset it used. `pantosim presets NAME` prints one. Generated at build time.", ""]
    for kind, title in (("catenaries", "Catenaries"), ("pantographs", "Pantographs")):
        lines += [f"## {title}", ""]
        for name in presets.names(kind):
            data = presets.get(kind, name)
            citation = " ".join(data.pop("citation").split())
            data.pop("name")
            lines += [f"### `{name}`", "", f"**Source.** {citation}", "", "| key | value |", "|---|---|"]
            lines += [f"| `{key}` | `{toml_value(value)}` |" for key, value in data.items()]
            lines.append("")
    return "\n".join(lines)


PAGES = {"case-file.md": case_file_page, "output.md": output_page, "presets.md": presets_page}
