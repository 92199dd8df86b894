"""Catenary types, and the interface that every one of them offers the rest of pantosim.

A catenary model is built from its case section (``build_catenary``) and implements
``Catenary``: linear structural matrices on its dynamic DOFs, the geometry of points on its
contact surface, and the quantities that outputs and reports need. Solvers, the simulator and
the results see nothing else. A type is one module, holding its case section's schema next to
its model, and one line of TYPES: the case schema's union, the dispatcher, the report and
``pantosim span`` read it. Modes are cached by the matrices themselves (``cache.fingerprint``),
so a model needs no cache key of its own.

Every point on the structure is a combination of POINT_DOFS dynamic DOFs (a Hermite beam
element's end displacements and rotations). DOFs are numbered along x, so that the matrices
are banded and the residual flexibility of the modal solver is local in DOF numbers. A model
whose modes to a cut-off are a good share of its DOFs (a catenary of wires) says so with
``dense_modes = True``: they then come from spectrum slicing (``modes``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from . import flexible, portal, rigid
from .interface import (
    POINT_DOFS,
    Catenary,
    CatenaryParams,
    CatenarySize,
    ContactMesh,
    FixedRows,
    OutsideStructure,
    Part,
)

__all__ = ["POINT_DOFS", "TYPES", "Catenary", "CatenaryParams", "CatenarySize", "CatenaryType", "ContactMesh",
           "FixedRows", "OutsideStructure", "Part", "build_catenary"]


@dataclass(frozen=True)
class CatenaryType:
    """A catenary type, registered once. ``schema``: its case section (pydantic, with a
    ``type`` tag); ``build``: its model from that section. What the rest reads of a type
    without branching on its name: ``report_figures``, the names of ``plots.FIGURES`` that a
    study report draws of it; ``wires``, the attribute path of its catenary of wires (""
    itself), whose contact wire's wave speed bounds the running speed; ``rail``, that of its
    conductor rail ("" itself), whose span criteria are the founding paper's eqs. 7 and 8.
    None where the type has no such part."""

    schema: type
    build: Callable[..., Catenary]
    report_figures: tuple[str, ...] = ()
    wires: str | None = None
    rail: str | None = None

    def part(self, params, path: str | None):
        """The part of a case section at ``path`` ("" the section itself), or None."""
        if path is None:
            return None
        for name in filter(None, path.split(".")):
            params = getattr(params, name)
        return params


TYPES: dict[str, CatenaryType] = {
    "rigid": CatenaryType(rigid.RigidCatenary, rigid.build, report_figures=("span_curves",), rail=""),
    "flexible": CatenaryType(flexible.FlexibleCatenary, flexible.build, wires=""),
    "portal": CatenaryType(portal.PortalCatenary, portal.build, wires="flexible", rail="rigid"),
}


_BUILT: dict[str, Catenary] = {}  # recent models by their section's content (treat as read-only)
MEMORY_SIZE = 4


def build_catenary(params) -> Catenary:
    """The model of the case's ``[catenary]`` section: built, or the same model again if the
    section is unchanged (a sweep over speed or pantographs reuses its line)."""
    key = params.model_dump_json()
    model = _BUILT.pop(key, None) or TYPES[params.type].build(params)
    while len(_BUILT) >= MEMORY_SIZE:
        _BUILT.pop(next(iter(_BUILT)))
    _BUILT[key] = model
    return model
