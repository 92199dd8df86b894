"""Direct solver: Newmark/HHT-α on the full finite-element system.

The effective matrix S = M/(βdt²) + (1+α)γ/(βdt)·C + (1+α)·K is banded and positive definite;
it is factored once (banded Cholesky). Each step solves S against the known right-hand side
and against the pantographs' contact vectors in one banded back-substitution (O(n) work), then
resolves the contact active set on the small gap system (a low-rank update of S).
This is the reference solver: plain NumPy/SciPy, with an optional per-step observer.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..contact import contact_force, resolve_active_set
from ..errors import SimulationDiverged
from ..integrators import Newmark
from ..linalg import BandedCholesky
from ..system import System, gap_vectors
from .history import History

NAME = "direct"


def run(
    system: System,
    integrator: Newmark,
    *,
    progress: Callable[[int], None] | None = None,
    observer: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
) -> History:
    """Integrate ``system`` over all its steps.

    ``progress(steps_done)`` is called now and then; ``observer(step, u, v)`` after every step.
    """
    m, c, k = system.mass, system.damping, system.stiffness
    alpha, dt = integrator.alpha, integrator.dt
    beta, gamma = integrator.beta, integrator.gamma
    a0, a1 = integrator.mass_factor, integrator.velocity_factor
    weight = integrator.stiffness_factor
    effective = a0 * m + integrator.damping_factor * c + weight * k
    factor = BandedCholesky(effective)

    contacts = system.contacts
    n_c = contacts.count
    kappa = weight * system.contact_stiffness
    history = History.allocate(system)

    u = system.initial_displacement.copy()
    v = np.zeros_like(u)
    a = np.zeros_like(u)
    load = system.load + system.force_vectors(0)
    contact_load = np.zeros_like(u)
    active = np.ones(n_c, dtype=np.bool_)
    multiplier, gap = np.zeros(n_c), np.zeros(n_c)
    work = np.zeros((n_c, n_c + 1))
    g = gap_vectors(system, 0)
    gap[:] = g.T @ u - system.surface[0]
    active[:] = gap > 0
    contact_load[:] = -g @ contact_force(gap, system.contact_stiffness)
    history.record(0, u, gap, system)
    if observer is not None:
        observer(0, u, v)

    rhs = np.zeros((len(u), 1 + n_c), order="F")  # LAPACK order: no copy per step
    step = 0
    try:
        with np.errstate(over="raise", invalid="raise"):
            for step in range(1, system.n_steps):
                u_pred = u + dt * v + dt * dt * (0.5 - beta) * a
                v_pred = v + (1.0 - gamma) * dt * a
                new_load = system.load + system.force_vectors(step) if system.forces.count else system.load
                known = m @ (a0 * u_pred) + weight * (c @ (a1 * u_pred - v_pred)) + weight * new_load
                if alpha != 0.0:
                    known += alpha * (c @ v + k @ u - load - contact_load)
                g = gap_vectors(system, step)
                rhs[:, 0] = known
                rhs[:, 1:] = g
                solved = factor.solve(rhs)
                u_free, z = solved[:, 0], solved[:, 1:]
                d0 = g.T @ u_free - system.surface[step]
                if n_c and resolve_active_set(g.T @ z, d0, kappa, active, multiplier, gap, work) < 0:
                    raise SimulationDiverged(system.time[step], system.train_x[step],
                                             "contact active set did not settle")
                u_new = u_free + z @ multiplier
                a = a0 * (u_new - u_pred)
                v = v_pred + gamma * dt * a
                u = u_new
                load = new_load
                contact_load = -g @ (contact_force(gap, system.contact_stiffness))
                history.record(step, u, gap, system)
                if observer is not None:
                    observer(step, u, v)
                if progress is not None and step % 2000 == 0:
                    progress(step)
    except FloatingPointError as err:
        raise SimulationDiverged(system.time[step], system.train_x[step], f"floating-point {err}") from None
    if not np.isfinite(u).all():
        raise SimulationDiverged(system.time[-1], system.train_x[-1], "non-finite displacements")
    if progress is not None:
        progress(system.n_steps)
    return history
