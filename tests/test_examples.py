"""Every example case runs (shortened where it is long) and gives physically sound results."""

from pathlib import Path

import pytest

from pantosim import load_case, simulate

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))
SHORTEN = ["catenary.element_length=0.2", "run.dt=2e-4"]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(path):
    case = load_case(path)
    start, _ = case.travel
    x0, _ = case.window
    short = load_case(path, SHORTEN + [f"run.end={x0 + 60.0 - min(p.offset for p in case.pantographs)}"])
    assert short.travel[0] == start
    summary = simulate(short).summary
    for stats, panto in zip(summary["pantographs"], short.pantographs):
        f0 = panto.uplift.force(short.run.speed_kmh)
        assert stats["mean"] == pytest.approx(f0, rel=0.05)
        assert 0 < stats["std"] < stats["mean"]
        assert stats["min"] <= stats["mean"] <= stats["max"]


def test_paper_example_is_the_papers_setting():
    case = load_case(Path(__file__).parent.parent / "examples" / "paper.toml")
    assert case.catenary.suspension.mass == 25.68 and case.catenary.suspension.stiffness == 3.78e7
    assert [p.offset for p in case.pantographs] == [0.0, -31.0]
    assert [len(p.masses) for p in case.pantographs] == [3, 3]
