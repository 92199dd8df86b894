"""Static profile under self-weight against closed-form beam deflections."""

import numpy as np
import pytest
from conftest import BAR, single_span
from scipy.constants import g

from pantosim.catenary import build_catenary
from pantosim.catenary.rigid import RigidCatenary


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


@pytest.mark.parametrize(("factor", "length"), [(1.0, 0.6), (0.25, 0.6), (0.05, 1.2), (3.0, 2.0)])
def test_a_joint_s_softer_stretch_deflects_as_virtual_work_says(factor, length):
    """Midspan deflection of a pinned span under a midspan load P with a stretch of EI·f
    centred on the span: δ = ∫ M m / EI dx = P/(2EI)·[a³/3 + (L³/8 − a³)/(3f)], a = (L − ℓ)/2
    (the stretch resolved to whole 0.1 m elements, so ℓ is a multiple of 0.2 m here)."""
    from pantosim.linalg import BandedCholesky

    span, load = 8.0, 1000.0
    params = RigidCatenary.model_validate(single_span(
        joints=[{"offset": span / 2, "length": length, "stiffness_factor": factor}]))
    model = build_catenary(params)
    dofs, weights = model.locate(np.array([span / 2]))
    force = np.zeros(model.n_dofs)
    np.add.at(force, dofs[0], load * weights[0])
    deflection = float(weights[0] @ BandedCholesky(model.stiffness).solve(force)[dofs[0]])
    ei = BAR["bending_stiffness"]
    a = (span - length) / 2
    expected = load / (2 * ei) * (a**3 / 3 + (span**3 / 8 - a**3) / (3 * factor))
    assert deflection == pytest.approx(expected, rel=1e-9)


def test_joints_add_their_mass_every_bar_length():
    bare = build_catenary(RigidCatenary.model_validate(single_span(n_spans=3, ends="free")))
    jointed = build_catenary(RigidCatenary.model_validate(single_span(
        n_spans=3, ends="free", joints=[{"offset": 2.0, "every": 10.0, "mass": 12.5}])))
    translation = np.zeros(bare.n_dofs)
    translation[0::2] = 1.0  # unit w at every node, no rotation: a rigid lift
    added = translation @ (jointed.mass @ translation) - translation @ (bare.mass @ translation)
    assert added == pytest.approx(3 * 12.5, rel=1e-12)  # joints at 2, 12 and 22 m of the 24 m line


def test_joint_misalignment_is_seeded_local_and_leaves_the_supports_alone():
    def model(**extra):
        return build_catenary(RigidCatenary.model_validate(single_span(n_spans=3, ends="free", seed=7,
                                                                       support_height_std=1e-3, **extra)))

    joints = [{"offset": 2.0, "every": 10.0, "length": 0.6, "misalignment_std": 1e-3}]
    bare, jointed, again = model(), model(joints=joints), model(joints=joints)
    at = np.array([2.0, 12.0, 22.0])
    bumps = jointed.irregularity(at)
    expected = np.random.default_rng([7, 1, 0]).normal(0.0, 1e-3, 3)
    np.testing.assert_allclose(bumps, expected, rtol=1e-12)  # the bump's height at each joint
    np.testing.assert_array_equal(again.irregularity(at), bumps)  # reproduced by the seed
    away = np.array([1.5, 5.0, 12.31, 17.0, 23.0])  # beyond 0.3 m from every joint
    assert not jointed.irregularity(away).any()
    np.testing.assert_array_equal(jointed.static_height(away), bare.static_height(away))  # supports unchanged
    other = build_catenary(RigidCatenary.model_validate(single_span(n_spans=3, ends="free", seed=8, joints=joints)))
    assert not np.allclose(other.irregularity(at), bumps)


def test_random_wear_is_seeded_never_negative_and_leaves_the_supports_alone():
    def model(seed, random_std):
        return build_catenary(RigidCatenary.model_validate(single_span(
            n_spans=3, ends="free", seed=seed, support_height_std=1e-3,
            wear={"amplitude": 0.0, "wavelength": 0.5, "random_std": random_std})))

    worn, again, other, plain = model(3, 2e-4), model(3, 2e-4), model(4, 2e-4), model(3, 0.0)
    knots = np.arange(0.0, 24.0 + 0.5, 0.5)
    expected = np.abs(np.random.default_rng([3, 2]).normal(0.0, 2e-4, len(knots)))
    np.testing.assert_allclose(worn.irregularity(knots[knots <= 24.0]), expected[knots <= 24.0], rtol=1e-12)
    x = np.linspace(0.0, 24.0, 20001)
    wear = worn.irregularity(x)
    assert wear.min() >= 0.0 and np.abs(np.diff(wear)).max() < 1e-5  # no negative wear, no jumps
    np.testing.assert_array_equal(again.irregularity(x), wear)
    assert not np.allclose(other.irregularity(x), wear)
    assert not plain.irregularity(x).any()
    np.testing.assert_array_equal(worn.static_height(x), plain.static_height(x))  # supports unchanged
    assert 0.5 * 2e-4 < wear.std() + wear.mean() < 2 * 2e-4  # of the order of σ
