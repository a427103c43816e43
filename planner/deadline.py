"""``Deadline``: the wall-clock budget of one plan, shared by every solve made for it."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from planner.errors import SolverTimeout

__all__ = ["Deadline"]


@dataclass
class Deadline:
    """Wall-clock budget of a solve [s]; ``check`` raises SolverTimeout once it is spent."""

    seconds: float
    start: float = field(default_factory=time.perf_counter)

    def remaining(self) -> float:
        return self.seconds - (time.perf_counter() - self.start)

    def check(self, what: str) -> None:
        if self.remaining() <= 0:
            raise SolverTimeout(
                f"{what} ran out of its time budget of {self.seconds:g} s", field="time_limit"
            )
