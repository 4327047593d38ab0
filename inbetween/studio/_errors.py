"""The studio's one error: a request the session refuses, with its HTTP status."""

from __future__ import annotations

from inbetween.planner.errors import PlannerError

__all__ = ["StudioError"]


class StudioError(PlannerError):
    """A request the session refuses: ``status`` is the HTTP status (400 malformed, 404
    missing, 409 refused edit, 415 unsupported audio), the message one line (a
    ``PlannerError``, so that the command line prints one at start-up as one line).

    Args:
        message: one line saying what and why.
        status: the HTTP status that goes with it.
    """

    def __init__(self, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.status = status
