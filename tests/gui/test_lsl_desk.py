"""A live desk session is published on LSL (issue 14): every event a loopback inlet receives
is the logged event, at its session time; ``--no-lsl`` publishes nothing."""

from __future__ import annotations

import json
import time

import pylsl
import pytest
from PySide6.QtWidgets import QApplication

from woz_app.control import SessionForm
from woz_app.session import load_session

pytestmark = [pytest.mark.gui, pytest.mark.gl]

DESK_OPTIONS = {"microphone": "off"}


def _frames(desk, clock, seconds: float, dt: float = 0.05) -> None:
    loop = desk.loop
    loop.stop()
    try:
        for _ in range(round(seconds / dt)):
            clock.advance(dt)
            loop.tick()
            QApplication.processEvents()
    finally:
        loop.start()


def test_a_desk_session_arrives_on_lsl_with_its_session_times(manual_desk):
    desk, clock = manual_desk()
    folder = desk.controller.start_session(SessionForm(participant="P15")).folder
    found = pylsl.resolve_byprop("source_id", f"woz-app:{folder.name}:markers", 1, 10.0)
    assert found, "the desk published no marker stream"
    inlet = pylsl.StreamInlet(found[0], max_buflen=60, recover=False)  # never block on a loss
    inlet.open_stream(10.0)
    _frames(desk, clock, 0.3)
    desk.controller.add_marker("greeting starts")
    desk.living.runtime.set_parameter("blink.rate_per_min", 40.0)
    _frames(desk, clock, 0.5)
    desk.controller.stop_session()
    received: list[dict] = []
    stamps: list[float] = []
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not any(r["type"] == "session_end" for r in received):
        chunk, ts = inlet.pull_chunk(timeout=0.2)  # the stream stays up after the session
        received += [json.loads(s[0]) for s in chunk]
        stamps += ts
    inlet.close_stream()
    # the next session replaces the finished one's streams
    second = desk.controller.start_session(SessionForm(participant="P15b")).folder
    desk.controller.stop_session()
    assert pylsl.resolve_byprop("source_id", f"woz-app:{folder.name}:markers", 1, 1.0) == []
    assert pylsl.resolve_byprop("source_id", f"woz-app:{second.name}:markers", 1, 5.0)

    log = load_session(folder).log
    logged = [e.to_record() for e in log.events]
    # everything logged since the inlet connected, in order, with its own time and fields
    assert received and received == logged[len(logged) - len(received) :]
    kinds = {r["type"] for r in received}
    assert {"marker", "character_state", "parameter", "lsl_clock", "session_end"} <= kinds
    start, end = log.of_type("lsl_clock")
    assert (start["at"], end["at"]) == ("start", "end")
    for record, stamp in zip(received, stamps, strict=True):
        assert stamp == pytest.approx(record["t"] + start["offset_s"], abs=1e-6)


def test_no_lsl_publishes_nothing(manual_desk):
    desk, _ = manual_desk(lsl=False)
    folder = desk.controller.start_session(SessionForm(participant="P16")).folder
    try:
        assert pylsl.resolve_byprop("source_id", f"woz-app:{folder.name}:markers", 1, 1.0) == []
    finally:
        desk.controller.stop_session()
    assert load_session(folder).log.of_type("lsl_clock") == []
