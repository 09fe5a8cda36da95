"""Errors of the desk controller."""

from __future__ import annotations

from woz_app.errors import WozError

__all__ = ["DeskError", "DeskInputError", "DeskStateError"]


class DeskError(WozError):
    """Base class of the controller's errors: each carries a message for the operator."""


class DeskInputError(DeskError, ValueError):
    """The operator's input is invalid (e.g. no participant ID)."""


class DeskStateError(DeskError, RuntimeError):
    """The command does not fit the desk's state (e.g. a marker with no session running)."""
