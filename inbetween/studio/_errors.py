"""The studio's one error: a request the session refuses, with its HTTP status."""

from __future__ import annotations

from inbetween.planner.errors import PlannerError

__all__ = ["StudioError"]


class StudioError(PlannerError):
    """A request the session refuses: ``status`` is the HTTP status (400 malformed, 403
    refused, 404 missing, 409 refused edit, 415 unsupported audio), the message one line (a
    ``PlannerError``, so that the command line prints one at start-up as one line).

    Args:
        message: one line saying what and why.
        status: the HTTP status that goes with it.
        confirm: the body field a request must set to true to go ahead (a save that would
            overwrite a file, ``"overwrite"``, or write outside the clip's folder,
            ``"confirm_outside"``); None when no confirmation would change the answer.
        path: the file the refusal is about (absolute), for the page's question.
    """

    def __init__(self, message: str, status: int = 400, *, confirm: str | None = None,
                 path: str | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.confirm = confirm
        self.path = path
