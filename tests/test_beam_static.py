"""Static profile under self-weight against closed-form beam deflections."""

import numpy as np
import pytest
from conftest import BAR, single_span
from scipy.constants import g

from pantosim.case import RigidCatenary
from pantosim.catenary import build_catenary


def test_simply_supported_span_sags_5qL4_over_384EI():
    params = RigidCatenary(**single_span(gravity=True, element_length=0.5))
    model = build_catenary(params)
    q = BAR["mass_per_length"] * g
    expected = -5 * q * 8.0**4 / (384 * BAR["bending_stiffness"])  # Roark, simply supported, uniform load
    # Hermite elements with consistent loads are nodally exact for a uniform load
    assert model.static_height(np.array([4.0]))[0] == pytest.approx(expected, rel=1e-10)
    # and the deflected shape is the quartic w(x) = q x (L³ − 2Lx² + x³)/(24 EI) everywhere
    x = np.linspace(0, 8, 33)
    exact = -q * x * (8.0**3 - 2 * 8.0 * x**2 + x**3) / (24 * BAR["bending_stiffness"])
    assert np.abs(model.static_height(x) - exact).max() < 1e-3 * abs(expected)


def test_interior_span_of_long_continuous_beam_sags_qL4_over_384EI():
    span = 6.0
    params = RigidCatenary(type="rigid", span=span, n_spans=41, **BAR, element_length=0.25,
                           gravity=True, suspension={"mass": 25.68, "stiffness": 3.78e7})
    model = build_catenary(params)
    middle = 20.5 * span  # end effects decay by (2 − √3) per span: negligible here
    # an interior span of an infinite continuous beam on rigid supports is clamped–clamped
    expected = -BAR["mass_per_length"] * g * span**4 / (384 * BAR["bending_stiffness"])
    assert model.static_height(np.array([middle]))[0] == pytest.approx(expected, rel=1e-6)
    # every support sits at its nominal height z = 0
    assert np.abs(model.static_height(model.support_x)).max() < 1e-15


def test_support_height_deviations_are_met_exactly():
    deviations = [0.0, 2e-3, -1e-3, 0.0]
    params = RigidCatenary(type="rigid", span=8.0, n_spans=3, **BAR, gravity=False,
                           suspension={"stiffness": 3.78e7}, support_height_deviations=deviations)
    model = build_catenary(params)
    assert np.allclose(model.static_height(model.support_x), deviations, atol=1e-15)
    # the bar bends smoothly between them: no kink, so the height is not piecewise linear
    x = np.array([12.0])
    assert model.static_height(x)[0] != pytest.approx(0.5e-3, abs=1e-5)


def test_random_support_heights_are_seeded():
    def heights(seed):
        params = RigidCatenary(type="rigid", span=8.0, n_spans=40, **BAR, gravity=False,
                               suspension={"stiffness": 3.78e7}, support_height_std=2e-3, seed=seed)
        model = build_catenary(params)
        return model.static_height(model.support_x)

    first, again, other = heights(1), heights(1), heights(2)
    assert np.array_equal(first, again)
    assert not np.allclose(first, other)
    assert np.std(first) == pytest.approx(2e-3, rel=0.35)  # 41 samples of N(0, 2 mm)
