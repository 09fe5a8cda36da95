"""What a session report counts and measures: rates, shares, reaction times, geometry.

Pure functions of a session's events (and its tracker table), for ``woz-app report``
(:mod:`woz_app.report`) and for analyses of one's own.  Times are session seconds, lengths
metres, angles degrees.  Nothing here reads a file or a clock, and nothing raises for missing
data: a measure the session cannot give is ``None`` (the report shows it as "n/a").

Definitions (the report states them too):

* **Session length**: ``duration_s`` of ``session.json`` when given, else the time of the
  ``session_end`` event, else the latest event time.
* **Participant speech**: the ``participant_speaking`` intervals of
  :func:`~woz_app.session.pairing.pair_events` (true → next false; one still open lasts until
  the session's end).  **Character speech**: the ``utterance`` intervals (``utterance_start``
  → its ``utterance_end``), merged where they overlap.
* **Blinks per minute**: ``blink`` events per minute of session (a double blink is one event).
* **Nods**: ``nod`` events (the automatic nod) and ``gesture`` events whose ``clip`` name
  contains ``nod`` (the wizard's nods); **nods per minute of participant speech** counts
  those whose time lies inside participant speech, over the minutes of that speech.
* **Reaction time**: for each participant speech interval that *ended* (its ``speaking``
  false was logged), the time from that end to the first operator ``utterance_trigger`` at or
  after it and before the participant's next speech onset; an end the wizard did not answer
  that way contributes nothing (``n`` counts the answered ends).
* **Geometry**, at each ``character_state`` sample: the participant's head is the newest
  tracker sample at or before it (none before the first sample); **distance** is horizontal
  (x–z) from the character's root to the head; **facing error** is the unsigned angle
  (0–180°) in the x–z plane between the character's facing ``(sin h, 0, cos h)`` and the
  direction to the head; **gaze error** is the 3-D angle between the logged ``gaze``
  direction and the line from the character's eyes (root + heading-rotated
  :data:`DEFAULT_EYES`) to the head.
* **Mutual gaze**: without eye tracking of the participant, a sample counts as mutual gaze
  when the character's gaze error is below the threshold (default
  :data:`MUTUAL_THRESHOLD_DEG`): the character looks at the participant's head, and the
  participant is assumed to look back.  The share is taken over the samples *while speaking*
  (inside character speech) and *while listening* (inside participant speech and outside
  character speech); samples without a head position are left out.

>>> from woz_app.session.events import Event, Source
>>> log = [Event(0.0, "blink", Source.AUTO), Event(30.0, "blink", Source.AUTO),
...        Event(60.0, "session_end", Source.SYSTEM)]
>>> per_minute(len(blink_times(log)), session_length(log))
2.0
"""

from __future__ import annotations

import bisect
import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from woz_app.session.events import Event, JsonValue, Source
from woz_app.session.pairing import Interval, pair_events, session_end_time
from woz_app.session.tables import Cell

__all__ = [
    "DEFAULT_EYES",
    "MUTUAL_THRESHOLD_DEG",
    "Cover",
    "Geometry",
    "Share",
    "Span",
    "Spread",
    "Step",
    "blink_times",
    "character_speech",
    "geometry",
    "inside",
    "merge",
    "mutual_gaze_share",
    "nod_times",
    "participant_speech",
    "per_minute",
    "reaction_times",
    "session_length",
    "spread",
    "steps",
    "total_length",
]

MUTUAL_THRESHOLD_DEG: Final = 10.0
"""Gaze error (deg) below which a sample counts as the character looking at the participant."""

DEFAULT_EYES: Final = (0.0, 1.6, 0.05)
"""The character's eye midpoint in its own frame (m: up 1.6, 5 cm in front of the root), as
DESIGN §8 puts it; the log does not record the character's skeleton."""


@dataclass(frozen=True, slots=True)
class Span:
    """A time interval ``[start, end]`` (s); ``ended`` is false when its end was not logged."""

    start: float
    end: float
    ended: bool = True

    @property
    def length(self) -> float:
        """``end - start`` (s), never negative."""
        return max(0.0, self.end - self.start)


@dataclass(frozen=True, slots=True)
class Step:
    """A state held from ``start`` to ``end`` (s): ``value`` is e.g. a gaze target."""

    start: float
    end: float
    value: str


@dataclass(frozen=True, slots=True)
class Spread:
    """Median and quartiles of ``n`` values (``q1 == median == q3`` when ``n`` is 1)."""

    n: int
    median: float
    q1: float
    q3: float

    @property
    def iqr(self) -> float:
        """The interquartile range ``q3 - q1``."""
        return self.q3 - self.q1


@dataclass(frozen=True, slots=True)
class Share:
    """``hits`` of ``n`` samples; :attr:`share` is ``None`` when ``n`` is 0."""

    hits: int
    n: int

    @property
    def share(self) -> float | None:
        """``hits / n``, or ``None`` for no samples."""
        return self.hits / self.n if self.n else None


@dataclass(frozen=True, slots=True)
class Geometry:
    """The character and participant at each ``character_state`` sample.

    All sequences are as long as :attr:`t`; ``None`` where the participant's head is not known
    (no tracker sample yet, or a sample without a position).
    """

    t: tuple[float, ...]
    distance_m: tuple[float | None, ...]
    facing_error_deg: tuple[float | None, ...]
    gaze_error_deg: tuple[float | None, ...]

    @property
    def known(self) -> int:
        """How many samples have a participant position."""
        return sum(d is not None for d in self.distance_m)


def _number(value: JsonValue | Cell | Any) -> float | None:
    if type(value) is float:  # the common case, first
        return value if math.isfinite(value) else None
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def session_length(events: Iterable[Event], duration_s: object = None) -> float:
    """Return the session's length (s): ``duration_s`` when it is a number ≥ 0, else the log's.

    The log's length is the ``session_end`` time, else the latest event time (0 when empty).
    """
    given = _number(duration_s)
    if given is not None and given >= 0:
        return given
    return session_end_time(events)[0]


def per_minute(count: int, seconds: float) -> float | None:
    """``count`` per minute of ``seconds``; ``None`` when ``seconds`` is not positive."""
    return count * 60.0 / seconds if seconds > 0 else None


def _intervals(
    events: Iterable[Event], trial_type: str, intervals: Sequence[Interval] | None
) -> list[Span]:
    rows = pair_events(events) if intervals is None else intervals
    return [
        Span(r.onset, r.onset + r.duration, r.ended_by not in ("session_end", "log_end"))
        for r in rows
        if r.trial_type == trial_type and r.ended_by is not None  # not a lone end (a point)
    ]


def participant_speech(
    events: Iterable[Event], *, intervals: Sequence[Interval] | None = None
) -> list[Span]:
    """Return the participant's speech intervals, in time order (see the module docstring).

    ``intervals`` is ``pair_events(events)`` when the caller has it already.
    """
    return _intervals(events, "participant_speaking", intervals)


def character_speech(
    events: Iterable[Event], *, intervals: Sequence[Interval] | None = None
) -> list[Span]:
    """When the character's utterances were heard: utterance intervals, overlaps merged.

    ``intervals`` is ``pair_events(events)`` when the caller has it already.
    """
    return merge(_intervals(events, "utterance", intervals))


def merge(spans: Iterable[Span]) -> list[Span]:
    """Return ``spans`` sorted by start with overlapping ones merged (``ended``: all ended)."""
    merged: list[Span] = []
    for span in sorted(spans, key=lambda s: s.start):
        if merged and span.start <= merged[-1].end:
            last = merged[-1]
            merged[-1] = Span(last.start, max(last.end, span.end), last.ended and span.ended)
        else:
            merged.append(span)
    return merged


def total_length(spans: Iterable[Span]) -> float:
    """Return the summed length (s) of ``spans`` (overlaps are counted twice)."""
    return sum(s.length for s in spans)


def inside(t: float, spans: Sequence[Span]) -> bool:
    """Whether ``start <= t <= end`` for one of ``spans`` (any order; see :class:`Cover`)."""
    return any(s.start <= t <= s.end for s in spans)


class Cover:
    """The union of some spans, for asking many times whether a time lies inside it.

    Equivalent to :func:`inside`, in O(log n) a question after an O(n log n) merge.
    """

    __slots__ = ("_ends", "_starts")

    def __init__(self, spans: Iterable[Span]) -> None:
        merged = merge(spans)
        self._starts = [s.start for s in merged]
        self._ends = [s.end for s in merged]

    def __contains__(self, t: float) -> bool:
        k = bisect.bisect_right(self._starts, t) - 1
        return k >= 0 and t <= self._ends[k]


def blink_times(events: Iterable[Event]) -> list[float]:
    """Return the times of the ``blink`` events, sorted."""
    return sorted(float(e.t) for e in events if e.type == "blink")


def nod_times(events: Iterable[Event]) -> list[float]:
    """Return the times of ``nod`` events and of ``gesture`` events of a ``*nod*`` clip."""
    out: list[float] = []
    for e in events:
        clip = e.fields.get("clip")
        if e.type == "nod" or (
            e.type == "gesture" and isinstance(clip, str) and "nod" in clip.lower()
        ):
            out.append(float(e.t))
    return sorted(out)


def spread(values: Sequence[float]) -> Spread | None:
    """Median and quartiles (inclusive method, as R's default type 7); ``None`` when empty."""
    if not values:
        return None
    ordered = sorted(values)
    if len(ordered) == 1:
        only = ordered[0]
        return Spread(1, only, only, only)
    q1, median, q3 = statistics.quantiles(ordered, n=4, method="inclusive")
    return Spread(len(ordered), median, q1, q3)


def reaction_times(
    events: Sequence[Event], *, intervals: Sequence[Interval] | None = None
) -> list[float]:
    """Seconds from each ended participant speech to the wizard's next utterance trigger.

    See the module docstring: the trigger must come from the operator, at or after the end
    and before the participant's next speech onset.  ``intervals`` is ``pair_events(events)``
    when the caller has it already.
    """
    speech = participant_speech(events, intervals=intervals)
    triggers = sorted(
        float(e.t) for e in events if e.type == "utterance_trigger" and e.source is Source.OPERATOR
    )
    out: list[float] = []
    for k, span in enumerate(speech):
        if not span.ended:
            continue
        limit = speech[k + 1].start if k + 1 < len(speech) else math.inf
        j = bisect.bisect_left(triggers, span.end)
        if j < len(triggers) and triggers[j] < limit:
            out.append(triggers[j] - span.end)
    return out


def steps(events: Iterable[Event], kind: str, field: str, end: float) -> list[Step]:
    """Return the states ``field`` of the ``kind`` events held over time, until ``end`` (s).

    Each event starts a step that lasts to the next event of that kind (or ``end``); a
    repeated value extends the current step; an event without a text value is skipped.
    """
    found = sorted(
        ((float(e.t), e.fields.get(field)) for e in events if e.type == kind),
        key=lambda item: item[0],
    )
    out: list[Step] = []
    for t, value in found:
        if not isinstance(value, str):
            continue
        if out and out[-1].value == value:
            continue
        if out:
            out[-1] = Step(out[-1].start, t, out[-1].value)
        out.append(Step(t, max(t, end), value))
    return out


def _head_lookup(
    tracker: Mapping[str, Sequence[Cell]] | None,
) -> tuple[list[float], list[tuple[float, float, float] | None]]:
    if tracker is None:
        return [], []
    times: list[float] = []
    heads: list[tuple[float, float, float] | None] = []
    columns = [tracker.get(name, ()) for name in ("t", "x", "y", "z")]
    for t, x, y, z in zip(*columns, strict=False):
        tn = _number(t)
        if tn is None:
            continue
        xn, yn, zn = _number(x), _number(y), _number(z)
        times.append(tn)
        heads.append(None if xn is None or yn is None or zn is None else (xn, yn, zn))
    order = sorted(range(len(times)), key=times.__getitem__)
    return [times[i] for i in order], [heads[i] for i in order]


def _angle_deg(a: Sequence[float], b: Sequence[float]) -> float | None:
    na = math.sqrt(sum(v * v for v in a))
    nb = math.sqrt(sum(v * v for v in b))
    if na == 0 or nb == 0:
        return None
    cos = sum(x * y for x, y in zip(a, b, strict=True)) / (na * nb)
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def _vector(value: JsonValue) -> tuple[float, float, float] | None:
    if not isinstance(value, list) or len(value) != 3:
        return None
    x, y, z = (_number(v) for v in value)
    return None if x is None or y is None or z is None else (x, y, z)


def geometry(
    events: Iterable[Event],
    tracker: Mapping[str, Sequence[Cell]] | None,
    *,
    eyes: Sequence[float] = DEFAULT_EYES,
) -> Geometry:
    """Distance, facing error and gaze error at each ``character_state`` (module docstring).

    Parameters
    ----------
    events
        The session's events; only ``character_state`` is read (``root``, ``heading_deg``,
        ``gaze``); a sample without a valid ``root`` and ``heading_deg`` is skipped.
    tracker
        The ``tracker`` stream table (``t``, ``x``, ``y``, ``z`` …), or ``None`` when the
        session has none (every measure is then ``None``).
    eyes
        The eye midpoint in the character's frame (m).
    """
    head_t, heads = _head_lookup(tracker)
    ts: list[float] = []
    dist: list[float | None] = []
    facing: list[float | None] = []
    gaze_err: list[float | None] = []
    states = sorted((e for e in events if e.type == "character_state"), key=lambda e: e.t)
    for e in states:
        root = _vector(e.fields.get("root"))
        heading = _number(e.fields.get("heading_deg"))
        if root is None or heading is None:
            continue
        t = float(e.t)
        ts.append(t)
        k = bisect.bisect_right(head_t, t + 1e-9) - 1
        head = heads[k] if k >= 0 else None
        if head is None:
            dist.append(None)
            facing.append(None)
            gaze_err.append(None)
            continue
        h = math.radians(heading)
        dx, dz = head[0] - root[0], head[2] - root[2]
        dist.append(math.hypot(dx, dz))
        facing.append(_angle_deg((math.sin(h), math.cos(h)), (dx, dz)))
        ex, ey, ez = eyes
        eye = (
            root[0] + math.cos(h) * ex + math.sin(h) * ez,
            root[1] + ey,
            root[2] - math.sin(h) * ex + math.cos(h) * ez,
        )
        look = _vector(e.fields.get("gaze"))
        to_head = (head[0] - eye[0], head[1] - eye[1], head[2] - eye[2])
        gaze_err.append(None if look is None else _angle_deg(look, to_head))
    return Geometry(tuple(ts), tuple(dist), tuple(facing), tuple(gaze_err))


def mutual_gaze_share(
    geo: Geometry,
    during: Sequence[Span],
    *,
    outside: Sequence[Span] = (),
    threshold_deg: float = MUTUAL_THRESHOLD_DEG,
) -> Share:
    """Count the samples inside ``during`` (not inside ``outside``) with mutual gaze.

    Samples without a gaze error (no head position) are not counted.
    """
    hits = n = 0
    inner, outer = Cover(during), Cover(outside)
    for t, err in zip(geo.t, geo.gaze_error_deg, strict=True):
        if err is None or t not in inner or t in outer:
            continue
        n += 1
        hits += err < threshold_deg
    return Share(hits, n)
