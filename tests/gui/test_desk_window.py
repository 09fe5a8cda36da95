from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QEvent, QPoint, QPointF, Qt
from PySide6.QtGui import QMouseEvent, QWheelEvent
from PySide6.QtWidgets import QApplication

from tests.gui.conftest import qimage_array
from woz_app.control import DeskState, Level
from woz_app.session import EVENT_TYPES, load_session

pytestmark = [pytest.mark.gui, pytest.mark.gl]


def _wait_for_frames(qtbot, view, n=3):
    qtbot.waitUntil(
        lambda: view.failure is not None or view.stats.summary().frames >= n, timeout=20_000
    )
    assert view.failure is None, view.failure


def test_the_desk_window_opens(make_desk):
    desk = make_desk()
    window = desk.window
    assert window.isVisible() and "woz-app desk" in window.windowTitle()
    menus = [a.text() for a in window.menuBar().actions()]
    assert "&View" in menus
    assert window.participant_menu.actions(), "one entry per screen"
    assert window.session_panel.start_button.isEnabled()
    assert not window.session_panel.stop_button.isEnabled()


def test_the_gl_view_draws_non_blank_frames_into_its_framebuffer(make_desk, qtbot):
    desk = make_desk()
    view = desk.window.view
    _wait_for_frames(qtbot, view)
    frame = qimage_array(view.grabFramebuffer())
    assert frame.shape[0] == view.height() and frame.shape[1] == view.width()
    assert frame.std() > 10
    assert len(np.unique(frame.reshape(-1, 3)[::97], axis=0)) > 20  # shaded, not flat
    qtbot.waitUntil(
        lambda: (
            "fps" in desk.window.frame_label.text() and desk.window.frame_label.text() != "– fps"
        ),
        timeout=5000,
    )


def test_start_marker_stop_writes_the_session_log(make_desk, qtbot):
    desk = make_desk()
    panel = desk.window.session_panel
    qtbot.keyClicks(panel.participant, "P07")
    qtbot.keyClicks(panel.condition, "robot-first")
    qtbot.keyClicks(panel.operator, "ana")
    qtbot.mouseClick(panel.start_button, Qt.MouseButton.LeftButton)
    assert desk.controller.state is DeskState.RUNNING, panel.error_label.text()
    folder = desk.controller.session.folder
    assert folder.name == "20261213-150000_P07"
    assert not panel.start_button.isEnabled() and panel.marker_button.isEnabled()
    qtbot.keyClicks(panel.marker_text, "participant looks away")
    qtbot.mouseClick(panel.marker_button, Qt.MouseButton.LeftButton)
    qtbot.keyClicks(panel.marker_text, "second note")
    qtbot.keyClick(panel.marker_text, Qt.Key.Key_Return)
    assert panel.marker_text.text() == ""
    qtbot.mouseClick(panel.stop_button, Qt.MouseButton.LeftButton)
    assert desk.controller.state is DeskState.IDLE

    loaded = load_session(folder)
    meta = loaded.metadata
    assert (meta["participant"], meta["condition"], meta["operator"]) == (
        "P07",
        "robot-first",
        "ana",
    )
    assert meta["app_version"] and isinstance(meta["clock_epoch"], float)
    types = [e.type for e in loaded.events]
    # the LSL clock offset is noted at the start and the end (the desk publishes on LSL)
    assert types == ["session_start", "lsl_clock", "marker", "marker", "lsl_clock", "session_end"]
    assert all(t in EVENT_TYPES for t in types if t != "lsl_clock")
    texts = [e.fields["text"] for e in loaded.log.of_type("marker")]
    assert texts == ["participant looks away", "second note"]
    times = [e.t for e in loaded.events]
    assert times == sorted(times) and times[0] == 0.0


def test_start_without_participant_id_shows_a_clear_message(make_desk, qtbot):
    desk = make_desk()
    panel = desk.window.session_panel
    qtbot.mouseClick(panel.start_button, Qt.MouseButton.LeftButton)
    assert "participant ID" in panel.error_label.text()
    assert desk.controller.state is DeskState.IDLE
    assert not (desk.controller.config.sessions_dir).exists()


def test_unwritable_sessions_folder_shows_a_clear_message(make_desk, qtbot, tmp_path):
    blocker = tmp_path / "file-not-folder"
    blocker.write_text("")
    desk = make_desk(sessions_dir=blocker)
    panel = desk.window.session_panel
    qtbot.keyClicks(panel.participant, "P1")
    qtbot.mouseClick(panel.start_button, Qt.MouseButton.LeftButton)
    assert "cannot create the sessions folder" in panel.error_label.text()
    assert desk.controller.state is DeskState.IDLE


def test_the_participant_window_opens_full_screen_and_renders(make_desk, qtbot):
    from woz_app.gui.session_panel import SessionPanel

    desk = make_desk()
    desk.window.open_participant_window(0, full_screen=True)
    window = desk.window.participant_window
    assert window is not None
    qtbot.waitExposed(window)
    qtbot.waitUntil(window.isFullScreen, timeout=5000)
    _wait_for_frames(qtbot, window.view)
    frame = qimage_array(window.view.grabFramebuffer())
    assert frame.std() > 10
    assert window.findChildren(SessionPanel) == []
    assert window.view in desk.loop.views
    desk.window.close_participant_window()
    qtbot.waitUntil(lambda: desk.window.participant_window is None, timeout=5000)
    assert desk.loop.views == [desk.window.view]


def test_a_failing_frame_is_reported_logged_and_the_loop_goes_on(make_desk, qtbot):
    desk = make_desk()
    panel = desk.window.session_panel
    qtbot.keyClicks(panel.participant, "P2")
    qtbot.mouseClick(panel.start_button, Qt.MouseButton.LeftButton)
    good = desk.loop.motion

    class Broken:
        def sample(self, t):
            raise RuntimeError("motion exploded")

    desk.loop.motion = Broken()
    qtbot.waitUntil(
        lambda: any("motion exploded" in m.text for m in desk.controller.messages), timeout=5000
    )
    assert desk.loop.running and desk.controller.state is DeskState.RUNNING
    assert "motion exploded" in desk.window.statusBar().currentMessage()
    desk.loop.motion = good
    ticks = desk.loop.ticks
    qtbot.waitUntil(lambda: desk.loop.ticks > ticks + 2, timeout=5000)
    folder = desk.controller.stop_session()
    errors = load_session(folder).log.of_type("error")
    assert len(errors) == 1 and "motion exploded" in errors[0].fields["message"]


def test_a_view_that_cannot_set_up_gl_shows_why(qtbot, tmp_path):
    from woz_app.app import DeskOptions, build_desk
    from woz_app.gui.desk_window import DeskWindow
    from woz_app.render import RenderError

    desk = build_desk(DeskOptions(sessions_dir=tmp_path))

    def broken_factory():
        raise RenderError("no usable GL context (simulated)")

    window = DeskWindow(desk.controller, desk.loop, broken_factory)
    qtbot.addWidget(window)
    window.show()
    qtbot.waitUntil(lambda: window.view.failure is not None, timeout=10_000)
    assert "simulated" in window.view.failure
    assert any(m.level is Level.ERROR and "simulated" in m.text for m in desk.controller.messages)
    assert window.messages.count() >= 1
    window.close()
    desk.close()


def test_a_missing_character_falls_back_to_the_figure_with_a_message(make_desk, tmp_path):
    desk = make_desk(character=tmp_path / "nope.glb")
    assert any("cannot be loaded" in m.text for m in desk.controller.messages)


def test_mouse_orbits_and_zooms_the_desk_view(make_desk, qtbot):
    desk = make_desk()
    view = desk.window.view
    before = view.camera
    center = QPointF(view.width() / 2, view.height() / 2)
    press = QMouseEvent(
        QEvent.Type.MouseButtonPress,
        center,
        view.mapToGlobal(center),
        Qt.MouseButton.LeftButton,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )
    moved_to = center + QPointF(50, 20)
    move = QMouseEvent(
        QEvent.Type.MouseMove,
        moved_to,
        view.mapToGlobal(moved_to),
        Qt.MouseButton.NoButton,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )
    QApplication.sendEvent(view, press)
    QApplication.sendEvent(view, move)
    assert view.camera.yaw_deg == pytest.approx(before.yaw_deg - 20.0)
    assert view.camera.pitch_deg == pytest.approx(before.pitch_deg + 8.0)
    wheel = QWheelEvent(
        center,
        view.mapToGlobal(center),
        QPoint(0, 0),
        QPoint(0, 120),
        Qt.MouseButton.NoButton,
        Qt.KeyboardModifier.NoModifier,
        Qt.ScrollPhase.NoScrollPhase,
        False,
    )
    QApplication.sendEvent(view, wheel)
    assert view.camera.distance_m == pytest.approx(before.distance_m * 0.9)


def test_closing_the_window_ends_a_running_session_as_quit(make_desk, qtbot):
    desk = make_desk()
    panel = desk.window.session_panel
    qtbot.keyClicks(panel.participant, "P3")
    qtbot.mouseClick(panel.start_button, Qt.MouseButton.LeftButton)
    folder = desk.controller.session.folder
    desk.window.close()
    loaded = load_session(folder)
    assert loaded.events[-1].type == "session_end"
    assert loaded.events[-1].fields["reason"] == "quit"
    assert loaded.metadata["end_reason"] == "quit"
    assert not desk.loop.running


def test_a_view_without_a_gl_context_is_reported(qtbot):
    from woz_app.gui.gl_view import CharacterView
    from woz_app.render.figure import PrimitiveFigure

    view = CharacterView(PrimitiveFigure)
    qtbot.addWidget(view)
    failures = []
    view.gl_failed.connect(failures.append)
    assert not view.check_gl()  # not shown yet: nothing to report
    assert failures == []
    view.show()
    qtbot.waitUntil(lambda: view.ready, timeout=10_000)
    assert view.check_gl() and failures == []
