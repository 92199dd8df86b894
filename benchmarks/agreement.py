"""Modal against direct solver: the worst relative difference of the filtered contact-force
statistics (mean, σ, max) over the pantographs, at close spacing and with several pantographs.

The setting is that of tests/unit/solvers/test_modal.py (8 spans of 8 m of the ocr-hu2025-1 bar with the Π
suspension, gravity, wear and support deviations, DSA380 heads, 200 km/h, dt 2e-4 s), whose
tolerances are set from these figures.

    python benchmarks/agreement.py
"""

from __future__ import annotations

import pantosim

LINE = {"type": "rigid", "span": 8.0, "n_spans": 8, "bending_stiffness": 1.7e5, "mass_per_length": 8.1,
        "element_length": 0.2, "gravity": True, "rayleigh": [0.0125, 1e-4],
        "suspension": {"mass": 25.68, "stiffness": 3.78e7}, "point_masses": [{"mass": 2.84, "every": 12.0}],
        "wear": {"amplitude": 5e-4, "wavelength": 0.6}, "support_height_deviations": [0.0, 1e-3] * 4 + [0.0]}
TRAINS = {"1 m apart": [0, -1], "2 m apart": [0, -2], "3 m apart": [0, -3], "31 m apart": [0, -31],
          "3 pantographs 0/-2/-15": [0, -2, -15], "4 pantographs 0/-1/-9/-12": [0, -1, -9, -12]}
STATS = ("mean", "std", "max")


def worst_differences(offsets: list[float]) -> dict[str, float]:
    """Worst |modal − direct| / |direct| in % of each statistic over the pantographs."""
    uplift = {"static": 90.0, "aero": 0.00097}
    pantographs = [{"name": f"p{i}", "preset": "DSA380", "offset": float(o), "uplift": uplift}
                   for i, o in enumerate(offsets)]
    case = pantosim.case_from_dict({"catenary": LINE, "pantographs": pantographs,
                                    "run": {"speed_kmh": 200.0, "dt": 2e-4, "skip_spans": 2}})
    direct = pantosim.simulate(case, solver="direct").summary["pantographs"]
    modal = pantosim.simulate(case, solver="modal").summary["pantographs"]
    return {k: max(100 * abs(m[k] - d[k]) / abs(d[k]) for m, d in zip(modal, direct)) for k in STATS}


def main() -> None:
    print(f"{'pantographs':28s}  worst |modal − direct| in %: " + "  ".join(f"{k:>6s}" for k in STATS))
    for label, offsets in TRAINS.items():
        worst = worst_differences(offsets)
        print(f"{label:28s}  {'':27s}" + "  ".join(f"{worst[k]:6.4f}" for k in STATS))


if __name__ == "__main__":
    main()
