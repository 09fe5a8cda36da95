"""Errors of the motion model."""

from __future__ import annotations

from woz_app.errors import InputLimitError, WozError

__all__ = ["BehaviourError", "BehaviourLimitError", "ClipError", "MotionError"]

_MESSAGE_MAX = 1000
"""Longest message a :class:`BehaviourError` keeps (a long list of names is cut)."""


class MotionError(WozError, ValueError):
    """A motion was built with invalid parameters (raised at construction, not at sampling)."""


class ClipError(MotionError):
    """A clip (keyframe data or clip file) is malformed."""


class BehaviourError(MotionError):
    """A behaviour XML file is invalid.

    The message names the file, line, element and attribute and says what was expected.
    The structured fields are kept for tools that want them.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        element: str | None = None,
        attribute: str | None = None,
    ) -> None:
        self.file = file
        self.line = line
        self.element = element
        self.attribute = attribute
        where = []
        if file is not None:
            where.append(str(file) + (f":{line}" if line is not None else ""))
        elif line is not None:
            where.append(f"line {line}")
        if element is not None:
            where.append(f"<{element}>")
        if attribute is not None:
            where.append(f"attribute '{attribute}'")
        self.detail = message
        text = ": ".join([" ".join(where), message]) if where else message
        text = "".join(c if c.isprintable() else "?" for c in text)  # always one line
        if len(text) > _MESSAGE_MAX:
            text = text[: _MESSAGE_MAX - 1] + "…"
        super().__init__(text)


class BehaviourLimitError(BehaviourError, InputLimitError):
    """A behaviour file is larger, deeper or builds more than a limit of :mod:`woz_app.limits`.

    Both a :class:`BehaviourError` (with file and line) and an
    :class:`~woz_app.errors.InputLimitError`; the message names the limit and how to raise it.
    """
