"""Draw the verification page's figures: a force moving over a simply supported span against
Frýba's series, and the modal solver against the direct one on the founding paper's case.

    python examples/verification_figures.py [--figures DIR] [--quick]

--quick runs the paper's case over 16 spans instead of 30 (the test suite's run).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import pantosim
from pantosim.analytical import moving_force_deflection

HERE = Path(__file__).resolve().parent
FIGURES = HERE.parent / "docs" / "figures"
BAR = {"bending_stiffness": 1.7e5, "mass_per_length": 8.1}  # the seed-ac-rigid bar
SPAN, FORCE = 8.0, 1000.0  # m, N


def _label(ax, xlabel: str, ylabel: str) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def _save(fig, path: Path) -> None:
    fig.savefig(path, dpi=110)
    plt.close(fig)


def moving_force(figures: Path) -> dict[float, float]:
    """Mid-span deflection under a force at 0.3 and 0.7 of the critical speed; returns the
    largest difference from Frýba's series over its peak, per speed ratio."""
    critical = np.pi / SPAN * np.sqrt(BAR["bending_stiffness"] / BAR["mass_per_length"])  # eq. 7, m/s
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.2), layout="constrained")
    errors = {}
    for ax, ratio in zip(axes, (0.3, 0.7)):
        case = pantosim.case_from_dict({
            "catenary": {"type": "rigid", "span": SPAN, "n_spans": 1, **BAR, "element_length": 0.1, "ends": "pinned",
                         "gravity": False, "suspension": {"stiffness": 1e7}},
            "pantographs": [{"name": "force", "model": "force", "uplift": {"static": FORCE}}],
            "run": {"speed_kmh": 3.6 * ratio * critical, "dt": 2e-5, "skip_spans": 0, "probes": [SPAN / 2]},
        })
        ds = pantosim.simulate(case).dataset
        t = ds.time.values
        exact = moving_force_deflection(SPAN / 2, t, ratio * critical, FORCE, SPAN, **BAR)
        simulated = ds.probe_displacement.sel(probe=SPAN / 2).values
        errors[ratio] = float(np.abs(simulated - exact).max() / np.abs(exact).max())
        ax.plot(t, 1e3 * exact, lw=2.5, color="0.75", label="Frýba's series")
        ax.plot(t, 1e3 * simulated, lw=1.0, color="C0", label="pantosim (direct, 80 elements)")
        ax.set_title(f"{ratio:g} × critical speed: largest difference {100 * errors[ratio]:.3f} % of the peak",
                     fontsize=9)
        _label(ax, "time (s)", "mid-span deflection (mm)")
    _save(fig, figures / "verification_moving_force.png")
    return errors


def modal_against_direct(figures: Path, quick: bool) -> dict[str, float]:
    """The paper's case at 200 km/h on both solvers; returns the relative differences of the
    leading pantograph's mean, σ and max."""
    overrides = ["run.speed_kmh=200"] + (["catenary.n_spans=16"] if quick else [])
    case = pantosim.load_case(HERE / "paper.toml", overrides)
    runs = {solver: pantosim.simulate(case, solver=solver) for solver in ("modal", "direct")}
    fig, ax = plt.subplots(figsize=(10, 3.2), layout="constrained")
    for solver, style in (("direct", dict(lw=2.5, color="0.75")), ("modal", dict(lw=0.9, color="C1"))):
        ds = runs[solver].dataset.sel(pantograph="leading")
        ax.plot(ds.position.values, ds.contact_force_filtered.values, label=f"{solver} solver", **style)
    x0, x1 = runs["direct"].summary["run"]["window_m"]
    ax.axvspan(x0, x1, color="C0", alpha=0.06, lw=0, label="analysis window (the bar's free ends outside it)")
    stats = {solver: run.summary["pantographs"][0] for solver, run in runs.items()}
    differences = {key: abs(stats["modal"][key] / stats["direct"][key] - 1) for key in ("mean", "std", "max")}
    ax.set_title("The founding paper's case at 200 km/h, leading pantograph: modal and direct differ by "
                 + ", ".join(f"{100 * value:.3f} % ({key})" for key, value in differences.items()), fontsize=9)
    _label(ax, "contact point x (m)", "contact force, filtered (N)")
    _save(fig, figures / "verification_modal_direct.png")
    return differences


def main(figures: Path = FIGURES, quick: bool = False) -> dict:
    figures.mkdir(parents=True, exist_ok=True)
    found = {"moving_force": moving_force(figures), "modal_direct": modal_against_direct(figures, quick)}
    for ratio, error in found["moving_force"].items():
        print(f"moving force at {ratio:g} × critical speed: largest difference {100 * error:.3f} % of the peak")
    print("modal against direct: " + ", ".join(f"{k} {100 * v:.4f} %" for k, v in found["modal_direct"].items()))
    print(f"figures written to {figures}/")
    return found


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=Path, default=FIGURES, help="where the figures go (default: docs/figures)")
    parser.add_argument("--quick", action="store_true", help="a shorter line for the solvers' comparison")
    args = parser.parse_args()
    main(args.figures, args.quick)
