"""Run the EN 50318 speed study (examples/en50318_speed_study.toml) and draw the models page's
figure of it.

    python examples/en50318_figures.py [--figures DIR] [--out DIR] [--quick]

--quick runs the two speeds of the standard's table only, 250 and 300 km/h (the test suite's run).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from pantosim import plots
from pantosim.en50318 import reference_ranges
from pantosim.study import load_study, run_study, table_rows

HERE = Path(__file__).resolve().parent
FIGURES = HERE.parent / "docs" / "figures"
RESULTS = HERE.parent / "results" / "en50318_speed"
QUICK_SPEEDS = (250.0, 300.0)


def main(figures: Path = FIGURES, out: Path = RESULTS, quick: bool = False) -> list[dict]:
    study = load_study(HERE / "en50318_speed_study.toml")
    if quick:
        study = replace(study, cases=[item for item in study.cases if item.case.run.speed_kmh in QUICK_SPEEDS])
    outcome = run_study(study, out)
    rows = sorted(table_rows(outcome), key=lambda row: row["run.speed_kmh"])
    figures.mkdir(parents=True, exist_ok=True)
    paths = plots.speed_statistics(rows, reference_ranges(), figures)
    for row in rows:
        print(f"{row['run.speed_kmh']:5.0f} km/h: mean {row['mean']:6.1f} N, σ {row['std']:5.1f} N, "
              f"max {row['max']:6.1f} N, min {row['min']:6.1f} N, uplift {1e3 * row['support_uplift_max']:5.1f} mm, "
              f"loss {row['contact_loss_pct']:.2f} %")
    print(f"figure: {paths['png']}")
    return rows


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=Path, default=FIGURES, help="where the figure goes (default: docs/figures)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="the study's folder (default: results/en50318_speed)")
    parser.add_argument("--quick", action="store_true", help="250 and 300 km/h only")
    args = parser.parse_args()
    main(args.figures, args.out, args.quick)
