"""Exceptions that the command line turns into clear messages."""

from __future__ import annotations


class CaseError(ValueError):
    """A case that cannot be run: one or more problems, each with its key and reason, and the
    file they were found in. ``key`` and ``reason`` are the first problem's."""

    def __init__(self, reason: str, *, key: str | None = None, file: str | None = None,
                 problems: list[tuple[str | None, str]] | None = None):
        self.problems = list(problems) if problems else [(key, reason)]
        self.key, self.reason = self.problems[0]
        self.file = file
        super().__init__(self._text())

    @classmethod
    def of(cls, problems: list[tuple[str | None, str]], file: str | None = None) -> CaseError:
        """One error that reports every problem in ``problems``."""
        key, reason = problems[0]
        return cls(reason, key=key, file=file, problems=problems)

    def _text(self) -> str:
        lines = []
        for key, reason in self.problems:
            where = ": ".join(part for part in (self.file, key) if part)
            lines.append(f"{where}: {reason}" if where else reason)
        if len(lines) > 1:
            lines.insert(0, f"{len(lines)} problems in {self.file or 'the case'}:")
        return "\n".join(lines)

    def located(self, file: str) -> CaseError:
        """The same error, attributed to ``file``."""
        return CaseError.of(self.problems, file=self.file or file)


class SimulationDiverged(RuntimeError):
    """The time integration produced non-finite or runaway values."""

    def __init__(self, time: float, position: float, detail: str):
        self.time = time
        self.position = position
        super().__init__(
            f"simulation diverged at t = {time:.6g} s (leading pantograph at x = {position:.6g} m): "
            f"{detail}. Try a smaller run.dt, a finer catenary.element_length, or check the inputs."
        )
