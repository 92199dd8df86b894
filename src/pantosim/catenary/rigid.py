"""Rigid catenary (overhead conductor rail): a Hermite-beam bar on equivalent suspensions.

The bar runs from x = 0 to n_spans·span with a suspension (mass on the bar, spring and dashpot
to ground) at every multiple of ``span``. Dynamics are written for the displacement u from the
static equilibrium: the suspensions are installed so that, under self-weight, every support
point sits at its nominal height (z = 0 plus any support height deviation), and the springs'
preload balances gravity exactly. Gravity and support deviations therefore enter only the
static profile z0(x), and the wire height is z0(x) + u(x, t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.constants import g as STANDARD_GRAVITY
from scipy.sparse.linalg import spsolve

from ..case import RigidCatenary
from ..irregularity import wear_profile
from . import beam


@dataclass(frozen=True, eq=False)
class RigidCatenaryModel:
    """Matrices on the dynamic DOFs and the contact geometry of a rigid catenary.

    Attributes are in SI units: ``mass`` (kg), ``stiffness`` (N/m), ``damping`` (N·s/m) are
    sparse CSR matrices over the dynamic (unconstrained) DOFs; ``nodes`` the node x (m).
    """

    params: RigidCatenary
    nodes: np.ndarray
    element_length: float
    mass: sp.csr_matrix
    stiffness: sp.csr_matrix
    damping: sp.csr_matrix
    dynamic_index: np.ndarray  # full DOF -> dynamic DOF, -1 where constrained
    static_profile: np.ndarray  # full DOF vector of z0 (m, rad)
    support_x: np.ndarray  # m
    support_dofs: np.ndarray  # dynamic DOF of each support's w, -1 where constrained

    @property
    def n_dofs(self) -> int:
        return self.mass.shape[0]

    @property
    def length(self) -> float:
        return float(self.nodes[-1])

    @property
    def span(self) -> float:
        return self.params.span

    def locate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dynamic DOFs (m, 4) and Hermite weights (m, 4) at positions ``x`` (m).

        The displacement at x is ``(weights * u[dofs]).sum(-1)``; the same weights spread a
        point force onto the DOFs. Constrained DOFs get index 0 and weight 0.
        """
        full, weights = self._locate_full(x)
        dofs = self.dynamic_index[full]
        weights = np.where(dofs >= 0, weights, 0.0)
        return np.maximum(dofs, 0), weights

    @property
    def element_dofs(self) -> np.ndarray:
        """Dynamic DOFs (n_el, 4) of every element (constrained ones as 0, as in ``locate``)."""
        return np.maximum(self.dynamic_index[beam.element_dofs(len(self.nodes) - 1)], 0)

    def element_of(self, x: np.ndarray) -> np.ndarray:
        """Index of the element that holds each position ``x``."""
        return _locate(x, self.element_length, len(self.nodes) - 1)[0]

    def static_height(self, x: np.ndarray) -> np.ndarray:
        """Static height z0 of the bar at ``x`` under self-weight and support deviations, m."""
        full, weights = self._locate_full(x)
        return (weights * self.static_profile[full]).sum(axis=-1)

    def surface_height(self, x: np.ndarray) -> np.ndarray:
        """Height of the contact surface at rest: static profile plus irregularities, m."""
        height = self.static_height(x)
        wear = self.params.wear
        if wear is not None:
            height = height + wear_profile(x, wear.amplitude, wear.wavelength)
        return height

    def _locate_full(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        element, weights = _locate(x, self.element_length, len(self.nodes) - 1)
        return 2 * element[..., None] + np.arange(4), weights


def build(params: RigidCatenary) -> RigidCatenaryModel:
    """Assemble the rigid catenary of a case."""
    per_span = max(1, math.ceil(params.span / params.element_length - 1e-9))
    n_el = per_span * params.n_spans
    h = params.span / per_span
    nodes = np.linspace(0.0, params.length, n_el + 1)
    n_full = 2 * len(nodes)

    dofs = beam.element_dofs(n_el)
    rows = np.repeat(dofs, 4, axis=1).ravel()
    cols = np.tile(dofs, (1, 4)).ravel()
    k_el = beam.stiffness(params.bending_stiffness, h).ravel()
    m_el = beam.consistent_mass(params.mass_per_length, h).ravel()
    stiffness = sp.coo_matrix((np.tile(k_el, n_el), (rows, cols)), shape=(n_full, n_full)).tocsr()
    mass = sp.coo_matrix((np.tile(m_el, n_el), (rows, cols)), shape=(n_full, n_full)).tocsr()

    support_nodes = np.arange(0, n_el + 1, per_span)
    support_w = 2 * support_nodes
    susp = params.suspension
    mass = mass + _diagonal(n_full, support_w, susp.mass)
    stiffness = stiffness + _diagonal(n_full, support_w, susp.stiffness)
    suspension_damping = _diagonal(n_full, support_w, susp.damping)

    lumped_x, lumped_m = _point_masses(params)
    if len(lumped_x):
        element, weights = _locate(lumped_x, h, n_el)
        el_dofs = dofs[element]
        block = lumped_m[:, None, None] * weights[:, :, None] * weights[:, None, :]
        mass = mass + sp.coo_matrix(
            (block.ravel(), (np.repeat(el_dofs, 4, axis=1).ravel(), np.tile(el_dofs, (1, 4)).ravel())),
            shape=(n_full, n_full),
        ).tocsr()

    alpha, beta = params.rayleigh
    damping = alpha * mass + beta * stiffness + suspension_damping

    constrained = _end_constraints(params, n_full)
    free = np.setdiff1d(np.arange(n_full), constrained)
    dynamic_index = -np.ones(n_full, dtype=np.int64)
    dynamic_index[free] = np.arange(len(free))

    profile = _static_profile(params, stiffness, mass, h, n_el, support_w, lumped_x, lumped_m)

    def reduce(matrix):
        return matrix[free][:, free].tocsr()

    return RigidCatenaryModel(
        params=params,
        nodes=nodes,
        element_length=h,
        mass=reduce(mass),
        stiffness=reduce(stiffness),
        damping=reduce(damping),
        dynamic_index=dynamic_index,
        static_profile=profile,
        support_x=nodes[support_nodes],
        support_dofs=dynamic_index[support_w],
    )


def _diagonal(n: int, index: np.ndarray, value: float) -> sp.csr_matrix:
    return sp.coo_matrix((np.full(len(index), value), (index, index)), shape=(n, n)).tocsr()


def _point_masses(params: RigidCatenary) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m) and masses (kg) of every lumped mass on the bar."""
    positions, masses = [np.zeros(0)], [np.zeros(0)]
    for pm in params.point_masses:
        x = np.array([pm.offset]) if pm.every is None else np.arange(pm.offset, params.length * (1 + 1e-12), pm.every)
        positions.append(x)
        masses.append(np.full(len(x), pm.mass))
    return np.concatenate(positions), np.concatenate(masses)


def _locate(x: np.ndarray, h: float, n_el: int) -> tuple[np.ndarray, np.ndarray]:
    """Element index and Hermite weights (…, 4) at positions x on a uniform mesh."""
    x = np.asarray(x, dtype=float)
    element = np.clip(np.floor(x / h).astype(np.int64), 0, n_el - 1)
    return element, beam.shape_functions(x / h - element, h)


def support_heights(params: RigidCatenary) -> np.ndarray:
    """Installed height of every support, m: given deviations plus the seeded random tolerance."""
    heights = np.zeros(params.n_spans + 1)
    if params.support_height_deviations is not None:
        heights += params.support_height_deviations
    if params.support_height_std > 0:
        heights += np.random.default_rng(params.seed).normal(0.0, params.support_height_std, len(heights))
    return heights


def _end_constraints(params: RigidCatenary, n_full: int) -> np.ndarray:
    fixed = []
    for node_w, condition in zip((0, n_full - 2), params.end_conditions):
        if condition in ("pinned", "clamped"):
            fixed.append(node_w)
        if condition == "clamped":
            fixed.append(node_w + 1)
    return np.array(sorted(fixed), dtype=np.int64)


def _static_profile(params, stiffness, mass, h, n_el, support_w, lumped_x, lumped_m) -> np.ndarray:
    """z0 on all DOFs: supports held at their installed heights, the bar loaded by gravity."""
    n_full = stiffness.shape[0]
    prescribed = np.zeros(n_full)
    held = np.zeros(n_full, dtype=bool)
    held[support_w] = True
    held[_end_constraints(params, n_full)] = True
    prescribed[support_w] = support_heights(params)

    load = np.zeros(n_full)
    if params.gravity:
        q = -params.mass_per_length * STANDARD_GRAVITY
        # full-shape values: np.add.at mis-broadcasts a (4,) operand over (n_el, 4) indices
        np.add.at(load, beam.element_dofs(n_el), np.tile(beam.uniform_load(q, h), (n_el, 1)))
        if len(lumped_x):
            element, weights = _locate(lumped_x, h, n_el)
            np.add.at(load, beam.element_dofs(n_el)[element], -STANDARD_GRAVITY * lumped_m[:, None] * weights)
    if not load.any() and not prescribed.any():
        return prescribed

    free = ~held
    k_ff = stiffness[free][:, free].tocsc()
    rhs = load[free] - stiffness[free][:, held] @ prescribed[held]
    profile = prescribed.copy()
    profile[free] = spsolve(k_ff, rhs)
    return profile
