"""The strict scalar types and the strict base model of every input schema (a leaf module):
a boolean or a string is never taken for a number, magnitudes stay finite, unknown keys are
errors and validated models are frozen."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, Strict

# Strict scalars: a boolean or a string is never taken for a number (``speed_kmh = true`` is an
# error, not 1 km/h); an integer is a valid float. Lists still validate into tuples.
# Magnitudes are bounded far beyond any railway quantity in SI units, so that products of them
# stay finite; a positive quantity is at least 1e-12 (a smaller one would be a zero in disguise).
MAX_MAGNITUDE = 1e15
MIN_POSITIVE = 1e-12


def _not_huge(value: float) -> float:
    if abs(value) > MAX_MAGNITUDE:
        raise ValueError(f"{value:g} is beyond {MAX_MAGNITUDE:g} in magnitude: no railway quantity is, in SI units")
    return value


def _moving(speed_kmh: float) -> float:
    if speed_kmh < MIN_SPEED_KMH:
        raise ValueError(f"{speed_kmh:g} km/h is below {MIN_SPEED_KMH:g} km/h: the train would be standing still")
    return speed_kmh


def _not_tiny(value: float) -> float:
    if value < MIN_POSITIVE:
        raise ValueError(f"{value:g} is below {MIN_POSITIVE:g}: too small to be other than zero, which is not allowed")
    return value


FiniteFloat = Annotated[float, Strict(), Field(allow_inf_nan=False), AfterValidator(_not_huge)]
PositiveFloat = Annotated[FiniteFloat, Field(gt=0), AfterValidator(_not_tiny)]
NonNegativeFloat = Annotated[FiniteFloat, Field(ge=0)]
Count = Annotated[int, Strict(), Field(ge=0)]
Flag = Annotated[bool, Strict()]
Text = Annotated[str, Strict()]
MAX_SPEED_KMH = 1000.0  # beyond any railway (the wheel-on-rail record is 574.8 km/h)
MIN_SPEED_KMH = 0.01  # a slower train is standing still
Speed = Annotated[FiniteFloat, Field(gt=0, le=MAX_SPEED_KMH), AfterValidator(_moving)]  # km/h
EndCondition = Literal["free", "pinned", "clamped"]


class StrictModel(BaseModel):
    """The base of every input model: unknown keys are errors, a validated model is frozen. A
    field's docstring, "[unit] One sentence.", is its description: the generated case-file
    reference reads it."""

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)


def capped(count: float) -> int:
    """A count computed in floating point, as an int: absurd or overflowed counts become 10¹⁸,
    which every limit refuses."""
    return int(count) if count < 1e18 else 10**18  # also for inf; NaN cannot arise from valid keys


# keys of a bar that set only heights (of the supports, or of the contact surface): bars that
# differ in these alone share their matrices, modes and statics
HEIGHT_KEYS = {"support_height_deviations", "support_height_std", "seed", "wear", "end_ramps"}


class Zone(StrictModel):
    """A stretch of line with statistics of its own: x from ``start`` to ``end`` (m), where
    each pantograph's contact point is."""

    name: Text = Field(min_length=1)
    """The zone's name, as its statistics are labelled."""
    start: FiniteFloat
    """[m] Where the zone begins."""
    end: FiniteFloat
    """[m] Where the zone ends (beyond start)."""
