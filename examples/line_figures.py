"""Run examples/line.toml and draw the models page's figures of it (the force along the line
with its overlaps and joints, and each bar's share through the first overlap).

    python examples/line_figures.py [--figures DIR] [--quick]

--quick runs a coarser mesh and dt up to just past the first overlap (the test suite's run).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pantosim
from pantosim import plots

HERE = Path(__file__).resolve().parent
FIGURES = HERE.parent / "docs" / "figures"
QUICK = ["catenary.element_length=0.2", "run.dt=2e-4", "run.end=300.0"]


def main(figures: Path = FIGURES, quick: bool = False) -> pantosim.Result:
    result = pantosim.simulate(pantosim.load_case(HERE / "line.toml", QUICK if quick else []))
    figures.mkdir(parents=True, exist_ok=True)
    zones = result.summary["zones"]
    plots.line_forces(result.dataset, zones, result.summary["run"]["window_m"], figures)
    plots.overlap_forces(result.dataset, next(z for z in zones if z["name"].startswith("overlap")), figures)
    for p in result.summary["pantographs"]:
        print(f"{p['name']}: mean {p['mean']:.1f} N, std {p['std']:.1f} N, contact loss {p['contact_loss_pct']:.2f} %")
    print(f"figures written to {figures}/")
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=Path, default=FIGURES, help="where the figures go (default: docs/figures)")
    parser.add_argument("--quick", action="store_true", help="a short, coarse run")
    args = parser.parse_args()
    main(args.figures, args.quick)
