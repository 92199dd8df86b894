"""Benchmark: real-time factor of the EN 50318 reference model (flexible catenary, 600 m).

The reference case of ``pantosim validate en50318`` at 250 km/h (dt = 2e-4 s, modes to 100 Hz),
with one pantograph and with two (the second 200 m behind), on the modal and the direct solver,
through the public ``Simulator``. Modes come from the disk cache after a first, untimed run
(the dense eigensolution takes tens of seconds once per machine). Prints medians: µs per step of
the time loop (modal), wall time end to end, and simulated seconds per wall second.

    python benchmarks/flexible.py [--repeats 3] [--solvers modal direct]
"""

from __future__ import annotations

import argparse
import statistics
import time

from pantosim import Simulator
from pantosim.en50318 import reference_case

TRAILING = {"preset": "EN50318-2002", "name": "trailing", "offset": -200.0}


def run_once(case, solver: str) -> dict:
    started = time.perf_counter()
    sim = Simulator(case, solver=solver)
    sim.advance()
    result = sim.result()
    total = time.perf_counter() - started
    run = result.summary["run"]
    return {"total_s": total, "loop_s": run.get("loop_time_s"), "steps": run["steps"],
            "simulated_s": run["simulated_time_s"], "means": [p["mean"] for p in result.summary["pantographs"]]}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--solvers", nargs="+", default=["modal", "direct"])
    args = parser.parse_args()
    one = reference_case(250.0)
    data = one.to_toml_dict()
    data["pantographs"] = [{**data["pantographs"][0], "name": "leading"}, TRAILING]
    from pantosim.case import case_from_dict

    two = case_from_dict(data)
    for label, case in (("one pantograph", one), ("two pantographs, 200 m apart", two)):
        for solver in args.solvers:
            if solver == "modal":
                run_once(case, solver)  # modes into the cache, kernels compiled
            runs = [run_once(case, solver) for _ in range(args.repeats if solver == "modal" else 1)]
            total = statistics.median(r["total_s"] for r in runs)
            simulated = runs[0]["simulated_s"]
            line = f"{label:<30} {solver:<7} end to end {total:7.2f} s = {simulated / total:6.2f}× real time"
            if runs[0]["loop_s"] is not None:
                loop = statistics.median(r["loop_s"] for r in runs)
                line += (f"; loop {1e6 * loop / runs[0]['steps']:6.1f} µs/step = {simulated / loop:6.2f}× real time")
            print(line + f" ({runs[0]['steps']} steps, {simulated:.2f} s simulated, mean forces "
                  + ", ".join(f"{m:.2f}" for m in runs[0]["means"]) + " N)", flush=True)


if __name__ == "__main__":
    main()
