"""The statics a run starts from: each lumped pantograph's working height and mean uplift over
the analysis window, from the solver's own static response of the catenary."""

from __future__ import annotations

import numpy as np

from .system import System
from .train import Trajectory

COMPLIANCE_SAMPLES = 1000  # static-rise samples for the working height (error < 0.01 % of F0)


def _step_mean(steps: np.ndarray, values: np.ndarray) -> float:
    """Mean over every step from steps[0] to steps[-1] of a smooth quantity known at ``steps``:
    the trapezoidal integral plus the half end values (Euler–Maclaurin), so that a coarse sample
    matches the all-steps mean that the statistics take, without the endpoint bias of a plain
    mean of the samples."""
    if len(steps) == 1:
        return float(values[0])
    total = np.trapezoid(values, steps) + 0.5 * (values[0] + values[-1])
    return float(total / (steps[-1] - steps[0] + 1))


def working_heights(system: System, trajectory: Trajectory, n_steps: int, static_rise) -> tuple:
    """Each lumped pantograph's working height and mean uplift over the analysis window.

    The working height is the mean, over the window's steps, of the height at which the head
    carries its uplift F0 statically: Σ_r k_r·(surface_r + rise_r)/K + F0/K over its rows
    (K = Σ k_r), where rise_r is the static rise of the contact surface under every
    pantograph's F0 (shared among its strips by stiffness) and the moving forces.
    ``static_rise(dofs, weights, forces)`` is the solver's static response, (S, N, 4) ×
    (S, N) -> (S, N), so that its own model of the catenary sets the height. The smooth parts,
    static rise and static height, are sampled (COMPLIANCE_SAMPLES per pantograph); the
    irregularities (wear, on a short wavelength) are averaged over every step. The mean uplift
    (N) is the time mean of F0(v).
    """
    n_p = len(system.lumped)
    if n_p == 0:
        return np.zeros(0), np.zeros(0)
    rows, case = system.rows, system.case
    x0, x1 = case.window
    offsets = np.array([p.offset for p in system.lumped])
    strips = np.flatnonzero(rows.bar[:rows.moving] == 0)  # one row per strip, on the lowest bar over it
    owner, row_offset, row_stiffness = rows.pantograph[strips], rows.offset[strips], rows.stiffness[strips]
    total_stiffness = np.bincount(owner, row_stiffness)  # K of each head, N/m
    share = row_stiffness / total_stiffness[owner]
    membership = (owner[:, None] == np.arange(n_p)[None, :]) * share[:, None]  # (R, P): Σ over a head's rows
    first_in, last_in = _window_steps(trajectory, n_steps, system.dt, offsets, x0, x1)
    irregularity, mean_uplift = np.zeros(n_p), np.zeros(n_p)
    for p, entry in enumerate(system.lumped):  # every step in the window, in blocks of bounded memory
        own = owner == p
        for first in range(first_in[p], last_in[p] + 1, 65536):
            t = np.arange(first, min(last_in[p] + 1, first + 65536)) * system.dt
            x = trajectory.position(t)
            irregularity[p] += (system.catenary.irregularity(x[:, None] + row_offset[own]) @ share[own]).sum()
            mean_uplift[p] += entry.uplift.force(3.6 * trajectory.speed(t)).sum()
    count = last_in - first_in + 1
    irregularity /= count
    mean_uplift /= count

    per_panto = max(1, COMPLIANCE_SAMPLES // n_p)
    samples = np.unique(np.concatenate([np.linspace(a, b, min(b - a + 1, per_panto)).astype(np.int64)
                                        for a, b in zip(first_in, last_in)]))
    t = samples * system.dt
    x = trajectory.position(t)
    speed_kmh = 3.6 * trajectory.speed(t)
    points = np.concatenate([x[:, None] + row_offset,
                             x[:, None] + np.array([p.offset for p in system.moving_forces]).reshape(1, -1)], axis=1)
    dofs, weights = system.catenary.locate(points)
    static = system.catenary.static_height(points[:, :len(strips)])
    f0 = np.column_stack([p.uplift.force(speed_kmh) for p in system.lumped])
    forces = np.concatenate([f0[:, owner] * share,
                             np.column_stack([p.uplift.force(speed_kmh) for p in system.moving_forces])
                             if system.moving_forces else np.zeros((len(t), 0))], axis=1)
    rise = static_rise(dofs, weights, forces)[:, :len(strips)] + static
    weighted_rise = rise @ membership
    mean_rise = np.empty(n_p)
    for p in range(n_p):
        keep = (samples >= first_in[p]) & (samples <= last_in[p])
        mean_rise[p] = _step_mean(samples[keep], weighted_rise[keep, p])
    return irregularity + mean_rise + mean_uplift / total_stiffness, mean_uplift


def _window_steps(trajectory: Trajectory, n_steps: int, dt: float, offsets, x0: float, x1: float):
    """First and last step at which each point at ``offsets`` from the train lies in [x0, x1]
    (the train only moves forward, so these steps are contiguous), as the statistics count them."""
    first, last = np.zeros(len(offsets), dtype=np.int64), np.zeros(len(offsets), dtype=np.int64)

    def inside(step, offset):
        return x0 <= float(trajectory.position(step * dt)) + offset <= x1

    def step_at(x):
        return int(np.clip(round(trajectory.time_at(max(x, float(trajectory.knots_x[0]))) / dt), 0, n_steps - 1))

    for p, offset in enumerate(offsets):
        a, b = step_at(x0 - offset), step_at(x1 - offset)
        while a > 0 and inside(a - 1, offset):  # rounding at the edges: settle on the exact test
            a -= 1
        while a < n_steps - 1 and not inside(a, offset):
            a += 1
        while b < n_steps - 1 and inside(b + 1, offset):
            b += 1
        while b > a and not inside(b, offset):
            b -= 1
        first[p], last[p] = a, b
    return first, last
