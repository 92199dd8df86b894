"""A line of anchor sections: independent bars in order along x, consecutive ones overlapping.

Each section is its own bar model (any catenary model with ``parts`` of one), placed at its
start x. The line's dynamic DOFs are the sections' one after another, so its matrices are block
diagonal: the sections are coupled only through the pantographs that touch them. At most two
bars cover any point (the case forbids more), so the bars fall into two slots, sections 1, 3,
5, ... and sections 2, 4, 6, ...: a contact row belongs to one slot (``bar`` 0 or 1) and
touches whichever section of its slot is over it, or nothing (weights 0, a surface at
ABSENT_HEIGHT, so its gap is never positive). Without a bar argument, a point means the lowest
contact surface over it (the one a head at rest would touch): probes, moving forces and the
working height use that.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .interface import ABSENT_HEIGHT, FixedRows, OutsideStructure, Part


@dataclass(frozen=True, eq=False)
class Line:
    """Anchor sections as one catenary model (the ``Catenary`` interface). SI units."""

    sections: list  # bar models, each in its own x from 0
    starts: np.ndarray  # (S,) m, x of each section's first support
    ends: np.ndarray  # (S,) m
    offsets: np.ndarray  # (S + 1,) first dynamic DOF of each section, and the total
    mass: sp.csr_matrix
    stiffness: sp.csr_matrix
    damping: sp.csr_matrix
    support_x: np.ndarray
    support_dofs: np.ndarray
    fixed_rows: FixedRows
    params: object

    @property
    def bars(self) -> int:
        return 1 if len(self.sections) == 1 else 2

    @property
    def n_dofs(self) -> int:
        return int(self.offsets[-1])

    @property
    def extent(self) -> tuple[float, float]:
        return float(self.starts[0]), float(self.ends.max())

    @property
    def parts(self) -> list[Part]:
        return [Part(int(offset), model, float(a), float(b))
                for offset, model, a, b in zip(self.offsets, self.sections, self.starts, self.ends)]

    def describe(self) -> dict:
        x0, x1 = self.extent
        return {"type": self.params.type, "length_m": x1 - x0, "n_spans": sum(s.params.n_spans for s in self.sections),
                "span_m": self.sections[0].params.span, "dofs": self.n_dofs,
                "sections": [{"start_m": float(a), "end_m": float(b), "n_spans": s.params.n_spans,
                              "span_m": s.params.span} for s, a, b in zip(self.sections, self.starts, self.ends)]}

    # ------------------------------------------------------------------ where the bars are
    def section_index(self, x: np.ndarray, bar: int | None = None) -> np.ndarray:
        """The section of slot ``bar`` over each x (−1: none); without ``bar``, the section of
        the lowest contact surface there."""
        x = self._on_line(x)
        if bar is None:
            return self._lowest(x)
        index = np.full(x.shape, -1, dtype=np.int64)
        own = np.arange(bar, len(self.sections), 2)
        if len(own):
            k = np.clip(np.searchsorted(self.starts[own], x, side="right") - 1, 0, len(own) - 1)
            inside = (x >= self.starts[own][k]) & (x <= self.ends[own][k])
            index[inside] = own[k[inside]]
        return index

    def _lowest(self, x: np.ndarray) -> np.ndarray:
        """The section with the lowest contact surface over each x (overlaps: the bar a head
        at rest touches)."""
        slots = [self.section_index(x, bar) for bar in range(self.bars)]
        heights = [self._gather(x, index, "surface_height", ABSENT_HEIGHT) for index in slots]
        index = slots[0] if self.bars == 1 else np.where(heights[1] < heights[0], slots[1], slots[0])
        if (index < 0).any():
            bad = x[index < 0].flat[0]
            raise OutsideStructure(f"x = {bad:g} m lies under no bar of the line")
        return index

    def _on_line(self, x) -> np.ndarray:
        """``x`` as floats, clipped onto the line within rounding (as a bar's mesh takes its
        ends); positions farther off raise OutsideStructure."""
        x = np.asarray(x, dtype=float)
        x0, x1 = self.extent
        tol = 1e-9 * (x1 - x0)
        outside = ~((x >= x0 - tol) & (x <= x1 + tol))
        if outside.any():
            raise OutsideStructure(f"x = {x[outside].flat[0]:g} m lies off the line [{x0:g}, {x1:g}] m")
        return np.clip(x, x0, x1)

    def _gather(self, x: np.ndarray, index: np.ndarray, method: str, fill: float) -> np.ndarray:
        """A per-point quantity of the sections in ``index`` (``fill`` where −1)."""
        out = np.full(x.shape, fill)
        for k, here in _by_section(index):
            out[here] = getattr(self.sections[k], method)(x[here] - self.starts[k])
        return out

    # ------------------------------------------------------------------ the Catenary interface
    def geometry(self, x: np.ndarray, bar: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Dynamic DOFs, weights (..., 4) and surface height at ``x`` of slot ``bar`` (absent:
        DOF 0, weight 0, ABSENT_HEIGHT), or of the lowest bar."""
        x = self._on_line(x)
        if bar is None:  # each slot located once, the lower surface kept
            slots = [self.geometry(x, slot) for slot in range(self.bars)]
            if self.bars == 1:
                return slots[0]
            lower = slots[1][2] < slots[0][2]
            if (np.minimum(slots[0][2], slots[1][2]) >= ABSENT_HEIGHT).any():
                self._lowest(x)  # raises, naming the point under no bar
            return tuple(np.where(lower[..., None] if a.ndim > x.ndim else lower, b, a) for a, b in zip(*slots))
        index = self.section_index(x, bar)
        dofs, weights = np.zeros((*x.shape, 4), dtype=np.int64), np.zeros((*x.shape, 4))
        height = np.full(x.shape, ABSENT_HEIGHT)
        for k, here in _by_section(index):
            d, w, h = self.sections[k].geometry(x[here] - self.starts[k])
            dofs[here], weights[here], height[here] = d + self.offsets[k], w, h
        return dofs, weights, height

    def locate(self, x: np.ndarray, bar: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        dofs, weights, _ = self.geometry(x, bar)
        return dofs, weights

    def surface_height(self, x: np.ndarray) -> np.ndarray:
        return self.geometry(x)[2]

    def static_height(self, x: np.ndarray) -> np.ndarray:
        x = self._on_line(x)
        return self._gather(x, self._lowest(x), "static_height", ABSENT_HEIGHT)

    def irregularity(self, x: np.ndarray) -> np.ndarray:
        x = self._on_line(x)
        return self._gather(x, self._lowest(x), "irregularity", 0.0)


def _by_section(index: np.ndarray):
    """(k, mask) for every section k in ``index`` (−1: none). A block of steps touches a few
    consecutive sections, so their range is scanned rather than hashed."""
    present = index[index >= 0]
    if present.size == 0:
        return
    for k in range(int(present.min()), int(present.max()) + 1):
        here = index == k
        if here.any():
            yield k, here


def build_line(params, build_bar) -> Line:
    """The line of ``params.sections``, each bar built by ``build_bar``."""
    sections = [build_bar(bar) for bar in params.bars()]
    starts = np.array(params.starts, dtype=float)
    ends = starts + np.array([s.extent[1] - s.extent[0] for s in sections])
    offsets = np.concatenate([[0], np.cumsum([s.n_dofs for s in sections])]).astype(np.int64)
    support_dofs = np.concatenate([np.where(s.support_dofs >= 0, s.support_dofs + offset, -1)
                                   for s, offset in zip(sections, offsets)])

    def stacked(name):
        return sp.block_diag([getattr(s, name) for s in sections], format="csr")

    return Line(sections=sections, starts=starts, ends=ends, offsets=offsets, mass=stacked("mass"),
                stiffness=stacked("stiffness"), damping=stacked("damping"),
                support_x=np.concatenate([s.support_x + a for s, a in zip(sections, starts)]),
                support_dofs=support_dofs, fixed_rows=FixedRows.none(), params=params)
