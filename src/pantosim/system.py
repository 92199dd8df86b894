"""The assembled system of a case: catenary + pantographs + contact geometry over time.

Everything a solver needs is precomputed here as flat arrays, so that solvers (and compiled
kernels) only step in time. Global DOFs are the catenary's dynamic DOFs followed by each
lumped pantograph's masses (head first).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from . import pantograph as panto
from .case import Case
from .catenary import build_catenary
from .contact import resolve_active_set
from .errors import SimulationDiverged
from .linalg import BandedCholesky

COMPLIANCE_SAMPLES = 1000  # static-deflection samples for the working height (error < 0.01 % of F0)
SUPPORT_SAMPLE_S = 5e-4  # s, sampling interval of the support uplift (10 samples per 200 Hz cycle)


@dataclass(frozen=True, eq=False)
class MovingPoints:
    """Points moving with the train: their x and the catenary weights there at every step."""

    names: list[str]
    x: np.ndarray  # (n_steps, n) m
    dofs: np.ndarray  # (n_steps, n, 4) catenary dynamic DOFs
    weights: np.ndarray  # (n_steps, n, 4) Hermite weights

    @property
    def count(self) -> int:
        return len(self.names)


@dataclass(frozen=True, eq=False)
class System:
    """A case ready to integrate. Units SI; heights z up; see module docstring for DOFs."""

    case: Case
    catenary: object
    mass: sp.csr_matrix
    damping: sp.csr_matrix
    stiffness: sp.csr_matrix
    load: np.ndarray  # (n_dofs,) constant load: uplifts and car-body spring preloads, N
    time: np.ndarray  # (n_steps,) s
    train_x: np.ndarray  # (n_steps,) leading pantograph's x, m
    contacts: MovingPoints  # lumped pantographs' contact points
    heads: np.ndarray  # (n_contacts,) global DOF of each head
    surface: np.ndarray  # (n_steps, n_contacts) contact-surface height at rest, m
    uplift: np.ndarray  # (n_contacts,) F0(v), N
    working_height: np.ndarray  # (n_contacts,) m
    forces: MovingPoints  # moving constant forces
    force_values: np.ndarray  # (n_forces,) N, upward on the wire
    force_surface: np.ndarray  # (n_steps, n_forces) contact-surface height at rest under them, m
    contact_stiffness: float  # N/m
    probe_x: np.ndarray  # (n_probes,) m
    probe_dofs: np.ndarray  # (n_probes, 4)
    probe_weights: np.ndarray  # (n_probes, 4)
    initial_displacement: np.ndarray  # (n_dofs,) static equilibrium at the first step

    @property
    def n_dofs(self) -> int:
        return self.mass.shape[0]

    @property
    def n_steps(self) -> int:
        return len(self.time)

    @property
    def dt(self) -> float:
        return self.case.run.dt

    @property
    def support_every(self) -> int:
        """Steps between samples of the support uplift."""
        return max(1, round(SUPPORT_SAMPLE_S / self.dt))

    def force_vectors(self, step: int) -> np.ndarray:
        """Load vector (n_dofs,) of the moving constant forces at ``step``, N."""
        return point_loads(self.n_dofs, self.forces, self.force_values, np.array([step]))[:, 0]


def point_loads(n_dofs: int, points: MovingPoints, values: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Load vectors (n_dofs, len(steps)) of forces ``values`` (N, upward) at the moving points."""
    loads = np.zeros((n_dofs, len(steps)))
    columns = np.arange(len(steps))[:, None]
    for p in range(points.count):
        np.add.at(loads, (points.dofs[steps, p], columns), values[p] * points.weights[steps, p])
    return loads


def build_system(case: Case) -> System:
    """Assemble everything a solver needs for ``case``."""
    catenary = build_catenary(case.catenary)
    run = case.run
    start, end = case.travel
    n_steps = int(np.floor((end - start) / (run.speed * run.dt) * (1 + 1e-12))) + 1
    time = np.arange(n_steps) * run.dt
    train_x = start + run.speed * time

    lumped = [p for p in case.pantographs if p.model == "lumped"]
    moving = [p for p in case.pantographs if p.model == "force"]
    contacts = _moving_points(catenary, lumped, train_x)
    forces = _moving_points(catenary, moving, train_x)
    surface = catenary.surface_height(contacts.x)
    uplift = np.array([p.uplift.force(run.speed_kmh) for p in lumped])
    force_values = np.array([p.uplift.force(run.speed_kmh) for p in moving])

    working_height = _working_heights(case, catenary, contacts, surface, uplift, forces, force_values)

    blocks_m, blocks_c, blocks_k, loads, heads = [catenary.mass], [catenary.damping], [catenary.stiffness], [], []
    n = catenary.n_dofs
    for p, f0, height in zip(lumped, uplift, working_height):
        m, c, k = panto.chain_matrices(p.masses, p.stiffnesses, p.dampings)
        blocks_m.append(m)
        blocks_c.append(c)
        blocks_k.append(k)
        loads.append(panto.constant_load(p.stiffnesses, f0, panto.rest_position(p.stiffnesses, f0, height)))
        heads.append(n)
        n += len(p.masses)
    load = np.concatenate([np.zeros(catenary.n_dofs), *loads])

    probe_x = np.asarray(run.probes, dtype=float)
    probe_dofs, probe_weights = catenary.locate(probe_x)

    system = System(
        case=case,
        catenary=catenary,
        mass=sp.block_diag(blocks_m, format="csr"),
        damping=sp.block_diag(blocks_c, format="csr"),
        stiffness=sp.block_diag(blocks_k, format="csr"),
        load=load,
        time=time,
        train_x=train_x,
        contacts=contacts,
        heads=np.array(heads, dtype=np.int64),
        surface=surface,
        uplift=uplift,
        working_height=working_height,
        forces=forces,
        force_values=force_values,
        force_surface=catenary.surface_height(forces.x),
        contact_stiffness=case.contact.stiffness,
        probe_x=probe_x,
        probe_dofs=probe_dofs,
        probe_weights=probe_weights,
        initial_displacement=np.zeros(n),
    )
    object.__setattr__(system, "initial_displacement", static_equilibrium(system, step=0))
    return system


def _moving_points(catenary, pantographs, train_x) -> MovingPoints:
    offsets = np.array([p.offset for p in pantographs], dtype=float)
    x = train_x[:, None] + offsets[None, :]
    dofs, weights = catenary.locate(x)
    return MovingPoints(names=[p.name for p in pantographs], x=x, dofs=dofs, weights=weights)


def gap_vectors(system: System, step: int) -> np.ndarray:
    """Dense contact vectors G (n_dofs, n_contacts) at ``step``: +1 on the head, −N on the wire."""
    g = np.zeros((system.n_dofs, system.contacts.count))
    for p in range(system.contacts.count):
        np.add.at(g[:, p], system.contacts.dofs[step, p], -system.contacts.weights[step, p])
        g[system.heads[p], p] = 1.0
    return g


def static_equilibrium(system: System, step: int) -> np.ndarray:
    """Static displacement (n_dofs,) with pantographs at their positions at ``step``."""
    factor = splu(system.stiffness.tocsc())
    g = gap_vectors(system, step)
    rhs = np.column_stack([system.load + system.force_vectors(step), g])
    with np.errstate(all="ignore"):  # overflow shows up as non-finite values, checked below
        solved = factor.solve(rhs)
    u0, z = solved[:, 0], solved[:, 1:]
    count = system.contacts.count
    with np.errstate(all="ignore"):
        h = g.T @ z
        d0 = g.T @ u0 - system.surface[step]
    active = np.ones(count, dtype=np.bool_)
    multiplier, gap = np.zeros(count), np.zeros(count)
    solves = resolve_active_set(h, d0, system.contact_stiffness, active, multiplier, gap,
                                np.zeros((count, count + 1))) if count else 1
    with np.errstate(all="ignore"):
        u = u0 + z @ multiplier
    if solves < 0 or not np.isfinite(u).all():
        raise SimulationDiverged(system.time[step], system.train_x[step],
                                 "no finite, consistent static equilibrium with the contacts")
    return u


def _step_mean(steps: np.ndarray, values: np.ndarray) -> float:
    """Mean over every step from steps[0] to steps[-1] of a smooth quantity known at ``steps``:
    the trapezoidal integral plus the half end values (Euler–Maclaurin), so that a coarse sample
    matches the all-steps mean that the statistics take, without the endpoint bias of a plain
    mean of the samples."""
    if len(steps) == 1:
        return float(values[0])
    total = np.trapezoid(values, steps) + 0.5 * (values[0] + values[-1])
    return float(total / (steps[-1] - steps[0] + 1))


def _working_heights(case, catenary, contacts, surface, uplift, forces, force_values) -> np.ndarray:
    """Each lumped pantograph's working height: the mean height over the analysis window of
    the contact surface as it stands under the static contact forces (F0 of every pantograph),
    plus the static penalty indentation F0/k_c. With the chain's rest position set for this
    height the static contact force there is F0, and so is the mean force in slow running.
    """
    if contacts.count == 0:
        return np.zeros(0)
    x0, x1 = case.window
    in_window = (contacts.x >= x0) & (contacts.x <= x1)
    mean_surface = np.array([surface[in_window[:, p], p].mean() for p in range(contacts.count)])

    # the static rise is smooth along the line: sample it evenly within each pantograph's window
    per_panto = max(1, COMPLIANCE_SAMPLES // contacts.count)
    samples = np.unique(np.concatenate([
        np.linspace(steps[0], steps[-1], min(len(steps), per_panto)).astype(np.int64)
        for steps in (np.flatnonzero(in_window[:, p]) for p in range(contacts.count))]))
    factor = BandedCholesky(catenary.stiffness)
    rise = np.zeros((len(samples), contacts.count))
    for rows in np.array_split(np.arange(len(samples)), max(1, len(samples) // 256)):
        chunk = samples[rows]
        loads = point_loads(catenary.n_dofs, contacts, uplift, chunk) + \
            point_loads(catenary.n_dofs, forces, force_values, chunk)
        deflection = factor.solve(loads)
        for p in range(contacts.count):
            w = contacts.weights[chunk, p]
            rise[rows, p] = (w * deflection[contacts.dofs[chunk, p], np.arange(len(chunk))[:, None]]).sum(-1)
    mean_rise = np.array([_step_mean(samples[in_window[samples, p]], rise[in_window[samples, p], p])
                          for p in range(contacts.count)])
    return mean_surface + mean_rise + uplift / case.contact.stiffness
