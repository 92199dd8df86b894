"""Co-simulation: a three-mass DSA380 written here in Python, stepped with fmpy as the master,
against the catenary exported as an FMU with external pantographs. Its contact force converges
to the whole case's (internal pantographs) as the communication step shrinks.

    python examples/cosimulation.py [--figures DIR] [--quick]

The master is Gauss–Seidel. At each communication point it gives the FMU the head's height and
velocity and steps it, then steps the pantograph over the same interval, the contact force held
at what the FMU returned. The pantograph uses Newmark's average acceleration with the case's dt.
--quick runs 8 spans instead of 16 (the test suite's run).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

import pantosim
from pantosim.cosim.fmu import build_fmu

HERE = Path(__file__).resolve().parent
FIGURES = HERE.parent / "docs" / "figures"
EVERY = (1, 2, 5, 10, 20)  # communication steps, in the case's dt
CASE = [("catenary.n_spans", 16), ("run.speed_kmh", 160.0), ("run.dt", 1e-4), ("run.skip_spans", 2),
        ("run.probes", [])]


class ThreeMass:
    """A lumped-mass chain (head first), the last spring and dashpot to a still car body, the
    uplift F0 on the lowest mass and the contact force on the head; z up, SI units. It starts in
    the static equilibrium under F0 with its head at ``head``."""

    def __init__(self, preset: dict, uplift: float, head: float, dt: float):
        self.mass = np.diag(preset["masses"])
        k, c = np.array(preset["stiffnesses"]), np.array(preset["dampings"])
        n = len(k)
        self.stiffness, self.damping = np.zeros((n, n)), np.zeros((n, n))
        for i in range(n):  # spring and dashpot i join mass i to mass i + 1 (the last: to the car body)
            for matrix, value in ((self.stiffness, k[i]), (self.damping, c[i])):
                matrix[i, i] += value
                if i + 1 < n:
                    matrix[i + 1, i + 1] += value
                    matrix[i, i + 1] -= value
                    matrix[i + 1, i] -= value
        self.dt = dt
        # statics: every spring above the lowest mass carries F0, the car-body spring nothing
        self.z = head + np.concatenate([[0.0], np.cumsum(uplift / k[:-1])])
        self.v, self.a = np.zeros(n), np.zeros(n)
        self.load = np.zeros(n)
        self.load[-1] = uplift + k[-1] * self.z[-1]  # F0, and the car-body spring's free length
        self.inverse = np.linalg.inv(4 / dt**2 * self.mass + 2 / dt * self.damping + self.stiffness)

    def step(self, contact_force: float) -> None:
        """One Newmark (average acceleration) step under the contact force on the head."""
        dt = self.dt
        load = self.load.copy()
        load[0] -= contact_force
        predicted = self.z + dt * self.v + dt * dt / 4 * self.a
        z = self.inverse @ (load + self.mass @ (4 / dt**2 * predicted) + self.damping @ (2 / dt * self.z + self.v))
        a = 4 / dt**2 * (z - predicted)
        self.v = self.v + dt / 2 * (self.a + a)
        self.z, self.a = z, a


def open_slave(path: Path):
    description = read_model_description(str(path))
    # unzipped beside the FMU (in the caller's temporary folder), not in a folder of the system's
    # temp that fmpy's extract() would leave behind
    unzipped = tempfile.mkdtemp(prefix="unzipped-", dir=path.parent)
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path), unzipdir=unzipped),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="catenary")
    slave.instantiate()
    return slave, {v.name: v.valueReference for v in description.modelVariables}


def cosimulate(path: Path, preset: dict, uplift: float, head: float, dt: float, steps: int, every: int):
    """The coupled run at a communication step of ``every`` dt: the contact force at each
    communication point (N)."""
    slave, vr = open_slave(path)
    inputs = [vr["leading.head_height"], vr["leading.head_velocity"]]
    force_vr = [vr["leading.contact_force"]]
    pantograph = ThreeMass(preset, uplift, head, dt)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal(inputs, [pantograph.z[0], 0.0])
    slave.exitInitializationMode()
    forces = [slave.getReal(force_vr)[0]]
    for k in range((steps - 1) // every):
        slave.setReal(inputs, [pantograph.z[0], pantograph.v[0]])
        slave.doStep(currentCommunicationPoint=k * every * dt, communicationStepSize=every * dt)
        force = slave.getReal(force_vr)[0]
        for _ in range(every):
            pantograph.step(force)
        forces.append(force)
    slave.freeInstance()
    return np.array(forces)


def main(figures: Path = FIGURES, quick: bool = False) -> list[dict]:
    overrides = dict(CASE)
    if quick:
        overrides["catenary.n_spans"] = 8
    data = pantosim.load_case(HERE / "paper.toml", overrides).to_toml_dict()
    data["pantographs"] = data["pantographs"][:1]  # one DSA380
    case = pantosim.case_from_dict(data)
    preset = {key: data["pantographs"][0][key] for key in ("masses", "stiffnesses", "dampings")}
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "catenary.fmu"
        built = build_fmu(case, path, pantographs="external")
        whole = built["result"].dataset  # the whole case, pantograph inside
        reference = whole.contact_force.values[0]
        head = float(whole.head_displacement.values[0, 0])
        uplift = case.pantographs[0].uplift.force(case.run.speed_kmh)
        x = whole.position.values[0]
        x0, x1 = built["result"].summary["run"]["window_m"]
        rows = []
        figure, axes = plt.subplots(1, 2, figsize=(11, 3.4), layout="constrained")
        for every in EVERY:
            forces = cosimulate(path, preset, uplift, head, built["dt"], built["steps"], every)
            points = np.arange(len(forces)) * every
            inside = (x[points] >= x0) & (x[points] <= x1)
            error = np.abs(forces - reference[points])[inside]
            rows.append({"every": every, "communication_ms": 1e3 * every * built["dt"],
                         "max_error_n": float(error.max()), "rms_error_n": float(np.sqrt(np.mean(error**2))),
                         "mean_n": float(forces[inside].mean()), "std_n": float(forces[inside].std())})
            if every in (1, 10, 20):
                axes[0].plot(x[points], forces, lw=0.7, label=f"co-simulation, {1e3 * every * built['dt']:g} ms")
        axes[0].plot(x, reference, lw=1.4, color="0.3", alpha=0.6, label="internal pantograph")
        axes[0].set_xlim(x0, min(x1, x0 + 40.0))
        axes[0].set_xlabel("contact point x (m)")
        axes[0].set_ylabel("contact force (N)")
        axes[0].legend(fontsize=7)
        steps_ms = [row["communication_ms"] for row in rows]
        axes[1].loglog(steps_ms, [row["max_error_n"] for row in rows], "o-", label="max")
        axes[1].loglog(steps_ms, [row["rms_error_n"] for row in rows], "s-", label="rms")
        axes[1].set_xlabel("communication step (ms)")
        axes[1].set_ylabel("|co-simulation − internal| (N)")
        axes[1].legend(fontsize=7)
        for ax in axes:
            ax.grid(alpha=0.3, which="both")
        figures.mkdir(parents=True, exist_ok=True)
        figure.savefig(figures / "cosimulation_error.png", dpi=110)
        plt.close(figure)
    print(f"internal pantograph: mean {reference[(x >= x0) & (x <= x1)].mean():.2f} N, "
          f"σ {reference[(x >= x0) & (x <= x1)].std():.2f} N")
    print("| communication step | max error (N) | rms error (N) | mean (N) | σ (N) |")
    print("|---|---|---|---|---|")
    for row in rows:
        print(f"| {row['communication_ms']:g} ms | {row['max_error_n']:.3f} | {row['rms_error_n']:.3f} | "
              f"{row['mean_n']:.2f} | {row['std_n']:.2f} |")
    return rows


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=Path, default=FIGURES, help="where the figure goes (default: docs/figures)")
    parser.add_argument("--quick", action="store_true", help="a shorter line")
    args = parser.parse_args()
    main(args.figures, args.quick)
