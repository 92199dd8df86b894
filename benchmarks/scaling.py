"""Benchmark: how the modal time loop's cost grows with modes, pantographs and line length.

Variants of the reference case of ``realtime.py`` (30 spans of 8 m, 200 km/h, dt = 1e-4 s):
the mode cut-off at 100/150/200 Hz, 1/2/4 pantographs 31 m apart, and 30/60 spans. Each
variant runs several times in this process (modes cached after the first), on one core;
the median µs per step of the time loop is printed.

    python benchmarks/scaling.py [--repeats 5]
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

# one core: no BLAS threads beside the loop; a mode cache of this benchmark's, removed at exit
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
if "PANTOSIM_CACHE" not in os.environ:
    os.environ["PANTOSIM_CACHE"] = tempfile.mkdtemp(prefix="pantosim-benchmark-")
    atexit.register(shutil.rmtree, os.environ["PANTOSIM_CACHE"], ignore_errors=True)

import argparse
import statistics

from realtime import CASE, OVERRIDES

import pantosim


def loop_us_per_step(case, repeats: int) -> tuple[int, float]:
    """Modes kept and the median time-loop µs per step (the first run, which compiles or loads
    the kernel and computes the modes, is left out)."""
    runs = []
    for _ in range(repeats + 1):
        sim = pantosim.Simulator(case, solver="modal")
        sim.advance()
        runs.append(sim.result().summary["run"])
    loop = statistics.median(r["loop_time_s"] for r in runs[1:])
    return runs[0]["modes"], 1e6 * loop / runs[0]["steps"]


def variant(n_pantographs: int, overrides: list[str]):
    """The reference case with ``n_pantographs`` copies of its leading pantograph, 31 m apart."""
    data = pantosim.load_case(CASE, OVERRIDES + overrides).to_toml_dict()
    lead = data["pantographs"][0]
    data["pantographs"] = [dict(lead, name=f"p{i + 1}", offset=-31.0 * i) for i in range(n_pantographs)]
    return pantosim.case_from_dict(data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    rows = [(f"{hz} Hz, 2 pantographs, 30 spans", 2, [f"run.mode_cutoff_hz={hz}"]) for hz in (100, 150, 200)]
    rows += [(f"150 Hz, {n} pantograph(s), {spans} spans", n, [f"catenary.n_spans={spans}"])
             for spans in (30, 60) for n in (1, 2, 4)]
    for label, n, overrides in rows:
        modes, us = loop_us_per_step(variant(n, overrides), args.repeats)
        print(f"{label:34s} {modes:4d} modes  {us:6.2f} µs/step")


if __name__ == "__main__":
    main()
