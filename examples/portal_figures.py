"""Run examples/portal.toml at 120 and 160 km/h and draw the models page's figure of it.

    python examples/portal_figures.py [--figures DIR] [--quick]

--quick runs six spans of rail instead of twenty, on the modal solver (the test suite's run).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pantosim
from pantosim import plots

HERE = Path(__file__).resolve().parent
FIGURES = HERE.parent / "docs" / "figures"
SPEEDS = (120.0, 160.0)
QUICK = ["catenary.rigid.n_spans=6", "run.solver=modal"]


def main(figures: Path = FIGURES, quick: bool = False) -> dict[float, pantosim.Result]:
    extra = QUICK if quick else []
    results = {speed: pantosim.simulate(pantosim.load_case(HERE / "portal.toml", [f"run.speed_kmh={speed}", *extra]))
               for speed in SPEEDS}
    figures.mkdir(parents=True, exist_ok=True)
    summary = results[SPEEDS[-1]].summary
    paths = plots.portal_forces({speed: r.dataset for speed, r in results.items()}, summary["zones"],
                                summary["run"]["window_m"], figures)
    for speed, result in results.items():
        for zone in result.summary["zones"]:
            p = zone["pantographs"][0]
            print(f"{speed:5.0f} km/h {zone['name']:<11} mean {p['mean']:6.1f} N, σ {p['std']:5.1f} N, "
                  f"max {p['max']:6.1f} N, min {p['min']:6.1f} N, contact loss {p['contact_loss_pct']:.2f} %")
    print(f"figure: {paths['png']}")
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=Path, default=FIGURES, help="where the figure goes (default: docs/figures)")
    parser.add_argument("--quick", action="store_true", help="a shorter line on the modal solver")
    args = parser.parse_args()
    main(args.figures, args.quick)
