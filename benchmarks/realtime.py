"""Benchmark: simulated seconds per wall second of each solver on the reference case.

Reference case: two DSA380 pantographs 31 m apart, 30 spans of 8 m (seed-ac-rigid), 200 km/h,
dt = 1e-4 s, the default mode cut-off. Each solver runs in its own fresh process (so peak
memory is its own, and the modal kernel's compilation shows apart), several times.

    python benchmarks/realtime.py [--repeats 5] [--solvers modal direct]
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
from pantosim.system import build_system
from pantosim.integrators import from_case
from pantosim.solvers import get_solver
from pantosim.results import make_result
import_s = time.perf_counter() - t0
case = pantosim.load_case(sys.argv[1], json.loads(sys.argv[2]))
solver, repeats = sys.argv[3], int(sys.argv[4])
runs = []
for i in range(repeats):
    t0 = time.perf_counter()
    system = build_system(case)
    t1 = time.perf_counter()
    history = get_solver(solver).run(system, from_case(case.run))
    t2 = time.perf_counter()
    runs.append({"assemble_s": t1 - t0, "solve_s": t2 - t1, "info": history.info,
                 "simulated_s": float(system.time[-1]), "steps": system.n_steps})
stats = make_result(system, history, solver=solver, wall_time=0.0).summary["pantographs"]
print(json.dumps({"import_s": import_s, "runs": runs, "stats": stats,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def measure(solver: str, repeats: int, cache: str) -> dict:
    # one core: no BLAS worker threads spinning beside the time loop; a cache folder of this benchmark's
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
               PANTOSIM_CACHE=cache)
    out = subprocess.run([sys.executable, "-c", WORKER, str(CASE), json.dumps(OVERRIDES), solver, str(repeats)],
                         check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--solvers", nargs="+", default=["modal", "direct"])
    parser.add_argument("--cutoff-hz", type=float, default=None, help="override run.mode_cutoff_hz")
    args = parser.parse_args()
    if args.cutoff_hz is not None:
        OVERRIDES.append(f"run.mode_cutoff_hz={args.cutoff_hz}")
    rates, stats = {}, {}
    cache = tempfile.mkdtemp(prefix="pantosim-benchmark-")  # empty: the first run shows the eigensolver
    for solver in args.solvers:
        result = measure(solver, args.repeats if solver == "modal" else max(1, args.repeats // 2), cache)
        stats[solver] = result["stats"]
        runs = result["runs"]
        sim = runs[0]["simulated_s"]
        total = statistics.median(r["assemble_s"] + r["solve_s"] for r in runs)
        print(f"{solver}: {runs[0]['steps']} steps, {sim:.3f} s simulated, {len(runs)} runs, "
              f"peak RSS {result['peak_rss_mb']:.0f} MB")
        print(f"  assemble (median)      {statistics.median(r['assemble_s'] for r in runs):8.3f} s")
        print(f"  solve (median)         {statistics.median(r['solve_s'] for r in runs):8.3f} s")
        if solver == "modal":
            info = [r["info"] for r in runs]
            loop = statistics.median(i["loop_time_s"] for i in info)
            # later runs reuse the in-process mode cache; the first run shows the eigensolver
            print(f"  modes kept             {info[0]['modes']:8d} (cut-off {info[0]['mode_cutoff_hz']:g} Hz,"
                  f" highest {info[0]['highest_mode_hz']:.1f} Hz)")
            print(f"  modes + residual, 1st  {info[0]['modal_setup_s']:8.3f} s (eigensolver, then cached)")
            print(f"  first kernel call      {info[0]['first_call_s']:8.3f} s (compile or cache load, excluded)")
            print(f"  time loop (median)     {loop:8.4f} s = {1e6 * loop / runs[0]['steps']:.2f} µs/step")
            print(f"  loop rate              {sim / loop:8.1f} simulated s per wall s")
            rates[solver + " loop"] = sim / loop
        print(f"  end-to-end rate        {sim / total:8.2f} simulated s per wall s (assemble + solve)")
        rates[solver] = sim / total
    if "modal" in args.solvers:
        fresh = measure("modal", 1, cache)  # a second process: kernel from numba's cache, modes from disk
        run = fresh["runs"][0]
        info = run["info"]
        start = fresh["import_s"] + run["assemble_s"] + info["modal_setup_s"] + info["first_call_s"]
        print(f"second process: import {fresh['import_s']:.2f} s, assemble {run['assemble_s']:.2f} s, "
              f"modes + residual {info['modal_setup_s']:.2f} s (disk cache), first kernel call "
              f"{info['first_call_s']:.3f} s (numba cache): time loop starts after {start:.2f} s")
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
