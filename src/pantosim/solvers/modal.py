"""Modal solver: the catenary in mass-normalised modes up to a cut-off, pantographs in their
own coordinates, and the whole time loop in one compiled kernel (``_kernel.run_steps``).

The catenary is linear, so in modal coordinates the effective matrix of the Newmark/HHT step
is diagonal and a step costs a few flops per retained mode and pantograph. Modal damping is the
diagonal of ΦᵀCΦ: exact for Rayleigh damping; the coupling that discrete suspension dashpots
would add between modes is dropped. The static gravity profile and the irregularities enter
through the contact-surface height exactly as in the direct solver, and the first step is the
modal model's own static equilibrium, so a truncated model starts without a transient.
"""

from __future__ import annotations

import time

import numpy as np

from ..cache import cached, fingerprint
from ..errors import SimulationDiverged
from ..integrators import Newmark
from ..modes import catenary_modes, residual_blocks, residual_columns
from ..system import System
from . import _kernel
from .history import History

NAME = "modal"
CHUNK = 25_000  # steps per kernel call, between progress reports


def run(system: System, integrator: Newmark, *, progress=None) -> History:
    """Integrate ``system`` with the catenary in modal coordinates."""
    started = time.perf_counter()
    catenary = system.catenary
    cutoff = system.case.run.mode_cutoff_hz
    freqs, phi = catenary_modes(catenary, cutoff_hz=cutoff)
    if len(freqs) == 0:
        raise SimulationDiverged(0.0, float(system.train_x[0]),
                                 f"no catenary mode lies below run.mode_cutoff_hz = {cutoff} Hz")
    phi = np.ascontiguousarray(phi)
    supports = catenary.support_dofs
    held = supports < 0
    free_supports = np.flatnonzero(~held)
    unit = np.zeros((len(free_supports), catenary.n_dofs))
    unit[np.arange(len(free_supports)), supports[free_supports]] = 1.0
    blocks, support_res = cached(
        ("residual", fingerprint(catenary.stiffness, catenary.mass, catenary.element_dofs, supports), cutoff),
        lambda: (residual_blocks(catenary, freqs, phi, catenary.element_dofs),
                 residual_columns(catenary, freqs, phi, unit)))
    probe_loads = np.zeros((len(system.probe_x), catenary.n_dofs))
    for r in range(len(system.probe_x)):
        np.add.at(probe_loads[r], system.probe_dofs[r], system.probe_weights[r])
    probe_res = residual_columns(catenary, freqs, phi, probe_loads)
    omega2 = (2 * np.pi * freqs) ** 2
    cmod = np.einsum("ij,ij->j", phi, catenary.damping @ phi)
    n_c = catenary.n_dofs
    mp, cp, kp = (matrix[n_c:, n_c:].toarray() for matrix in (system.mass, system.damping, system.stiffness))
    modes_s = time.perf_counter() - started  # eigensolver (or its cache) and residual flexibility

    heads = (system.heads - n_c).astype(np.int64)
    load_p = system.load[n_c:].copy()
    history = History.allocate(system)
    support_max = np.full(len(free_supports), -np.inf)
    out = (history.contact_force, history.head_height, history.wire_height, history.force_wire_height,
           history.probe_displacement, support_max)
    contact = (system.contacts.dofs, system.contacts.weights, system.surface,
               _self_flexibility(catenary, blocks, system.contacts))
    forces = (system.forces.dofs, system.forces.weights, system.force_values, system.force_surface,
              _self_flexibility(catenary, blocks, system.forces))
    probe_rows = np.einsum("rl,rlj->rj", system.probe_weights, phi[system.probe_dofs]).reshape(-1, phi.shape[1])
    probes = (probe_rows, np.ascontiguousarray(probe_res.T))
    support_arrays = (np.ascontiguousarray(phi[supports[free_supports]].T), np.ascontiguousarray(support_res.T))
    m, d, n_p = len(freqs), len(load_p), system.contacts.count
    state = (np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(d), np.zeros(d), np.zeros(d),
             np.zeros(m), np.zeros(d), np.ones(n_p, dtype=np.bool_))
    work = _kernel.allocate_work(m, d, n_p, system.forces.count, len(free_supports))
    kc = system.contact_stiffness
    every = float(system.support_every)

    def advance(first, last, coef, inv_s, inv_sp):
        failed = _kernel.run_steps(first, last, coef, (inv_s, omega2, cmod), phi,
                                   (mp, cp, kp, inv_sp, load_p, heads), contact, forces, probes,
                                   support_arrays, state, out, work)
        if failed >= 0:
            raise SimulationDiverged(float(system.time[failed]), float(system.train_x[failed]),
                                     "non-finite or runaway contact gap in the modal solver")

    # step 0: the static equilibrium, as a step with no inertia or damping and S = K
    static = (integrator.dt, integrator.alpha, integrator.beta, integrator.gamma, 0.0, 0.0, 1.0, kc, every)
    compile_started = time.perf_counter()
    advance(0, 1, static, 1.0 / omega2, np.linalg.inv(kp))  # first call compiles (or loads the cache)
    first_call_s = time.perf_counter() - compile_started

    weight = integrator.stiffness_factor
    a0, a1 = integrator.mass_factor, integrator.velocity_factor
    coef = (integrator.dt, integrator.alpha, integrator.beta, integrator.gamma, a0, a1, weight, kc, every)
    inv_s = 1.0 / (a0 + integrator.damping_factor * cmod + weight * omega2)
    inv_sp = np.linalg.inv(a0 * mp + integrator.damping_factor * cp + weight * kp)
    loop_started = time.perf_counter()
    for first in range(1, system.n_steps, CHUNK):
        advance(first, min(first + CHUNK, system.n_steps), coef, inv_s, inv_sp)
        if progress is not None:
            progress(min(first + CHUNK, system.n_steps))
    history.support_uplift_max[free_supports] = support_max
    history.info = {
        "modes": int(m),
        "mode_cutoff_hz": float(cutoff),
        "highest_mode_hz": float(freqs[-1]),
        "modal_setup_s": modes_s,
        "first_call_s": first_call_s,
        "loop_time_s": time.perf_counter() - loop_started,
    }
    return history


def _self_flexibility(catenary, blocks, points) -> np.ndarray:
    """Nᵀ G_e N at every step and point: the left-out modes' static deflection per newton."""
    element = catenary.element_of(points.x)
    w = points.weights
    return np.einsum("spi,spij,spj->sp", w, blocks[element], w)
