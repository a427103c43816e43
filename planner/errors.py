"""The one exception hierarchy of the library.

    PlannerError
    ├── InvalidInput        a value is malformed: wrong shape, not finite, out of its range
    │   └── Unreachable     a pose or actuator position has no real solution of the closures
    ├── Infeasible          the limits admit no motion of the requested kind
    └── SolverFailed        a numerical solver did not converge
        └── SolverTimeout   a numerical solver ran out of its time budget

Every error carries ``field`` (the input it is about, e.g. ``"orientations"``) and, where it
applies, ``index`` (the row of that input), so that the service can name both.
"""

from __future__ import annotations

__all__ = [
    "Infeasible",
    "InvalidInput",
    "PlannerError",
    "SolverFailed",
    "SolverTimeout",
    "StartTooFast",
    "Unreachable",
]


class PlannerError(Exception):
    """Base of every error the library raises on purpose."""

    def __init__(self, message: str, *, field: str | None = None, index: int | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        self.index = index


class InvalidInput(PlannerError):
    """An input value is malformed or outside its documented range."""


class Unreachable(InvalidInput):
    """A pose (or actuator position) for which a closure constraint has no real solution."""


class Infeasible(PlannerError):
    """No motion satisfies the requested limits (the message names the binding limit)."""


class StartTooFast(Infeasible):
    """A moving start too fast for a path method to follow its path (field ``start.velocity``);
    ``fastest`` [rad/s]: the largest path speed the path can be entered at there."""

    def __init__(
        self,
        message: str,
        fastest: float = 0.0,
        *,
        field: str | None = "start.velocity",
        index: int | None = None,
    ) -> None:
        super().__init__(message, field=field, index=index)
        self.fastest = fastest


class SolverFailed(PlannerError):
    """A numerical solver ended without a usable solution."""


class SolverTimeout(SolverFailed):
    """A numerical solver stopped at its time or iteration budget."""
