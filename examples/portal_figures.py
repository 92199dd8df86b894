"""Run examples/portal.toml at 120 and 160 km/h and draw the models page's figure of it into
docs/figures/.

    python examples/portal_figures.py
"""

from __future__ import annotations

from pathlib import Path

import pantosim
from pantosim import plots

HERE = Path(__file__).resolve().parent
SPEEDS = (120.0, 160.0)


def main() -> None:
    results = {speed: pantosim.simulate(pantosim.load_case(HERE / "portal.toml", [f"run.speed_kmh={speed}"]))
               for speed in SPEEDS}
    out = HERE.parent / "docs" / "figures"
    out.mkdir(parents=True, exist_ok=True)
    summary = results[SPEEDS[-1]].summary
    paths = plots.portal_forces({speed: r.dataset for speed, r in results.items()}, summary["zones"],
                                summary["run"]["window_m"], out)
    for speed, result in results.items():
        for zone in result.summary["zones"]:
            p = zone["pantographs"][0]
            print(f"{speed:5.0f} km/h {zone['name']:<11} mean {p['mean']:6.1f} N, σ {p['std']:5.1f} N, "
                  f"max {p['max']:6.1f} N, min {p['min']:6.1f} N, contact loss {p['contact_loss_pct']:.2f} %")
    print(f"figure: {paths['png']}")


if __name__ == "__main__":
    main()
