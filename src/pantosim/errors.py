"""Exceptions that the command line turns into clear messages."""

from __future__ import annotations


class CaseError(ValueError):
    """A case file that cannot be run: names the file, the key and the reason."""

    def __init__(self, reason: str, *, key: str | None = None, file: str | None = None):
        self.reason = reason
        self.key = key
        self.file = file
        super().__init__(self._text())

    def _text(self) -> str:
        where = ": ".join(part for part in (self.file, self.key) if part)
        return f"{where}: {self.reason}" if where else self.reason

    def located(self, file: str) -> CaseError:
        """The same error, attributed to ``file``."""
        return CaseError(self.reason, key=self.key, file=self.file or file)


class SimulationDiverged(RuntimeError):
    """The time integration produced non-finite or runaway values."""

    def __init__(self, time: float, position: float, detail: str):
        self.time = time
        self.position = position
        super().__init__(
            f"simulation diverged at t = {time:.6g} s (leading pantograph at x = {position:.6g} m): "
            f"{detail}. Try a smaller run.dt, a finer catenary.element_length, or check the inputs."
        )
