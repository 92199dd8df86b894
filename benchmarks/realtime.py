"""Benchmark: simulated seconds per wall second of each solver on the reference case.

Reference case: two DSA380 pantographs 31 m apart, 30 spans of 8 m (seed-ac-rigid), 200 km/h,
dt = 1e-4 s, the default mode cut-off. Each solver runs in its own fresh process (so peak
memory is its own), several times, through the public ``Simulator``: set-up, advance, result.
For the modal solver it prints the time loop, end to end, and the stepper's overhead when the
same case is driven in chunks of ``--chunk`` steps (as a co-simulation would).

    python benchmarks/realtime.py [--repeats 5] [--solvers modal direct] [--chunk 1000]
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
from pathlib import Path

CASE = Path(__file__).resolve().parent.parent / "examples" / "paper.toml"
OVERRIDES = ["run.speed_kmh=200", "run.dt=1e-4", "catenary.n_spans=30", "catenary.span=8"]

WORKER = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import pantosim
import_s = time.perf_counter() - t0
case = pantosim.load_case(sys.argv[1], json.loads(sys.argv[2]))
solver, repeats, chunk = sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
runs = []
for i in range(repeats):
    t0 = time.perf_counter()
    sim = pantosim.Simulator(case, solver=solver)
    t1 = time.perf_counter()
    sim.advance()
    t2 = time.perf_counter()
    result = sim.result()
    t3 = time.perf_counter()
    run = {"assemble_s": t1 - t0, "solve_s": t2 - t1, "result_s": t3 - t2, "total_s": t3 - t0,
           "info": result.summary["run"], "simulated_s": result.summary["run"]["simulated_time_s"],
           "steps": result.summary["run"]["steps"]}
    if solver == "modal":  # the same case driven in chunks of `chunk` steps, as a co-simulation would
        t0 = time.perf_counter()
        driven = pantosim.Simulator(case, solver=solver)
        while not driven.done:
            driven.advance(steps=chunk)
        driven.result()
        run["chunked_total_s"] = time.perf_counter() - t0
    runs.append(run)
stats = result.summary["pantographs"]
print(json.dumps({"import_s": import_s, "runs": runs, "stats": stats,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def measure(solver: str, repeats: int, cache: str, chunk: int = 1000) -> dict:
    # one core: no BLAS worker threads spinning beside the time loop; a cache folder of this benchmark's
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
               PANTOSIM_CACHE=cache)
    out = subprocess.run([sys.executable, "-c", WORKER, str(CASE), json.dumps(OVERRIDES), solver, str(repeats),
                          str(chunk)],
                         check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--solvers", nargs="+", default=["modal", "direct"])
    parser.add_argument("--cutoff-hz", type=float, default=None, help="override run.mode_cutoff_hz")
    parser.add_argument("--chunk", type=int, default=1000, help="steps per advance in the chunked run")
    args = parser.parse_args()
    if args.cutoff_hz is not None:
        OVERRIDES.append(f"run.mode_cutoff_hz={args.cutoff_hz}")
    rates, stats = {}, {}
    cache = tempfile.mkdtemp(prefix="pantosim-benchmark-")  # empty: the first run shows the eigensolver
    for solver in args.solvers:
        result = measure(solver, args.repeats if solver == "modal" else max(1, args.repeats // 2), cache, args.chunk)
        stats[solver] = result["stats"]
        runs = result["runs"]
        sim = runs[0]["simulated_s"]
        total = statistics.median(r["total_s"] for r in runs)
        print(f"{solver}: {runs[0]['steps']} steps, {sim:.3f} s simulated, {len(runs)} runs, "
              f"peak RSS {result['peak_rss_mb']:.0f} MB")
        print(f"  set-up (median)        {statistics.median(r['assemble_s'] for r in runs):8.3f} s "
              "(assembly, modes from the cache, working heights, static start)")
        print(f"  advance (median)       {statistics.median(r['solve_s'] for r in runs):8.3f} s")
        print(f"  result (median)        {statistics.median(r['result_s'] for r in runs):8.3f} s")
        if solver == "modal":
            info = [r["info"] for r in runs]
            loop = statistics.median(i["loop_time_s"] for i in info)
            # later runs reuse the in-process mode cache; the first run shows the eigensolver
            print(f"  modes kept             {info[0]['modes']:8d} (cut-off {info[0]['mode_cutoff_hz']:g} Hz,"
                  f" highest {info[0]['highest_mode_hz']:.1f} Hz)")
            print(f"  modes + residual, 1st  {info[0]['modal_setup_s']:8.3f} s (eigensolver, then cached)")
            print(f"  time loop (median)     {loop:8.4f} s = {1e6 * loop / runs[0]['steps']:.2f} µs/step")
            print(f"  loop rate              {sim / loop:8.1f} simulated s per wall s")
            ratio = statistics.median(r["total_s"] / r["info"]["loop_time_s"] for r in runs)
            print(f"  end to end / loop      {ratio:8.2f} (median of the per-run ratios)")
            chunked = statistics.median(r["chunked_total_s"] / r["total_s"] - 1 for r in runs)
            print(f"  stepper overhead       {100 * chunked:8.1f} % (chunks of {args.chunk} steps, end to end)")
            rates[solver + " loop"] = sim / loop
        print(f"  end-to-end rate        {sim / total:8.2f} simulated s per wall s (assemble + solve)")
        rates[solver] = sim / total
    if "modal" in args.solvers:
        fresh = measure("modal", 1, cache)  # a second process: kernel from numba's cache, modes from disk
        run = fresh["runs"][0]
        info = run["info"]
        start = fresh["import_s"] + run["assemble_s"]
        print(f"second process: import {fresh['import_s']:.2f} s, set-up {run['assemble_s']:.2f} s (modes + residual "
              f"{info['modal_setup_s']:.2f} s from the disk cache, kernel from numba's cache): time loop starts "
              f"after {start:.2f} s")
    shutil.rmtree(cache, ignore_errors=True)
    if "modal" in rates and "direct" in rates:
        print(f"ratio modal/direct, end to end: {rates['modal'] / rates['direct']:.1f}x; "
              f"modal loop vs direct: {rates['modal loop'] / rates['direct']:.0f}x")
        print("agreement, modal vs direct (filtered contact force, % of the direct value):")
        for m, d in zip(stats["modal"], stats["direct"]):
            diffs = ", ".join(f"{key} {100 * (m[key] - d[key]) / abs(d[key]):+.3f}" for key in ("mean", "std", "max"))
            print(f"  {d['name']:10s} {diffs}")


if __name__ == "__main__":
    main()
