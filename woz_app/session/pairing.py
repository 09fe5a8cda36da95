"""Paired events as intervals: what was heard, played or said from when to when.

The log records beginnings and ends as separate events; an analysis wants intervals with an
onset and a duration.  :func:`pair_events` sorts the events by time (ties in log order) and
turns them into :class:`Interval` rows by the rules of :data:`PAIRINGS`:

* ``utterance``: ``utterance_start`` → the first later ``utterance_end`` of the same ``id``
  (the sound really stopped); when there is none, the first played ``utterance_interrupt``
  (``queued`` not true) of that ``id`` (the command to cut it);
* ``clip``: ``clip_start`` → the first later ``clip_end`` or ``clip_stop`` of the same
  ``clip``; one clip plays at a time, so the next ``clip_start`` ends it when neither comes
  first;
* ``participant_speaking``: ``speaking`` true → the next ``speaking`` false; a repeated true
  while speaking is ignored.

An end is looked for only before the next start of the same key (``id``, ``clip``); when
none comes, that next start ends the interval (:attr:`Interval.ended_by` names its type).  A
start that never ends lasts until the session's end: the ``session_end`` event, else the
latest time in the log (a session that crashed); ``ended_by`` is then ``"session_end"`` or
``"log_end"``.

Events consumed as the end of an interval are not repeated as point events; everything else
(``utterance_trigger``, ``utterance_interrupt`` of queued entries, ``blink``, ``marker``,
ends with no start …) is a point :class:`Interval` of duration 0, or of its ``duration_s``
field when that is a non-negative number (``smile``, ``proxemic_step``).
``character_state`` is a stream (:data:`STREAM_EVENT_TYPES`) and is left out.  The module
is pure: it reads no files and no clock.

>>> from woz_app.session.events import Event, Source
>>> log = [Event(1.0, "utterance_start", Source.OPERATOR, {"id": "hi"}),
...        Event(2.5, "utterance_end", Source.OPERATOR, {"id": "hi", "reason": "finished"}),
...        Event(3.0, "session_end", Source.SYSTEM, {"reason": "operator"})]
>>> [(i.trial_type, i.onset, i.duration, i.ended_by) for i in pair_events(log)]
[('utterance', 1.0, 1.5, 'utterance_end'), ('session_end', 3.0, 0.0, None)]
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Final

from woz_app.session.events import Event, JsonValue, Source

__all__ = [
    "PAIRINGS",
    "STREAM_EVENT_TYPES",
    "Interval",
    "Pairing",
    "pair_events",
    "session_end_time",
]

STREAM_EVENT_TYPES: Final = frozenset({"character_state"})
"""Event types that are a continuous stream (exported as streams, not as events)."""


@dataclass(frozen=True, slots=True)
class Pairing:
    """One rule that pairs start and end events into intervals.

    Attributes
    ----------
    trial_type
        The name of the intervals (BIDS ``trial_type``).
    start
        Whether an event starts an interval.
    ends
        Tests for the end events, in order of preference: an end of a later test is used
        only when no end of an earlier one comes before the next start.
    key
        The field that ties an end to its start (``None``: one interval open at a time,
        repeated starts ignored).
    exclusive
        Whether a start of any key ends the open interval (one at a time).
    """

    trial_type: str
    start: Callable[[Event], bool]
    ends: tuple[Callable[[Event], bool], ...]
    key: str | None = None
    exclusive: bool = False


def _is(kind: str, **where: JsonValue) -> Callable[[Event], bool]:
    def test(event: Event) -> bool:
        return event.type == kind and all(event.fields.get(k) == v for k, v in where.items())

    return test


def _played_interrupt(event: Event) -> bool:
    return event.type == "utterance_interrupt" and event.fields.get("queued") is not True


PAIRINGS: Final = (
    Pairing(
        "utterance",
        _is("utterance_start"),
        (_is("utterance_end"), _played_interrupt),
        key="id",
    ),
    Pairing(
        "clip",
        _is("clip_start"),
        (lambda e: e.type in ("clip_end", "clip_stop"),),
        key="clip",
        exclusive=True,
    ),
    Pairing(
        "participant_speaking",
        _is("participant_speaking", speaking=True),
        (_is("participant_speaking", speaking=False),),
    ),
)
"""The pairing rules (see the module docstring)."""


@dataclass(frozen=True, slots=True)
class Interval:
    """One row of the exported events: an interval or a point event.

    Attributes
    ----------
    onset
        Session seconds of the start (or of the point event).
    duration
        Seconds; 0 for a point event without ``duration_s``.
    trial_type
        The pairing's name (``utterance``, ``clip``, ``participant_speaking``) or, for a
        point event, its event type.
    source
        Who caused the start (or the point event).
    fields
        The start's fields, then the end's fields that the start lacks or holds with the
        same value; an end field whose value differs is named ``end_<field>``.
    ended_by
        The type of the event that ended the interval, ``"session_end"`` / ``"log_end"``
        for a start that never ended, or ``None`` for a point event.
    order
        The index of the start (or point) event in the log, to keep ties in log order.
    """

    onset: float
    duration: float
    trial_type: str
    source: Source
    fields: Mapping[str, JsonValue] = field(default_factory=dict)
    ended_by: str | None = None
    order: int = 0


def session_end_time(events: Iterable[Event]) -> tuple[float, str]:
    """Return when the session ended and how that is known.

    ``(t, "session_end")`` of the last ``session_end`` event, else ``(latest t, "log_end")``
    (0 for an empty log).
    """
    latest = 0.0
    end: float | None = None
    for e in events:
        latest = max(latest, float(e.t))
        if e.type == "session_end":
            end = float(e.t)
    return (end, "session_end") if end is not None else (latest, "log_end")


def _merge(start: Event, end: Event | None) -> dict[str, JsonValue]:
    merged: dict[str, JsonValue] = dict(start.fields)
    if end is None:
        return merged
    for name, value in end.fields.items():
        if name not in merged or merged[name] == value:
            merged[name] = value
        else:
            merged[f"end_{name}"] = value
    return merged


def _point(index: int, event: Event) -> Interval:
    duration = event.fields.get("duration_s")
    length = 0.0
    if isinstance(duration, int | float) and not isinstance(duration, bool):
        value = float(duration)
        if math.isfinite(value) and value >= 0:
            length = value
    return Interval(
        onset=float(event.t),
        duration=length,
        trial_type=event.type,
        source=event.source,
        fields=dict(event.fields),
        order=index,
    )


def _match(log: list[Event], rule: Pairing) -> tuple[dict[int, int | None], set[int]]:
    """Match the starts of ``rule`` in the time-ordered ``log`` with their ends.

    Returns ``start index → end index`` (``None``: never ended) and the indices consumed
    (ends used, repeated starts ignored).  An end index may be a start (of the next interval)
    when the interval was cut by it; such an index is not consumed.
    """
    matches: dict[int, int | None] = {}
    consumed: set[int] = set()
    if rule.key is None:
        open_at: int | None = None
        for j, event in enumerate(log):
            if rule.start(event):
                if open_at is None:
                    open_at = j
                else:
                    consumed.add(j)  # already open: a repeated start is ignored
            elif open_at is not None and any(test(event) for test in rule.ends):
                matches[open_at] = j
                consumed.add(j)
                open_at = None
        if open_at is not None:
            matches[open_at] = None
        return matches, consumed
    starts = [j for j, event in enumerate(log) if rule.start(event)]
    candidates = [[j for j, event in enumerate(log) if test(event)] for test in rule.ends]
    for n, i in enumerate(starts):
        key = log[i].fields.get(rule.key)
        later = (j for j in starts[n + 1 :] if rule.exclusive or log[j].fields.get(rule.key) == key)
        boundary = next(later, len(log))
        found: int | None = None
        for ends in candidates:
            for j in ends[bisect.bisect_right(ends, i) :]:
                if j >= boundary:
                    break
                if j not in consumed and log[j].fields.get(rule.key) == key:
                    found = j
                    break
            if found is not None:
                consumed.add(found)
                break
        if found is None and boundary < len(log):
            found = boundary  # the next start (of this key, or any when exclusive) ends it
        matches[i] = found
    return matches, consumed


def pair_events(events: Iterable[Event]) -> list[Interval]:
    """Return the intervals and point events of ``events``, sorted by onset (ties: log order).

    See the module docstring for the rules.  ``character_state`` events are left out.
    """
    numbered = sorted(enumerate(events), key=lambda item: (float(item[1].t), item[0]))
    log = [event for _, event in numbered]
    order = [index for index, _ in numbered]
    end_t, end_kind = session_end_time(log)
    matched: dict[int, tuple[Pairing, int | None]] = {}
    consumed: set[int] = set()
    for rule in PAIRINGS:
        matches, used = _match(log, rule)
        consumed |= used
        for start_index, end_index in matches.items():
            matched[start_index] = (rule, end_index)
    rows: list[Interval] = []
    for index, event in enumerate(log):
        if index in consumed or event.type in STREAM_EVENT_TYPES:
            continue
        if index not in matched:
            rows.append(_point(order[index], event))
            continue
        rule, end_index = matched[index]
        end = log[end_index] if end_index is not None else None
        cut = end is not None and end_index not in consumed  # ended by the next start
        finish = float(end.t) if end is not None else max(end_t, float(event.t))
        rows.append(
            Interval(
                onset=float(event.t),
                duration=finish - float(event.t),
                trial_type=rule.trial_type,
                source=event.source,
                fields=_merge(event, None if cut else end),
                ended_by=end.type if end is not None else end_kind,
                order=order[index],
            )
        )
    rows.sort(key=lambda r: (r.onset, r.order))
    return rows
