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
import math
import re
import tomllib
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args

from pydantic import (
    AfterValidator,
    BaseModel,
    Field,
    ValidationError,
    create_model,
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
    capped,
)
from .errors import CaseError

# --------------------------------------------------------------------------- catenary


class Suspension(StrictModel):
    """Equivalent suspension at every support: mass on the bar, spring and dashpot to ground."""

    mass: NonNegativeFloat = 0.0  # kg
    stiffness: PositiveFloat  # N/m
    damping: NonNegativeFloat = 0.0  # N·s/m


class PointMasses(StrictModel):
    """Lumped masses on the bar at x = offset + j·every (j = 0, 1, ...) inside the line."""

    mass: PositiveFloat  # kg
    every: PositiveFloat | None = None  # m; None: a single mass at ``offset``
    offset: NonNegativeFloat = 0.0  # m


class Joint(StrictModel):
    """Expansion or busbar joints in the bar, at x = offset + j·every (j = 0, 1, ...) inside the
    bar, or once at ``offset``: a lumped mass, and a stretch of ``length`` centred on the joint
    whose bending stiffness is ``stiffness_factor`` times the bar's (resolved to whole elements:
    those whose middle lies in it), or, for a hinge, whose rotational stiffness is
    ``rotational_stiffness`` (the stretch gets EI = k_θ·l, l its resolved length, so that its
    bending compliance l/EI is 1/k_θ). ``misalignment_std`` gives each joint a seeded random
    misalignment: the contact surface rises (or dips) by h ~ N(0, std) at the joint, along a
    raised cosine over the joint's stretch. Expansion joints get a statistics zone each."""

    kind: Literal["busbar", "expansion"] = "busbar"
    offset: NonNegativeFloat = 0.0  # m
    every: PositiveFloat | None = None  # m; None: a single joint at ``offset``
    mass: NonNegativeFloat = 0.0  # kg
    length: PositiveFloat = 0.5  # m
    stiffness_factor: PositiveFloat = 1.0  # EI in the stretch / EI of the bar
    rotational_stiffness: PositiveFloat | None = None  # N·m/rad: a hinge (instead of stiffness_factor)
    misalignment_std: Annotated[NonNegativeFloat, AfterValidator(
        lambda s: _within_a_wire(3 * s, "3·misalignment_std") / 3)] = 0.0  # m, seeded random height of each bump

    @model_validator(mode="after")
    def _one_stiffness(self) -> Joint:
        if self.rotational_stiffness is not None and "stiffness_factor" in self.model_fields_set:
            raise ValueError("give stiffness_factor or rotational_stiffness (a hinge), not both")
        return self

    def positions(self, length: float) -> list[float]:
        """x of every joint of the series on a bar of ``length`` (m), from the bar's start."""
        if self.every is None:
            return [self.offset]
        count = capped(max(length * (1 + 1e-12) - self.offset, 0.0) / self.every) + 1
        return [self.offset + j * self.every for j in range(min(count, 10**7))]


class EndRamp(StrictModel):
    """The end approach of a bar: its last ``length`` metres bend up, away from the pantograph,
    by ``rise`` at the tip. No published figures exist; the defaults are this project's
    assumption (see README)."""

    length: PositiveFloat = 6.0  # m
    rise: NonNegativeFloat = 0.01  # m


def _within_a_wire(depth: float, what: str) -> float:
    if depth > MAX_IRREGULARITY:
        raise ValueError(f"{what} {depth:g} m is deeper than any contact wire or conductor rail's wear allowance "
                         f"(at most {MAX_IRREGULARITY:g} m)")
    return depth


MAX_IRREGULARITY = 0.02  # m: deeper than the whole section of any contact wire (AC-150: 14.8 mm high)


class Wear(StrictModel):
    """Wear of the contact surface, W(x) = (A/2)(1 − cos 2πx/λ), raising the surface; with
    ``random_std`` > 0 plus a seeded random wear: depths |N(0, σ)| (wear only removes) at knots
    every λ, joined by a monotone cubic (PCHIP, so never negative). A and 3σ are at most
    MAX_IRREGULARITY."""

    amplitude: Annotated[NonNegativeFloat, AfterValidator(lambda a: _within_a_wire(a, "the amplitude"))]  # m (A)
    wavelength: PositiveFloat  # m (λ)
    random_std: Annotated[NonNegativeFloat, AfterValidator(lambda s: _within_a_wire(3 * s, "3·random_std") / 3)] = 0.0


class _BarKeys(StrictModel):
    """Keys that describe one bar (one anchor section): the line's defaults, or a section's own."""

    span: PositiveFloat  # m, distance between suspensions
    n_spans: Annotated[Count, Field(ge=1)] | None = None  # with sections: each section's default
    bending_stiffness: PositiveFloat  # N·m² (EI)
    mass_per_length: PositiveFloat  # kg/m (ρA)
    element_length: PositiveFloat = 0.1  # m, target finite-element length
    ends: EndCondition | tuple[EndCondition, EndCondition] = "free"
    rayleigh: tuple[NonNegativeFloat, NonNegativeFloat] = (0.0, 0.0)  # (α 1/s, β s)
    suspension: Suspension
    point_masses: list[PointMasses] = []  # offsets from the bar's start
    joints: list[Joint] = []  # offsets from the bar's start
    wear: Wear | None = None
    end_ramps: EndRamp | tuple[EndRamp | None, EndRamp | None] | None = None  # both ends, or (start, end)
    support_height_deviations: list[FiniteFloat] | None = None  # m, one per support, z up
    support_height_std: NonNegativeFloat = 0.0  # m, random installation tolerance of each support


BAR_KEYS = tuple(_BarKeys.model_fields)


def _section_model() -> type[StrictModel]:
    """``Section``: a ``start``, an optional ``seed``, and every bar key of ``_BarKeys``,
    optional (an omitted one takes the ``[catenary]`` value), with the same constraints."""
    def optional(field):
        kind = Annotated[field.annotation, *field.metadata] if field.metadata else field.annotation
        return kind | None, None

    bar_keys = {name: optional(field) for name, field in _BarKeys.model_fields.items()}
    return create_model(
        "Section", __base__=StrictModel, __doc__=(
            "One anchor section of a line: its own bar from x = ``start`` (its first support, m) "
            "over ``n_spans`` spans. Every other key is optional; an omitted one takes the "
            "``[catenary]`` value. Positions inside the section (point masses, joints) are "
            "measured from its start."),
        start=(NonNegativeFloat, ...),  # m
        seed=(Annotated[Count, Field(lt=2**63)] | None, None),  # default: derived from catenary.seed and the index
        **bar_keys)


Section = _section_model()


RIGID_UPLIFT_LIMIT = 0.5  # m: a conductor rail lifted this far has left its clamps' travel many times over
EXPANSION_ZONE_SPANS = 0.5  # an expansion joint's zone reaches this many spans to either side


class RigidCatenary(_BarKeys):
    """Overhead conductor rail: Euler–Bernoulli bars on equivalent Π suspensions; one bar, or a
    chain of anchor sections (``sections``) that may overlap."""

    type: Literal["rigid"] = "rigid"
    gravity: Flag = True
    seed: Annotated[Count, Field(lt=2**63)] = 0  # seeds the random support heights (a study's replicates vary it)
    sections: list[Section] | None = None  # anchor sections in order along x (None: one bar from x = 0)

    def bars(self) -> list[RigidCatenary]:
        """The line's bars, each as a one-bar catenary starting at its own x = 0 (see
        ``starts``): the sections with the line's values as defaults, or the line itself.
        Section 0 keeps the line's seed, so one explicit section is the line without sections."""
        return list(self._bars)

    @cached_property
    def _bars(self) -> tuple[RigidCatenary, ...]:  # validated once (the model is frozen)
        if self.sections is None:
            return (self,)
        base = self.model_dump(exclude={"sections"})
        bars = []
        for index, section in enumerate(self.sections):
            own = {key: getattr(section, key) for key in section.model_fields_set - {"start"}}
            own.setdefault("seed", self.seed if index == 0 else _derived_seed(self.seed, index))
            bars.append(RigidCatenary.model_validate({**base, **own}))
        return tuple(bars)

    @property
    def starts(self) -> list[float]:
        """x of each bar's first support, m."""
        return [0.0] if self.sections is None else [s.start for s in self.sections]

    @property
    def length(self) -> float:
        """Length of one bar in m (its n_spans spans)."""
        return self.span * self.n_spans

    @property
    def end_conditions(self) -> tuple[EndCondition, EndCondition]:
        return (self.ends, self.ends) if isinstance(self.ends, str) else tuple(self.ends)

    @property
    def ramps(self) -> tuple[EndRamp | None, EndRamp | None]:
        """The end ramps at the start and at the end of the bar (None: level to the tip)."""
        return (self.end_ramps, self.end_ramps) if not isinstance(self.end_ramps, tuple) else self.end_ramps

    @property
    def extent(self) -> tuple[float, float]:
        """x of the line's first and last point, m."""
        if self.sections is None:
            return 0.0, self.length
        ends = [start + bar.length for start, bar in zip(self.starts, self.bars())]
        return self.starts[0], max(ends)

    def window(self, skip_spans: int) -> tuple[float, float]:
        """The line less ``skip_spans`` spans at each end (of its first and last bar), m."""
        bars, starts = self.bars(), self.starts
        return starts[0] + skip_spans * bars[0].span, starts[-1] + bars[-1].length - skip_spans * bars[-1].span

    def zones(self) -> list[Zone]:
        """The line's own zones: every overlap of two sections, and every expansion joint (half
        a span to either side of it)."""
        found = []
        bars, starts = self.bars(), self.starts
        for k in range(len(bars) - 1):
            end = starts[k] + bars[k].length
            if starts[k + 1] < end:
                found.append(Zone(name=f"overlap {k + 1}-{k + 2}", start=starts[k + 1], end=end))
        for start, bar in zip(starts, bars):
            for joint in bar.joints:
                if joint.kind != "expansion":
                    continue
                for x in joint.positions(bar.length):
                    reach = EXPANSION_ZONE_SPANS * bar.span
                    name = f"expansion joint at {start + x:g} m"
                    found.append(Zone(name=name, start=max(start, start + x - reach),
                                      end=min(start + bar.length, start + x + reach)))
        return found

    def size(self, cutoff_hz: float) -> dict[str, int]:
        """What the model will hold, known before it is built: DOFs, supports, lumped masses
        and (an over-estimate of) the modes below ``cutoff_hz``: the bar's bending modes up to
        wavenumber (ω²ρA/EI)^¼, plus one per suspension. Over sections: the sums, and under
        ``distinct_modes`` the modes of the distinct bars only (the modal solver's memory),
        under ``section_modes`` (``_dofs``, ``_supports``) the most of any one bar."""
        if self.sections is not None:
            sizes = [bar.size(cutoff_hz) for bar in self.bars()]
            total = {key: sum(size[key] for size in sizes) for key in sizes[0]}
            distinct = {bar.model_dump_json(exclude=HEIGHT_KEYS): size for bar, size in zip(self.bars(), sizes)}
            total["distinct_modes"] = sum(size["modes"] for size in distinct.values())
            total["distinct_dofs"] = sum(size["dofs"] for size in distinct.values())
            for key in ("modes", "dofs", "supports"):
                total[f"section_{key}"] = max(size[key] for size in sizes)
            total["sections"] = len(sizes)
            return total
        per_span = max(1, capped(math.ceil(min(self.span / self.element_length - 1e-9, 1e18))))
        def count(series):
            return sum(1 if item.every is None else capped(max(self.length - item.offset, 0.0) / item.every) + 1
                       for item in series)

        wear = self.wear
        knots = capped(self.length / wear.wavelength) + 2 if wear is not None and wear.random_std > 0 else 0
        wavenumber = (2 * math.pi * cutoff_hz) ** 0.5 * (self.mass_per_length / self.bending_stiffness) ** 0.25
        dofs = 2 * (per_span * self.n_spans + 1)
        modes = min(dofs, capped(1.2 * self.length * wavenumber / math.pi) + self.n_spans + 1 + 8)
        return {"dofs": dofs, "supports": self.n_spans + 1, "point_masses": count(self.point_masses),
                "joints": count(self.joints), "wear_knots": knots, "modes": modes,
                "distinct_modes": modes, "distinct_dofs": dofs, "section_modes": modes, "section_dofs": dofs,
                "section_supports": self.n_spans + 1, "sections": 1}

    @property
    def uplift_limit(self) -> float:
        """The contact line's rise from rest, m, beyond which its linear model means nothing."""
        return RIGID_UPLIFT_LIMIT

    def element_lengths(self) -> dict[str, float]:
        """Every element-length key of the line (dotted, below catenary) with its value, m: the
        line's, and each section's own."""
        found = {"element_length": self.element_length}
        for k, section in enumerate(self.sections or []):
            if section.element_length is not None:
                found[f"sections.{k}.element_length"] = section.element_length
        return found

    def problems(self) -> list[tuple[str, str]]:
        """Geometry that the schema's types cannot check: (key below catenary, reason) pairs."""
        if self.sections is None:
            if self.n_spans is None:
                return [("n_spans", "required key is missing (or give sections)")]
            return self._bar_problems()
        if not self.sections:
            return [("sections", "give at least one section (or leave sections out for one bar)")]
        found = []
        for k, section in enumerate(self.sections):
            if section.n_spans is None and self.n_spans is None:
                found.append((f"sections[{k}].n_spans", "required key is missing (or give catenary.n_spans)"))
        if found:
            return found
        bars, starts = self.bars(), self.starts
        for k, bar in enumerate(bars):
            found += [(f"sections[{k}].{key}", reason) for key, reason in bar._bar_problems()]
        for k in range(len(bars) - 1):
            end = starts[k] + bars[k].length
            if starts[k + 1] <= starts[k]:
                found.append((f"sections[{k + 1}].start", f"start {starts[k + 1]} m must lie beyond section {k + 1}'s "
                                                          f"start ({starts[k]} m): sections go in order along x"))
            elif starts[k + 1] > end:
                found.append((f"sections[{k + 1}].start", f"start {starts[k + 1]} m leaves a gap after section "
                                                          f"{k + 1}, which ends at {end} m: sections must touch or "
                                                          "overlap"))
            elif starts[k + 1] < starts[k] + 0.5 * bars[k].length:
                found.append((f"sections[{k + 1}].start", f"section {k + 2} overlaps more than half of section "
                                                          f"{k + 1}: overlaps are a few spans of two bars"))
        for k in range(len(bars) - 2):
            end = starts[k] + bars[k].length
            if starts[k + 2] <= end:
                found.append((f"sections[{k + 2}].start", f"section {k + 3} starts at {starts[k + 2]} m, before "
                                                          f"section {k + 1} ends ({end} m): at most two bars may "
                                                          "overlap at any point"))
        return found

    def _bar_problems(self) -> list[tuple[str, str]]:
        found = _length_problems(self.length, "n_spans")
        if self.element_length > self.span:
            found.append(("element_length", f"element_length {self.element_length} m is longer than the span "
                                            f"{self.span} m"))
        n_supports = self.n_spans + 1
        if self.support_height_deviations is not None and len(self.support_height_deviations) != n_supports:
            found.append(("support_height_deviations", f"needs one value per support ({n_supports}), got "
                                                       f"{len(self.support_height_deviations)}"))
        start, end = self.ramps
        if start is not None and end is not None and start.length + end.length > self.length:
            found.append(("end_ramps", f"the ramps ({start.length} m and {end.length} m) are longer together than "
                                       f"the line ({self.length} m)"))
        for i, joint in enumerate(self.joints):
            if joint.offset > self.length:
                found.append((f"joints[{i}].offset", f"offset {joint.offset} m lies beyond the line's end "
                                                     f"({self.length} m)"))
            if joint.every is not None and joint.every < joint.length:
                found.append((f"joints[{i}].every", f"joints every {joint.every} m would overlap: each one's stretch "
                                                    f"is {joint.length} m long"))
            if joint.length < self.element_length:
                found.append((f"joints[{i}].length", f"length {joint.length} m is shorter than one element "
                                                     f"(element_length {self.element_length} m): the joint's stretch "
                                                     "would hold no element; give a longer joint or a finer mesh"))
        for i, pm in enumerate(self.point_masses):
            if pm.offset > self.length:
                found.append((f"point_masses[{i}].offset", f"offset {pm.offset} m lies beyond the line's end "
                                                           f"({self.length} m)"))
        return found


class Wire(StrictModel):
    """A tensioned wire of a flexible catenary: an Euler–Bernoulli beam under axial tension."""

    tension: PositiveFloat  # N
    bending_stiffness: PositiveFloat  # N·m² (EI)
    mass_per_length: PositiveFloat  # kg/m (ρA)

    @property
    def wave_speed(self) -> float:
        """Speed of transverse waves √(T/ρA) of the wire as a string, m/s."""
        return math.sqrt(self.tension / self.mass_per_length)


class Droppers(StrictModel):
    """The droppers of every span: at ``positions`` (m from the span's first support), each a
    spring of ``stiffness`` that acts in tension only, with a clamp mass on each wire."""

    positions: list[PositiveFloat] = Field(min_length=1)  # m, from each span's first support, increasing
    stiffness: PositiveFloat  # N/m, in tension
    clamp_mass_contact: NonNegativeFloat = 0.0  # kg, on the contact wire
    clamp_mass_messenger: NonNegativeFloat = 0.0  # kg, on the messenger wire


class SteadyArm(StrictModel):
    """The steady arm at every support: a mass on the contact wire and a spring to ground."""

    stiffness: PositiveFloat  # N/m, vertical
    mass: NonNegativeFloat = 0.0  # kg, lumped on the contact wire


class MessengerSupport(StrictModel):
    """The messenger wire's support at every pole: a spring (and dashpot) to ground."""

    stiffness: PositiveFloat  # N/m, vertical
    mass: NonNegativeFloat = 0.0  # kg, lumped on the messenger wire
    damping: NonNegativeFloat = 0.0  # N·s/m


class FlexibleCatenary(StrictModel):
    """Flexible catenary: a contact wire hung from a messenger wire by droppers, both wires
    tensioned beams pinned at the first and last support. Heights are from the contact wire's
    design height at the supports (z = 0); the messenger sits ``encumbrance`` above it there, and
    the contact wire sags by ``presag`` at mid-span (a parabola through the supports). The
    dropper lengths are found so that the contact wire takes those heights at rest."""

    type: Literal["flexible"] = "flexible"
    span: PositiveFloat  # m
    n_spans: Annotated[Count, Field(ge=2)]
    contact_wire: Wire
    messenger_wire: Wire
    droppers: Droppers
    steady_arm: SteadyArm
    messenger_support: MessengerSupport
    encumbrance: PositiveFloat = 1.2  # m, messenger above the contact wire at the supports (system height)
    presag: NonNegativeFloat = 0.0  # m, the contact wire's design sag at mid-span
    stagger: NonNegativeFloat = 0.0  # m, lateral offset of the contact wire at the supports, alternating (reports only)
    element_length: PositiveFloat = 0.5  # m, target finite-element length (the mesh also has nodes at droppers)
    rayleigh: tuple[NonNegativeFloat, NonNegativeFloat] = (0.0, 0.0)  # (α 1/s, β s)
    wear: Wear | None = None
    seed: Annotated[Count, Field(lt=2**63)] = 0  # a study's replicate number (no random input yet)

    @property
    def length(self) -> float:
        """Length of the line, m."""
        return self.span * self.n_spans

    @property
    def extent(self) -> tuple[float, float]:
        return 0.0, self.length

    def window(self, skip_spans: int) -> tuple[float, float]:
        """The line less ``skip_spans`` spans at each end, m."""
        return skip_spans * self.span, self.length - skip_spans * self.span

    def zones(self) -> list[Zone]:
        return []

    @property
    def uplift_limit(self) -> float:
        """Half the system height: by then the droppers have long gone slack and the wires are far
        from the small deflections of the linear model, m."""
        return 0.5 * self.encumbrance

    def element_lengths(self) -> dict[str, float]:
        """The element-length key (below catenary) with its value, m."""
        return {"element_length": self.element_length}

    def intervals(self) -> list[int]:
        """Elements in each stretch of a span between support, droppers and support."""
        breaks = [0.0, *self.droppers.positions, self.span]
        return [max(1, capped(math.ceil(min((b - a) / self.element_length - 1e-9, 1e18))))
                for a, b in itertools.pairwise(breaks)]

    def size(self, cutoff_hz: float) -> dict[str, int]:
        """DOFs, supports, lumped masses and (an over-estimate of) the modes below ``cutoff_hz``:
        each wire's modes up to the wavenumber of a tensioned beam at the cut-off, plus one per
        support and dropper."""
        nodes = sum(self.intervals()) * self.n_spans + 1
        dofs = 4 * nodes - 4
        omega = 2 * math.pi * cutoff_hz
        modes = 0
        for wire in (self.contact_wire, self.messenger_wire):
            ei, t, mu = wire.bending_stiffness, wire.tension, wire.mass_per_length
            wavenumber = math.sqrt((-t + math.sqrt(t * t + 4 * ei * mu * omega**2)) / (2 * ei))
            modes += capped(1.2 * self.length * wavenumber / math.pi)
        droppers = len(self.droppers.positions) * self.n_spans
        modes = min(dofs, modes + self.n_spans + 1 + droppers + 8)
        masses = 2 * droppers + 2 * (self.n_spans + 1)
        return {"dofs": dofs, "supports": self.n_spans + 1, "point_masses": masses, "joints": 0, "wear_knots": 0,
                "modes": modes, "distinct_modes": modes, "distinct_dofs": dofs, "section_modes": modes,
                "section_dofs": dofs, "section_supports": self.n_spans + 1, "sections": 1, "dense_modes": True,
                "fixed_rows": droppers}

    def problems(self) -> list[tuple[str, str]]:
        """Geometry that the schema's types cannot check: (key below catenary, reason) pairs."""
        found = _length_problems(self.length, "n_spans")
        positions = self.droppers.positions
        if any(b <= a for a, b in itertools.pairwise(positions)):
            found.append(("droppers.positions", "positions must increase strictly along the span"))
        if positions[-1] >= self.span:
            found.append(("droppers.positions", f"a dropper at {positions[-1]} m lies at or beyond the span's end "
                                                f"({self.span} m): positions are measured from the span's first "
                                                "support"))
        if self.element_length > self.span:
            found.append(("element_length", f"element_length {self.element_length} m is longer than the span "
                                            f"{self.span} m"))
        if self.presag >= self.encumbrance:
            found.append(("presag", f"presag {self.presag} m reaches the messenger's height at the supports "
                                    f"(encumbrance {self.encumbrance} m)"))
        found += _random_wear_problems(self.wear)
        return found


class RigidSide(StrictModel):
    """The conductor rail of a portal line: a rigid bar on equivalent suspensions, one every
    ``span``."""

    span: PositiveFloat  # m
    n_spans: Annotated[Count, Field(ge=1)]
    bending_stiffness: PositiveFloat  # N·m² (EI)
    mass_per_length: PositiveFloat  # kg/m (ρA)
    suspension: Suspension
    element_length: PositiveFloat = 0.1  # m
    rayleigh: tuple[NonNegativeFloat, NonNegativeFloat] = (0.0, 0.0)  # (α 1/s, β s)

    @property
    def length(self) -> float:
        return self.span * self.n_spans


class Transition(StrictModel):
    """The transition bar at a tunnel portal: it takes up the contact wire, whose tension is
    anchored at the portal, and grows in bending stiffness and mass per length from the wire's
    values to the conductor rail's, on suspensions like the rail's. No published figures were
    found for its length or grading: the defaults are this project's assumptions (see README)."""

    length: PositiveFloat = 10.0  # m
    grading: Literal["geometric", "linear"] = "geometric"  # how EI and ρA grow along it
    suspensions: Annotated[Count, Field(ge=1)] = 2  # equally spaced along it, the first at its wire end
    element_length: PositiveFloat = 0.1  # m
    # where the contact wire's tension is anchored: at the rail end (the wire runs on, clamped in
    # the transition bar, so its tension stiffens the bar's soft end) or at the wire end (the
    # bar carries no tension)
    anchor: Literal["rail_end", "wire_end"] = "rail_end"


class PortalCatenary(StrictModel):
    """A line through a tunnel portal: a flexible catenary, a transition bar, and the rigid
    conductor rail inside the tunnel (``tunnel`` names the end of the line that lies inside it:
    "start", a train leaving the tunnel; "end", a train entering it). The contact wire's tension
    is anchored at the portal, the messenger's too; both sides are at the same nominal height."""

    type: Literal["portal"]
    tunnel: Literal["start", "end"] = "start"
    flexible: FlexibleCatenary
    rigid: RigidSide
    transition: Transition = Transition()
    wear: Wear | None = None
    seed: Annotated[Count, Field(lt=2**63)] = 0

    @property
    def pieces(self) -> list[tuple[str, float]]:
        """(name, length m) of the line's three stretches in order along x."""
        order = [("flexible", self.flexible.length), ("transition", self.transition.length),
                 ("rigid", self.rigid.length)]
        return order[::-1] if self.tunnel == "start" else order

    @property
    def length(self) -> float:
        return sum(length for _, length in self.pieces)

    @property
    def uplift_limit(self) -> float:
        return self.flexible.uplift_limit

    def element_lengths(self) -> dict[str, float]:
        """Each stretch's element-length key (below catenary), the flexible side's first, m."""
        return {"flexible.element_length": self.flexible.element_length,
                "rigid.element_length": self.rigid.element_length,
                "transition.element_length": self.transition.element_length}

    @property
    def extent(self) -> tuple[float, float]:
        return 0.0, self.length

    def window(self, skip_spans: int) -> tuple[float, float]:
        """The line less ``skip_spans`` spans of its own kind at each end, m."""
        spans = {"flexible": self.flexible.span, "rigid": self.rigid.span}
        first, last = self.pieces[0][0], self.pieces[-1][0]
        return skip_spans * spans[first], self.length - skip_spans * spans[last]

    def zones(self) -> list[Zone]:
        """A zone per stretch: the flexible catenary, the transition and the conductor rail."""
        found, x = [], 0.0
        for name, length in self.pieces:
            found.append(Zone(name=name, start=x, end=x + length))
            x += length
        return found

    def size(self, cutoff_hz: float) -> dict[str, int]:
        """The flexible side's size, plus the bar's (transition and rail) DOFs and modes."""
        size = dict(self.flexible.size(cutoff_hz))
        # unvalidated: the rail's keys are validated as RigidSide, and a sound but huge line must
        # reach the budget (its length may be beyond what a RigidCatenary accepts)
        bar = RigidCatenary.model_construct(type="rigid", span=self.rigid.span, n_spans=self.rigid.n_spans,
                            bending_stiffness=self.rigid.bending_stiffness, mass_per_length=self.rigid.mass_per_length,
                            element_length=self.rigid.element_length, suspension=self.rigid.suspension).size(cutoff_hz)
        transition = 2 * capped(math.ceil(self.transition.length / self.transition.element_length)) + 8
        for key in ("dofs", "modes", "distinct_modes", "distinct_dofs", "section_modes", "section_dofs"):
            size[key] += bar[key] + transition
        size["supports"] += bar["supports"] + self.transition.suspensions
        size["section_supports"] = size["supports"]
        return size

    def problems(self) -> list[tuple[str, str]]:
        found = [(f"flexible.{key}", reason) for key, reason in self.flexible.problems()]
        found += _length_problems(self.rigid.length, "rigid.n_spans")
        found += _length_problems(self.length, "transition.length")
        rigid = self.rigid
        if rigid.element_length > rigid.span:
            found.append(("rigid.element_length", f"element_length {rigid.element_length} m is longer than the span "
                                                  f"{rigid.span} m"))
        spacing = self.transition.length / self.transition.suspensions
        if spacing > self.flexible.span:
            found.append(("transition.length", f"the transition's {self.transition.suspensions} suspensions are "
                                               f"{spacing:g} m apart, more than a span of the catenary "
                                               f"({self.flexible.span:g} m): shorten the transition or give it more "
                                               "suspensions"))
        if self.transition.element_length > self.transition.length / self.transition.suspensions:
            found.append(("transition.element_length", "element_length is longer than the spacing of the "
                                                       "transition's suspensions"))
        if self.rigid.bending_stiffness <= self.flexible.contact_wire.bending_stiffness:
            found.append(("rigid.bending_stiffness", "the conductor rail must be stiffer than the contact wire it "
                                                     "takes over from"))
        found += _random_wear_problems(self.wear)
        return found


MAX_LINE_LENGTH = 1e7  # m: ten thousand kilometres, beyond any line (and any study of one)


def _length_problems(length: float, key: str) -> list[tuple[str, str]]:
    if length > MAX_LINE_LENGTH:
        return [(key, f"the line would be {length:.3g} m long, beyond {MAX_LINE_LENGTH:g} m: no line is")]
    return []


def _random_wear_problems(wear: Wear | None) -> list[tuple[str, str]]:
    if wear is not None and wear.random_std > 0:
        return [("wear.random_std", "random wear is modelled on the rigid catenary only; give the periodic wear "
                                    "(amplitude, wavelength) alone")]
    return []


def _derived_seed(seed: int, index: int) -> int:
    """Section ``index``'s seed from the line's: a stream of its own, reproducible."""
    digest = hashlib.sha256(f"{seed}/section/{index}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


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


class Zone(StrictModel):
    """A stretch of line with statistics of its own: x from ``start`` to ``end`` (m), where
    each pantograph's contact point is."""

    name: Text = Field(min_length=1)
    start: FiniteFloat  # m
    end: FiniteFloat  # m


class Run(StrictModel):
    """How to run: speed, time step, solver, window and probes."""

    speed_kmh: Speed | None = None  # constant speed, km/h
    speed_profile: Annotated[list[tuple[FiniteFloat, Speed]], Field(min_length=1)] | None = None  # [[x m, km/h]]
    dt: PositiveFloat = 1e-4  # s
    solver: Literal["auto", "direct", "modal"] = "auto"  # auto: modal, unless one bar is too long for it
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


CatenarySection = Annotated[Union[RigidCatenary, FlexibleCatenary, PortalCatenary],  # noqa: UP007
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
        return problems + [("pantographs", f"the pantographs span {highest - lowest} m, more than the line "
                                           f"({length} m)")]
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
