"""Errors of the session log."""

from __future__ import annotations

from woz_app.errors import WozError

__all__ = ["SessionError", "SessionFileError", "SessionLogError", "SessionStateError"]


class SessionError(WozError):
    """Base class of the session package's errors."""


class SessionFileError(SessionError, OSError):
    """A session folder or file cannot be created, written or read.

    Attributes
    ----------
    path
        The file or folder concerned (``None`` when unknown).
    """

    def __init__(self, message: str, path: object = None) -> None:
        super().__init__(message)
        self.path = path

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "session file error"


class SessionLogError(SessionError, ValueError):
    """An event or a log line is malformed.

    Attributes
    ----------
    line
        1-based line number in ``events.jsonl`` (``None`` when not reading a file).
    """

    def __init__(self, message: str, line: int | None = None) -> None:
        super().__init__(message)
        self.line = line


class SessionStateError(SessionError, RuntimeError):
    """An operation does not fit the session's state (e.g. logging after close)."""
