"""Case files: TOML validated into typed models, with presets, overrides and clear errors.

``schema`` holds the ``Case`` model, ``loading`` reads files and applies presets and overrides,
``problems`` turns every problem into a (key, reason) pair. Units are SI throughout, except
keys whose name says otherwise (``speed_kmh``).
"""

from .._schema import (
    MAX_MAGNITUDE,
    MAX_SPEED_KMH,
    MIN_POSITIVE,
    MIN_SPEED_KMH,
    Count,
    FiniteFloat,
    Flag,
    NonNegativeFloat,
    PositiveFloat,
    Speed,
    StrictModel,
    Text,
)
from .loading import MAX_DEPTH, MAX_FILE_BYTES, case_from_dict, load_case, parse_value, read_toml
from .problems import case_problems, schema_problems
from .schema import (
    MAX_BASE_DISPLACEMENT,
    OUTPUT_VARIABLES,
    BaseMotion,
    Case,
    Contact,
    Output,
    Pantograph,
    Run,
    Uplift,
)

__all__ = [
    "MAX_BASE_DISPLACEMENT", "MAX_DEPTH", "MAX_FILE_BYTES", "MAX_MAGNITUDE", "MAX_SPEED_KMH", "MIN_POSITIVE",
    "MIN_SPEED_KMH", "OUTPUT_VARIABLES", "BaseMotion", "Case", "Contact", "Count", "FiniteFloat", "Flag",
    "NonNegativeFloat", "Output", "Pantograph", "PositiveFloat", "Run", "Speed", "StrictModel", "Text", "Uplift",
    "case_from_dict", "case_problems", "load_case", "parse_value", "read_toml", "schema_problems",
]
