"""A case's reduced model for the C core, from the modal solver: the operators of the static
start and of a dynamic step, and the geometry of every step along the case's own trajectory
(the contact rows' DOFs, weights, surface heights, residual flexibility and modes). The car
bodies are still in it; the FMU drives them from its inputs. SI units.

The inputs are those the modal solver gives its numba kernel, with every part (every anchor
section of a line) stepped at once: the core steps what the kernel steps. Moving-force
pantographs and a case's own car-body motion are refused with their key."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import CaseError

FORMAT = b"PANTOSIM-MODEL-1"  # 16 bytes: the model file's magic and version
NAME_BYTES = 32


@dataclass
class ReducedModel:
    """What the core needs, by name (``arrays``), and what the model description says
    (``pantographs``: name, head DOF, lowest DOF, rows; ``dt`` s, ``steps``)."""

    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    pantographs: list[dict] = field(default_factory=list)
    dt: float = 0.0
    steps: int = 0


def _refuse(case) -> None:
    for panto in case.pantographs:
        if not panto.lumped:
            raise CaseError("a moving-force pantograph cannot be driven from outside: give a lumped one",
                            key=f"pantographs.{panto.name}.model")
        if panto.base_motion is not None:
            raise CaseError("the FMU's inputs drive the car body: leave base_motion out",
                            key=f"pantographs.{panto.name}.base_motion")


def reduced_model(case, cut: str = "internal") -> tuple[ReducedModel, object]:
    """The reduced model of ``case`` for the C core, from the modal solver's own inputs for
    every part stepped at once (``solvers.modal.Stepper.whole_line``); returns it and the
    Result of a run of the case (the reference the FMU reproduces with still car bodies).

    ``cut = "external"`` leaves the pantographs out: each becomes one prescribed head (its
    height an input), touching the line through its strips' rows as in the case."""
    from ..simulator import Simulator

    _refuse(case)
    sim = Simulator(case, solver="modal")  # its start sets the working heights, as a run's does
    system = sim.system
    trajectory = system.planned_trajectory()
    chunk = system.chunk(0, sim.n_steps, trajectory, system.base_motions())  # the car bodies still
    inputs = sim.stepper.whole_line(chunk)
    sim.advance()
    result = sim.result()
    model = ReducedModel(dt=float(system.dt), steps=int(sim.n_steps))
    arrays = model.arrays
    for kind in ("static", "dynamic"):
        coef, modes, chain, structure = inputs[kind]
        arrays[f"{kind}.coef"] = np.array([coef.dt, coef.alpha, coef.beta, coef.gamma, coef.a0, coef.a1,
                                           coef.weight])
        arrays[f"{kind}.inv_s"] = modes.inv_s
        for name, value in zip(("inv_sp", "tq", "tv", "ta"), chain):
            arrays[f"{kind}.{name}"] = value
        arrays[f"{kind}.structure_h"] = structure.h
        arrays[f"{kind}.structure_cross"] = structure.cross
    _, modes, _, structure = inputs["dynamic"]
    arrays.update({"phi": modes.phi, "omega2": modes.omega2, "cmod": modes.cmod, "band": modes.band,
                   "structure_shapes": structure.shapes,
                   "collector": system.rows.collector, "stiffness": system.rows.stiffness})
    for name, value in zip(("dofs", "weights", "surface", "self_residual", "mode_lo", "mode_hi"), inputs["rows"]):
        arrays[f"step.{name}"] = value
    arrays["step.load"] = chunk.pantograph_load
    d = system.chain_dofs
    car_stiffness, car_damping = np.zeros(d), np.zeros(d)
    for p, panto in enumerate(system.lumped):
        lowest = int(system.lowest[p])
        car_stiffness[lowest], car_damping[lowest] = panto.stiffnesses[-1], panto.dampings[-1]
        owned = np.flatnonzero(system.rows.pantograph == p)
        model.pantographs.append({"name": panto.name, "rows": owned.tolist(),
                                  "head": int(system.rows.collector[owned[0]]), "lowest": lowest})
    arrays["car_stiffness"], arrays["car_damping"] = car_stiffness, car_damping
    arrays["pantograph_lowest"] = np.array([entry["lowest"] for entry in model.pantographs], dtype=np.int64)
    # each moving row's pantograph (−1 for the structure's rows), and the uplift F0(v) at each step
    owner = np.full(system.rows.count, -1, dtype=np.int64)
    for p, entry in enumerate(model.pantographs):
        owner[entry["rows"]] = p
    arrays["row_pantograph"] = owner
    if cut == "external":
        _cut_out_pantographs(model)
    time = np.arange(model.steps) * system.dt
    speed_kmh = 3.6 * trajectory.speed(time)
    arrays["step.uplift"] = np.column_stack([p.uplift.force(speed_kmh) for p in system.lumped])  # N
    arrays["step.position"] = np.column_stack([trajectory.position(time) + p.offset for p in system.lumped])  # m
    return model, result


def _cut_out_pantographs(model: ReducedModel) -> None:
    """The external cut: one DOF per pantograph, its head, whose height the input prescribes.
    With no compliance (inv_sp = 0) and no dynamics of its own, the core's free response of a
    head is its input height, and the contact rows solve against the catenary alone."""
    arrays, count = model.arrays, len(model.pantographs)
    for kind in ("static", "dynamic"):
        for name in ("inv_sp", "tq", "tv", "ta"):
            arrays[f"{kind}.{name}"] = np.zeros((count, count))
    arrays["collector"] = np.where(arrays["row_pantograph"] >= 0, arrays["row_pantograph"], -1)
    arrays["step.load"] = np.zeros((model.steps, count))
    arrays["car_stiffness"], arrays["car_damping"] = np.zeros(count), np.zeros(count)
    arrays["pantograph_lowest"] = np.arange(count, dtype=np.int64)
    arrays["cut"] = np.array([1], dtype=np.int64)
    for p, entry in enumerate(model.pantographs):
        entry["head"] = entry["lowest"] = p


def write_model(path, model: ReducedModel) -> None:
    """The model file: FORMAT, the count, then each array as its name (NAME_BYTES, NUL-padded),
    its kind (b"d" float64, b"q" int64), its rank, its shape (int64 each) and its data (C order,
    little-endian)."""
    with open(path, "wb") as out:
        out.write(FORMAT)
        out.write(np.int64(len(model.arrays)).tobytes())
        for name, array in model.arrays.items():
            kind = b"q" if np.issubdtype(array.dtype, np.integer) else b"d"
            data = np.ascontiguousarray(array, dtype="<i8" if kind == b"q" else "<f8")
            out.write(name.encode().ljust(NAME_BYTES, b"\0"))
            out.write(kind + bytes(7))
            out.write(np.int64(data.ndim).tobytes())
            out.write(np.asarray(data.shape, dtype="<i8").tobytes())
            out.write(data.tobytes())
