"""Case files: TOML validated into typed models, with presets, overrides and clear errors.

Units are SI throughout, except keys whose name says otherwise (``speed_kmh``). z is upward,
x runs along the track from the first support at x = 0.
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from . import presets
from .errors import CaseError

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
EndCondition = Literal["free", "pinned", "clamped"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --------------------------------------------------------------------------- catenary


class Suspension(_Strict):
    """Equivalent suspension at every support: mass on the bar, spring and dashpot to ground."""

    mass: NonNegativeFloat = 0.0  # kg
    stiffness: PositiveFloat  # N/m
    damping: NonNegativeFloat = 0.0  # N·s/m


class PointMasses(_Strict):
    """Lumped masses on the bar at x = offset + j·every (j = 0, 1, ...) inside the line."""

    mass: PositiveFloat  # kg
    every: PositiveFloat | None = None  # m; None: a single mass at ``offset``
    offset: NonNegativeFloat = 0.0  # m


class Wear(_Strict):
    """Wear of the contact surface, W(x) = (A/2)(1 − cos 2πx/λ), raising the surface."""

    amplitude: NonNegativeFloat  # m (A)
    wavelength: PositiveFloat  # m (λ)


class RigidCatenary(_Strict):
    """Overhead conductor rail: Euler–Bernoulli bar on equivalent Π suspensions."""

    type: Literal["rigid"] = "rigid"
    span: PositiveFloat  # m, distance between suspensions
    n_spans: Annotated[int, Field(ge=1)]
    bending_stiffness: PositiveFloat  # N·m² (EI)
    mass_per_length: PositiveFloat  # kg/m (ρA)
    element_length: PositiveFloat = 0.1  # m, target finite-element length
    ends: EndCondition | tuple[EndCondition, EndCondition] = "free"
    gravity: bool = True
    rayleigh: tuple[NonNegativeFloat, NonNegativeFloat] = (0.0, 0.0)  # (α 1/s, β s)
    suspension: Suspension
    point_masses: list[PointMasses] = []
    wear: Wear | None = None
    support_height_deviations: list[FiniteFloat] | None = None  # m, one per support, z up
    support_height_std: NonNegativeFloat = 0.0  # m, random installation tolerance of each support
    seed: int = 0  # seeds the random support heights (a study's replicates vary it)

    @property
    def length(self) -> float:
        """Length of the line in m."""
        return self.span * self.n_spans

    @property
    def end_conditions(self) -> tuple[EndCondition, EndCondition]:
        return (self.ends, self.ends) if isinstance(self.ends, str) else tuple(self.ends)


# --------------------------------------------------------------------------- pantographs


class Uplift(_Strict):
    """Uplift law F0(v) = static + aero·v², v in km/h, N."""

    static: FiniteFloat  # N
    aero: FiniteFloat = 0.0  # N/(km/h)²

    def force(self, speed_kmh: float) -> float:
        return self.static + self.aero * speed_kmh**2


class Pantograph(_Strict):
    """A lumped-mass chain (head first) or a moving constant force (``model = "force"``)."""

    name: str
    offset: FiniteFloat = 0.0  # m, position in the train: leading 0, trailing −spacing
    model: Literal["lumped", "force"] = "lumped"
    masses: list[PositiveFloat] | None = None  # kg, head first
    stiffnesses: list[PositiveFloat] | None = None  # N/m, k_i joins mass i to i+1, last to car
    dampings: list[NonNegativeFloat] | None = None  # N·s/m, like stiffnesses
    uplift: Uplift
    preset: str | None = None
    citation: str | None = None

    @model_validator(mode="after")
    def _chain_is_complete(self) -> Pantograph:
        chain = {"masses": self.masses, "stiffnesses": self.stiffnesses, "dampings": self.dampings}
        if self.model == "force":
            given = [k for k, v in chain.items() if v is not None]
            if given:
                raise ValueError(f"a 'force' pantograph has no {', '.join(given)}")
            return self
        missing = [k for k, v in chain.items() if v is None]
        if missing:
            raise ValueError(f"a lumped pantograph needs {', '.join(missing)} (or a preset)")
        lengths = {k: len(v) for k, v in chain.items()}
        if len(set(lengths.values())) != 1 or lengths["masses"] == 0:
            raise ValueError(f"masses, stiffnesses and dampings must have one equal, non-zero length; got {lengths}")
        return self


class Contact(_Strict):
    """Penalty contact, F = k_c·max(0, δ)."""

    stiffness: PositiveFloat = 82300.0  # N/m, the literature's value (see parameters.md)


class Run(_Strict):
    """How to run: speed, time step, solver, window and probes."""

    speed_kmh: PositiveFloat
    dt: PositiveFloat = 1e-4  # s
    solver: Literal["direct", "modal"] = "modal"
    integrator: Literal["newmark", "hht"] = "newmark"  # newmark: average acceleration
    hht_alpha: Annotated[float, Field(ge=-1.0 / 3.0, le=0.0)] = -0.05
    start: FiniteFloat | None = None  # m, leading pantograph's x at the first step
    end: FiniteFloat | None = None  # m, leading pantograph's x at the last step
    skip_spans: Annotated[int, Field(ge=0)] = 2  # spans dropped from statistics at each end
    probes: list[FiniteFloat] = []  # m, x of displacement probes
    filter_hz: PositiveFloat = 20.0  # low-pass cut-off for statistics (EN 50317/50318)
    mode_cutoff_hz: PositiveFloat = 150.0  # modal solver: keep catenary modes up to here, Hz

    @property
    def speed(self) -> float:
        """Speed in m/s."""
        return self.speed_kmh / 3.6


class Case(_Strict):
    """A complete, validated case."""

    title: str = ""
    description: str = ""
    catenary: RigidCatenary
    pantographs: list[Pantograph] = Field(min_length=1)
    contact: Contact = Contact()
    run: Run

    @property
    def train_extent(self) -> tuple[float, float]:
        offsets = [p.offset for p in self.pantographs]
        return min(offsets), max(offsets)

    @property
    def travel(self) -> tuple[float, float]:
        """(start, end): the leading pantograph's x at the first and last step, m."""
        lowest, highest = self.train_extent
        start = -lowest if self.run.start is None else self.run.start
        end = self.catenary.length - highest if self.run.end is None else self.run.end
        return start, end

    @property
    def window(self) -> tuple[float, float]:
        """x range of the statistics: the line less ``skip_spans`` spans at each end, m."""
        skip = self.run.skip_spans * self.catenary.span
        return skip, self.catenary.length - skip

    def to_toml_dict(self) -> dict[str, Any]:
        """The resolved case as plain data (no None values), suitable for metadata."""
        return self.model_dump(mode="json", exclude_none=True)


# --------------------------------------------------------------------------- loading


def load_case(path: str | Path, overrides: list[str] | dict[str, Any] | None = None) -> Case:
    """Read, resolve presets in, override and validate a case file.

    ``overrides`` are ``"dotted.key=value"`` strings (values in TOML syntax, bare words as
    strings) or a mapping of dotted keys to values. Raises CaseError naming file, key, reason.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise CaseError(f"cannot read the file ({err.strerror})", file=str(path)) from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"not valid TOML: {err}", file=str(path)) from None
    try:
        return case_from_dict(raw, overrides)
    except CaseError as err:
        raise err.located(str(path)) from None


def case_from_dict(raw: dict[str, Any], overrides: list[str] | dict[str, Any] | None = None) -> Case:
    """Validate a case given as plain data (the parsed TOML)."""
    data = copy.deepcopy(raw)
    _name_pantographs(data)  # first, so that overrides may address pantographs by name
    for key, value in _parse_overrides(overrides).items():
        _set_dotted(data, key, value)
    _name_pantographs(data)  # again, for pantographs that the overrides brought in
    data = _resolve_presets(data)
    try:
        case = Case.model_validate(data)
    except ValidationError as err:
        first = err.errors()[0]
        raise CaseError(_reason(first), key=_dotted(first["loc"])) from None
    check_geometry(case)
    return case


def _reason(error: dict) -> str:
    message = error["msg"].removeprefix("Value error, ")
    if error["type"] == "extra_forbidden":
        return "unknown key (check the spelling)"
    if error["type"] == "missing":
        return "required key is missing"
    return message


def _dotted(loc: tuple) -> str:
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        elif "[" in part or "(" in part:  # pydantic's tags for union members and validators
            continue
        else:
            text += f".{part}" if text else str(part)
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
    if part.isdigit() and int(part) < len(items):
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
    pantographs = data.get("pantographs")
    if isinstance(pantographs, list):
        for i, panto in enumerate(pantographs):
            if isinstance(panto, dict) and "preset" in panto:
                base = _preset("pantographs", panto["preset"], f"pantographs[{i}].preset")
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


def check_geometry(case: Case) -> None:
    """Checks that span several sections of the case. Raises CaseError with the key."""
    cat, run = case.catenary, case.run
    if cat.element_length > cat.span:
        raise CaseError(f"element_length {cat.element_length} m is longer than the span {cat.span} m",
                        key="catenary.element_length")
    n_supports = cat.n_spans + 1
    if cat.support_height_deviations is not None and len(cat.support_height_deviations) != n_supports:
        raise CaseError(f"needs one value per support ({n_supports}), got {len(cat.support_height_deviations)}",
                        key="catenary.support_height_deviations")
    for i, pm in enumerate(cat.point_masses):
        if pm.offset > cat.length:
            raise CaseError(f"offset {pm.offset} m lies beyond the line's end ({cat.length} m)",
                            key=f"catenary.point_masses[{i}].offset")
    names = [p.name for p in case.pantographs]
    for i, name in enumerate(names):
        if names.index(name) != i:
            raise CaseError(f"name {name!r} is used twice", key=f"pantographs[{i}].name")
    lowest, highest = case.train_extent
    if highest - lowest >= cat.length:
        raise CaseError(f"the pantographs span {highest - lowest} m, more than the line ({cat.length} m)",
                        key="pantographs")
    start, end = case.travel
    first, last = -lowest, cat.length - highest
    tol = 1e-9 * cat.length
    if start < first - tol:
        raise CaseError(f"start {start} m puts a pantograph before the line's start (minimum {first} m)",
                        key="run.start")
    if end > last + tol:
        raise CaseError(f"end {end} m puts a pantograph past the line's end (maximum {last} m)", key="run.end")
    if end <= start:
        raise CaseError(f"end ({end} m) must lie beyond start ({start} m)", key="run.end")
    if 2 * run.skip_spans >= cat.n_spans:
        raise CaseError(f"skipping {run.skip_spans} spans at each end leaves no analysis window "
                        f"on {cat.n_spans} spans", key="run.skip_spans")
    x0, x1 = case.window
    for i, panto in enumerate(case.pantographs):
        if start + panto.offset > x1 or end + panto.offset < x0:
            raise CaseError(f"pantograph {panto.name!r} never enters the analysis window [{x0}, {x1}] m",
                            key=f"pantographs[{i}].offset")
    for i, x in enumerate(run.probes):
        if not 0.0 <= x <= cat.length:
            raise CaseError(f"probe at {x} m lies outside the line [0, {cat.length}] m", key=f"run.probes[{i}]")
    steps = (end - start) / (run.speed * run.dt)
    if steps > 5e7:
        raise CaseError(f"the run would take {math.ceil(steps):.3g} steps; choose a larger dt or a shorter run",
                        key="run.dt")
    if run.filter_hz >= 0.5 / run.dt:
        raise CaseError(f"filter_hz {run.filter_hz} must be below the Nyquist frequency {0.5 / run.dt} Hz",
                        key="run.filter_hz")
