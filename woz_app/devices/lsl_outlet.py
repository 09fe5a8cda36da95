"""The session on Lab Streaming Layer: every event as a marker, the states as numbers (pylsl).

While a session runs, :class:`SessionOutlet` publishes two streams that LabRecorder records into
one XDF file next to EEG, eye tracking or physiology:

* ``woz-app`` (type ``Markers``, one ``string`` channel, irregular rate): every accepted event
  as its ``events.jsonl`` line, so the marker carries ``t`` (session seconds), ``type`` and
  every field;
* ``woz-app-state`` (type ``State``, ``double``, nominal 10 Hz): one sample per
  ``character_state`` event: ``root_x root_y root_z`` (m), ``heading_deg``, ``gaze_x gaze_y
  gaze_z`` (unit vector), then the participant's head ``head_x head_y head_z`` (m, the newest
  tracker position given to :meth:`~SessionOutlet.note_participant`, NaN before the first).

**Time.**  A sample's LSL timestamp is the moment the event *happened*, not when it was pushed:
``lsl_t = t + offset`` with ``offset = local_clock() − session.now()`` measured when the outlet
starts (the midpoint of ``local_clock()`` calls around ``now()``, narrowest of three tries).
Both clocks are monotonic seconds on this machine, so the offset stays put; it is measured
again at the end and both values go into the log as ``lsl_clock`` events (``offset_s``,
``at``: ``start`` | ``end``, ``drift_s`` at the end), so an analyst can check it.

pylsl (and the liblsl it loads) is imported when the outlet starts, not with this module; a
machine without liblsl gets :class:`~woz_app.devices.errors.DeviceOpenError` there.
:func:`publish_sessions` puts every session the desk starts on LSL (``woz-app desk --no-lsl``
turns it off).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Final

from woz_app.control.desk_controller import DeskController, DeskState, Level
from woz_app.devices.errors import DeviceOpenError
from woz_app.session.events import Event, JsonValue, Source

__all__ = [
    "MARKER_STREAM",
    "STATE_CHANNELS",
    "STATE_STREAM",
    "SessionOutlet",
    "lsl_offset",
    "publish_sessions",
]

MARKER_STREAM: Final = "woz-app"
STATE_STREAM: Final = "woz-app-state"
STATE_CHANNELS: Final = (
    ("root_x", "m"),
    ("root_y", "m"),
    ("root_z", "m"),
    ("heading_deg", "degrees"),
    ("gaze_x", ""),
    ("gaze_y", ""),
    ("gaze_z", ""),
    ("head_x", "m"),
    ("head_y", "m"),
    ("head_z", "m"),
)
"""The state stream's channels and units (the participant's head last)."""

_STATE_RATE_HZ: Final = 10.0


def _pylsl() -> Any:
    try:
        import pylsl  # loads liblsl: only when an outlet starts
    except (ImportError, OSError, RuntimeError) as exc:
        raise DeviceOpenError(f"LSL outlet: pylsl/liblsl cannot be loaded ({exc})") from None
    return pylsl


def lsl_offset(local_clock: Callable[[], float], now: Callable[[], float]) -> float:
    """Return ``local_clock() − now()``: the midpoint reading of the narrowest of three tries."""
    best: tuple[float, float] | None = None
    for _ in range(3):
        before = local_clock()
        t = now()
        after = local_clock()
        width = after - before
        if best is None or width < best[0]:
            best = (width, 0.5 * (before + after) - t)
    assert best is not None
    return best[1]


def _triple(value: object) -> tuple[float, float, float] | None:
    if isinstance(value, Sequence) and len(value) == 3:
        try:
            x, y, z = (float(v) for v in value)
        except (TypeError, ValueError):
            return None
        return (x, y, z)
    return None


class SessionOutlet:
    """Publishes a session's events and states on LSL (see the module docstring).

    Parameters
    ----------
    now
        The session clock (seconds since the session started).
    source_id
        A stable id for the streams (LabRecorder reconnects to the same source after a
        restart): e.g. ``"woz-app:" + session folder name``.
    log
        Where the ``lsl_clock`` events go (the session's ``log``).
    """

    def __init__(
        self, now: Callable[[], float], source_id: str, log: Callable[[Event], None]
    ) -> None:
        self._now = now
        self._source_id = source_id
        self._log = log
        self._pylsl: Any = None
        self._markers: Any = None
        self._states: Any = None
        self._offset = 0.0
        self._head: tuple[float, float, float] = (math.nan, math.nan, math.nan)
        self.pushed = 0
        """Markers pushed so far."""

    @property
    def offset(self) -> float:
        """``local_clock() − session time`` in seconds, as measured at :meth:`start`."""
        return self._offset

    def start(self) -> float:
        """Create both outlets, measure the clock offset, log it; return the offset.

        Raises
        ------
        DeviceOpenError
            When pylsl or liblsl cannot be loaded or an outlet cannot be created.
        """
        pylsl = _pylsl()
        try:
            markers = pylsl.StreamInfo(
                MARKER_STREAM,
                "Markers",
                1,
                pylsl.IRREGULAR_RATE,
                pylsl.cf_string,
                f"{self._source_id}:markers",
            )
            markers.desc().append_child_value("clock", "t in each marker: session seconds")
            states = pylsl.StreamInfo(
                STATE_STREAM,
                "State",
                len(STATE_CHANNELS),
                _STATE_RATE_HZ,
                pylsl.cf_double64,
                f"{self._source_id}:state",
            )
            channels = states.desc().append_child("channels")
            for label, unit in STATE_CHANNELS:
                ch = channels.append_child("channel")
                ch.append_child_value("label", label)
                ch.append_child_value("unit", unit)
            self._markers = pylsl.StreamOutlet(markers)
            self._states = pylsl.StreamOutlet(states)
        except (RuntimeError, OSError, ValueError) as exc:
            raise DeviceOpenError(f"LSL outlet: cannot create the streams ({exc})") from None
        self._pylsl = pylsl
        self._offset = lsl_offset(pylsl.local_clock, self._now)
        self._log(
            Event(
                self._now(), "lsl_clock", Source.SYSTEM, {"offset_s": self._offset, "at": "start"}
            )
        )
        return self._offset

    def note_participant(self, position: Sequence[float]) -> None:
        """Keep the participant's newest head position (m) for the state samples."""
        p = _triple(position)
        if p is not None:
            self._head = p

    def push(self, event: Event) -> None:
        """Publish ``event`` (a session listener: call it with every accepted event)."""
        if self._markers is None:
            return
        stamp = event.t + self._offset
        self._markers.push_sample([event.to_json_line()], stamp)
        self.pushed += 1
        if event.type == "character_state" and self._states is not None:
            root = _triple(event.fields.get("root")) or (math.nan,) * 3
            gaze = _triple(event.fields.get("gaze")) or (math.nan,) * 3
            heading = event.fields.get("heading_deg")
            h = float(heading) if isinstance(heading, int | float) else math.nan
            self._states.push_sample([*root, h, *gaze, *self._head], stamp)

    def finish(self, end_t: float) -> None:
        """Measure the offset again and log it with its drift (a session closing hook)."""
        if self._pylsl is None:
            return
        offset = lsl_offset(self._pylsl.local_clock, self._now)
        fields: dict[str, JsonValue] = {
            "offset_s": offset,
            "at": "end",
            "drift_s": offset - self._offset,
        }
        self._log(Event(end_t, "lsl_clock", Source.SYSTEM, fields))

    def close(self) -> None:
        """Drop both outlets (receivers see the streams end)."""
        self._markers = None
        self._states = None


def publish_sessions(
    controller: DeskController, participant: Callable[[], Sequence[float] | None]
) -> Callable[[DeskState], None]:
    """Return a desk state listener that puts every session it starts on LSL.

    ``participant()`` gives the participant's newest head position (m) or ``None``; it is read
    with every event.  An outlet that cannot start (no liblsl) is reported to the operator as
    a warning and the session goes on without it.  A finished session's streams stay up until
    the next session starts (or the desk closes), so a recorder receives the last markers,
    ``session_end`` among them, before the stream goes away.
    """
    current: list[SessionOutlet] = []

    def on_state(state: DeskState) -> None:
        session = controller.session
        if state is DeskState.RUNNING and session is not None:
            while current:
                current.pop().close()
            outlet = SessionOutlet(session.now, f"woz-app:{session.folder.name}", session.log)
            try:
                outlet.start()
            except DeviceOpenError as exc:
                controller.report(Level.WARNING, f"LSL is off for this session: {exc}", "lsl")
                return

            def push(event: Event) -> None:
                head = participant()
                if head is not None:
                    outlet.note_participant(head)
                outlet.push(event)

            session.add_listener(push)
            session.add_closing_hook(outlet.finish)
            current.append(outlet)

    return on_state
