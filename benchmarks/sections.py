"""Benchmark: the cost of a line of anchor sections against a single section.

Sections of 32 spans of 8 m (256 m) on the seed-ac-rigid bar, each overlapping the next by one
span (starts every 248 m) with the default end ramps; two DSA380 pantographs 31 m apart at
160 km/h, dt = 1e-4 s, modal solver, histories off, BLAS on one thread. Lines of 1, 10 and 40 sections (40: 9.9 km)
each run the same 200 m of travel, across an overlap where there is one (the single section:
x = 40 .. 240 m). The 40-section line also runs its whole length. Each configuration runs in
one process, in ``--repeats`` interleaved rounds after a first that compiles and fills the mode
cache (so that the machine's drift hits each alike); it prints the median simulated seconds per
wall second, of the time loop and end to end, the set-up time, the peak resident memory of each
configuration run once in a fresh process of its own, and the loop's and the end-to-end rate's
ratio to the single section's (medians of the per-round ratios).

    python benchmarks/sections.py [--repeats 5] [--skip-full]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

WORKER = r"""
import json, resource, sys, time
import pantosim
from pantosim import case_from_dict

def make(sections, start, end):
    catenary = {"preset": "seed-ac-rigid", "span": 8.0, "n_spans": 32, "rayleigh": [0.0125, 1e-4],
                "element_length": 0.1, "end_ramps": {}}
    if sections > 1:
        catenary["sections"] = [{"start": 248.0 * k} for k in range(sections)]
    uplift = {"static": 90.0, "aero": 0.00097}
    return case_from_dict({
        "catenary": catenary,
        "pantographs": [{"name": "leading", "preset": "DSA380", "uplift": uplift},
                        {"name": "trailing", "preset": "DSA380", "offset": -31.0, "uplift": uplift}],
        "run": {"speed_kmh": 160.0, "dt": 1e-4, "start": start, "end": end, "skip_spans": 1, "solver": "modal"},
        "output": {"histories": "none"}})

configs, repeats = json.loads(sys.argv[1]), int(sys.argv[2])
cases = [make(*config) for config in configs]
runs = [[] for _ in cases]
for round_ in range(repeats + 1):  # interleaved rounds: the machine's drift hits every configuration alike
    for case, kept in zip(cases, runs):
        t0 = time.perf_counter()
        result = pantosim.simulate(case)
        total = time.perf_counter() - t0
        run = result.summary["run"]
        if round_ > 0:  # the first compiles and fills the mode cache
            kept.append({"total_s": total, "loop_s": run["loop_time_s"], "setup_s": run["modal_setup_s"],
                         "simulated_s": run["simulated_time_s"], "live_max": run["parts_live_max"],
                         "distinct": run["distinct_parts"], "modes": run["modes"]})
print(json.dumps({"runs": runs, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def measure(configs: list, repeats: int, cache: str) -> dict:
    env = {**os.environ, "PANTOSIM_CACHE": cache, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-c", WORKER, json.dumps(configs), str(repeats)],
                          capture_output=True, text=True, env=env, check=True)
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--skip-full", action="store_true", help="leave out the 40-section line's whole length")
    args = parser.parse_args()
    middle = 248.0 * 5 - 100.0  # 200 m across the overlap of sections 5 and 6
    configs = {"1 section, 200 m": (1, 40.0, 240.0), "10 sections, 200 m": (10, middle, middle + 200.0),
               "40 sections, 200 m": (40, middle, middle + 200.0)}
    if not args.skip_full:
        configs["40 sections, 9.9 km"] = (40, 40.0, 248.0 * 40 - 40.0)
    cache = tempfile.mkdtemp(prefix="pantosim-bench-cache-")
    try:
        timed = measure(list(configs.values()), args.repeats, cache)  # all in one process, interleaved
        peaks = [measure([config], 0, cache)["peak_rss_mb"] for config in configs.values()]  # one process each
        print(f"{'line, travel':<22}{'loop ×rt':>10}{'e2e ×rt':>10}{'set-up s':>10}{'live':>6}{'modes':>7}"
              f"{'peak MB':>9}{'loop / 1':>10}{'e2e / 1':>9}")
        for label, runs, peak in zip(configs, timed["runs"], peaks):
            loop = statistics.median(r["simulated_s"] / r["loop_s"] for r in runs)
            e2e = statistics.median(r["simulated_s"] / r["total_s"] for r in runs)
            setup = statistics.median(r["setup_s"] for r in runs)
            ratios = [statistics.median((r["simulated_s"] / r[key]) / (b["simulated_s"] / b[key])
                                        for r, b in zip(runs, timed["runs"][0])) for key in ("loop_s", "total_s")]
            print(f"{label:<22}{loop:>10.1f}{e2e:>10.1f}{setup:>10.3f}{runs[0]['live_max']:>6}{runs[0]['modes']:>7}"
                  f"{peak:>9.0f}{ratios[0]:>10.2f}{ratios[1]:>9.2f}")
    finally:
        shutil.rmtree(cache, ignore_errors=True)


if __name__ == "__main__":
    main()
