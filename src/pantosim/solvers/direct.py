"""Direct solver: Newmark/HHT-α on the full finite-element system.

The effective matrix S = M/(βdt²) + (1+α)γ/(βdt)·C + (1+α)·K is banded and positive definite;
it is factored once (banded Cholesky). Each step solves S against the known right-hand side
and against the moving contact rows' vectors in one banded back-substitution (O(n) work), then
resolves the contact active set on the small gap system (a low-rank update of S). The fixed
rows of the structure (droppers) do not move: their responses S⁻¹g are solved once.
This is the reference solver: plain NumPy/SciPy.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..contact import contact_force, resolve_active_set
from ..errors import SimulationDiverged
from ..integrators import Newmark
from ..linalg import BandedCholesky
from ..system import Chunk, System
from .history import ChunkOutputs

RUNAWAY_GAP = 1e30  # m: a contact gap beyond this has run away (the modal kernel's bound too)
NAME = "direct"


@dataclass
class _State:
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    load: np.ndarray  # applied load of the last step (HHT)
    contact_load: np.ndarray  # contact load of the last step (HHT)
    active: np.ndarray
    support_max: np.ndarray
    solves: int = 0  # solves of the rows' gap system so far (a step's: 1 + its flips)


class Stepper:
    """Steps a system on its full finite-element matrices; see ``pantosim.solvers``."""

    def __init__(self, system: System, integrator: Newmark):
        self.system, self.integrator = system, integrator
        cat = system.catenary
        self.n_cat = cat.n_dofs
        self.mass = sp.block_diag([cat.mass, sp.csr_matrix(system.chain_mass)], format="csr")
        self.damping = sp.block_diag([cat.damping, sp.csr_matrix(system.chain_damping)], format="csr")
        self.stiffness = sp.block_diag([cat.stiffness, sp.csr_matrix(system.chain_stiffness)], format="csr")
        it = integrator
        effective = it.mass_factor * self.mass + it.damping_factor * self.damping + it.stiffness_factor * self.stiffness
        self._factor = BandedCholesky(effective)
        self._kappa = it.stiffness_factor * system.rows.stiffness
        self._fixed = _FixedRows.of(system, self.mass.shape[0], self._factor)
        self._state = self._fresh_state()
        self.info = {"n_dofs": int(self.mass.shape[0])}

    def _fresh_state(self) -> _State:
        n = self.mass.shape[0]
        return _State(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
                      np.ones(self.system.rows.count, dtype=np.bool_),
                      np.where(self.system.catenary.support_dofs >= 0, -np.inf, 0.0))

    @property
    def support_max(self) -> np.ndarray:
        return self._state.support_max.copy()

    @property
    def active_set_solves(self) -> int:
        return self._state.solves

    def static_rise(self, dofs, weights, forces) -> np.ndarray:
        """Static rise at points (S, N, 4) under forces (S, N) at them, m: banded solves with K."""
        n_samples, n_points = forces.shape
        rise = np.zeros((n_samples, n_points))
        factor = BandedCholesky(self.system.catenary.stiffness)
        for rows in np.array_split(np.arange(n_samples), max(1, n_samples // 256)):
            loads = np.zeros((self.n_cat, len(rows)))
            columns = np.broadcast_to(np.arange(len(rows))[:, None, None], dofs[rows].shape)
            np.add.at(loads, (dofs[rows], columns), weights[rows] * forces[rows][..., None])
            deflection = factor.solve(loads)
            rise[rows] = (weights[rows] * deflection[dofs[rows], columns]).sum(-1)
        return rise

    def _vectors(self, chunk: Chunk, i: int) -> np.ndarray:
        """Dense gap vectors (n, R_moving) of the moving rows at chunk step i: +1 on the
        collector, −N on the catenary."""
        rows = self.system.rows
        g = np.zeros((self.mass.shape[0], rows.moving))
        for r in range(rows.moving):
            np.add.at(g[:, r], chunk.row_dofs[i, r], -chunk.row_weights[i, r])
            if rows.collector[r] >= 0:
                g[self.n_cat + rows.collector[r], r] = 1.0
        return g

    def _gap_system(self, chunk: Chunk, i: int, u_free: np.ndarray, z: np.ndarray, g: np.ndarray,
                    fixed: _FixedRows) -> tuple[np.ndarray, np.ndarray]:
        """H and d0 of every row (moving rows first, then the fixed rows) at chunk step i."""
        n_m = g.shape[1]
        count = n_m + fixed.count
        h, d0 = np.empty((count, count)), np.empty(count)
        h[:n_m, :n_m] = g.T @ z
        d0[:n_m] = g.T @ u_free - chunk.row_surface[i, :n_m]
        if fixed.count:
            cross = -np.einsum("rk,rkf->rf", chunk.row_weights[i, :n_m], fixed.response[chunk.row_dofs[i, :n_m]])
            h[:n_m, n_m:], h[n_m:, :n_m] = cross, cross.T
            h[n_m:, n_m:] = fixed.h
            d0[n_m:] = fixed.vectors_t @ u_free - fixed.offset
        return h, d0

    def _respond(self, u_free, z, multiplier, fixed: _FixedRows) -> np.ndarray:
        """The displacement under the rows' multipliers: moving rows' columns, then any fixed
        row in its active set."""
        n_m = z.shape[1]
        u = u_free + z @ multiplier[:n_m]
        acting = np.flatnonzero(multiplier[n_m:])
        if len(acting):
            u += fixed.response[:, acting] @ multiplier[n_m + acting]
        return u

    def _row_load(self, g, gap, fixed: _FixedRows) -> np.ndarray:
        """The load of the rows' forces on the DOFs (N)."""
        force = contact_force(gap, self.system.rows.stiffness)
        n_m = g.shape[1]
        return -(g @ force[:n_m]) - fixed.vectors @ force[n_m:]

    def _load(self, chunk: Chunk, i: int) -> np.ndarray:
        load = np.zeros(self.mass.shape[0])
        for f in range(chunk.force_values.shape[1]):
            np.add.at(load, chunk.force_dofs[i, f], chunk.force_values[i, f] * chunk.force_weights[i, f])
        load[self.n_cat:] = chunk.pantograph_load[i]
        return load

    def _record(self, chunk: Chunk, i: int, out: ChunkOutputs, u: np.ndarray, gap: np.ndarray) -> None:
        s, state = self.system, self._state
        held = s.rows.collector >= 0
        out.gap[i] = gap
        out.collector[i] = 0.0
        out.collector[i, held] = u[self.n_cat + s.rows.collector[held]]
        if chunk.force_values.shape[1]:
            out.force_wire[i] = (chunk.force_weights[i] * u[chunk.force_dofs[i]]).sum(-1) + chunk.force_surface[i]
        if len(s.probe_x):
            out.probe[i] = (s.probe_weights * u[s.probe_dofs]).sum(-1)
        if (chunk.first + i) % s.support_every == 0:
            supports = s.catenary.support_dofs  # held supports (−1) stay at their initial 0
            free = supports >= 0
            state.support_max[free] = np.maximum(state.support_max[free], u[supports[free]])

    def start(self, chunk: Chunk) -> ChunkOutputs:
        """The static equilibrium at the chunk's step, with the contact active set resolved."""
        self._state = self._fresh_state()
        s, state = self.system, self._state
        out = ChunkOutputs.allocate(1, s.rows.count, chunk.force_values.shape[1], len(s.probe_x))
        g = self._vectors(chunk, 0)
        load = self._load(chunk, 0)
        factor = BandedCholesky(self.stiffness)
        fixed = _FixedRows.of(s, self.mass.shape[0], factor)
        with np.errstate(all="ignore"):  # overflow shows up as non-finite values, checked below
            solved = factor.solve(np.column_stack([load, g]))
            u0, z = solved[:, 0], solved[:, 1:]
            h, d0 = self._gap_system(chunk, 0, u0, z, g, fixed)
        count = s.rows.count
        multiplier, gap = np.zeros(count), np.zeros(count)
        solves = resolve_active_set(h, d0, s.rows.stiffness, state.active, multiplier, gap,
                                    np.zeros((count, count + 1))) if count else 1
        with np.errstate(all="ignore"):
            u = self._respond(u0, z, multiplier, fixed)
        if solves < 0 or not np.isfinite(u).all():
            raise SimulationDiverged(float(chunk.time[0]), float(chunk.train_x[0]),
                                     "no finite, consistent static equilibrium with the contacts")
        state.solves += solves if count else 0
        state.u[:] = u
        state.load[:] = load
        state.contact_load[:] = self._row_load(g, gap, fixed)
        self._record(chunk, 0, out, u, gap)
        return out

    def advance(self, chunk: Chunk) -> ChunkOutputs:
        s, it, state = self.system, self.integrator, self._state
        m, c, k = self.mass, self.damping, self.stiffness
        alpha, dt, beta, gamma = it.alpha, it.dt, it.beta, it.gamma
        a0, a1, weight = it.mass_factor, it.velocity_factor, it.stiffness_factor
        n_r = s.rows.count
        out = ChunkOutputs.allocate(chunk.size, n_r, chunk.force_values.shape[1], len(s.probe_x))
        multiplier, gap, work = np.zeros(n_r), np.zeros(n_r), np.zeros((n_r, n_r + 1))
        rhs = np.zeros((m.shape[0], 1 + s.rows.moving))
        u, v, a = state.u, state.v, state.a
        i = 0
        try:
            with np.errstate(over="raise", invalid="raise"):
                for i in range(chunk.size):
                    u_pred = u + dt * v + dt * dt * (0.5 - beta) * a
                    v_pred = v + (1.0 - gamma) * dt * a
                    new_load = self._load(chunk, i)
                    known = m @ (a0 * u_pred) + weight * (c @ (a1 * u_pred - v_pred)) + weight * new_load
                    if alpha != 0.0:
                        known += alpha * (c @ v + k @ u - state.load - state.contact_load)
                    g = self._vectors(chunk, i)
                    rhs[:, 0] = known
                    rhs[:, 1:] = g
                    solved = self._factor.solve(rhs)
                    u_free, z = solved[:, 0], solved[:, 1:]
                    h, d0 = self._gap_system(chunk, i, u_free, z, g, self._fixed)
                    solved = resolve_active_set(h, d0, self._kappa, state.active, multiplier, gap, work) if n_r else 0
                    if solved < 0:
                        raise SimulationDiverged(float(chunk.time[i]), float(chunk.train_x[i]),
                                                 "contact active set did not settle")
                    state.solves += solved
                    if not np.abs(gap).max(initial=0.0) <= RUNAWAY_GAP:  # false for NaN too
                        raise SimulationDiverged(float(chunk.time[i]), float(chunk.train_x[i]),
                                                 "non-finite or runaway contact gap in the direct solver")
                    u_new = self._respond(u_free, z, multiplier, self._fixed)
                    a = a0 * (u_new - u_pred)
                    v = v_pred + gamma * dt * a
                    u = u_new
                    state.load[:] = new_load
                    if alpha != 0.0:  # only HHT's α-weighting reads the last step's loads
                        state.contact_load[:] = self._row_load(g, gap, self._fixed)
                    self._record(chunk, i, out, u, gap)
        except FloatingPointError as err:
            raise SimulationDiverged(float(chunk.time[i]), float(chunk.train_x[i]), f"floating-point {err}") from None
        if not np.isfinite(u).all():
            raise SimulationDiverged(float(chunk.time[-1]), float(chunk.train_x[-1]), "non-finite displacements")
        state.u, state.v, state.a = u, v, a
        return out

    def get_state(self) -> _State:
        return copy.deepcopy(self._state)

    def set_state(self, state: _State) -> None:
        self._state = copy.deepcopy(state)


@dataclass(frozen=True)
class _FixedRows:
    """The structure's fixed rows against one factored matrix S: their gap vectors g (n, F),
    sparse (−N on the catenary), responses S⁻¹g (n, F) and sensitivities gᵀS⁻¹g (F, F)."""

    vectors: sp.csr_matrix
    vectors_t: sp.csr_matrix  # (F, n)
    response: np.ndarray
    h: np.ndarray
    offset: np.ndarray

    @property
    def count(self) -> int:
        return len(self.offset)

    @classmethod
    def of(cls, system: System, n: int, factor: BandedCholesky) -> _FixedRows:
        fixed = system.catenary.fixed_rows
        columns = np.broadcast_to(np.arange(fixed.count)[:, None], fixed.dofs.shape)
        vectors = sp.coo_matrix((-fixed.weights.ravel(), (fixed.dofs.ravel(), columns.ravel())),
                                shape=(n, fixed.count)).tocsr()
        response = factor.solve(vectors.toarray()) if fixed.count else np.zeros((n, 0))
        return cls(vectors, vectors.T.tocsr(), response, np.asarray(vectors.T @ response),
                   np.asarray(fixed.offset, dtype=float))
