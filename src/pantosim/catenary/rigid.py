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
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.constants import g as STANDARD_GRAVITY
from scipy.interpolate import PchipInterpolator
from scipy.sparse.linalg import splu

from .._schema import HEIGHT_KEYS
from ..irregularity import end_ramp, wear_profile
from . import beam
from ._mesh import as_tracks, hermite_locate, hermite_points
from .interface import FixedRows, OnePart, OutsideStructure


@dataclass(frozen=True, eq=False)
class RigidCatenaryModel(OnePart):
    """Matrices on the dynamic DOFs and the contact geometry of a rigid catenary.

    Attributes are in SI units: ``mass`` (kg), ``stiffness`` (N/m), ``damping`` (N·s/m) are
    sparse CSR matrices over the dynamic (unconstrained) DOFs; ``nodes`` the node x (m).
    """

    params: object  # the case's [catenary] section (read by attribute; see ``build``)
    nodes: np.ndarray
    mass: sp.csr_matrix
    stiffness: sp.csr_matrix
    damping: sp.csr_matrix
    dynamic_index: np.ndarray  # full DOF -> dynamic DOF, -1 where constrained
    static_profile: np.ndarray  # full DOF vector of z0 (m, rad)
    support_x: np.ndarray  # m
    support_dofs: np.ndarray  # dynamic DOF of each support's w, -1 where constrained
    fixed_rows: FixedRows

    @property
    def length(self) -> float:
        return float(self.nodes[-1] - self.nodes[0])

    def describe(self) -> dict:
        return {"type": "rigid", "length_m": self.length, "span_m": self.params.span,
                "n_spans": self.params.n_spans, "elements": len(self.nodes) - 1, "dofs": self.n_dofs}

    def irregularity(self, x: np.ndarray) -> np.ndarray:
        """Wear of the contact surface and the end ramps (both raising it), m."""
        x = np.asarray(x, dtype=float)
        wear = self.params.wear
        rise = np.zeros(x.shape) if wear is None else wear_profile(x, wear.amplitude, wear.wavelength)
        if self._random_wear is not None:
            rise = rise + self._random_wear(np.clip(x, *self.extent))
        x0, x1 = self.extent
        for ramp, distance in zip(self.params.ramps, (x - x0, x1 - x)):
            if ramp is not None:
                rise = rise + end_ramp(distance, ramp.length, ramp.rise)
        for joint, heights in zip(self.params.joints, self._misalignments):
            if heights is not None:
                index, offset = _nearest_joint(joint, x, len(heights))
                inside = np.abs(offset) < 0.5 * joint.length
                rise = rise + np.where(inside, 0.5 * heights[index] * (1 + np.cos(2 * np.pi * offset / joint.length)),
                                       0.0)
        return rise

    @cached_property
    def _random_wear(self):
        """The seeded random wear W_r(x) (m) as a function, or None. A stream of its own."""
        wear = self.params.wear
        if wear is None or wear.random_std == 0:
            return None
        x0, x1 = self.extent
        knots = np.arange(x0, x1 + wear.wavelength, wear.wavelength)
        depth = np.abs(np.random.default_rng([self.params.seed, 2]).normal(0.0, wear.random_std, len(knots)))
        return PchipInterpolator(knots, depth, extrapolate=False)

    @cached_property
    def _misalignments(self) -> list[np.ndarray | None]:
        """Each joint series' seeded random misalignment heights (None without), m. A stream of
        its own per series, so that adding joints leaves the support heights as they were."""
        return [np.random.default_rng([self.params.seed, 1, i]).normal(0.0, joint.misalignment_std,
                                                                       len(_joint_positions(joint, self.length)))
                if joint.misalignment_std > 0 else None for i, joint in enumerate(self.params.joints)]

    @cached_property
    def element_owner(self) -> np.ndarray:
        """The part each element belongs to (every one to part 0: one bar, no gaps)."""
        return np.zeros(len(self.nodes) - 1, dtype=np.int64)

    def _points(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Dynamic DOFs, weights and static height at ``x``, in one compiled pass."""
        x = np.asarray(x, dtype=float)
        points = as_tracks(x)
        dofs, weights = np.empty((*points.shape, 4), dtype=np.int64), np.empty((*points.shape, 4))
        height = np.empty(points.shape)
        _check_on_bar(hermite_points(self.nodes, self.element_owner, self.dynamic_index, self.static_profile, np.nan,
                                     points, dofs, weights, height, np.empty(points.shape, dtype=np.int64)),
                      points, self.nodes)
        return dofs.reshape((*x.shape, 4)), weights.reshape((*x.shape, 4)), height.reshape(x.shape)


_STRUCTURES: dict[str, _Structure] = {}
STRUCTURE_MEMORY = 2


def build(params):
    """Assemble the rigid catenary of a case: one bar, or a line of anchor sections."""
    if params.sections is None:
        return build_bar(params)
    from .line import build_line

    return build_line(params, build_bar)


def build_bar(params) -> RigidCatenaryModel:
    """Assemble one rigid bar from x = 0 (``params`` without sections)."""
    key = params.model_dump_json(exclude=HEIGHT_KEYS)
    structure = _STRUCTURES.pop(key, None) or _structure(params)
    while len(_STRUCTURES) >= STRUCTURE_MEMORY:
        _STRUCTURES.pop(next(iter(_STRUCTURES)))
    _STRUCTURES[key] = structure
    return RigidCatenaryModel(
        params=params,
        nodes=structure.nodes,
        mass=structure.mass,
        stiffness=structure.stiffness,
        damping=structure.damping,
        dynamic_index=structure.dynamic_index,
        static_profile=structure.statics.profile(support_heights(params)),
        support_x=structure.nodes[structure.support_nodes],
        support_dofs=structure.support_dofs,
        fixed_rows=FixedRows.none(),
    )


@dataclass(frozen=True, eq=False)
class _Structure:
    """What a rigid line's support heights do not change: mesh, matrices, statics."""

    nodes: np.ndarray
    mass: sp.csr_matrix
    stiffness: sp.csr_matrix
    damping: sp.csr_matrix
    dynamic_index: np.ndarray
    support_nodes: np.ndarray
    support_dofs: np.ndarray  # the same array for every line of this structure: a cache key part
    statics: _Statics


def _structure(params) -> _Structure:
    per_span = max(1, math.ceil(params.span / params.element_length - 1e-9))
    n_el = per_span * params.n_spans
    nodes = np.linspace(0.0, params.length, n_el + 1)
    n_full = 2 * len(nodes)

    dofs = beam.element_dofs(n_el)
    rows = np.repeat(dofs, 4, axis=1).ravel()
    cols = np.tile(dofs, (1, 4)).ravel()
    lengths = np.diff(nodes)
    k_el = beam.stiffness(_element_bending_stiffness(params, nodes), lengths).ravel()
    m_el = beam.consistent_mass(params.mass_per_length, lengths).ravel()
    stiffness = sp.coo_matrix((k_el, (rows, cols)), shape=(n_full, n_full)).tocsr()
    mass = sp.coo_matrix((m_el, (rows, cols)), shape=(n_full, n_full)).tocsr()

    support_nodes = np.arange(0, n_el + 1, per_span)
    support_w = 2 * support_nodes
    susp = params.suspension
    mass = mass + _diagonal(n_full, support_w, susp.mass)
    stiffness = stiffness + _diagonal(n_full, support_w, susp.stiffness)
    suspension_damping = _diagonal(n_full, support_w, susp.damping)

    lumped_x, lumped_m = _point_masses(params)
    if len(lumped_x):
        element, weights = _locate(lumped_x, nodes)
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

    def reduce(matrix):
        return matrix[free][:, free].tocsr()

    return _Structure(nodes=nodes, mass=reduce(mass), stiffness=reduce(stiffness), damping=reduce(damping),
                      dynamic_index=dynamic_index, support_nodes=support_nodes, support_dofs=dynamic_index[support_w],
                      statics=_Statics.of(params, stiffness, nodes, support_w, lumped_x, lumped_m))


def _diagonal(n: int, index: np.ndarray, value: float) -> sp.csr_matrix:
    return sp.coo_matrix((np.full(len(index), value), (index, index)), shape=(n, n)).tocsr()


def _point_masses(params) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m) and masses (kg) of every lumped mass on the bar, joints' included."""
    positions, masses = [np.zeros(0)], [np.zeros(0)]
    for pm in params.point_masses:
        x = np.array([pm.offset]) if pm.every is None else np.arange(pm.offset, params.length * (1 + 1e-12), pm.every)
        positions.append(x)
        masses.append(np.full(len(x), pm.mass))
    for joint in params.joints:
        if joint.mass > 0:
            positions.append(_joint_positions(joint, params.length))
            masses.append(np.full(len(positions[-1]), joint.mass))
    return np.concatenate(positions), np.concatenate(masses)


def _joint_positions(joint, length: float) -> np.ndarray:
    return np.array(joint.positions(length))


def _element_bending_stiffness(params, nodes: np.ndarray) -> np.ndarray:
    """EI of every element (N·m²): the bar's, times each joint's factor on the elements whose
    middle lies in the joint's stretch; for a hinge, k_θ times the stretch's resolved length."""
    middle = 0.5 * (nodes[1:] + nodes[:-1])
    lengths = np.diff(nodes)
    bending = np.full(len(middle), params.bending_stiffness)
    for joint in params.joints:
        count = len(_joint_positions(joint, params.length))
        index, offset = _nearest_joint(joint, middle, count)
        inside = np.abs(offset) < 0.5 * joint.length
        if joint.rotational_stiffness is None:
            bending[inside] *= joint.stiffness_factor
        else:
            stretch = np.bincount(index[inside], lengths[inside], minlength=count)  # m, per joint
            bending[inside] = joint.rotational_stiffness * stretch[index[inside]]
    return bending


def _nearest_joint(joint, x: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """For every x (m), the index of the nearest of a series' ``count`` joints and x minus its
    position (m), for all x at once."""
    if joint.every is None:
        return np.zeros(np.shape(x), dtype=np.int64), x - joint.offset
    index = np.clip(np.round((x - joint.offset) / joint.every), 0, count - 1).astype(np.int64)
    return index, x - (joint.offset + index * joint.every)


def _locate(x: np.ndarray, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Element index and Hermite weights (…, 4) at positions x on a mesh with ``nodes`` (m).

    Positions off the bar raise OutsideStructure; the last node belongs to the last element."""
    x = np.asarray(x, dtype=float)
    points = as_tracks(x)
    element, weights = np.empty(points.shape, dtype=np.int64), np.empty((*points.shape, 4))
    _check_on_bar(hermite_locate(nodes, points, element, weights), points, nodes)
    return element.reshape(x.shape), weights.reshape((*x.shape, 4))


def _check_on_bar(bad: int, x: np.ndarray, nodes: np.ndarray) -> None:
    """Raise OutsideStructure for the position a compiled location reported off the bar."""
    if bad >= 0:
        raise OutsideStructure(f"x = {x.flat[bad]:g} m lies off the bar [{nodes[0]:g}, {nodes[-1]:g}] m")


def support_heights(params) -> np.ndarray:
    """Installed height of every support, m: given deviations plus the seeded random tolerance."""
    heights = np.zeros(params.n_spans + 1)
    if params.support_height_deviations is not None:
        heights += params.support_height_deviations
    if params.support_height_std > 0:
        heights += np.random.default_rng(params.seed).normal(0.0, params.support_height_std, len(heights))
    return heights


def _end_constraints(params, n_full: int) -> np.ndarray:
    fixed = []
    for node_w, condition in zip((0, n_full - 2), params.end_conditions):
        if condition in ("pinned", "clamped"):
            fixed.append(node_w)
        if condition == "clamped":
            fixed.append(node_w + 1)
    return np.array(sorted(fixed), dtype=np.int64)


@dataclass(frozen=True, eq=False)
class _Statics:
    """The static profile z0 on all DOFs for any support heights: supports held at their
    installed heights, the bar loaded by gravity. K_ff is factorised once."""

    n_full: int
    support_w: np.ndarray
    held: np.ndarray  # bool (n_full,)
    load_free: np.ndarray  # gravity on the free DOFs, N
    coupling: sp.csr_matrix  # K_fh
    factor: object  # scipy splu factor of K_ff

    @classmethod
    def of(cls, params, stiffness, nodes, support_w, lumped_x, lumped_m) -> _Statics:
        n_full = stiffness.shape[0]
        held = np.zeros(n_full, dtype=bool)
        held[support_w] = True
        held[_end_constraints(params, n_full)] = True
        load = np.zeros(n_full)
        n_el = len(nodes) - 1
        if params.gravity:
            q = -params.mass_per_length * STANDARD_GRAVITY
            np.add.at(load, beam.element_dofs(n_el), beam.uniform_load(q, np.diff(nodes)))
            if len(lumped_x):
                element, weights = _locate(lumped_x, nodes)
                np.add.at(load, beam.element_dofs(n_el)[element], -STANDARD_GRAVITY * lumped_m[:, None] * weights)
        free = ~held
        k_ff = stiffness[free][:, free].tocsc()
        return cls(n_full, support_w, held, load[free], stiffness[free][:, held].tocsr(), splu(k_ff))

    def profile(self, heights: np.ndarray) -> np.ndarray:
        """z0 (m, rad) on all DOFs with the supports at ``heights`` (m)."""
        prescribed = np.zeros(self.n_full)
        prescribed[self.support_w] = heights
        if not self.load_free.any() and not prescribed.any():
            return prescribed
        profile = prescribed.copy()
        profile[~self.held] = self.factor.solve(self.load_free - self.coupling @ prescribed[self.held])
        return profile
