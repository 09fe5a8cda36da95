"""The desk's framings follow the character, and the desk warns about what it cannot show.

* A CMU walk played from the Clips panel carries Ada 3–4 m: the desk view's and the
  participant window's cameras follow her; once the wizard orbits the desk view by hand it
  stays where it was put.
* A framing with nothing of the character in view is reported once, naming the framing.
* A quadruped running Ada's behaviour: the desk names the behaviours that are off, and the
  dog's own clip is in the Clips panel; a 4 m character gets the size warning.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QEvent, QPointF, Qt
from PySide6.QtGui import QMouseEvent
from PySide6.QtWidgets import QApplication

from tests.character.scaled_models import root_scaled_copy
from tests.gui.frames import FRAME_S, advance_frames
from tests.render.quadruped import CLIP, write_quadruped_folder
from woz_app.control import Level
from woz_app.render.framing import FigureHeights, Framing

pytestmark = pytest.mark.gl

DESK_OPTIONS = {"microphone": "off"}
"""No microphone: these tests look at the views and clips (closing a JACK input stream right
after opening it has crashed PortAudio)."""

ROOT = Path(__file__).resolve().parents[2]
ADA = ROOT / "characters" / "ada"
WALK = ROOT / "tests" / "data" / "bvh" / "cmu_12_01_walk.bvh"


DESK_WINDOW_SIZE = (800, 600)
"""The window size of the ``manual_desk`` fixture (tests/gui/conftest.py) here."""


def _advance(qtbot, desk, clock, seconds: float, step: float = 0.05) -> None:
    """Move animation time on in frame-sized steps: one loop tick and one paint each."""
    advance_frames(desk, clock, seconds, step)


def _walking_ada(tmp_path: Path) -> Path:
    folder = tmp_path / "ada"
    shutil.copytree(ADA, folder)
    shutil.copy(WALK, folder / "clips" / "walk.bvh")
    toml = folder / "character.toml"
    toml.write_text(toml.read_text().replace("[clips]\n", '[clips]\nwalk = "clips/walk.bvh"\n'))
    return folder


def _drag(view, dx: float, dy: float) -> None:
    center = QPointF(view.width() / 2, view.height() / 2)
    for kind, pos, button in (
        (QEvent.Type.MouseButtonPress, center, Qt.MouseButton.LeftButton),
        (QEvent.Type.MouseMove, center + QPointF(dx, dy), Qt.MouseButton.NoButton),
    ):
        event = QMouseEvent(
            kind,
            pos,
            view.mapToGlobal(pos),
            button,
            Qt.MouseButton.LeftButton,
            Qt.KeyboardModifier.NoModifier,
        )
        QApplication.sendEvent(view, event)


def test_the_framings_follow_a_walk_until_the_wizard_orbits(manual_desk, qtbot, tmp_path):
    desk, clock = manual_desk(character=_walking_ada(tmp_path))
    window = desk.window
    view = window.view
    assert view.following is Framing.CONVERSATION
    _advance(qtbot, desk, clock, 0.3, step=FRAME_S)
    start = view.camera
    window.open_participant_window(full_screen=False)
    participant = window.participant_window
    assert participant is not None and participant.view.following is Framing.CONVERSATION
    qtbot.waitExposed(participant)
    desk.clip_player.play("walk")
    _advance(qtbot, desk, clock, 2.5, step=FRAME_S)
    pose = view.pose
    assert pose is not None and pose.root_position[2] > 1.5  # she has walked on
    for v in (view, participant.view):
        assert v.camera.target[2] - start.target[2] > 1.2  # the camera came along
        assert abs(v.camera.target[2] - pose.root_position[2]) < 0.4
    _drag(view, 40, 0)  # the wizard takes the desk camera
    assert view.following is None
    placed = view.camera
    _advance(qtbot, desk, clock, 0.8, step=FRAME_S)
    assert view.camera == placed
    assert participant.view.following is Framing.CONVERSATION
    window.set_framing(Framing.FULL)  # choosing a framing follows again
    assert view.following is Framing.FULL


def test_nothing_in_view_is_reported_once_naming_the_framing(manual_desk, qtbot):
    desk, clock = manual_desk()
    _advance(qtbot, desk, clock, 0.2)
    assert not [m for m in desk.controller.messages if "in view" in m.text]
    wrong = FigureHeights(bottom_y=40.0, top_y=41.7, hips_y=40.9, eye_y=41.6)  # mis-measured
    desk.window.view.follow(wrong, Framing.FULL, 12.0)
    _advance(qtbot, desk, clock, 0.5)
    desk.window.view.follow(wrong, Framing.FULL, 12.0)  # out of view again: not repeated
    _advance(qtbot, desk, clock, 0.5)
    found = [m for m in desk.controller.messages if "in view" in m.text]
    assert len(found) == 1
    assert found[0].level is Level.WARNING
    assert "Nothing of the character is in view in the desk view's full framing" in found[0].text


@pytest.fixture
def dog_folder(tmp_path) -> Path:
    return write_quadruped_folder(tmp_path / "dog", ADA / "clips")


OFF = [
    "Gaze is off: the character has no head or eye bones",
    "Nod is off: the character has no neck or head bone",
    "Posture is off: the character has none of the bones its clips move",
    "Blink is off: the character has no morph or expression named 'blink'",
    "Smile is off: the character has no morph or expression named 'happy'",
]


def test_a_quadruped_desk_says_which_behaviours_are_off(manual_desk, qtbot, dog_folder):
    desk, clock = manual_desk(character=dog_folder)
    texts = [m.text for m in desk.controller.messages if m.level is Level.WARNING]
    for expected in OFF:
        assert any(t.startswith(expected) for t in texts), (expected, texts)
    assert CLIP in desk.clip_player.names
    desk.clip_player.play(CLIP)
    _advance(qtbot, desk, clock, 0.3)
    assert desk.window.view.ready
    assert not [m for m in desk.controller.messages if m.level is Level.ERROR]


def test_ada_has_every_behaviour_and_no_size_warning(manual_desk):
    desk, _ = manual_desk()
    texts = [m.text for m in desk.controller.messages]
    # behaviours name what is off with a colon ("Gaze is off: ..."); the render message under
    # software GL says "multisampling is off." and is no behaviour
    assert not [t for t in texts if " is off:" in t or "implausibly sized" in t]


def test_a_6m_character_gets_the_size_warning(manual_desk, tmp_path):
    giant = root_scaled_copy(ADA / "ada.glb", tmp_path / "giant.glb", 6.0 / 1.705)
    desk, _ = manual_desk(character=giant)
    texts = [m.text for m in desk.controller.messages if m.level is Level.WARNING]
    assert any("implausibly sized" in t for t in texts), texts
    assert desk.window.figure.height_m == pytest.approx(6.0, rel=0.02)
    assert np.isclose(
        desk.window.view.camera.distance_m / desk.window.figure.height_m, 1.03, rtol=0.1
    )
