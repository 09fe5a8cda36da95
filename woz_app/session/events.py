"""Session events: one record type, typed constructors per event kind (DESIGN §7).

A line of ``events.jsonl`` is ``{"t": s, "type": str, "source": str, ...fields}``, with ``t``
in seconds since session start (monotonic) and ``source`` one of :class:`Source`.  An
:class:`Event` is the frozen in-memory form; :meth:`Event.to_json_line` and
:meth:`Event.from_record` convert.  The constructors below (``marker(t, text)`` …) are the
preferred way to build events, so every writer spells the fields the same way.

>>> marker(1.5, "participant laughs").to_json_line()
'{"t": 1.5, "type": "marker", "source": "operator", "text": "participant laughs"}'
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import Any, Final, TypeAlias

from woz_app.session.errors import SessionLogError

__all__ = [
    "EVENT_TYPES",
    "Event",
    "JsonValue",
    "Source",
    "error",
    "marker",
    "parameter",
    "session_end",
    "session_start",
    "warning",
]

JsonValue: TypeAlias = bool | int | float | str | list["JsonValue"] | dict[str, "JsonValue"] | None
"""A value that JSON can hold."""

EVENT_TYPES: Final = frozenset(
    {
        "session_start",
        "session_end",
        "utterance_trigger",
        "utterance_start",
        "utterance_end",
        "utterance_interrupt",
        "gesture",
        "expression",
        "blink",
        "smile",
        "gaze",
        "nod",
        "posture_shift",
        "proxemic_step",
        "participant_speaking",
        "participant_posture_shift",
        "parameter",
        "marker",
        "character_state",
        "error",
        "warning",
    }
)
"""The event types DESIGN §7 names.  Other types are allowed (extensions), not misspellings
of these: :func:`Event.__post_init__` only checks the name is a non-empty identifier."""

_RESERVED: Final = frozenset({"t", "type", "source"})


class Source(StrEnum):
    """Who caused an event."""

    OPERATOR = "operator"
    """The wizard at the desk."""
    AUTO = "auto"
    """An automatic behaviour of the character."""
    INPUT = "input"
    """A sensor or input device (tracker, microphone)."""
    SYSTEM = "system"
    """The program itself (session start/end, errors)."""


@dataclass(frozen=True, slots=True)
class Event:
    """One line of the session log.

    Attributes
    ----------
    t
        Seconds since session start (monotonic); finite and ``>= 0``.
    type
        Event type, e.g. ``"marker"`` (see :data:`EVENT_TYPES`).
    source
        Who caused it.
    fields
        Further JSON fields; keys ``t``, ``type`` and ``source`` are reserved.  Read-only.
    """

    t: float
    type: str
    source: Source
    fields: Mapping[str, JsonValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.t, int | float) or isinstance(self.t, bool):
            raise SessionLogError(f"event time must be a number, got {type(self.t).__name__}")
        try:
            shown = float(self.t)
        except OverflowError:  # an int beyond float range
            shown = math.inf
        if not math.isfinite(shown) or shown < 0:
            raise SessionLogError(f"event time must be finite and >= 0, got {shown!r}")
        if (
            not isinstance(self.type, str)
            or not self.type
            or not self.type.replace("_", "a").isalnum()
        ):
            raise SessionLogError(f"event type must be an identifier, got {self.type!r:.80}")
        clash = _RESERVED.intersection(self.fields)
        if clash:
            raise SessionLogError(f"event fields may not be named {sorted(clash)}")
        object.__setattr__(self, "source", Source(self.source))
        object.__setattr__(self, "fields", MappingProxyType(dict(self.fields)))

    def to_record(self) -> dict[str, JsonValue]:
        """Return the event as a JSON object (``t``, ``type``, ``source`` first)."""
        record: dict[str, JsonValue] = {
            "t": float(self.t),
            "type": self.type,
            "source": self.source.value,
        }
        record.update(self.fields)
        return record

    def to_json_line(self) -> str:
        """Return the event as one line of JSON, without the newline.

        Raises
        ------
        SessionLogError
            If a field is not JSON-serialisable (or is NaN/infinite).
        """
        try:
            return json.dumps(self.to_record(), ensure_ascii=False, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise SessionLogError(f"event {self.type!r} cannot be written as JSON: {exc}") from exc

    @classmethod
    def from_record(cls, record: Mapping[str, Any], line: int | None = None) -> Event:
        """Build an event from a parsed JSON object.

        Raises
        ------
        SessionLogError
            If ``t``, ``type`` or ``source`` is missing or invalid.
        """
        where = f" (line {line})" if line is not None else ""
        try:
            t = record["t"]
            kind = record["type"]
            source = Source(record["source"])
        except KeyError as exc:
            raise SessionLogError(f"event{where} lacks the field {exc}", line) from exc
        except ValueError as exc:
            raise SessionLogError(f"event{where}: {exc}", line) from exc
        if not isinstance(kind, str):
            raise SessionLogError(f"event{where}: type must be a string", line)
        rest = {k: v for k, v in record.items() if k not in _RESERVED}
        try:
            return cls(t=t, type=kind, source=source, fields=rest)
        except SessionLogError as exc:
            raise SessionLogError(f"event{where}: {exc}", line) from exc

    def __getitem__(self, key: str) -> JsonValue:
        """Return ``t``, ``type``, ``source`` or a field by name."""
        return self.to_record()[key]


# ---------------------------------------------------------------------- constructors
def session_start(t: float = 0.0, **fields: JsonValue) -> Event:
    """Return the ``session_start`` event (``t`` is normally 0)."""
    return Event(t, "session_start", Source.SYSTEM, fields)


def session_end(t: float, reason: str = "operator", **fields: JsonValue) -> Event:
    """Return the ``session_end`` event; ``reason`` says why (``operator``, ``quit`` …)."""
    return Event(t, "session_end", Source.SYSTEM, {"reason": reason, **fields})


def marker(t: float, text: str, source: Source = Source.OPERATOR) -> Event:
    """Return a ``marker`` event: an operator note with free ``text``."""
    return Event(t, "marker", source, {"text": text})


def parameter(t: float, name: str, value: JsonValue, source: Source = Source.OPERATOR) -> Event:
    """Return a ``parameter`` event: parameter ``name`` was set to ``value``."""
    return Event(t, "parameter", source, {"name": name, "value": value})


def error(t: float, message: str, where: str = "", source: Source = Source.SYSTEM) -> Event:
    """Return an ``error`` event; ``where`` names the part that failed (``render`` …)."""
    return Event(t, "error", source, {"message": message, "where": where})


def warning(t: float, message: str, where: str = "", source: Source = Source.SYSTEM) -> Event:
    """Return a ``warning`` event; ``where`` names the part concerned."""
    return Event(t, "warning", source, {"message": message, "where": where})
