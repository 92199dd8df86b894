"""Case files: TOML validated into typed models, with presets, overrides and clear errors.

Units are SI throughout, except keys whose name says otherwise (``speed_kmh``). z is upward,
x runs along the track from the first support at x = 0.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import json
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args

from pydantic import (
    AfterValidator,
    BaseModel,
    Field,
    ValidationError,
    model_validator,
)

from . import presets
from ._reading import NotRegular, TooLarge, read_regular
from ._schema import (  # noqa: F401 - the strict types, re-exported for the case's users
    HEIGHT_KEYS,
    MAX_MAGNITUDE,
    MAX_SPEED_KMH,
    MIN_POSITIVE,
    MIN_SPEED_KMH,
    Count,
    EndCondition,
    FiniteFloat,
    Flag,
    NonNegativeFloat,
    PositiveFloat,
    Speed,
    StrictModel,
    Text,
    Zone,
    capped,
)
from .catenary import TYPES
from .errors import CaseError
from .plan import SOLVER_CHOICES

# --------------------------------------------------------------------------- pantographs


class Uplift(StrictModel):
    """Uplift law F0(v) = static + aero·v², v in km/h, N. Both terms push up (never negative)."""

    static: PositiveFloat  # N
    aero: NonNegativeFloat = 0.0  # N/(km/h)²

    def force(self, speed_kmh):
        """F0 at ``speed_kmh`` (a number or an array), N."""
        return self.static + self.aero * speed_kmh**2


MAX_BASE_DISPLACEMENT = 5.0  # m: a car body's height beyond any pantograph's working range
CarBodyHeight = Annotated[FiniteFloat, Field(ge=-MAX_BASE_DISPLACEMENT, le=MAX_BASE_DISPLACEMENT)]


class BaseMotion(StrictModel):
    """Vertical motion of the car body under a pantograph (the lowest spring's far end), m,
    within ±MAX_BASE_DISPLACEMENT.

    Either a harmonic z = amplitude·sin(2π·frequency_hz·t + phase_deg) or a ``table`` of
    [time s, displacement m] rows, linear between rows and held at its end values.
    """

    amplitude: CarBodyHeight | None = None  # m
    frequency_hz: PositiveFloat | None = None  # Hz
    phase_deg: FiniteFloat = 0.0  # degrees
    table: list[tuple[NonNegativeFloat, CarBodyHeight]] | None = None  # [[t s, z m], ...]

    @model_validator(mode="after")
    def _one_kind(self) -> BaseMotion:
        harmonic = self.amplitude is not None or self.frequency_hz is not None
        if harmonic == (self.table is not None):
            raise ValueError("give either amplitude and frequency_hz (a harmonic) or a table of [time, z] rows")
        if harmonic and (self.amplitude is None or self.frequency_hz is None):
            raise ValueError("a harmonic base motion needs both amplitude and frequency_hz")
        if self.table is not None:
            times = [row[0] for row in self.table]
            if len(times) < 2 or any(b <= a for a, b in itertools.pairwise(times)):
                raise ValueError("the table needs at least two rows with strictly increasing times")
        return self


PANTOGRAPH_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,63}")  # it names CSV columns, NetCDF labels and --set keys


def _pantograph_name(name: str) -> str:
    if not PANTOGRAPH_NAME.fullmatch(name):
        raise ValueError(f"name {name!r} is not allowed: a pantograph's name is a letter followed by up to 63 letters, "
                         "digits, '_' or '-' (it names columns of timeseries.csv and keys of --set)")
    return name



class Pantograph(StrictModel):
    """A lumped-mass chain (head first) or a moving constant force (``model = "force"``)."""

    name: Annotated[Text, AfterValidator(_pantograph_name)]
    offset: FiniteFloat = 0.0  # m, position in the train: leading 0, trailing −spacing
    model: Literal["lumped", "force"] = "lumped"
    masses: list[PositiveFloat] | None = None  # kg, head first
    stiffnesses: list[PositiveFloat] | None = None  # N/m, k_i joins mass i to i+1, last to car
    dampings: list[NonNegativeFloat] | None = None  # N·s/m, like stiffnesses
    uplift: Uplift
    strips: list[FiniteFloat] = Field(default=[0.0], min_length=1)  # m, collector strips along x
    head_length: PositiveFloat = 0.6  # m, the head's extent along the track (for spacing checks)
    base_motion: BaseMotion | None = None
    preset: str | None = None
    citation: str | None = None

    @model_validator(mode="after")
    def _chain_is_complete(self) -> Pantograph:
        chain = {"masses": self.masses, "stiffnesses": self.stiffnesses, "dampings": self.dampings}
        if self.model == "force":
            given = [k for k, v in chain.items() if v is not None]
            if self.base_motion is not None:
                given.append("base_motion")
            if given:
                raise ValueError(f"a 'force' pantograph has no {', '.join(given)}")
            return self
        missing = [k for k, v in chain.items() if v is None]
        if missing:
            raise ValueError(f"a lumped pantograph needs {', '.join(missing)} (or a preset)")
        lengths = {k: len(v) for k, v in chain.items()}
        if len(set(lengths.values())) != 1 or lengths["masses"] == 0:
            raise ValueError(f"masses, stiffnesses and dampings must have one equal, non-zero length; got {lengths}")
        if len(set(self.strips)) != len(self.strips):
            raise ValueError("strips must be at distinct positions")
        if max(self.strips) - min(self.strips) > self.head_length:
            raise ValueError(f"the strips span {max(self.strips) - min(self.strips):g} m, more than "
                             f"head_length {self.head_length:g} m")
        return self


class Contact(StrictModel):
    """Penalty contact, F = k_c·max(0, δ): k_c for the whole head, shared equally by its strips."""

    stiffness: PositiveFloat = 82300.0  # N/m, the literature's value (see parameters.md)


class Run(StrictModel):
    """How to run: speed, time step, solver, window and probes."""

    speed_kmh: Speed | None = None  # constant speed, km/h
    speed_profile: Annotated[list[tuple[FiniteFloat, Speed]], Field(min_length=1)] | None = None  # [[x m, km/h]]
    dt: PositiveFloat = 1e-4  # s
    solver: Literal[SOLVER_CHOICES] = "auto"  # auto: modal, unless one bar is too long for it (plan.SOLVERS)
    integrator: Literal["newmark", "hht"] = "newmark"  # newmark: average acceleration
    hht_alpha: Annotated[FiniteFloat, Field(ge=-1.0 / 3.0, le=0.0)] = -0.05
    start: FiniteFloat | None = None  # m, leading pantograph's x at the first step
    end: FiniteFloat | None = None  # m, leading pantograph's x at the last step
    skip_spans: Count = 2  # spans dropped from statistics at each end
    probes: list[FiniteFloat] = []  # m, x of displacement probes
    filter_hz: PositiveFloat = 20.0  # low-pass cut-off for statistics (EN 50317/50318)
    mode_cutoff_hz: PositiveFloat = 150.0  # modal solver: keep catenary modes up to here, Hz
    zones: list[Zone] = []  # stretches with statistics of their own

    def problems(self) -> list[tuple[str, str]]:
        """Combinations of keys that the types cannot check: (key below run, reason) pairs."""
        found = []
        if self.speed_kmh is None and self.speed_profile is None:
            found.append(("speed_kmh", "required key is missing (or give speed_profile = [[x m, km/h], ...])"))
        if self.speed_kmh is not None and self.speed_profile is not None:
            found.append(("speed_kmh", "give speed_kmh (constant) or speed_profile, not both"))
        if self.speed_profile is not None:
            xs = [row[0] for row in self.speed_profile]
            if any(b <= a for a, b in itertools.pairwise(xs)):
                found.append(("speed_profile", "positions must increase strictly"))
        names = [zone.name for zone in self.zones]
        for i, zone in enumerate(self.zones):
            if zone.end <= zone.start:
                found.append((f"zones.{zone.name}.end", f"end ({zone.end} m) must lie beyond start ({zone.start} m)"))
            if names.index(zone.name) != i:
                found.append((f"zones[{i}].name", f"zone name {zone.name!r} is used twice"))
        if "hht_alpha" in self.model_fields_set and self.integrator != "hht":
            found.append(("hht_alpha", f"is given but integrator is {self.integrator!r}, not \"hht\""))
        return found

    @property
    def reference_speed_kmh(self) -> float:
        """The constant speed, or the profile's first speed, km/h."""
        return self.speed_kmh if self.speed_kmh is not None else self.speed_profile[0][1]

    @property
    def speed(self) -> float:
        """Reference speed in m/s (the constant speed, or the profile's first)."""
        return self.reference_speed_kmh / 3.6


OUTPUT_VARIABLES = ("contact_force", "contact_force_filtered", "head_displacement", "wire_height", "position",
                    "speed", "probe_displacement", "support_uplift_max", "row_force", "contact_force_by_section")


class Output(StrictModel):
    """What a run keeps. Statistics are always taken on the full signal; then ``histories``
    ("full", or "none": statistics only), every ``decimate``-th sample of them, and the
    ``variables`` named (default: all) are kept."""

    histories: Literal["full", "none"] = "full"
    decimate: Annotated[Count, Field(ge=1, le=10**9)] = 1
    variables: list[Literal[OUTPUT_VARIABLES]] | None = None  # default: every variable

    def keeps(self, variable: str) -> bool:
        return self.variables is None or variable in self.variables


# the catenary types' sections, one per registered type (catenary.TYPES)
CatenarySection = Annotated[Union[tuple(kind.schema for kind in TYPES.values())],  # noqa: UP007
                            Field(discriminator="type")]


class Case(StrictModel):
    """A complete, validated case."""

    title: Text = ""
    description: Text = ""
    catenary: CatenarySection
    pantographs: list[Pantograph] = Field(min_length=1)
    contact: Contact = Contact()
    run: Run
    output: Output = Output()

    @property
    def train_extent(self) -> tuple[float, float]:
        """The rearmost and foremost contact points relative to the leading point, m."""
        behind = [p.offset + (min(p.strips) if p.model == "lumped" else 0.0) for p in self.pantographs]
        ahead = [p.offset + (max(p.strips) if p.model == "lumped" else 0.0) for p in self.pantographs]
        return min(behind), max(ahead)

    @property
    def travel(self) -> tuple[float, float]:
        """(start, end): the leading pantograph's x at the first and last step, m."""
        lowest, highest = self.train_extent
        x0, x1 = self.catenary.extent
        start = x0 - lowest if self.run.start is None else self.run.start
        end = x1 - highest if self.run.end is None else self.run.end
        return start, end

    @property
    def window(self) -> tuple[float, float]:
        """x range of the statistics: the line less ``skip_spans`` spans at each end, m."""
        return self.catenary.window(self.run.skip_spans)

    @property
    def zones(self) -> list[Zone]:
        """Every stretch with statistics of its own: the line's (overlaps, expansion joints),
        then the user's (run.zones)."""
        return [*self.catenary.zones(), *self.run.zones]

    def digest(self) -> str:
        """A short hash of the resolved case's content (a study names its cases by it)."""
        text = json.dumps(self.to_toml_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_toml_dict(self) -> dict[str, Any]:
        """The resolved case as plain data (no None values), suitable for metadata; it
        validates again to the same case."""
        data = self.model_dump(mode="json", exclude_none=True)
        if self.run.integrator != "hht":
            del data["run"]["hht_alpha"]  # a Newmark case with hht_alpha is refused
        return data


# --------------------------------------------------------------------------- loading


def load_case(path: str | Path, overrides: list[str] | dict[str, Any] | None = None) -> Case:
    """Read, resolve presets in, override and validate a case file.

    ``overrides`` are ``"dotted.key=value"`` strings (values in TOML syntax, bare words as
    strings) or a mapping of dotted keys to values. Raises CaseError naming file, key, reason.
    """
    path = Path(path)
    raw = read_toml(path)
    try:
        return case_from_dict(raw, overrides)
    except CaseError as err:
        raise err.located(str(path)) from None


MAX_FILE_BYTES = 16 * 2**20  # far above any case or study; a bigger file is not one
MAX_DEPTH = 16  # tables and arrays nested deeper than this are not a case


def read_toml(path: Path, *, key: str | None = None, what: str = "the file") -> dict[str, Any]:
    """Parse a TOML file, refusing what is not UTF-8 text, too large or nested too deeply
    (CaseError naming ``path``, or ``key`` when given)."""
    def fail(reason: str) -> CaseError:
        return CaseError(reason, key=key) if key else CaseError(reason, file=str(path))

    try:
        data = read_regular(path, MAX_FILE_BYTES)
    except TooLarge:
        raise fail(f"{what} is larger than {MAX_FILE_BYTES / 2**20:.0f} MiB, the most a case or study file "
                   "holds") from None
    except NotRegular:
        raise fail(f"{what} {str(path)!r} is not a regular file (a device, a FIFO or a folder)") from None
    except OSError as err:
        raise fail(f"cannot read {what} {str(path)!r} ({err.strerror})") from None
    if data.startswith((b"\xff\xfe", b"\xfe\xff")) or b"\x00" in data:
        raise fail(f"{what} is not UTF-8 text (binary, or UTF-16); save it as UTF-8")
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark (as some Windows editors write) is fine
    except UnicodeDecodeError as err:
        raise fail(f"{what} is not UTF-8 text (byte {err.start}: {data[err.start:err.start + 1]!r}); "
                   "save it as UTF-8") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise fail(f"{what} is not valid TOML: {err}") from None
    except RecursionError:
        raise fail(f"{what} nests tables or arrays more than {MAX_DEPTH} levels deep") from None
    if _depth(raw) > MAX_DEPTH:
        raise fail(f"{what} nests tables or arrays more than {MAX_DEPTH} levels deep")
    return raw


def _depth(value: Any) -> int:
    """How deeply tables and arrays nest in parsed TOML (iterative: no recursion limit)."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        node, level = stack.pop()
        if isinstance(node, dict | list):
            deepest = max(deepest, level + 1)
            if level + 1 <= MAX_DEPTH:
                stack.extend((child, level + 1) for child in (node.values() if isinstance(node, dict) else node))
    return deepest


def case_from_dict(raw: dict[str, Any], overrides: list[str] | dict[str, Any] | None = None) -> Case:
    """Validate a case given as plain data (the parsed TOML). Every problem found is reported
    in one CaseError, each with its key (pantographs named, as overrides address them)."""
    parsed = _parse_overrides(overrides)
    if _depth(raw) > MAX_DEPTH or _depth(parsed) > MAX_DEPTH:
        raise CaseError(f"the case nests tables or arrays more than {MAX_DEPTH} levels deep")
    data = copy.deepcopy(raw)
    _name_pantographs(data)  # first, so that overrides may address pantographs by name
    for key, value in parsed.items():
        _set_dotted(data, key, value)
    _name_pantographs(data)  # again, for pantographs that the overrides brought in
    data = _resolve_presets(data)
    try:
        case = Case.model_validate(data)
    except ValidationError as err:
        raise CaseError.of(schema_problems(Case, err, data)) from None
    problems = check_geometry(case)
    if problems:
        raise CaseError.of(problems)
    return case


def schema_problems(model: type[BaseModel], err: ValidationError, data: Any) -> list[tuple[str, str]]:
    """(key, reason) for every error of a validation. An unknown key names the nearest valid
    key, and the "missing" error of the key it most likely misspells is dropped."""
    errors = [(_clean(model, e["loc"]), e) for e in err.errors()]
    suggestions = {}
    for loc, error in errors:
        if error["type"] == "extra_forbidden":
            match = difflib.get_close_matches(str(loc[-1]), _fields_at(model, error["loc"][:-1]), n=1, cutoff=0.6)
            suggestions[loc] = match[0] if match else None
    misspelt = {loc[:-1] + (name,) for loc, name in suggestions.items() if name}
    problems = []
    for loc, error in errors:
        if error["type"] == "missing" and loc in misspelt:
            continue
        if error["type"] == "extra_forbidden":
            hint = suggestions.get(loc)
            reason = f"unknown key; did you mean {hint}?" if hint else "unknown key (check the spelling)"
        elif error["type"] == "missing":
            reason = "required key is missing"
        elif error["type"] == "union_tag_invalid":
            reason = f"unknown type {error['ctx']['tag']!r}; available: {error['ctx']['expected_tags']}"
        else:
            reason = error["msg"].removeprefix("Value error, ")
        problems.append((_dotted(loc, data), reason))
    return problems


def _clean(model: Any, loc: tuple) -> tuple:
    """A pydantic error location without the tags it adds for unions and validators."""
    clean, skip_tag = [], False
    for part in loc:
        if skip_tag:
            skip_tag = False
            continue
        if isinstance(part, str) and ("[" in part or "(" in part):
            continue
        clean.append(part)
        if isinstance(part, str):
            field = getattr(model, "model_fields", {}).get(part)
            skip_tag = field is not None and field.discriminator is not None
            model = _model_in(field.annotation) if field is not None else None
    return tuple(clean)


def _fields_at(model: Any, loc: tuple) -> list[str]:
    """The valid keys of the table at ``loc`` (pydantic's location, with a discriminated
    union's tag after its field: the tag picks the member) in the schema ``model``."""
    parts = iter(loc)
    for part in parts:
        if isinstance(part, int):
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return []
        if field.discriminator is not None:
            tag = next(parts, None)
            members = [m for m in get_args(field.annotation) if isinstance(m, type)]
            model = next((m for m in members if m.model_fields[field.discriminator].default == tag
                          or tag in get_args(m.model_fields[field.discriminator].annotation)), None)
        else:
            model = _model_in(field.annotation)
    return list(getattr(model, "model_fields", {}))


def _model_in(annotation: Any) -> Any:
    """The pydantic model inside an annotation such as ``list[X] | None`` (the first one)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _dotted(loc: tuple, data: Any = None) -> str:
    """A clean location as a dotted key; list entries that have a name are given by it."""
    text, node = "", data
    for part in loc:
        if isinstance(part, int):
            entry = node[part] if isinstance(node, list) and part < len(node) else None
            name = entry.get("name") if isinstance(entry, dict) else None
            addressable = isinstance(name, str) and PANTOGRAPH_NAME.fullmatch(name)  # else by its index
            text += f".{name}" if addressable else f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            node = None
    return text


def _parse_overrides(overrides) -> dict[str, Any]:
    if overrides is None:
        return {}
    if isinstance(overrides, dict):
        return dict(overrides)
    parsed = {}
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise CaseError(f"override {item!r} must look like key=value", key="--set")
        parsed[key.strip()] = parse_value(value.strip())
    return parsed


def parse_value(text: str) -> Any:
    """A TOML value (number, bool, array, inline table, quoted string) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise CaseError(f"the value nests arrays or tables more than {MAX_DEPTH} levels deep", key="--set") from None


def _set_dotted(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            index = _list_index(node, part, key)
            if last:
                node[index] = value
            else:
                node = node[index]
            continue
        if not isinstance(node, dict):
            raise CaseError(f"cannot set {key!r}: {'.'.join(parts[:i])!r} is not a table", key=key)
        if last:
            node[part] = value
        else:
            node = node.setdefault(part, {})


def _list_index(items: list, part: str, key: str) -> int:
    if part.isascii() and part.isdigit() and int(part) < len(items):  # "²" and "٣" are digits to str, not to int
        return int(part)
    names = [item.get("name") for item in items if isinstance(item, dict)]
    if part in names:
        return names.index(part)
    raise CaseError(f"no list entry {part!r} (give an index or a name)", key=key)


def _merge(base: dict, top: dict) -> dict:
    """Deep merge: tables merge key by key, everything else in ``top`` replaces ``base``."""
    merged = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _resolve_presets(data: dict) -> dict:
    catenary = data.get("catenary")
    if isinstance(catenary, dict) and "preset" in catenary:
        base = _preset("catenaries", catenary["preset"], "catenary.preset")
        data["catenary"] = _merge(base, {k: v for k, v in catenary.items() if k != "preset"})
    flexible = data["catenary"].get("flexible") if isinstance(data.get("catenary"), dict) else None
    if isinstance(flexible, dict) and "preset" in flexible:  # a portal line's flexible side
        base = _preset("catenaries", flexible["preset"], "catenary.flexible.preset")
        data["catenary"]["flexible"] = _merge(base, {k: v for k, v in flexible.items() if k != "preset"})
    pantographs = data.get("pantographs")
    if isinstance(pantographs, list):
        for i, panto in enumerate(pantographs):
            if isinstance(panto, dict) and "preset" in panto:
                base = _preset("pantographs", panto["preset"], _dotted(("pantographs", i, "preset"), data))
                base["preset"] = base.pop("name")
                pantographs[i] = _merge(base, {k: v for k, v in panto.items() if k != "preset"})
    return data


def _preset(kind: str, name: Any, key: str) -> dict:
    try:
        data = presets.get(kind, str(name))
    except KeyError as err:
        raise CaseError(err.args[0], key=key) from None
    if kind == "catenaries":
        data.pop("name")
        data.pop("citation")
    return data


def _name_pantographs(data: dict) -> None:
    """Unnamed pantographs are called leading/trailing (by offset) or pantograph<i>."""
    pantographs = data.get("pantographs")
    if not isinstance(pantographs, list) or not all(isinstance(p, dict) for p in pantographs):
        return
    if len(pantographs) <= 2:
        order = sorted(range(len(pantographs)), key=lambda i: -_number(pantographs[i].get("offset", 0.0)))
        labels = dict(zip(order, ("leading", "trailing")))
    else:
        labels = {i: f"pantograph{i + 1}" for i in range(len(pantographs))}
    for i, panto in enumerate(pantographs):
        panto.setdefault("name", labels[i])


def _number(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) else 0.0


def check_geometry(case: Case) -> list[tuple[str, str]]:
    """Checks that span several sections of the case: (key, reason) for each problem found."""
    run = case.run
    problems = [(f"run.{key}", reason) for key, reason in run.problems()]
    if problems:  # the checks below need a speed
        return problems
    problems = [(f"catenary.{key}", reason) for key, reason in case.catenary.problems()]
    where = {p.name: f"pantographs.{p.name}" for p in case.pantographs}
    names = [p.name for p in case.pantographs]
    for i, name in enumerate(names):
        if names.index(name) != i:
            problems.append((f"pantographs[{i}].name", f"name {name!r} is used twice"))
    if problems:  # the checks below assume a sound catenary and distinct names
        return problems
    problems += _spacing_problems(case, where)
    x_first, x_last = case.catenary.extent
    length = x_last - x_first
    lowest, highest = case.train_extent
    if highest - lowest >= length:
        rearmost = min(case.pantographs, key=lambda p: p.offset)  # its offset is what spreads the train
        return problems + [(f"{where[rearmost.name]}.offset", f"the pantographs span {highest - lowest} m, more "
                                                              f"than the line ({length} m)")]
    start, end = case.travel
    first, last = x_first - lowest, x_last - highest
    tol = 1e-9 * length
    if start < first - tol:
        problems.append(("run.start", f"start {start} m puts a pantograph before the line's start "
                                      f"(minimum {first} m)"))
    if end > last + tol:
        problems.append(("run.end", f"end {end} m puts a pantograph past the line's end (maximum {last} m)"))
    if end <= start:
        problems.append(("run.end", f"end ({end} m) must lie beyond start ({start} m)"))
    x0, x1 = case.window
    if x1 <= x0:
        problems.append(("run.skip_spans", f"skipping {run.skip_spans} spans at each end leaves no analysis "
                                           f"window on the line [{x_first}, {x_last}] m"))
    elif not problems:
        for panto in case.pantographs:
            if start + panto.offset > x1 or end + panto.offset < x0:
                problems.append((f"{where[panto.name]}.offset", f"pantograph {panto.name!r} never enters the "
                                                                 f"analysis window [{x0}, {x1}] m"))
    own = {zone.name for zone in case.catenary.zones()}
    for zone in run.zones:
        if zone.name in own:
            problems.append((f"run.zones.{zone.name}", f"zone name {zone.name!r} is one of the line's own zones; "
                                                       "choose another"))
        if zone.start < x_first or zone.end > x_last:
            problems.append((f"run.zones.{zone.name}", f"zone [{zone.start}, {zone.end}] m reaches beyond the line "
                                                       f"[{x_first}, {x_last}] m"))
    seen = set()
    for i, x in enumerate(run.probes):
        if not x_first <= x <= x_last:
            problems.append((f"run.probes[{i}]", f"probe at {x} m lies outside the line [{x_first}, {x_last}] m"))
        if x in seen:
            problems.append((f"run.probes[{i}]", f"probe at {x} m is given twice"))
        seen.add(x)
    if not problems:
        from .plan import budget_problems

        problems += budget_problems(case)
    if run.filter_hz >= 0.5 / run.dt:  # the step is what resolves: the filter is the standard's (EN 50317)
        problems.append(("run.dt", f"dt {run.dt:g} s puts the Nyquist frequency ({0.5 / run.dt:g} Hz) at or below "
                                   f"the statistics' filter (run.filter_hz = {run.filter_hz:g} Hz); choose dt below "
                                   f"{0.5 / run.filter_hz:g} s"))
    return problems


def _spacing_problems(case: Case, where: dict[str, str]) -> list[tuple[str, str]]:
    """Pantographs whose heads would overlap along the track."""
    problems = []
    ordered = sorted(case.pantographs, key=lambda p: p.offset)
    for behind, ahead in itertools.pairwise(ordered):
        clearance = 0.5 * (behind.head_length + ahead.head_length)
        if ahead.offset - behind.offset < clearance:
            problems.append((f"{where[ahead.name]}.offset",
                             f"pantograph {ahead.name!r} is {ahead.offset - behind.offset:g} m from "
                             f"{behind.name!r}; their heads need at least {clearance:g} m (head_length)"))
    return problems
