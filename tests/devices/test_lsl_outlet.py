"""The session published on LSL, received by a real pylsl inlet over loopback."""

from __future__ import annotations

import datetime
import json
import math
import time
import uuid
from pathlib import Path
from typing import Any

import pylsl
import pytest

from woz_app.devices.lsl_outlet import (
    MARKER_STREAM,
    STATE_CHANNELS,
    STATE_STREAM,
    SessionOutlet,
    lsl_offset,
)
from woz_app.session import ManualClock, Session, SessionMetadata, load_session, marker
from woz_app.session.events import Event, Source


def _inlet(source_id: str) -> Any:
    found = pylsl.resolve_byprop("source_id", source_id, 1, 10.0)
    assert found, f"no LSL stream {source_id} on loopback"
    inlet = pylsl.StreamInlet(found[0], max_buflen=60, recover=False)
    inlet.open_stream(10.0)
    return inlet


def _pull(inlet: Any, count: int, timeout_s: float = 10.0) -> tuple[list[Any], list[float]]:
    samples: list[Any] = []
    stamps: list[float] = []
    deadline = time.monotonic() + timeout_s
    while len(samples) < count and time.monotonic() < deadline:
        chunk, ts = inlet.pull_chunk(timeout=0.2)
        samples += chunk
        stamps += ts
    return samples, stamps


def _state(t: float, root: list[float], heading: float, gaze: list[float]) -> Event:
    return Event(
        t, "character_state", Source.AUTO, {"root": root, "heading_deg": heading, "gaze": gaze}
    )


@pytest.fixture
def running(tmp_path: Path) -> Any:
    clock = ManualClock()
    session = Session.open(
        tmp_path, SessionMetadata(participant="P01"), clock, datetime.datetime(2026, 1, 2, 3, 4, 5)
    )
    outlet = SessionOutlet(session.now, f"woz-app-test:{uuid.uuid4()}", session.log)
    offset = outlet.start()
    session.add_listener(outlet.push)
    session.add_closing_hook(outlet.finish)
    markers = _inlet(f"{outlet._source_id}:markers")
    states = _inlet(f"{outlet._source_id}:state")
    yield clock, session, outlet, offset, markers, states
    markers.close_stream()
    states.close_stream()
    session.close()
    outlet.close()


def test_every_event_arrives_as_a_marker_stamped_with_its_session_time(running: Any) -> None:
    clock, session, outlet, offset, markers, _ = running
    sent: list[Event] = []
    for t, text in [(0.25, "first"), (1.5, "tab\there"), (2.0, "Zoë 李"), (3.75, "")]:
        clock.advance(t - clock.now())
        event = marker(session.now(), text)
        session.log(event)
        sent.append(event)
    clock.advance(1.0)
    session.close()
    got, stamps = _pull(markers, len(sent) + 2)  # the end's lsl_clock and session_end too
    records = [json.loads(s[0]) for s in got]
    assert [(r["type"], r["t"]) for r in records] == [
        *(("marker", e.t) for e in sent),
        ("lsl_clock", 4.75),
        ("session_end", 4.75),
    ]
    assert [r.get("text") for r in records[:4]] == ["first", "tab\there", "Zoë 李", ""]
    for record, stamp in zip(records, stamps, strict=True):
        assert stamp == pytest.approx(record["t"] + offset, abs=1e-9)
    assert outlet.pushed == len(sent) + 2


def test_states_arrive_as_numbers_with_the_participants_head(running: Any) -> None:
    clock, session, outlet, offset, _, states = running
    assert states.info().channel_count() == len(STATE_CHANNELS)
    assert states.info().name() == STATE_STREAM
    session.log(_state(0.1, [0.0, 0.0, 0.5], 10.0, [0.0, 0.1, 0.99]))
    outlet.note_participant((0.2, 1.6, 1.3))
    clock.advance(0.2)
    session.log(_state(0.2, [0.0, 0.0, 0.6], -5.0, [0.1, 0.0, 0.99]))
    got, stamps = _pull(states, 2)
    assert stamps == pytest.approx([0.1 + offset, 0.2 + offset], abs=1e-9)
    assert got[0][:7] == [0.0, 0.0, 0.5, 10.0, 0.0, 0.1, 0.99]
    assert all(math.isnan(v) for v in got[0][7:])  # no tracker sample yet
    assert got[1] == [0.0, 0.0, 0.6, -5.0, 0.1, 0.0, 0.99, 0.2, 1.6, 1.3]


def test_the_log_notes_the_lsl_clock_offset_at_start_and_end(running: Any) -> None:
    clock, session, _, offset, _, _ = running
    clock.advance(2.0)
    session.close()
    clocks = load_session(session.folder).log.of_type("lsl_clock")
    assert [e["at"] for e in clocks] == ["start", "end"]
    assert clocks[0]["offset_s"] == offset
    assert clocks[1].t == 2.0
    assert clocks[1]["drift_s"] == pytest.approx(clocks[1]["offset_s"] - offset)  # type: ignore[operator]


def test_a_failing_listener_is_dropped_and_the_log_keeps_every_event(tmp_path: Path) -> None:
    session = Session.open(
        tmp_path, SessionMetadata(participant="P02"), ManualClock(), datetime.datetime(2026, 1, 2)
    )
    seen: list[str] = []

    def broken(event: Event) -> None:
        raise RuntimeError("the network is down")

    session.add_listener(broken)
    session.add_listener(lambda e: seen.append(e.type))
    session.log(marker(0.5, "a"))
    session.log(marker(0.6, "b"))
    session.close()
    assert seen == ["marker", "marker", "session_end"]
    types = [e.type for e in load_session(session.folder).log]
    assert types == ["session_start", "marker", "marker", "session_end"]


@pytest.mark.parametrize(
    ("readings", "expected"),
    [
        # (before, now, after) per try: the narrowest try wins, its midpoint minus now
        ([(10.0, 1.0, 10.4), (20.0, 2.0, 20.1), (30.0, 3.0, 30.2)], 18.05),
        ([(5.0, 5.0, 5.0), (6.0, 1.0, 9.0), (7.0, 1.0, 9.0)], 0.0),
    ],
)
def test_the_offset_is_read_from_the_narrowest_try(
    readings: list[tuple[float, float, float]], expected: float
) -> None:
    lsl = iter(v for before, _, after in readings for v in (before, after))
    now = iter(n for _, n, _ in readings)
    assert lsl_offset(lambda: next(lsl), lambda: next(now)) == pytest.approx(expected)


def test_the_marker_stream_follows_the_lsl_marker_convention(running: Any) -> None:
    _, _, _, _, markers, _ = running
    info = markers.info()
    assert (info.name(), info.type(), info.channel_count()) == (MARKER_STREAM, "Markers", 1)
    assert info.nominal_srate() == pylsl.IRREGULAR_RATE
    assert info.channel_format() == pylsl.cf_string
