"""The assembled system of a case: catenary, pantograph chains and contact rows.

The system holds what does not change during a run. What does change — the train's position
and speed, the car body's motion — lives in the simulator, which asks ``System.chunk`` for the
geometry and loads of a block of steps at a time, so nothing is stored for the whole run.
Global DOFs of the direct solver are the catenary's dynamic DOFs followed by each lumped
pantograph's masses (head first); the pantograph DOFs alone are the "pantograph block".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from . import pantograph as panto
from .case import Case
from .catenary import POINT_DOFS, Catenary, build_catenary
from .train import BaseMotion, Trajectory, base_motion, case_trajectory, steps_until

SUPPORT_SAMPLE_S = 5e-4  # s, sampling interval of the support uplift (10 samples per 200 Hz cycle)


@dataclass(frozen=True, eq=False)
class Rows:
    """Contact rows: the first ``moving`` move with the train (one per collector strip of a
    lumped pantograph and bar slot of the catenary, slot-major), the rest are the catenary's
    fixed unilateral elements."""

    names: list[str]
    pantograph: np.ndarray  # (R,) index of the owning lumped pantograph, −1 for fixed rows
    bar: np.ndarray  # (R,) the catenary's bar slot the row touches, −1 for fixed rows
    collector: np.ndarray  # (R,) pantograph-block DOF of the head, −1 for fixed rows
    offset: np.ndarray  # (R,) m: along-track offset from the leading point (moving rows), x (fixed)
    stiffness: np.ndarray  # (R,) N/m
    moving: int

    @property
    def count(self) -> int:
        return len(self.names)


@dataclass(frozen=True, eq=False)
class Chunk:
    """Geometry and loads of steps first .. first + n − 1 (arrays indexed by step − first)."""

    first: int
    time: np.ndarray  # (n,) s
    train_x: np.ndarray  # (n,) m, leading pantograph's reference point
    speed: np.ndarray  # (n,) m/s
    row_dofs: np.ndarray  # (n, R_moving, 4): the moving rows (the fixed ones are ``catenary.fixed_rows``)
    row_weights: np.ndarray  # (n, R_moving, 4)
    row_surface: np.ndarray  # (n, R_moving) m
    force_dofs: np.ndarray  # (n, F, 4)
    force_weights: np.ndarray  # (n, F, 4)
    force_values: np.ndarray  # (n, F) N
    force_surface: np.ndarray  # (n, F) m
    pantograph_load: np.ndarray  # (n, d) N

    @property
    def size(self) -> int:
        return len(self.time)

    def steps(self, a: int, b: int) -> Chunk:
        """The chunk's steps a .. b − 1 (indices within the chunk) as a chunk of their own."""
        fields = {name: value[a:b] for name, value in vars(self).items() if isinstance(value, np.ndarray)}
        return Chunk(first=self.first + a, **fields)


@dataclass(eq=False)
class System:
    """A case ready to integrate. Units SI; heights z up. ``rest`` (the car-body end of each
    chain's lowest spring) is set by ``set_working_heights`` before a run."""

    case: Case
    catenary: Catenary
    lumped: list  # the case's lumped pantographs
    moving_forces: list  # the case's moving-force pantographs
    chain_mass: np.ndarray  # (d, d) kg, block diagonal over the chains
    chain_damping: np.ndarray  # (d, d) N·s/m
    chain_stiffness: np.ndarray  # (d, d) N/m
    lowest: np.ndarray  # (P,) block DOF of each lowest mass
    rows: Rows
    probe_x: np.ndarray  # (Q,) m
    probe_dofs: np.ndarray  # (Q, 4)
    probe_weights: np.ndarray  # (Q, 4)
    rest: np.ndarray  # (P,) m
    working_height: np.ndarray  # (P,) m

    @property
    def dt(self) -> float:
        return self.case.run.dt

    @property
    def chain_dofs(self) -> int:
        return self.chain_mass.shape[0]

    @property
    def support_every(self) -> int:
        """Steps between samples of the support uplift."""
        return max(1, round(SUPPORT_SAMPLE_S / self.dt))

    def planned_trajectory(self) -> Trajectory:
        """The case's trajectory: constant speed or the speed profile, from run.start."""
        return case_trajectory(self.case)

    def planned_steps(self, trajectory: Trajectory) -> int:
        """Steps until the leading pantograph reaches run.end along ``trajectory``."""
        return steps_until(trajectory, self.case.travel[1], self.dt)

    def base_motions(self) -> list[BaseMotion]:
        return [base_motion(p.base_motion) for p in self.lumped]

    def chunk(self, first: int, last: int, trajectory: Trajectory, bases: list[BaseMotion]) -> Chunk:
        """The geometry and loads of steps first..last−1."""
        time = np.arange(first, last) * self.dt
        train_x = trajectory.position(time)
        speed = trajectory.speed(time)
        rows, n = self.rows, len(time)
        x = train_x[:, None] + rows.offset[None, :rows.moving]
        dofs, weights, surface = self._moving_geometry(x)  # the fixed rows do not move: not repeated per step
        speed_kmh = 3.6 * speed
        if self.moving_forces:
            offsets = np.array([p.offset for p in self.moving_forces], dtype=float)
            fdofs, fweights, fsurface = self.catenary.geometry(train_x[:, None] + offsets[None, :])
            values = np.column_stack([p.uplift.force(speed_kmh) for p in self.moving_forces])
        else:
            fdofs, fweights = np.zeros((n, 0, POINT_DOFS), dtype=np.int64), np.zeros((n, 0, POINT_DOFS))
            fsurface = values = np.zeros((n, 0))
        return Chunk(first, time, train_x, speed, np.ascontiguousarray(dofs), np.ascontiguousarray(weights),
                     np.ascontiguousarray(surface), fdofs, fweights, values, fsurface,
                     self._pantograph_load(time, speed_kmh, bases))

    def _moving_geometry(self, x: np.ndarray):
        """Geometry of the moving rows at their positions x (n, R_moving): each on its bar slot."""
        return self.catenary.geometry(x, self.rows.bar[:self.rows.moving])

    def _pantograph_load(self, time, speed_kmh, bases) -> np.ndarray:
        """(n, d): uplift F0(v) plus the car-body spring and dashpot on each lowest mass."""
        load = np.zeros((len(time), self.chain_dofs))
        for p, (entry, base) in enumerate(zip(self.lumped, bases)):
            k, c = entry.stiffnesses[-1], entry.dampings[-1]
            z, rate = base(time)
            load[:, self.lowest[p]] = entry.uplift.force(speed_kmh) + k * (self.rest[p] + z) + c * rate
        return load

    def set_working_heights(self, heights: np.ndarray, uplifts: np.ndarray) -> None:
        """Set each chain's rest position so that, held at ``heights`` (m) and pushed by
        ``uplifts`` (N), its head carries exactly the uplift."""
        self.working_height = np.asarray(heights, dtype=float)
        self.rest = np.array([panto.rest_position(p.stiffnesses, f0, z)
                              for p, f0, z in zip(self.lumped, uplifts, self.working_height)])


def build_system(case: Case) -> System:
    """Assemble the time-independent parts of ``case``."""
    catenary = build_catenary(case.catenary)
    lumped = [p for p in case.pantographs if p.lumped]
    moving = [p for p in case.pantographs if not p.lumped]
    blocks_m, blocks_c, blocks_k, lowest = [], [], [], []
    strips = []  # (name, owner, collector DOF, offset, stiffness) of every collector strip
    d = 0
    for index, p in enumerate(lumped):
        m, c, k = panto.chain_matrices(p.masses, p.stiffnesses, p.dampings)
        blocks_m.append(m)
        blocks_c.append(c)
        blocks_k.append(k)
        lowest.append(d + len(p.masses) - 1)
        for s, strip in enumerate(p.strips):
            strips.append((p.name if len(p.strips) == 1 else f"{p.name}/strip{s + 1}", index, d, p.offset + strip,
                           case.contact.stiffness / len(p.strips)))
        d += len(p.masses)
    # one row per strip and bar slot, slot-major: off the overlaps a slot's rows are the only
    # ones in contact, and they stay together at the front of the kernel's row loops
    slots = catenary.bars
    layout = [(bar, strip) for bar in range(slots) for strip in strips]
    names = [name if slots == 1 else f"{name}/slot{bar + 1}" for bar, (name, *_) in layout]
    owner, collector, offset, stiffness = ([strip[i] for _, strip in layout] for i in range(1, 5))
    bars = [bar for bar, _ in layout]
    fixed = catenary.fixed_rows
    rows = Rows(names=names + list(fixed.names),
                pantograph=np.array(owner + [-1] * fixed.count, dtype=np.int64),
                bar=np.array(bars + [-1] * fixed.count, dtype=np.int64),
                collector=np.array(collector + [-1] * fixed.count, dtype=np.int64),
                offset=np.concatenate([np.array(offset, dtype=float), np.full(fixed.count, np.nan)]),
                stiffness=np.concatenate([np.array(stiffness, dtype=float), fixed.stiffness]),
                moving=len(names))
    probe_x = np.asarray(case.run.probes, dtype=float)
    probe_dofs, probe_weights = catenary.locate(probe_x)

    def block(matrices):
        return scipy.linalg.block_diag(*matrices) if matrices else np.zeros((0, 0))

    return System(case=case, catenary=catenary, lumped=lumped, moving_forces=moving,
                  chain_mass=block(blocks_m), chain_damping=block(blocks_c), chain_stiffness=block(blocks_k),
                  lowest=np.array(lowest, dtype=np.int64), rows=rows,
                  probe_x=probe_x, probe_dofs=probe_dofs.reshape(-1, POINT_DOFS),
                  probe_weights=probe_weights.reshape(-1, POINT_DOFS), rest=np.zeros(len(lumped)),
                  working_height=np.zeros(len(lumped)))
