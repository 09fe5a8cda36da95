"""A character that exists but cannot be loaded: the desk offers the bundled character.

The offer is a question box before the desk opens (``build_desk_or_bundled``); accepted, the
desk shows Ada and says why; declined, it keeps the stand-in figure with the load error.
"""

from __future__ import annotations

import pytest
from PySide6.QtWidgets import QMessageBox

from tests.gui.conftest import WHEN
from woz_app.app import DeskOptions, build_desk_or_bundled
from woz_app.gui.character_offer import KEEP_STAND_IN, USE_BUNDLED, bundled_offer_box
from woz_app.render.character_mesh import bundled_character_path


@pytest.fixture
def broken(tmp_path):
    path = tmp_path / "broken.glb"
    path.write_bytes(b"glTF\x02\x00\x00\x00" + b"\x00" * 40)
    return path


def _build(tmp_path, character, answers):
    asked: list[tuple[str, str]] = []

    def ask(problem: str, name: str) -> bool:
        asked.append((problem, name))
        return answers

    options = DeskOptions(sessions_dir=tmp_path / "sessions", character=character)
    desk = build_desk_or_bundled(options, ask, wall_clock=lambda: WHEN)
    return desk, asked


def _texts(desk):
    return [m.text for m in desk.controller.messages]


def test_accepting_the_offer_shows_the_bundled_character(qtbot, tmp_path, broken):
    desk, asked = _build(tmp_path, broken, answers=True)
    try:
        assert len(asked) == 1
        problem, name = asked[0]
        assert str(broken) in problem and name == "Ada"
        assert desk.character_problem is None
        assert desk.controller.config.character == bundled_character_path()
        assert any("the bundled character is shown instead" in t for t in _texts(desk))
        assert any(str(broken) in t for t in _texts(desk))
    finally:
        desk.close()


def test_declining_keeps_the_stand_in_and_the_error(qtbot, tmp_path, broken):
    desk, asked = _build(tmp_path, broken, answers=False)
    try:
        assert len(asked) == 1
        assert desk.character_problem is not None and str(broken) in desk.character_problem
        assert any("showing the stand-in figure" in t for t in _texts(desk))
    finally:
        desk.close()


def test_a_character_that_loads_is_not_questioned(qtbot, tmp_path):
    desk, asked = _build(tmp_path, bundled_character_path(), answers=True)
    try:
        assert asked == [] and desk.character_problem is None
    finally:
        desk.close()


def test_the_question_box_defaults_to_the_bundled_character(qtbot):
    box = bundled_offer_box("broken.glb: not a glTF file", "Ada")
    qtbot.addWidget(box)
    buttons = {b.text(): b for b in box.buttons()}
    assert set(buttons) == {f"{USE_BUNDLED} Ada", KEEP_STAND_IN}
    assert box.defaultButton() is buttons[f"{USE_BUNDLED} Ada"]
    assert box.escapeButton() is buttons[KEEP_STAND_IN]
    assert box.informativeText() == "broken.glb: not a glTF file"
    assert box.icon() == QMessageBox.Icon.Warning
