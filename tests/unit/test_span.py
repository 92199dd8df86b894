"""Analytical span formulas against hand-computed values, and the recommendation logic."""

import math

import numpy as np
import pytest

from pantosim import span
from pantosim.study import Criteria

EI, MU = 1.7e5, 8.1  # ocr-hu2025-1 bar


def test_wave_speed_eq7_with_rho_as_mass_per_length():
    # hand: (π/8)·√(1.7e5/8.1) = 0.392699·144.871 = 56.89 m/s (parameters.md: 56.9 m/s, 205 km/h)
    assert span.wave_speed(EI, MU, 8.0) == pytest.approx(56.89, abs=0.01)
    assert 3.6 * span.wave_speed(EI, MU, 6.0) == pytest.approx(273.1, abs=0.1)
    assert 3.6 * span.wave_speed(EI, MU, 10.0) == pytest.approx(163.8, abs=0.1)
    # it is the critical speed 2·f1·L of a simply supported span
    assert span.wave_speed(EI, MU, 8.0) == pytest.approx(2 * span.first_frequency(EI, MU, 8.0) * 8.0, rel=1e-12)


def test_first_frequency_and_span_passing():
    assert span.first_frequency(EI, MU, 8.0) == pytest.approx(math.pi / 128 * math.sqrt(EI / MU), rel=1e-12)
    assert span.span_passing_frequency(144.0, 8.0) == pytest.approx(5.0)


@pytest.mark.parametrize("speed,expected", [(80, 27.1), (140, 16.5), (200, 12.6)])
def test_max_span_eq8_in_kmh_convention(speed, expected):
    # parameters.md, worked out by hand with F_c = 90 + 0.00097 v²
    force = 90 + 0.00097 * speed**2
    assert span.max_span_eq8(force, EI, MU, speed) == pytest.approx(expected, abs=0.05)


@pytest.mark.parametrize("length,limit", [(6.0, 191), (8.0, 143), (10.0, 115)])
def test_seventy_percent_rule(length, limit):
    assert 0.7 * 3.6 * span.wave_speed(EI, MU, length) == pytest.approx(limit, abs=0.6)
    assert span.critical_span(limit, EI, MU) == pytest.approx(length, rel=0.005)


def row(speed, length, mean, std, loss=0.0, name="leading", replicate=0):
    return {"run.speed_kmh": speed, "catenary.span": length, "pantograph": name, "replicate": replicate,
            "mean": mean, "std": std, "stat_max": mean + 3 * std, "stat_min": mean - 3 * std,
            "max": mean + 2 * std, "min": mean - 2 * std, "contact_loss_pct": loss}


def test_recommendation_takes_the_longest_span_meeting_every_criterion():
    rows = [
        row(80, 6, 100, 5), row(80, 8, 100, 10), row(80, 10, 100, 20),                 # all pass
        row(140, 6, 110, 10), row(140, 8, 110, 30), row(140, 10, 110, 40),             # 10: σ > 0.3 Fm
        row(140, 8, 110, 30, name="trailing", loss=0.5),                               # 8: trailing loses contact
        row(200, 6, 130, 20), row(200, 8, 250, 40), row(200, 10, 130, 20, replicate=1),  # 8: Fm + 3σ > 350
        row(200, 10, 130, 45),                                                          # 10: Fm − 3σ < 0
    ]
    result = span.recommend(rows, Criteria())
    assert result[80.0]["longest_span"] == 10 and result[80.0]["acceptable_spans"] == [6, 8, 10]
    assert result[140.0]["acceptable_spans"] == [6] and result[140.0]["failed_criteria"] == {
        8.0: ["contact_loss"], 10.0: ["stat_min", "std_ratio"]}
    assert result[200.0]["acceptable_spans"] == [6]
    assert result[200.0]["failed_criteria"][8.0] == ["stat_max"]
    assert "stat_min" in result[200.0]["failed_criteria"][10.0]


def test_criteria_are_configurable():
    rows = [row(100, 8, 100, 25)]
    assert span.recommend(rows, Criteria())[100.0]["longest_span"] == 8
    assert span.recommend(rows, Criteria(max_std_ratio=0.2))[100.0]["longest_span"] is None


def test_recommendation_needs_speed_and_span_axes():
    with pytest.raises(ValueError, match="catenary.span"):
        span.recommend([{"run.speed_kmh": 80, "mean": 1.0, "std": 0.1}], Criteria())


def test_recommendation_on_the_95th_percentile_of_replicates():
    """20 replicates of one span, one of them bad: every-replicate judgement fails it, the 95th
    percentile (interpolated between the two largest σ/Fm) judges it on the rest."""
    good = [row(100, 8, 100, 20 + 0.1 * r, replicate=r) for r in range(19)]
    bad = row(100, 8, 100, 40, replicate=19)  # σ/Fm = 0.4 > 0.3
    assert span.recommend([*good, bad], Criteria())[100.0]["longest_span"] is None
    design = span.design_rows([*good, bad])
    assert len(design) == 1 and design[0]["replicates"] == 20
    ratios = sorted([0.2 + 0.001 * r for r in range(19)] + [0.4])
    assert design[0]["std"] / design[0]["mean"] == pytest.approx(np.quantile(ratios, 0.95))
    assert np.quantile(ratios, 0.95) == pytest.approx(0.218 + 0.05 * (0.4 - 0.218))  # 0.227 < 0.3
    assert span.recommend([*good, bad], Criteria(), quantile=0.95)[100.0]["longest_span"] == 8
    # and a study where most replicates are bad fails on the percentile too
    many_bad = [row(100, 8, 100, 40, replicate=r) for r in range(10)] + good[:10]
    assert span.recommend(many_bad, Criteria(), quantile=0.95)[100.0]["longest_span"] is None
