"""Run the EN 50318 speed study (examples/en50318_speed_study.toml) and draw the models page's
figure of it into docs/figures/.

    python examples/en50318_figures.py
"""

from __future__ import annotations

from pathlib import Path

from pantosim import plots
from pantosim.en50318 import reference_ranges
from pantosim.study import load_study, run_study, table_rows

HERE = Path(__file__).resolve().parent


def main() -> None:
    out = HERE.parent / "results" / "en50318_speed"
    outcome = run_study(load_study(HERE / "en50318_speed_study.toml"), out)
    rows = sorted(table_rows(outcome), key=lambda row: row["run.speed_kmh"])
    figures = HERE.parent / "docs" / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    paths = plots.speed_statistics(rows, reference_ranges(), figures)
    for row in rows:
        print(f"{row['run.speed_kmh']:5.0f} km/h: mean {row['mean']:6.1f} N, σ {row['std']:5.1f} N, "
              f"max {row['max']:6.1f} N, min {row['min']:6.1f} N, uplift {1e3 * row['support_uplift_max']:5.1f} mm, "
              f"loss {row['contact_loss_pct']:.2f} %")
    print(f"figure: {paths['png']}")


if __name__ == "__main__":
    main()
