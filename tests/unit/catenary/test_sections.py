"""Lines of anchor sections: overlaps, end ramps, per-section forces, zones, and the modal
solver that steps only the sections near the train."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import BAR, make_case

from pantosim import CaseError, Simulator, simulate
from pantosim.catenary import build_catenary
from pantosim.catenary.rigid import _element_bending_stiffness
from pantosim.irregularity import end_ramp

F0 = 100.0
PANTOGRAPH = [{"name": "leading", "preset": "DSA380", "uplift": {"static": F0}}]
CONTACT = 82300.0  # N/m, the default contact stiffness


def bar(**extra):
    return {"type": "rigid", "span": 8.0, **BAR, "element_length": 0.2, "gravity": True,
            "rayleigh": [0.0125, 1e-4], "suspension": {"mass": 25.68, "stiffness": 3.78e7}, **extra}


def two_sections(**extra):
    """Two identical 4-span sections overlapping by one span: [0, 32] and [24, 56] m."""
    return bar(n_spans=4, sections=[{"start": 0.0}, {"start": 24.0}], **extra)


def slow_run(catenary, start, end, **run):
    return make_case(catenary, PANTOGRAPH, {"speed_kmh": 5.0, "start": start, "end": end, "skip_spans": 0,
                                            "dt": 2e-4, **run})


def static_split(catenary, x, solver="modal"):
    """Each bar's force (N) in the static equilibrium with the head at ``x`` (step 0)."""
    ds = simulate(slow_run(catenary, x, x + 0.01), solver=solver).dataset
    assert ds.position.values[0, 0] == x
    return ds.contact_force_by_section.values[0, :, 0], ds.contact_force.values[0, 0]


@pytest.mark.parametrize("solver", ["modal", "direct"])
def test_level_overlap_shares_the_force_equally_in_its_middle(solver):
    # the two bars over the overlap [24, 32] are mirror images about x = 28 (meshes included):
    # there each carries half, the total is F0 (to the 0.1 N/m car-body spring's share), and
    # at mirrored points the bars swap their shares
    by_bar, total = static_split(two_sections(), 28.0, solver)
    assert by_bar.sum() == pytest.approx(total, rel=1e-12)
    assert by_bar[0] == pytest.approx(by_bar[1], rel=1e-9)
    assert total == pytest.approx(F0, rel=1e-5)
    before, _ = static_split(two_sections(), 26.5, solver)
    after, _ = static_split(two_sections(), 29.5, solver)
    assert abs(before[0] - before[1]) > 0.2 * F0  # off the middle the bars differ (sag, compliance)
    np.testing.assert_allclose(before, after[::-1], rtol=1e-7)  # the mirrored meshes' rounding


def test_force_is_continuous_through_an_overlap_with_ramps_and_jumps_without():
    # the gap of a row changes per step by at most v·slope·dt on a ramp, so the total force by at
    # most 2·k·v·max slope·dt (two rows); level free ends give a step in the envelope instead
    ramp = {"length": 2.0, "rise": 0.03}
    speed, dt = 5.0 / 3.6, 2e-4
    bound = 2 * CONTACT * speed * (1.875 * ramp["rise"] / ramp["length"]) * dt  # 15/8 s²(1−s)²: the quintic's slope
    for ramps, smooth in ((ramp, True), (None, False)):
        extra = {} if ramps is None else {"end_ramps": ramps}
        ds = simulate(slow_run(two_sections(**extra), 18.0, 38.0)).dataset
        jump = np.abs(np.diff(ds.contact_force.values[0])).max()
        if smooth:
            assert jump < bound
        else:
            assert jump > 20 * bound


def test_past_its_ramp_a_bar_carries_no_force():
    ramp = {"length": 2.0, "rise": 0.03}
    ds = simulate(slow_run(two_sections(end_ramps=ramp), 18.0, 38.0)).dataset
    x = ds.position.values[0]
    first, second = ds.contact_force_by_section.values[0]
    assert (first[x > 32.0] == 0).all() and (second[x < 24.0] == 0).all()  # beyond each bar
    # where a ramp has lifted its bar four static penetrations above the other bar, the head
    # has left it (the bars' sags differ by millimetres, so the ramp's own rise is not the test)
    line = build_catenary(make_case(two_sections(end_ramps=ramp), PANTOGRAPH, {"speed_kmh": 5.0}).catenary)
    inside = (x > 24.0) & (x < 32.0)
    above = line.geometry(x[inside], 0)[2] - line.geometry(x[inside], 1)[2]
    lifted = 4 * F0 / CONTACT
    assert (above > lifted).sum() > 1000 and (above < -lifted).sum() > 1000  # both bars are lifted somewhere
    assert (first[inside][above > lifted] == 0).all() and (second[inside][above < -lifted] == 0).all()
    assert end_ramp(0.0, ramp["length"], ramp["rise"]) == ramp["rise"]
    assert first[(x > 26) & (x < 29)].min() > 0 and second[(x > 26) & (x < 29)].min() > 0  # shared inside


def test_the_lowest_bar_s_surface_is_its_static_height_plus_its_irregularity():
    # irregularity() picks the lower bar only where two overlap, surface_height() and
    # static_height() locate both everywhere: they must name the same bar at every point
    ramp = {"length": 2.0, "rise": 0.03}
    line = build_catenary(make_case(two_sections(end_ramps=ramp, wear={"amplitude": 1e-3, "wavelength": 0.7}),
                                    PANTOGRAPH, {"speed_kmh": 5.0}).catenary)
    x = np.linspace(0.0, 56.0, 20001)
    rise = line.irregularity(x)
    np.testing.assert_allclose(line.surface_height(x) - line.static_height(x), rise, rtol=0, atol=1e-15)
    inside = (x > 24.0) & (x < 32.0)
    assert set(line.section_index(x[inside])) == {0, 1}  # the lower bar changes in the overlap
    ends = np.concatenate([x, [0.0, 24.0, 32.0, 56.0]])  # each bar's ends, exactly
    for bar in (0, 1):  # a slot's section is where its contact surface is, ends included
        on = line.section_index(ends, bar) >= 0
        np.testing.assert_array_equal(on, line.geometry(ends, bar)[2] < 1.0)
    assert rise[inside].max() > 1e-3  # a ramp's rise, not the wear alone, is met there


def test_one_explicit_section_is_the_line_without_sections():
    plain = bar(n_spans=5, support_height_std=1e-3, seed=7, end_ramps={"length": 2.0, "rise": 0.02},
                joints=[{"every": 12.0, "offset": 4.0, "mass": 3.0, "stiffness_factor": 0.5, "misalignment_std": 5e-4}])
    sectioned = {**plain, "sections": [{"start": 0.0}]}
    run = {"speed_kmh": 120.0, "skip_spans": 1, "probes": [12.0]}
    a = simulate(make_case(plain, PANTOGRAPH, run))
    b = simulate(make_case(sectioned, PANTOGRAPH, run))
    for name in ("contact_force", "head_displacement", "wire_height", "probe_displacement", "support_uplift_max"):
        np.testing.assert_array_equal(a.dataset[name].values, b.dataset[name].values, err_msg=name)
    assert a.summary["pantographs"] == b.summary["pantographs"]


def three_sections(**extra):
    return bar(n_spans=6, end_ramps={"length": 2.0, "rise": 0.02}, support_height_std=5e-4,
               sections=[{"start": 0.0}, {"start": 40.0}, {"start": 80.0, "n_spans": 5}], **extra)


def test_modal_and_direct_agree_on_three_sections_with_overlaps():
    uplift = {"static": 90.0, "aero": 0.00097}
    pantographs = [{"name": "leading", "preset": "DSA380", "uplift": uplift},
                   {"name": "trailing", "preset": "DSA380", "offset": -20.0, "uplift": uplift}]
    run = {"speed_kmh": 140.0, "skip_spans": 1, "dt": 1e-4}
    case = make_case(three_sections(), pantographs, run)
    modal, direct = simulate(case, solver="modal"), simulate(case, solver="direct")
    assert modal.summary["run"]["parts_live_max"] < 3  # the first section was dropped before the last joined
    for a, b in zip(modal.summary["pantographs"], direct.summary["pantographs"]):
        assert a["mean"] == pytest.approx(b["mean"], rel=1e-3)
        assert a["std"] == pytest.approx(b["std"], rel=5e-3)
        assert a["max"] == pytest.approx(b["max"], rel=1e-2)
    for a, b in zip(modal.summary["zones"], direct.summary["zones"]):
        for pa, pb in zip(a["pantographs"], b["pantographs"]):
            assert pa["max"] == pytest.approx(pb["max"], rel=1e-2), a["name"]
    # the supports' uplift, sampled only while a section is stepped, against the direct solver's
    # sampling of every support throughout
    up_m = modal.dataset.support_uplift_max.values
    up_d = direct.dataset.support_uplift_max.values
    assert np.abs(up_m - up_d).max() <= 0.02 * up_d.max()
    force_m = modal.dataset.contact_force_by_section.values
    force_d = direct.dataset.contact_force_by_section.values
    assert np.abs(force_m - force_d).max() <= 0.02 * force_d.max()


def test_rows_off_every_bar_are_left_out_without_changing_any_output():
    # off the overlaps the modal kernel leaves out each strip's row on the absent bar; the head,
    # the wire under it and a moving force's wire height must still match the direct solver,
    # which steps every row throughout
    pantographs = [{"name": "leading", "preset": "DSA380", "uplift": {"static": 90.0}},
                   {"name": "load", "model": "force", "offset": -10.0, "uplift": {"static": 120.0}}]
    case = make_case(three_sections(), pantographs, {"speed_kmh": 100.0, "skip_spans": 1, "dt": 1e-4})
    modal, direct = simulate(case, solver="modal").dataset, simulate(case, solver="direct").dataset
    for name, rows in (("head_displacement", [0]), ("wire_height", [0, 1])):  # the moving force has no head
        a, b = modal[name].values[rows], direct[name].values[rows]
        assert np.isfinite(a).all() and np.abs(a).max() < 1.0, name  # no row's absent surface leaks in
        assert np.abs(a - b).max() <= 0.02 * np.abs(b - b.mean(axis=1, keepdims=True)).max(), name


def test_replicate_seeds_reproduce_exactly_and_differ_per_section():
    def heights(seed):
        line = build_catenary(make_case(three_sections(seed=seed), PANTOGRAPH, {"speed_kmh": 100.0}).catenary)
        return line.static_height(line.support_x[:-1] + 1e-9)

    assert np.array_equal(heights(3), heights(3))
    assert not np.array_equal(heights(3), heights(4))
    line = build_catenary(make_case(three_sections(seed=3), PANTOGRAPH, {"speed_kmh": 100.0}).catenary)
    first, second = (line.sections[k].static_height(np.arange(0.0, 41.0, 8.0)) for k in (0, 1))
    assert not np.allclose(first, second)  # each section draws its own tolerances
    run = {"speed_kmh": 120.0, "skip_spans": 1}
    a = simulate(make_case(three_sections(seed=3), PANTOGRAPH, run))
    b = simulate(make_case(three_sections(seed=3), PANTOGRAPH, run))
    np.testing.assert_array_equal(a.dataset.contact_force.values, b.dataset.contact_force.values)


def test_overlaps_and_expansion_joints_get_zones_of_their_own():
    joints = [{"kind": "expansion", "offset": 20.0, "mass": 8.0}]
    case = make_case(three_sections(joints=joints), PANTOGRAPH, {"speed_kmh": 120.0, "skip_spans": 1,
                                                                   "zones": [{"name": "mine", "start": 50, "end": 60}]})
    names = [zone.name for zone in case.zones]
    assert names == ["overlap 1-2", "overlap 2-3", "expansion joint at 20 m", "expansion joint at 60 m",
                     "expansion joint at 100 m", "mine"]
    assert (case.zones[0].start, case.zones[0].end) == (40.0, 48.0)
    summary = simulate(case).summary
    assert [zone["name"] for zone in summary["zones"]] == names
    assert all(zone["pantographs"][0]["max"] is not None for zone in summary["zones"])


def test_a_hinge_is_a_stretch_of_bending_stiffness_k_theta_times_its_length():
    hinge = make_case(bar(n_spans=3, joints=[{"offset": 12.0, "length": 0.4, "rotational_stiffness": 2e4}]),
                      PANTOGRAPH, {"speed_kmh": 100.0, "skip_spans": 0}).catenary
    model = build_catenary(hinge)
    bending = _element_bending_stiffness(hinge, model.nodes)
    soft = bending < BAR["bending_stiffness"]
    assert soft.sum() == 2  # the two 0.2 m elements centred on the joint
    assert bending[soft] == pytest.approx(2e4 * 0.4)  # compliance l/EI = 1/k_θ


@pytest.mark.parametrize("sections,key,reason", [
    ([{"start": 0.0}, {"start": 40.0}], "catenary.sections[1].start", "leaves a gap"),
    ([{"start": 0.0}, {"start": 0.0}], "catenary.sections[1].start", "in order"),
    ([{"start": 0.0}, {"start": 20.0}, {"start": 30.0}], "catenary.sections[2].start", "at most two bars"),
    ([{"start": 0.0}, {"start": 8.0}], "catenary.sections[1].start", "more than half"),
    ([], "catenary.sections", "at least one"),
    ([{"start": 0.0, "span": 8.0, "element_length": 9.0}], "catenary.sections[0].element_length", "longer than"),
])
def test_impossible_section_layouts_are_refused(sections, key, reason):
    with pytest.raises(CaseError) as err:
        make_case(bar(n_spans=4, sections=sections), PANTOGRAPH, {"speed_kmh": 100.0})
    assert any(k == key and reason in text for k, text in err.value.problems), err.value.problems


def test_section_keys_are_checked_like_the_line_s():
    with pytest.raises(CaseError) as err:
        make_case(bar(sections=[{"start": 0.0, "n_spans": 4, "mass_per_lenght": 3.0}, {"start": 24.0}]),
                  PANTOGRAPH, {"speed_kmh": 100.0})
    keys = [k for k, _ in err.value.problems]
    assert "catenary.sections[0].mass_per_lenght" in keys


def test_the_simulator_steps_only_sections_near_the_train():
    line = bar(n_spans=4, end_ramps={"length": 2.0, "rise": 0.02},
               sections=[{"start": 24.0 * k} for k in range(8)])  # 8 sections, 200 m
    sim = Simulator(make_case(line, PANTOGRAPH, {"speed_kmh": 160.0, "skip_spans": 1}))
    sim.advance()
    assert sim._stepper.info["distinct_parts"] == 1  # eight identical bars, modelled once
    assert sim._stepper.info["parts_live_max"] == 2
    assert sim.result().summary["pantographs"][0]["mean"] == pytest.approx(F0, rel=0.02)


def test_auto_picks_modal_per_section_and_direct_for_one_long_bar():
    from pantosim.plan import AUTO_MAX_MODES, chosen_solver

    run = {"speed_kmh": 160.0, "end": 100.0}
    long_bar = make_case(bar(n_spans=500), PANTOGRAPH, run)  # 4 km in one piece
    assert long_bar.catenary.size(150.0).section_modes > AUTO_MAX_MODES
    assert chosen_solver(long_bar) == "direct"
    assert chosen_solver(long_bar, "modal") == "modal"  # asked for, it is what runs
    sections = make_case(bar(n_spans=32, sections=[{"start": 248.0 * k} for k in range(17)]), PANTOGRAPH, run)
    assert chosen_solver(sections) == "modal"  # the same 4 km in 17 sections
    assert chosen_solver(make_case(bar(n_spans=30), PANTOGRAPH, {"speed_kmh": 160.0})) == "modal"
