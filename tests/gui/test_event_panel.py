"""The event panel: a button and a hotkey per named event, clear of the desk's own keys."""

from __future__ import annotations

import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication, QLabel, QLineEdit, QVBoxLayout, QWidget

from tests.gui.fake_runtime import FakeRuntime
from woz_app.gui.desk_window import DeskWindow
from woz_app.gui.event_panel import EMPTY_TEXT, HOTKEYS, EventPanel, assign_hotkeys, canonical_key
from woz_app.gui.utterance_panel import PANEL_KEYS

pytestmark = [pytest.mark.gui]

DESK_RESERVED = {**DeskWindow.DESK_KEYS, **PANEL_KEYS, "Shift+F2": "utterance hello"}


def _shown(qtbot, widget: QWidget) -> None:
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    widget.activateWindow()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is widget, timeout=5_000)


@pytest.mark.parametrize(
    ("events", "reserved", "expected"),
    [
        (("a", "b"), {}, {"a": "Shift+F1", "b": "Shift+F2"}),
        (("a", "b"), {"Shift+F1": "x"}, {"a": "Shift+F2", "b": "Shift+F3"}),
        (("a", "b"), ["shift+f1", "SHIFT+F2"], {"a": "Shift+F3", "b": "Shift+F4"}),
        (tuple("abcdefghijklmn"), {}, dict(zip("abcdefghijkl", HOTKEYS, strict=True))),
        (tuple("abc"), dict.fromkeys(HOTKEYS[:11], "x"), {"a": "Shift+F12"}),
        ((), {}, {}),
    ],
)
def test_hotkeys_are_shift_f1_to_f12_minus_the_reserved_ones(events, reserved, expected):
    assert assign_hotkeys(events, reserved) == expected


def test_no_event_key_clashes_with_the_desks_keys():
    events = tuple(f"event_{k}" for k in range(20))
    keys = assign_hotkeys(events, DESK_RESERVED)
    taken = {canonical_key(k) for k in DESK_RESERVED}
    assert len(keys) == 11  # Shift+F2 is an utterance's
    assert not {canonical_key(k) for k in keys.values()} & taken
    assert len(set(keys.values())) == len(keys)


def test_a_button_per_event_and_a_click_sends_it(qtbot):
    runtime = FakeRuntime()
    panel = EventPanel(runtime, DESK_RESERVED, now=lambda: 7.25)
    _shown(qtbot, panel)
    assert list(panel.buttons) == ["greet", "sit_down", "wave_back"]
    assert panel.hotkeys == {"greet": "Shift+F1", "sit_down": "Shift+F3", "wave_back": "Shift+F4"}
    assert panel.buttons["sit_down"].text() == "Shift+F3  sit_down"
    assert "Shift+F3" in panel.buttons["sit_down"].toolTip()
    qtbot.mouseClick(panel.buttons["sit_down"], Qt.MouseButton.LeftButton)
    assert runtime.sent == [("sit_down", 7.25)]
    assert panel.sent_label.text() == "Sent sit_down"
    assert panel.keys == {
        "Shift+F1": "the event greet",
        "Shift+F3": "the event sit_down",
        "Shift+F4": "the event wave_back",
    }


def test_a_hotkey_sends_its_event_wherever_the_focus_is(qtbot):
    runtime = FakeRuntime()
    host = QWidget()
    field = QLineEdit()
    panel = EventPanel(runtime, DESK_RESERVED)
    layout = QVBoxLayout(host)
    layout.addWidget(field)
    layout.addWidget(panel)
    _shown(qtbot, host)
    field.setFocus()
    qtbot.keyClick(field, Qt.Key.Key_F4, Qt.KeyboardModifier.ShiftModifier)
    assert runtime.sent == [("wave_back", None)]
    qtbot.keyClick(field, Qt.Key.Key_F2, Qt.KeyboardModifier.ShiftModifier)  # reserved
    qtbot.keyClick(field, Qt.Key.Key_F1)  # no Shift: not the event's key
    assert runtime.sent == [("wave_back", None)]
    qtbot.keyClick(field, Qt.Key.Key_F1, Qt.KeyboardModifier.ShiftModifier)
    assert runtime.sent[-1] == ("greet", None)


def test_space_on_a_focused_button_sends_it(qtbot):
    runtime = FakeRuntime()
    panel = EventPanel(runtime)
    _shown(qtbot, panel)
    panel.buttons["greet"].setFocus()
    qtbot.keyClick(panel.buttons["greet"], Qt.Key.Key_Space)
    assert runtime.sent == [("greet", None)]


def test_events_past_the_last_free_key_get_a_button_without_one(qtbot):
    runtime = FakeRuntime(events=tuple(f"e{k:02d}" for k in range(14)))
    panel = EventPanel(runtime)
    qtbot.addWidget(panel)
    assert len(panel.buttons) == 14 and len(panel.shortcuts) == 12
    assert panel.buttons["e13"].text() == "e13"
    assert "no hotkey left" in panel.buttons["e13"].toolTip()
    qtbot.mouseClick(panel.buttons["e13"], Qt.MouseButton.LeftButton)
    assert runtime.sent == [("e13", None)]


def test_a_refused_event_is_shown(qtbot):
    runtime = FakeRuntime()
    panel = EventPanel(runtime)
    qtbot.addWidget(panel)
    shown = []
    panel.error_shown.connect(shown.append)
    runtime.events = ("greet",)  # the tree changed under the panel
    qtbot.mouseClick(panel.buttons["sit_down"], Qt.MouseButton.LeftButton)
    assert "no event 'sit_down'" in panel.error_label.text()
    assert shown == [panel.error_label.text()]
    assert panel.sent_label.text() == ""
    qtbot.mouseClick(panel.buttons["greet"], Qt.MouseButton.LeftButton)
    assert panel.error_label.text() == ""


def test_a_tree_without_events_says_so(qtbot):
    panel = EventPanel(FakeRuntime(events=()))
    qtbot.addWidget(panel)
    assert panel.buttons == {} and panel.shortcuts == {}
    assert EMPTY_TEXT in [label.text() for label in panel.findChildren(QLabel)]
