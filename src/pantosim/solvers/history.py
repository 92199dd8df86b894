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
    """The chunks of a run in order: at each step the train's position and speed and each
    pantograph's contact force (what the statistics need), and the solver's outputs if
    ``keep_outputs`` (a run that keeps its histories); without them a step costs 8·(2 + P) bytes."""

    keep_outputs: bool = True
    chunks: list = field(default_factory=list)  # (first step, train_x, speed, force (n, P), ChunkOutputs or None)

    @property
    def steps(self) -> int:
        return sum(len(chunk[1]) for chunk in self.chunks)

    def append(self, first: int, train_x: np.ndarray, speed: np.ndarray, force: np.ndarray,
               outputs: ChunkOutputs) -> None:
        self.chunks.append((first, train_x, speed, force, outputs if self.keep_outputs else None))

    def truncate(self, steps: int) -> None:
        """Keep the first ``steps`` steps (a state restored to an earlier step)."""
        kept = []
        for first, x, v, force, out in self.chunks:
            if first >= steps:
                break
            n = min(len(x), steps - first)
            kept.append((first, x[:n], v[:n], force[:n], None if out is None else ChunkOutputs(*(a[:n] for a in out))))
        self.chunks = kept

    def joined(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, ChunkOutputs | None]:
        """train_x (n,), speed (n,), force (n, P) and the outputs (None if not kept) of every
        step so far, concatenated. The history then holds them as one chunk (not twice)."""
        if len(self.chunks) > 1:
            first, x, v, force, outs = zip(*self.chunks)
            joined = None if outs[0] is None else ChunkOutputs(*(np.concatenate(arrays) for arrays in zip(*outs)))
            self.chunks = [(first[0], np.concatenate(x), np.concatenate(v), np.concatenate(force), joined)]
        return self.chunks[0][1:]
