"""The desk's clip panel, the character it shows and its camera framings (pytest-qt)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import Qt

from tests.gui.frames import FRAME_S, advance_frames
from woz_app.character.pose_stages import StagedMotion
from woz_app.control import DeskState
from woz_app.render.framing import Framing
from woz_app.session import load_session

pytestmark = [pytest.mark.gui, pytest.mark.gl]

DESK_OPTIONS = {"microphone": "off"}
"""No microphone: these tests look at the views and clips (closing a JACK input stream right
after opening it has crashed PortAudio)."""

WAVE_PEAK_S = 1.215
"""Half-way through Ada's wave (2.43 s): the right forearm is ~97° from idle."""


DESK_WINDOW_SIZE = (1000, 700)
"""The window size of the ``manual_desk`` fixture (tests/gui/conftest.py) here."""


def _angle_deg(a, b) -> float:
    return math.degrees(2.0 * math.acos(min(1.0, abs(float(np.dot(a, b))))))


def _advance(qtbot, desk, clock, seconds: float, step: float = 0.05) -> None:
    """Move animation time on in frame-sized steps: one loop tick and one paint each."""
    advance_frames(desk, clock, seconds, step)


def _drawn_vs_behaviour(desk, clock, joint: str) -> float:
    """Angle between the joint in the pose handed to the view and in the behaviour alone."""
    drawn = desk.window.view.pose
    assert drawn is not None
    behaviour = desk.clip_player.layer.base.sample(clock.now())
    return _angle_deg(drawn.rotation(joint), behaviour.rotation(joint))


def test_the_panel_lists_the_bundled_characters_clips(manual_desk):
    desk, _ = manual_desk()
    panel = desk.window.clip_panel
    assert panel is not None
    names = [
        panel.clip_list.item(i).data(Qt.ItemDataRole.UserRole)
        for i in range(panel.clip_list.count())
    ]
    assert names == desk.clip_player.names
    assert {"idle", "wave", "nod_small", "head_shake", "shrug", "blink"} <= set(names)
    assert not panel.play_button.isEnabled()  # nothing chosen yet
    assert not panel.stop_button.isEnabled()
    assert panel.state_label.text() == "Behaviour only"


def test_play_changes_the_drawn_pose_stop_returns_and_the_gesture_is_logged(manual_desk, qtbot):
    desk, clock = manual_desk()
    panel = desk.window.clip_panel
    session = desk.window.session_panel
    qtbot.keyClicks(session.participant, "P9")
    qtbot.mouseClick(session.start_button, Qt.MouseButton.LeftButton)
    assert desk.controller.state is DeskState.RUNNING

    _advance(qtbot, desk, clock, 0.2, step=FRAME_S)
    assert _drawn_vs_behaviour(desk, clock, "rightLowerArm") < 1e-6  # the behaviour alone
    panel.select("wave")
    assert panel.play_button.isEnabled()
    qtbot.mouseClick(panel.play_button, Qt.MouseButton.LeftButton)
    assert panel.stop_button.isEnabled() and panel.state_label.text() == "Playing wave"
    _advance(qtbot, desk, clock, WAVE_PEAK_S, step=FRAME_S)
    assert _drawn_vs_behaviour(desk, clock, "rightLowerArm") > 45.0
    # the behaviour still owns the head; its gaze reads the character's root and heading,
    # fed after each frame from the frame's pose, so a second sample differs by rounding
    assert _drawn_vs_behaviour(desk, clock, "head") < 1e-3

    qtbot.mouseClick(panel.stop_button, Qt.MouseButton.LeftButton)
    _advance(qtbot, desk, clock, 0.6, step=FRAME_S)
    assert _drawn_vs_behaviour(desk, clock, "rightLowerArm") < 1e-6
    assert not panel.stop_button.isEnabled() and panel.state_label.text() == "Behaviour only"

    folder = desk.controller.stop_session()
    gestures = load_session(folder).log.of_type("gesture")
    assert len(gestures) == 1
    assert gestures[0].fields["clip"] == "wave" and gestures[0].source.value == "operator"
    assert 0.0 < gestures[0].t
    lines = (folder / "events.jsonl").read_text().splitlines()
    assert any('"type": "gesture"' in line and '"clip": "wave"' in line for line in lines)


def test_a_one_shot_clip_ends_by_itself_and_loop_keeps_it_going(manual_desk, qtbot):
    desk, clock = manual_desk()
    panel = desk.window.clip_panel
    # the frame loop samples the clip layer under the character's secondary stages
    assert isinstance(desk.loop.motion, StagedMotion)
    assert desk.loop.motion.child is desk.clip_player.layer
    wave = next(c for c in desk.clip_player.clips if c.name == "wave")

    panel.select("wave")
    panel.clip_list.itemActivated.emit(panel.clip_list.currentItem())  # double-click / Enter
    assert desk.clip_player.playing == "wave"
    _advance(qtbot, desk, clock, wave.duration_s + 0.5, step=FRAME_S)
    assert desk.clip_player.playing is None
    assert panel.state_label.text() == "Behaviour only" and not panel.stop_button.isEnabled()

    panel.loop_box.click()
    assert panel.loop_box.isChecked() and desk.clip_player.loop
    qtbot.mouseClick(panel.play_button, Qt.MouseButton.LeftButton)
    _advance(qtbot, desk, clock, 2 * wave.duration_s + WAVE_PEAK_S, step=FRAME_S)
    assert desk.clip_player.playing == "wave"
    assert panel.state_label.text() == "Playing wave (loop)"
    assert _drawn_vs_behaviour(desk, clock, "rightLowerArm") > 45.0  # third cycle, mid-wave

    panel.loop_box.click()  # loop off: ends this cycle
    assert not desk.clip_player.loop
    _advance(qtbot, desk, clock, wave.duration_s + 0.5, step=FRAME_S)
    assert desk.clip_player.playing is None


def test_play_without_a_choice_explains_itself(manual_desk):
    desk, _ = manual_desk()
    panel = desk.window.clip_panel
    panel.play_selected()
    assert "Choose a clip" in panel.error_label.text()
    assert desk.clip_player.playing is None


def test_the_framing_menu_switches_between_conversation_and_full_body(manual_desk):
    desk, _ = manual_desk()
    window = desk.window
    conversation = window.view.camera
    figure = window.figure
    assert figure.hips_y < conversation.target[1] < figure.top_y  # looks at the upper body
    assert 1.2 < conversation.eye[1] < 1.6  # about eye height for Ada (1.69 m)
    assert window.framing_actions[Framing.CONVERSATION].isChecked()
    window.framing_actions[Framing.FULL].trigger()
    full = window.view.camera
    assert full.distance_m > 1.5 * conversation.distance_m
    assert full.target[1] < conversation.target[1]
    assert window.framing_actions[Framing.FULL].isChecked()
    window.framing_actions[Framing.CONVERSATION].trigger()
    assert window.view.camera.distance_m == pytest.approx(conversation.distance_m, rel=0.05)


def test_the_participant_window_frames_the_character_for_conversation(manual_desk, qtbot):
    desk, _ = manual_desk()
    desk.window.open_participant_window(0, full_screen=False)
    window = desk.window.participant_window
    qtbot.waitExposed(window)
    camera = window.view.camera
    assert camera.yaw_deg == 0.0
    assert desk.window.figure.hips_y < camera.target[1] < desk.window.figure.top_y
    desk.window.close_participant_window()


def _wait_for_frames(qtbot, view, n=2):
    qtbot.waitUntil(
        lambda: view.failure is not None or view.stats.summary().frames >= n, timeout=30_000
    )
    assert view.failure is None, view.failure


def test_the_desk_shows_a_test_data_model_and_lists_its_own_clips(manual_desk, qtbot, testdata):
    desk, clock = manual_desk(character=testdata / "gltf" / "RiggedFigure.glb")
    assert not [m for m in desk.controller.messages if m.level.value == "error"]
    panel = desk.window.clip_panel
    assert desk.clip_player.names == ["animation_0"]
    assert panel.clip_list.item(0).text().startswith("animation_0")
    _wait_for_frames(qtbot, desk.window.view)
    panel.select("animation_0")
    qtbot.mouseClick(panel.play_button, Qt.MouseButton.LeftButton)
    _advance(qtbot, desk, clock, 0.6)
    drawn = desk.window.view.pose
    # the file's own joints: torso_joint_2 drives "spine", as the rig's shape shows it to be
    assert drawn is not None and "spine" in drawn.joints


def test_a_bare_vrm_runs_the_idle_motion_with_an_empty_clip_list(manual_desk, qtbot, testdata):
    desk, _ = manual_desk(character=testdata / "vrm" / "vrm1" / "basic_armature_vrm1.vrm")
    assert not [m for m in desk.controller.messages if m.level.value == "error"]
    assert desk.clip_player.names == []
    assert not desk.window.clip_panel.clip_list.isEnabled()
    assert desk.clip_player.layer.base.name == "idle"
    _wait_for_frames(qtbot, desk.window.view)
