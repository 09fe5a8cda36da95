"""The input panel: source health rows and the microphone meter, from hand-made readings."""

from __future__ import annotations

import pytest

from woz_app.control.input_samples import MicReading, SourceHealth
from woz_app.gui.input_panel import STATE_COLORS, InputPanel, source_state

pytestmark = [pytest.mark.gui]

TRACKER = SourceHealth(
    "osc 127.0.0.1:9000 /participant/head",
    "tracker",
    rate_hz=59.6,
    accepted=1200,
    dropped={"nan": 3, "out_of_order": 5, "duplicate": 0},
    last_t=20.0,
    stale=False,
    running=True,
)
MIC = SourceHealth("microphone", "microphone", 100.0, 2000, {}, 20.0, False, True)


@pytest.fixture
def rig(qtbot):
    state = {"sources": [TRACKER, MIC], "mic": None}
    panel = InputPanel(lambda: state["sources"], lambda: state["mic"])
    qtbot.addWidget(panel)
    return state, panel


@pytest.mark.parametrize(
    ("changes", "state"),
    [
        ({}, "ok"),
        ({"stale": True}, "stale"),
        ({"running": False}, "stopped"),
        ({"running": False, "error": "port 9000 in use"}, "error"),
        ({"stale": True, "error": "socket closed"}, "error"),
    ],
)
def test_the_state_shown_for_a_source(changes, state):
    from dataclasses import replace

    assert source_state(replace(TRACKER, **changes)) == state


def test_a_row_per_source_with_rate_dropped_and_state(rig):
    _, panel = rig
    assert list(panel.rows) == [TRACKER.name, "microphone"]
    row = panel.rows[TRACKER.name]
    assert row.name.text() == TRACKER.name
    assert row.rate.text() == "60 Hz"
    assert row.dropped.text() == "8"
    assert row.dropped.toolTip() == "Dropped:\nout_of_order: 5\nnan: 3"
    assert row.state.text() == "● ok" and STATE_COLORS["ok"] in row.state.styleSheet()
    assert "accepted: 1200" in row.name.toolTip()
    assert panel.rows["microphone"].dropped.toolTip() == "No samples dropped"


def test_refresh_shows_a_source_going_stale_and_failing(rig):
    from dataclasses import replace

    state, panel = rig
    state["sources"] = [replace(TRACKER, stale=True, rate_hz=0.0), MIC]
    panel.refresh()
    row = panel.rows[TRACKER.name]
    assert row.state.text() == "● stale" and STATE_COLORS["stale"] in row.state.styleSheet()
    assert row.rate.text() == "0 Hz"
    state["sources"] = [replace(TRACKER, running=False, error="socket closed"), MIC]
    panel.refresh()
    assert row.state.text() == "● error"
    assert "error: socket closed" in row.state.toolTip()


def test_sources_coming_and_going_rebuild_the_rows(rig):
    state, panel = rig
    state["sources"] = [MIC]
    panel.refresh()
    assert list(panel.rows) == ["microphone"]
    state["sources"] = []
    panel.refresh()
    assert panel.rows == {} and panel.empty_label.isVisibleTo(panel)
    assert panel.empty_label.text() == "No input sources"


@pytest.mark.parametrize(
    ("level", "bar", "text"),
    [
        (-30.4, -30, "-30 dBFS"),
        (-120.0, -60, "-120 dBFS"),
        (3.0, 0, "3 dBFS"),
        (-0.2, 0, "0 dBFS"),
        (float("nan"), -60, "– dBFS"),
        (float("-inf"), -60, "– dBFS"),
    ],
)
def test_the_level_bar_shows_dbfs_clamped_to_its_range(rig, level, bar, text):
    state, panel = rig
    state["mic"] = MicReading(1.0, level, False, False, -52.0)
    panel.refresh()
    assert panel.level_bar.value() == bar
    assert panel.level_bar.text() == text


def test_the_detector_state_and_noise_floor(rig):
    state, panel = rig
    panel.refresh()
    assert not panel.level_bar.isEnabled()
    assert panel.speaking_label.text() == "No microphone reading yet"
    state["mic"] = MicReading(2.0, -22.0, True, True, -51.6)
    panel.refresh()
    assert panel.level_bar.isEnabled()
    assert panel.speaking_label.text() == "● speaking · voice"
    assert panel.noise_label.text() == "noise floor -52 dBFS"
    state["mic"] = MicReading(2.5, -48.0, False, False, -50.0)
    panel.refresh()
    assert panel.speaking_label.text() == "○ silent"


def test_no_microphone_section_without_a_microphone(qtbot):
    panel = InputPanel(lambda: [TRACKER])
    qtbot.addWidget(panel)
    assert not panel.mic_box.isVisibleTo(panel)
    panel.refresh()
    assert list(panel.rows) == [TRACKER.name]
