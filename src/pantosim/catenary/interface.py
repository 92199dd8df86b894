"""The catenary interface (``Catenary``, see ``pantosim.catenary``) and its shared pieces."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp

POINT_DOFS = 4
ABSENT_HEIGHT = 100.0  # m: the surface a contact row sees where its bar is absent, far above any head


class Part(NamedTuple):
    """A mechanically independent piece of a catenary (an anchor section's bar): its model, whose
    dynamic DOFs are the catenary's from ``dof_offset`` on, and the x range it covers (m)."""

    dof_offset: int
    model: Catenary  # the part's own model (a bar, or the whole line of one piece)
    start: float
    end: float


class ContactMesh(NamedTuple):
    """One bar slot's contact surface as a Hermite mesh, as ``_mesh.hermite_points`` reads it:
    the surface at x is located in the element of the last node at or before x, its static
    height interpolated from the nodal profile; irregularities add to it. What a model exported
    for co-simulation (``cosim.export``) carries of the geometry."""

    nodes: np.ndarray  # (n,) m, increasing
    owner: np.ndarray  # (n − 1,) the part of each element, −1 for a gap (no bar there)
    dynamic_index: np.ndarray  # (2n,) dynamic DOF of each node's [w, θ], −1 where held
    profile: np.ndarray  # (2n,) static height (m) and slope (rad) of each node


class OutsideStructure(ValueError):
    """A position off the structure: the catenary does not extrapolate."""


@dataclass(frozen=True, eq=False)
class FixedRows:
    """Unilateral elements that belong to the structure, fixed in space (droppers, stops).

    Row i acts with force stiffness[i]·max(0, δ_i), δ_i = −Σ weights[i]·u[dofs[i]] − offset[i]:
    it pushes the structure along +weights when the structure moves against it, and is slack
    otherwise. A negative stiffness −k takes out a spring k that the linear matrices contain,
    while δ > 0: a dropper, taut in the matrices, that would be compressed (``flexible``).
    Shapes (n, POINT_DOFS) for dofs and weights; (n,) for the others (N/m, m).
    """

    names: list[str]
    dofs: np.ndarray
    weights: np.ndarray
    offset: np.ndarray
    stiffness: np.ndarray

    @classmethod
    def none(cls) -> FixedRows:
        return cls([], np.zeros((0, POINT_DOFS), dtype=np.int64), np.zeros((0, POINT_DOFS)), np.zeros(0), np.zeros(0))

    @property
    def count(self) -> int:
        return len(self.names)


class OnePart:
    """What a catenary of one mechanical piece provides of the interface from its ``nodes``,
    ``mass``, ``irregularity(x)`` and ``_points(x)`` (dynamic DOFs, weights and static height
    at x, in one pass): one contact surface, one part (itself), one section."""

    bars = 1  # a point is under at most one contact surface
    dense_modes = False  # a bar's modes to a cut-off are few of its DOFs (a catenary of wires says True)

    @property
    def n_dofs(self) -> int:
        return self.mass.shape[0]

    @property
    def extent(self) -> tuple[float, float]:
        return float(self.nodes[0]), float(self.nodes[-1])

    @property
    def parts(self) -> list[Part]:
        return [Part(0, self, *self.extent)]

    def contact_meshes(self) -> list[ContactMesh]:
        """The one contact surface's mesh (``contact_mesh``), as the only slot."""
        return [self.contact_mesh]

    def stagger(self, x: np.ndarray) -> np.ndarray:
        """Lateral position of the contact surface from the track's centre line, m: 0 (a bar
        that is not staggered)."""
        return np.zeros(np.shape(x))

    def section_index(self, x: np.ndarray, bar: int = 0) -> np.ndarray:
        """The section (always 0) whose bar ``bar`` is over each x."""
        return np.zeros(np.shape(x), dtype=np.int64)

    def locate(self, x: np.ndarray, bar: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Dynamic DOFs (..., 4) and Hermite weights (..., 4) at positions ``x`` (m) (``bar``:
        0 or None, the one surface). The displacement at x is ``(weights * u[dofs]).sum(-1)``;
        the same weights spread a point force onto the DOFs. Held DOFs get index 0, weight 0."""
        dofs, weights, _ = self._points(x)
        return dofs, weights

    def static_height(self, x: np.ndarray) -> np.ndarray:
        """Height of the contact surface at rest under self-weight (z = 0: the supports' nominal
        height), m."""
        return self._points(x)[2]

    def surface_height(self, x: np.ndarray) -> np.ndarray:
        """Height of the contact surface at rest: static profile plus irregularities, m."""
        return self.geometry(x)[2]

    def geometry(self, x: np.ndarray, bar=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``locate(x)`` and ``surface_height(x)`` at once, locating each point once (``bar``:
        the one surface, however given)."""
        dofs, weights, static = self._points(x)
        return dofs, weights, static + self.irregularity(x)


@runtime_checkable
class Catenary(Protocol):
    """What every catenary model provides. SI units; z up; x along the track."""

    mass: sp.csr_matrix  # kg, over the dynamic DOFs
    stiffness: sp.csr_matrix  # N/m
    damping: sp.csr_matrix  # N·s/m
    support_x: np.ndarray  # m, x of every support (for uplift outputs)
    support_dofs: np.ndarray  # dynamic DOF of each support's vertical displacement, −1 if held
    fixed_rows: FixedRows  # unilateral elements of the structure (none for a rigid bar)
    dense_modes: bool  # its modes to a cut-off are a good share of its DOFs: spectrum slicing

    @property
    def n_dofs(self) -> int: ...

    @property
    def bars(self) -> int:
        """How many contact surfaces may lie over one point (1; 2 on a line of sections): each
        collector strip gets a contact row per bar slot."""

    @property
    def parts(self) -> list[Part]:
        """The mechanically independent pieces, in DOF order (one for a single bar)."""

    def section_index(self, x: np.ndarray, bar: int | None = None) -> np.ndarray:
        """The section of slot ``bar`` over each x (−1: none; without ``bar``, the lowest)."""

    @property
    def extent(self) -> tuple[float, float]:
        """x of the contact surface's first and last point, m."""

    def locate(self, x: np.ndarray, bar: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Dynamic DOFs and weights (..., POINT_DOFS) of the contact surface at ``x`` (m): the
        displacement there is (weights·u[dofs]).sum(-1), and the same weights spread a point
        force. ``bar``: the bar slot (absent there: weights 0), or None for the lowest surface.
        Raises OutsideStructure for x off the structure (no clipping beyond rounding)."""

    def static_height(self, x: np.ndarray) -> np.ndarray:
        """Height of the contact surface at rest under self-weight, m (smooth along x)."""

    def contact_meshes(self) -> list[ContactMesh]:
        """Each bar slot's contact surface as a Hermite mesh (slot order): where ``geometry(x,
        bar)`` locates its points, before irregularities."""

    def stagger(self, x: np.ndarray) -> np.ndarray:
        """Lateral position of the contact surface from the track's centre line at x, m (where a
        pantograph's strip touches it, across the strip)."""

    def irregularity(self, x: np.ndarray) -> np.ndarray:
        """What the surface adds to the static height (wear), m (may vary on a short scale)."""

    def surface_height(self, x: np.ndarray) -> np.ndarray:
        """Static height plus irregularities (wear) of the contact surface, m."""

    def geometry(self, x: np.ndarray, bar=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``locate(x, bar)`` and the surface height in one pass: dofs, weights, height (an
        absent bar's height is ABSENT_HEIGHT, far above any head). ``bar`` may also give a slot
        per column of x's last axis (the contact rows of a chunk, slot-major)."""

    def describe(self) -> dict:
        """Quantities for reports and metadata (type, length, spans, ...), JSON-ready."""


@dataclass(frozen=True)
class CatenarySize:
    """What a catenary's model will hold, known before it is built: counts of DOFs, supports,
    lumped masses, joints, random-wear knots and fixed rows, and an over-estimate of its modes
    below a cut-off. Over a line of sections: the sums, under ``distinct_*`` those of its
    distinct bars only (the modal solver's memory), under ``section_*`` the most of any one bar
    (``one_part`` makes them a single part's own)."""

    dofs: int
    supports: int
    point_masses: int
    modes: int
    distinct_modes: int
    distinct_dofs: int
    section_modes: int
    section_dofs: int
    section_supports: int
    sections: int = 1
    joints: int = 0
    wear_knots: int = 0
    fixed_rows: int = 0  # the structure's unilateral rows (droppers)
    dense_modes: bool = False  # its modes to a cut-off come from spectrum slicing

    @classmethod
    def one_part(cls, *, dofs: int, supports: int, point_masses: int, modes: int, **extra) -> CatenarySize:
        """The size of a catenary of one mechanical part: its distinct and section counts are its own."""
        return cls(dofs=dofs, supports=supports, point_masses=point_masses, modes=modes, distinct_modes=modes,
                   distinct_dofs=dofs, section_modes=modes, section_dofs=dofs, section_supports=supports, **extra)


@runtime_checkable
class CatenaryParams(Protocol):
    """What every catenary type's case section (its schema) provides, before a model is built.
    Lengths in m."""

    type: str  # the section's tag, a key of catenary.TYPES

    @property
    def extent(self) -> tuple[float, float]:
        """x of the line's first and last point."""

    @property
    def uplift_limit(self) -> float:
        """The contact line's rise from rest beyond which its linear model means nothing."""

    def window(self, skip_spans: int) -> tuple[float, float]:
        """The line less ``skip_spans`` spans at each end: the statistics' window."""

    def zones(self) -> list:
        """The line's own stretches with statistics of their own (``Zone``)."""

    def problems(self) -> list[tuple[str, str]]:
        """What its keys' types cannot check: (key below catenary, reason) pairs."""

    def size(self, cutoff_hz: float) -> CatenarySize:
        """What the model will hold, known before it is built."""

    def element_lengths(self) -> dict[str, float]:
        """Every element-length key (below catenary) with its value."""
