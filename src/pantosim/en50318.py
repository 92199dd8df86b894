"""Validation against EN 50318: the reference model's statistics next to the standard's ranges.

The reference case (``data/en50318_case.toml``) runs at each speed of the ranges' table
(``data/en50318.toml``); every quantity is judged against its range, and a miss says by how much.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources

from .case import case_from_dict
from .errors import CaseError
from .statistics import STAT_KEYS

QUANTITIES = (*STAT_KEYS[:-1], "support_uplift_max", STAT_KEYS[-1])  # the standard's rows, in its table's order
LABELS = {"mean": ("mean contact force Fm", "N"), "std": ("standard deviation σ", "N"),
          "stat_max": ("statistical max Fm + 3σ", "N"), "stat_min": ("statistical min Fm − 3σ", "N"),
          "max": ("actual max", "N"), "min": ("actual min", "N"),
          "support_uplift_max": ("max uplift at a steady arm", "m"), "contact_loss_pct": ("loss of contact", "%")}


@dataclass(frozen=True)
class Check:
    """One quantity of one case: its value, the standard's range, and how far outside it lies
    (0 inside; in the quantity's unit)."""

    speed_kmh: float
    quantity: str
    value: float
    low: float
    high: float

    @property
    def miss(self) -> float:
        return max(self.low - self.value, self.value - self.high, 0.0)

    @property
    def passed(self) -> bool:
        return self.miss == 0.0


def _data(name: str) -> dict:
    return tomllib.loads(resources.files("pantosim").joinpath("data", name).read_text(encoding="utf-8"))


def reference_ranges() -> list[dict]:
    """The standard's ranges per speed: {"speed_kmh", quantity: [low, high], ...}."""
    return _data("en50318.toml")["cases"]


FIXED_KEYS = ("run.speed_kmh", "run.speed_profile")  # the standard's: each row is judged at its own speed


def reference_case(speed_kmh: float, overrides: list[str] | None = None):
    """The EN 50318 reference case at ``speed_kmh``. Overrides may change anything but the
    speed, which each row of ranges fixes (a changed speed would be judged under another's label)."""
    for item in overrides or []:
        key = item.partition("=")[0].strip()
        if key in FIXED_KEYS:
            speeds = " and ".join(f"{ranges['speed_kmh']:g}" for ranges in reference_ranges())
            raise CaseError(f"{key} cannot be overridden: the standard judges its reference model at {speeds} km/h, "
                            "each row at its own speed", key="--set")
    return case_from_dict(_data("en50318_case.toml"), [f"run.speed_kmh={speed_kmh!r}", *(overrides or [])])


def run_en50318(*, solver: str | None = None, overrides: list[str] | None = None) -> tuple[list[dict], list[Check]]:
    """Run the reference model at every speed of the ranges. Returns the statistics per speed
    ({"speed_kmh", quantity: value, ...}, the JSON cases) and every check."""
    from .simulator import simulate

    cases, checks = [], []
    for ranges in reference_ranges():
        speed = ranges["speed_kmh"]
        summary = simulate(reference_case(speed, overrides), solver=solver).summary
        stats = summary["pantographs"][0]
        values = {key: stats[key] for key in QUANTITIES if key != "support_uplift_max"}
        values["support_uplift_max"] = summary["support_uplift_max"]
        cases.append({"speed_kmh": speed, **{key: values[key] for key in QUANTITIES}})
        checks += [Check(speed, key, float(values[key]), *ranges[key]) for key in QUANTITIES]
    return cases, checks


def format_checks(checks: list[Check]) -> str:
    """A table: each quantity at each speed, its range and pass or fail (with the miss)."""
    head = f"{'speed':>5}  {'quantity':<30}{'value':>10}{'range':>20}  result"
    lines = [head, "-" * len(head)]
    for c in checks:
        label, unit = LABELS[c.quantity]
        scale, shown = (1e3, "mm") if unit == "m" else (1.0, unit)
        value = f"{scale * c.value:.2f}"
        span = f"{scale * c.low:g} to {scale * c.high:g} {shown}"
        result = "pass" if c.passed else f"FAIL by {scale * c.miss:.2f} {shown}"
        lines.append(f"{c.speed_kmh:>5g}  {label:<30}{value:>10}{span:>20}  {result}")
    passed = sum(c.passed for c in checks)
    lines.append(f"{passed} of {len(checks)} rows pass")
    return "\n".join(lines)
