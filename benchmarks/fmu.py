"""Benchmark: the co-simulation FMU (internal pantographs) against the numba kernel, in one run.

    python benchmarks/fmu.py [--repeats 3]

For the reference rigid case (the founding paper's, 200 km/h, dt 1e-4 s) and the EN 50318
case (250 km/h, dt 2e-4 s): the FMU is exported, then stepped through fmpy in communication
steps of 1 ms; printed are µs per communication step (median and maximum over the run) and per
step, next to the numba kernel's loop in µs per step (from the recording run), and the margin of
the worst communication step to a 1 kHz rig's budget of 1 000 µs. fmpy's ctypes call is
included in every communication step.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from realtime import CASE, OVERRIDES

from pantosim import load_case
from pantosim.cosim.fmu import build_fmu
from pantosim.en50318 import reference_case

COMMUNICATION_S = 1e-3  # a 1 kHz rig


def step_through(path: Path, steps: int, dt: float) -> list[float]:
    description = read_model_description(str(path))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    every = round(COMMUNICATION_S / dt)
    times, t = [], 0.0
    for _ in range((steps - 1) // every):
        started = time.perf_counter()
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=every * dt)
        times.append(time.perf_counter() - started)
        t += every * dt
    slave.terminate()
    slave.freeInstance()
    return times


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cases = {"rigid reference (paper, 200 km/h)": load_case(CASE, OVERRIDES),
             "EN 50318, one pantograph (250 km/h)": reference_case(250.0)}
    with tempfile.TemporaryDirectory() as folder:
        for label, case in cases.items():
            path = Path(folder) / "case.fmu"
            path.unlink(missing_ok=True)
            built = build_fmu(case, path)
            run = built["result"].summary["run"]
            numba_us = 1e6 * run["loop_time_s"] / run["steps"]
            every = round(COMMUNICATION_S / built["dt"])
            medians, worst = [], 0.0
            for _ in range(args.repeats):
                times = step_through(path, built["steps"], built["dt"])
                medians.append(statistics.median(times))
                worst = max(worst, max(times))
            median = statistics.median(medians)
            per_step = 1e6 * median / every
            print(f"{label}: {built['steps']} steps of {built['dt']:g} s, {every} per communication step")
            print(f"  FMU through fmpy: {1e6 * median:8.1f} µs per 1 ms communication step (median of "
                  f"{args.repeats} runs' medians), {per_step:6.2f} µs per step")
            print(f"  worst communication step {1e6 * worst:8.1f} µs: a 1 kHz rig's {1e6 * COMMUNICATION_S:.0f} µs "
                  f"budget holds it {COMMUNICATION_S / worst:5.2f} times")
            print(f"  numba kernel loop {numba_us:6.2f} µs per step (the recording run): FMU / kernel = "
                  f"{per_step / numba_us:5.2f}")


if __name__ == "__main__":
    main()
