"""Run examples/line.toml and draw the models page's figures of it into docs/figures/.

    python examples/line_figures.py
"""

from __future__ import annotations

from pathlib import Path

import pantosim
from pantosim import plots

HERE = Path(__file__).resolve().parent


def main() -> None:
    result = pantosim.simulate(pantosim.load_case(HERE / "line.toml"))
    out = HERE.parent / "docs" / "figures"
    out.mkdir(parents=True, exist_ok=True)
    zones = result.summary["zones"]
    plots.line_forces(result.dataset, zones, result.summary["run"]["window_m"], out)
    plots.overlap_forces(result.dataset, next(z for z in zones if z["name"].startswith("overlap")), out)
    for p in result.summary["pantographs"]:
        print(f"{p['name']}: mean {p['mean']:.1f} N, std {p['std']:.1f} N, contact loss {p['contact_loss_pct']:.2f} %")
    print(f"figures written to {out}/")


if __name__ == "__main__":
    main()
