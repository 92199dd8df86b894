"""The founding paper's span recommendations by speed band (its section 5), and whether a
study's verdict agrees with them."""

from __future__ import annotations

# the founding paper's conclusion (section 5), by speed band
PAPER_BANDS = [(0.0, 80.0, [8.0, 10.0], "8 or 10 m below 80 km/h"),
               (80.0, 140.0, [6.0, 8.0], "6 or 8 m for 80–140 km/h")]


def paper_verdict(speed_kmh: float) -> str:
    """What the founding paper recommends at ``speed_kmh`` (both bands at their shared 80 km/h)."""
    said = [text for low, high, _, text in PAPER_BANDS if low <= speed_kmh <= high]
    return "; ".join(said) if said else "no recommendation in the paper"


def paper_agreement(speed_kmh: float, verdict: dict) -> str:
    """Does the simulation agree with the paper at this speed? Yes when every span the paper
    recommends meets the criteria and no longer span does."""
    spans = {s for low, high, band, _ in PAPER_BANDS if low <= speed_kmh <= high for s in band}
    if not spans:
        return "—"
    acceptable = set(verdict["acceptable_spans"])
    longest = verdict["longest_span"]
    agrees = spans <= acceptable and longest is not None and longest <= max(spans)
    return "yes" if agrees else "NO"
