"""What every solver returns per chunk of steps, and the run's history built from those chunks."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np


class ChunkOutputs(NamedTuple):
    """Per-step outputs of a chunk of steps (the compiled kernel fills them as they are).
    Heights in m (z up)."""

    gap: np.ndarray  # (n, R) contact-row gaps (penetration), m
    collector: np.ndarray  # (n, R) height of each row's collector (the head), 0 for fixed rows
    force_wire: np.ndarray  # (n, F) contact-surface height under each moving force
    probe: np.ndarray  # (n, Q) dynamic displacement u at the probes

    @classmethod
    def allocate(cls, n: int, n_rows: int, n_forces: int, n_probes: int) -> ChunkOutputs:
        """Outputs to be filled (every entry is written by the solver)."""
        return cls(np.empty((n, n_rows)), np.empty((n, n_rows)), np.empty((n, n_forces)), np.empty((n, n_probes)))


@dataclass(eq=False)
class History:
    """The chunks of a run in order, with the train's position and speed at each step."""

    chunks: list = field(default_factory=list)  # (first step, train_x, speed, ChunkOutputs)

    @property
    def steps(self) -> int:
        return sum(len(x) for _, x, _, _ in self.chunks)

    def append(self, first: int, train_x: np.ndarray, speed: np.ndarray, outputs: ChunkOutputs) -> None:
        self.chunks.append((first, train_x, speed, outputs))

    def truncate(self, steps: int) -> None:
        """Keep the first ``steps`` steps (a state restored to an earlier step)."""
        kept = []
        for first, x, v, out in self.chunks:
            if first >= steps:
                break
            n = min(len(x), steps - first)
            kept.append((first, x[:n], v[:n], ChunkOutputs(*(array[:n] for array in out))))
        self.chunks = kept

    def joined(self) -> tuple[np.ndarray, np.ndarray, ChunkOutputs]:
        """train_x (n,), speed (n,) and the outputs of every step so far, concatenated."""
        outs = [c[3] for c in self.chunks]
        return (np.concatenate([c[1] for c in self.chunks]), np.concatenate([c[2] for c in self.chunks]),
                ChunkOutputs(*(np.concatenate(arrays) for arrays in zip(*outs))))
