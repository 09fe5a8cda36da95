"""The desk shows at once when the session log cannot be written, and the session goes on."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from PySide6.QtCore import Qt

from woz_app.control import DeskState, Level
from woz_app.session import load_session

pytestmark = [
    pytest.mark.gui,
    pytest.mark.gl,
    pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full"),
]


def _make_disk_full(path: Path) -> None:
    """Point this process's descriptor on ``path`` (the log writer's) at ``/dev/full``."""
    for name in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{name}")
        except OSError:
            continue
        if target == str(path):
            full = os.open("/dev/full", os.O_WRONLY)
            os.dup2(full, int(name))
            os.close(full)
            return
    raise AssertionError(f"{path} is not open")


def test_a_full_disk_shows_in_the_messages_panel_and_the_status_bar(make_desk, qtbot):
    desk = make_desk()
    window = desk.window
    panel = window.session_panel
    qtbot.keyClicks(panel.participant, "P9")
    qtbot.mouseClick(panel.start_button, Qt.MouseButton.LeftButton)
    session = desk.controller.session
    assert session is not None
    qtbot.waitUntil(lambda: session.status().written >= 1, timeout=5000)
    assert "LOG NOT WRITTEN" not in window.session_label.text()

    _make_disk_full(session.events_path)
    qtbot.keyClicks(panel.marker_text, "written when the disk is full")
    qtbot.keyClick(panel.marker_text, Qt.Key.Key_Return)

    def shown() -> bool:
        rows = [window.messages.item(i).text() for i in range(window.messages.count())]
        return any("ERROR" in row and "cannot be written" in row for row in rows)

    qtbot.waitUntil(shown, timeout=5000)
    assert "No space left on device" in window.statusBar().currentMessage()
    errors = [m for m in desk.controller.messages if m.level is Level.ERROR]
    assert len(errors) == 1 and "events.fallback.jsonl" in errors[0].text
    qtbot.waitUntil(lambda: "LOG NOT WRITTEN" in window.session_label.text(), timeout=5000)
    assert "No space left" in window.session_label.toolTip()
    assert desk.loop.running and desk.controller.state is DeskState.RUNNING

    qtbot.mouseClick(panel.stop_button, Qt.MouseButton.LeftButton)
    assert desk.controller.state is DeskState.IDLE
    assert any("The session log failed" in m.text for m in desk.controller.messages)
    assert "LOG NOT WRITTEN" not in window.session_label.text()
    loaded = load_session(session.folder)
    assert loaded.metadata["log_complete"] is False and not loaded.log_complete
    assert loaded.fallback is not None
    markers = [e.fields["text"] for e in loaded.fallback.of_type("marker")]
    assert markers == ["written when the disk is full"]
    assert loaded.fallback.events[-1].type == "session_end"
