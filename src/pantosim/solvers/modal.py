"""Modal solver: the catenary in mass-normalised modes up to a cut-off, pantographs in their
own coordinates, and the time loop in one compiled kernel (``_kernel.run_steps``).

The catenary is linear, so in modal coordinates the effective matrix of the Newmark/HHT step
is diagonal and a step costs a few flops per retained mode and contact row. Modal damping is
the diagonal of ΦᵀCΦ: exact for Rayleigh damping; the coupling that discrete suspension
dashpots would add between modes is dropped. The modes left out act quasi-statically through
their residual flexibility G = K⁻¹ − ΦΛ⁻¹Φᵀ, between every pair of contact rows within its
band (``modes.residual_band``) and at probes and supports, so the quasi-static response is
exact at any cut-off. The static gravity profile and the irregularities enter through the
contact-surface height exactly as in the direct solver, and the first step is the modal
model's own static equilibrium, so a truncated model starts without a transient.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from ..cache import cached, fingerprint
from ..errors import CaseError, SimulationDiverged
from ..integrators import Newmark
from ..modes import catenary_modes, residual_band, residual_columns
from ..system import Chunk, System
from . import _kernel
from .history import ChunkOutputs

NAME = "modal"


class Stepper:
    """Steps a system in modal coordinates; see ``pantosim.solvers`` for the interface."""

    def __init__(self, system: System, integrator: Newmark):
        started = time.perf_counter()
        self.system, self.integrator = system, integrator
        catenary = system.catenary
        cutoff = system.case.run.mode_cutoff_hz
        freqs, phi = catenary_modes(catenary, cutoff_hz=cutoff)
        if len(freqs) == 0:
            lowest = catenary_modes(catenary, count=1)[0][0]
            raise CaseError(f"no catenary mode lies below {cutoff} Hz (the first is at {lowest:.4g} Hz); "
                            "raise the cut-off", key="run.mode_cutoff_hz")
        phi = np.ascontiguousarray(phi)
        supports = catenary.support_dofs
        self._free_supports = np.flatnonzero(supports >= 0)
        key = fingerprint(catenary.stiffness, catenary.mass, catenary.damping, supports)
        band, support_res, cmod = cached(("modal model", key, cutoff),
                                         lambda: _modal_model(catenary, freqs, phi, self._free_supports))
        probe_res, = cached(("probe residual", key, cutoff, tuple(system.probe_x)),
                            lambda: (_probe_residual(system, freqs, phi),))
        omega2 = (2 * np.pi * freqs) ** 2
        self._phi, self._omega2, self._cmod, self._band = phi, omega2, cmod, band
        probe_rows = _mode_rows(phi, system.probe_dofs, system.probe_weights)
        self._fixed = _kernel.Fixed(np.ascontiguousarray(probe_rows.T), probe_res,
                                    np.ascontiguousarray(phi[supports[self._free_supports]].T), support_res)
        m, n_r = len(freqs), system.rows.count
        self._state = self._fresh_state()
        self._work = _kernel.allocate_work(m, system.chain_dofs, n_r, len(system.moving_forces),
                                           len(self._free_supports), len(system.probe_x))
        self._dynamic = self._operators(integrator.mass_factor, integrator.velocity_factor,
                                        integrator.damping_factor, integrator.stiffness_factor)
        self.info = {"modes": int(m), "mode_cutoff_hz": float(cutoff), "highest_mode_hz": float(freqs[-1]),
                     "residual_band_dofs": int(band.shape[1] // 2),
                     "modal_setup_s": time.perf_counter() - started, "loop_time_s": 0.0}

    def _operators(self, a0: float, a1: float, damping_factor: float, weight: float):
        """Kernel coefficients, modal effective inverse and pantograph operators for a step with
        effective matrix a0·M + damping_factor·C + weight·K (a0 = 0, weight = 1: statics)."""
        s = self.system
        it = self.integrator
        coef = _kernel.Coefficients(it.dt, it.alpha, it.beta, it.gamma, a0, a1, weight, s.support_every)
        inv_s = 1.0 / (a0 + damping_factor * self._cmod + weight * self._omega2)
        mp, cp, kp = s.chain_mass, s.chain_damping, s.chain_stiffness
        inv_sp = np.linalg.inv(a0 * mp + damping_factor * cp + weight * kp) if len(mp) else np.zeros((0, 0))
        # Newmark predictor and right-hand side of the pantographs folded into three matrices
        e = a0 * mp + weight * a1 * cp
        c_u, c_v = it.dt**2 * (0.5 - it.beta), (1.0 - it.gamma) * it.dt
        tq = inv_sp @ (e + it.alpha * kp)
        tv = inv_sp @ (it.dt * e - (weight - it.alpha) * cp)
        ta = inv_sp @ (c_u * e - weight * c_v * cp)
        modes = _kernel.Modes(self._phi, inv_s, self._omega2, self._cmod, self._band)
        return coef, modes, _kernel.Chain(inv_sp, tq, tv, ta)

    def _fresh_state(self) -> _kernel.State:
        m, d = len(self._omega2), self.system.chain_dofs
        return _kernel.State(np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(d), np.zeros(d), np.zeros(d),
                             np.zeros(m), np.zeros(d), np.ones(self.system.rows.count, dtype=np.bool_),
                             np.full(len(self._free_supports), -np.inf))

    @property
    def support_max(self) -> np.ndarray:
        out = np.where(self.system.catenary.support_dofs >= 0, -np.inf, 0.0)
        out[self._free_supports] = self._state.support_max
        return out

    def static_rise(self, dofs, weights, forces) -> np.ndarray:
        """The modal model's static rise at points (S, N, 4) under forces (S, N), m."""
        shapes = _mode_rows(self._phi, dofs, weights)
        modal_load = np.einsum("snj,sn->sj", shapes, forces) / self._omega2
        modal = np.einsum("snj,sj->sn", shapes, modal_load)
        residual = np.empty((*forces.shape, forces.shape[1]))
        _kernel.residual_matrix(self._band, np.ascontiguousarray(dofs), np.ascontiguousarray(weights), residual)
        return modal + np.einsum("snk,sk->sn", residual, forces)

    def start(self, chunk: Chunk) -> ChunkOutputs:
        """Step 0: the static equilibrium, a step with no inertia or damping and S = K."""
        self.set_state(self._fresh_state())
        return self._run(chunk, self._operators(0.0, 0.0, 0.0, 1.0), timed=False)

    def advance(self, chunk: Chunk) -> ChunkOutputs:
        return self._run(chunk, self._dynamic, timed=True)

    def _run(self, chunk: Chunk, operators, *, timed: bool) -> ChunkOutputs:
        coef, modes, chain = operators
        s = self.system
        out = ChunkOutputs.allocate(chunk.size, s.rows.count, len(s.moving_forces), len(s.probe_x))
        self_residual = np.empty(chunk.row_surface.shape)  # in a pass of its own: cache-friendly
        _kernel.residual_diagonal(self._band, chunk.row_dofs, chunk.row_weights, self_residual)
        rows = _kernel.Rows(s.rows.collector, s.rows.stiffness, chunk.row_dofs, chunk.row_weights, chunk.row_surface,
                            self_residual)
        response = chunk.pantograph_load @ (coef.weight * chain.inv_sp.T)
        loads = _kernel.Loads(chunk.force_dofs, chunk.force_weights, chunk.force_values, chunk.force_surface,
                              chunk.pantograph_load, response)
        started = time.perf_counter()
        failed = _kernel.run_steps(chunk.first, coef, modes, chain, rows, loads, self._fixed, self._state, out,
                                   self._work)
        if timed:
            self.info["loop_time_s"] += time.perf_counter() - started
        if failed >= 0:
            raise SimulationDiverged(float(chunk.time[failed]), float(chunk.train_x[failed]),
                                     "non-finite or runaway contact gap in the modal solver")
        return out

    def get_state(self) -> _kernel.State:
        return copy.deepcopy(self._state)

    def set_state(self, state: _kernel.State) -> None:
        for mine, theirs in zip(self._state, state):
            mine[...] = theirs


def _modal_model(catenary, freqs, phi, free_supports):
    """The residual band, the support residual columns (n_dofs, S) and the modal damping of a
    catenary."""
    unit = np.zeros((len(free_supports), catenary.n_dofs))
    unit[np.arange(len(free_supports)), catenary.support_dofs[free_supports]] = 1.0
    return (residual_band(catenary, freqs, phi), np.ascontiguousarray(residual_columns(catenary, freqs, phi, unit).T),
            np.einsum("ij,ij->j", phi, catenary.damping @ phi))


def _probe_residual(system, freqs, phi):
    loads = np.zeros((len(system.probe_x), system.catenary.n_dofs))
    for r in range(len(system.probe_x)):
        np.add.at(loads[r], system.probe_dofs[r], system.probe_weights[r])
    return np.ascontiguousarray(residual_columns(system.catenary, freqs, phi, loads).T)


def _mode_rows(phi, dofs, weights) -> np.ndarray:
    """Mode shapes (..., m) at points (..., 4)."""
    out = np.empty((*dofs.shape[:-1], phi.shape[1]))
    _kernel.mode_rows(phi, np.ascontiguousarray(dofs.reshape(-1, 4)), np.ascontiguousarray(weights.reshape(-1, 4)),
                      out.reshape(-1, phi.shape[1]))
    return out
