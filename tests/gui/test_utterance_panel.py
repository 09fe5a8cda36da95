"""The utterance panel and the Say field, driven as the wizard would: clicks and keys (pytest-qt).

Each desk runs on a manual animation clock with a hand-stepped null audio backend on the same
clock, so every "callback" and every frame happens when the test says and the log's times can
be checked exactly; the synthesizer is a fake that speaks at once (on the worker thread).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication

from tests.behaviour.library_files import write_library, write_track, write_wav
from tests.gui.conftest import WHEN, close_desks
from tests.gui.frames import tick_and_paint
from woz_app.audio import AudioEngine, NullBackend
from woz_app.control import DeskState
from woz_app.lipsync import TrackPhone, TrackWord
from woz_app.session import ManualClock, load_session
from woz_app.speech import Speech

pytestmark = [pytest.mark.gui, pytest.mark.gl, pytest.mark.audio]

RATE = 48_000
BLOCK = 480  # 10 ms
LATENCY_S = 0.005
STEP = BLOCK / RATE
FRAME_S = 0.1
"""A frame is drawn every 100 ms of the manual clock (software GL draws slowly)."""


class FakeVoice:
    """A synthesizer that says anything as a 120 Hz buzz with one ``AA`` per word."""

    name = "fake:voice"

    def __init__(self) -> None:
        self.texts: list[str] = []

    def synthesize(self, text: str) -> Speech:
        self.texts.append(text)
        words = text.split()
        rate, per_word = 16_000, 0.25
        n = int(rate * per_word * len(words))
        samples = (np.sin(np.arange(n) * 2 * np.pi * 120 / rate) * 6000).astype(np.int16)
        return Speech(
            samples=samples,
            sample_rate_hz=rate,
            text=text,
            words=tuple(
                TrackWord(w, k * per_word, (k + 0.9) * per_word) for k, w in enumerate(words)
            ),
            phones=tuple(
                TrackPhone("AA", k * per_word + 0.02, (k + 0.85) * per_word)
                for k in range(len(words))
            ),
            synthesizer=self.name,
            synth_s=0.0,
        )

    def close(self) -> None:
        pass


@dataclass
class Rig:
    desk: object
    clock: ManualClock
    session_clock: ManualClock
    backend: NullBackend
    voice: FakeVoice
    qtbot: object

    @property
    def panel(self):
        return self.desk.window.utterance_panel

    @property
    def controller(self):
        return self.desk.utterances.controller

    def advance(self, seconds: float, frame_s: float = FRAME_S) -> None:
        """Audio callbacks every 10 ms and a frame every ``frame_s``, on one clock."""
        per_frame = max(1, round(frame_s / STEP))
        for _ in range(max(1, round(seconds / (per_frame * STEP)))):
            for _ in range(per_frame):
                self.backend.step()
                self.clock.advance(STEP)
                self.session_clock.advance(STEP)
            tick_and_paint(self.desk)  # one tick and one paint at the frame's time

    def key(self, key, modifier=Qt.KeyboardModifier.NoModifier, widget=None) -> None:
        """A key press where the keyboard focus is (the desk window by default)."""
        target = widget or QApplication.focusWidget() or self.desk.window
        self.qtbot.keyClick(target, key, modifier)

    def start_session(self, participant: str = "P1") -> None:
        session = self.desk.window.session_panel
        self.qtbot.keyClicks(session.participant, participant)
        self.qtbot.mouseClick(session.start_button, Qt.MouseButton.LeftButton)
        assert self.desk.controller.state is DeskState.RUNNING

    def events(self, kind: str | None = None):
        folder = self.desk.controller.stop_session()
        log = load_session(folder).log
        return log.of_type(kind) if kind else list(log)


@pytest.fixture
def rig_desk(qtbot, tmp_path):
    """Build desks on a manual clock with a stepped null backend; close them after the test."""
    from woz_app.app import DeskOptions, build_desk

    rigs = []

    def make(**options) -> Rig:
        options.setdefault("sessions_dir", tmp_path / "sessions")
        clock = ManualClock()
        clock.start()
        session_clock = ManualClock()
        backend = NullBackend(RATE, 2, BLOCK, latency_s=LATENCY_S, threaded=False)
        engine = AudioEngine(backend, now=clock.now).start()
        voice = FakeVoice()
        desk = build_desk(
            DeskOptions(**options),
            wall_clock=lambda: WHEN,
            animation_clock=clock,
            session_clock=session_clock,
            audio_engine=engine,
            synthesizer=lambda: voice,
        )
        rig = Rig(desk, clock, session_clock, backend, voice, qtbot)
        rigs.append(rig)
        desk.window.resize(1000, 700)
        desk.window.show()
        qtbot.waitExposed(desk.window)
        desk.window.activateWindow()
        qtbot.waitUntil(lambda: QApplication.activeWindow() is desk.window, timeout=5_000)
        desk.loop.start()
        return rig

    yield make
    close_desks([rig.desk for rig in rigs])


def _small_library(folder, *, broken: bool = False):
    """Two utterances; with ``broken`` the second one's audio is missing."""
    write_wav(folder / "audio" / "hi.wav", seconds=0.4)
    write_track(folder / "visemes" / "hi.json", duration=0.4)
    if not broken:
        write_wav(folder / "audio" / "no.wav", seconds=0.3)
    write_track(folder / "visemes" / "no.json", duration=0.3)
    return write_library(
        folder,
        """
[[utterance]]
id = "hi"
text = "Hi"
hotkey = "F1"

[[utterance]]
id = "no"
text = "No"
category = "Answers"
hotkey = "F2"
""",
    )


# ------------------------------------------------------------------------------ the library


def test_the_panel_groups_the_demo_library_by_category_with_its_hotkeys(rig_desk):
    rig = rig_desk()
    panel = rig.panel
    library = rig.desk.utterances.library
    assert library is not None and len(panel.buttons) == 32
    titles = [box.title() for box in panel._groups.values()]
    assert titles == list(library.categories)
    hello = panel.buttons["greet_hello"]
    assert hello.text().startswith("F1  Hello!") and hello.isEnabled()
    assert "Hotkey: F1" in hello.toolTip()
    assert set(panel.shortcuts) == {u.id for u in library.utterances}  # every key is free
    assert panel.unbound == {}
    config = rig.desk.controller.config
    assert config.utterances is not None and config.utterances.name == "demo"


def test_a_click_plays_the_utterance_moves_the_lips_and_logs_each_step(rig_desk, qtbot):
    rig = rig_desk()
    rig.start_session()
    rig.advance(0.05)
    t_press = rig.clock.now()
    qtbot.mouseClick(rig.panel.buttons["greet_hello"], Qt.MouseButton.LeftButton)
    rig.advance(0.6)
    playing = rig.controller.now_playing
    assert playing is not None and playing.id == "greet_hello"
    assert "greet_hello" in rig.panel.playing_label.text() and rig.panel.progress.value() > 0
    drawn = rig.desk.window.view.pose
    mouth = rig.desk.utterances.layer.visemes.morphs
    assert drawn is not None and max(drawn.weight(m) for m in mouth) > 0.05
    assert drawn.weight("happy") > 0.3  # the expression (0.7, attack 0.3 s)
    rig.advance(2.5)
    assert rig.controller.now_playing is None
    assert rig.panel.playing_label.text() == "Nothing playing"
    events = rig.events()
    kinds = [e.type for e in events if e.type.startswith(("utterance", "gesture", "expression"))]
    assert kinds[:2] == ["utterance_trigger", "utterance_start"]
    assert {"gesture", "expression", "utterance_end"} <= set(kinds)
    trigger = next(e for e in events if e.type == "utterance_trigger")
    start = next(e for e in events if e.type == "utterance_start")
    end = next(e for e in events if e.type == "utterance_end")
    assert trigger.fields["id"] == "greet_hello" and trigger.source.value == "operator"
    # the session clock and the animation clock differ by the time the session started
    offset = trigger.t - t_press
    heard = start.t - offset - t_press
    assert heard == pytest.approx(LATENCY_S, abs=1e-9)  # the next callback, plus the latency
    assert start.fields["latency_ms"] == pytest.approx(heard * 1e3, abs=0.5)
    assert end.fields["reason"] == "finished"
    assert end.t - start.t == pytest.approx(end.fields["played_s"], abs=STEP)
    gesture = next(e for e in events if e.type == "gesture")
    assert gesture.fields == {"clip": "wave", "utterance": "greet_hello"}


def test_a_hotkey_plays_its_utterance(rig_desk):
    rig = rig_desk()
    rig.start_session()
    rig.key(Qt.Key.Key_F5)
    rig.key(Qt.Key.Key_1, Qt.KeyboardModifier.ControlModifier)  # interrupts: bc_mm_hm
    rig.key(Qt.Key.Key_F1, Qt.KeyboardModifier.ShiftModifier)  # interrupts: close_questions
    rig.advance(0.1)
    assert rig.controller.now_playing.id == "close_questions"
    ids = [e.fields["id"] for e in rig.events("utterance_trigger")]
    assert ids == ["day_how", "bc_mm_hm", "close_questions"]


def test_plain_letter_hotkeys_are_not_taken_from_a_text_field(rig_desk, tmp_path, qtbot):
    folder = tmp_path / "lib"
    write_wav(folder / "audio" / "a.wav", seconds=0.3)
    write_track(folder / "visemes" / "a.json", duration=0.3)
    write_library(folder, '[[utterance]]\nid = "a"\ntext = "Ah"\nhotkey = "A"\n')
    rig = rig_desk(utterances=folder)
    for field in (rig.panel.filter, rig.panel.say_field.text):
        field.setFocus()
        rig.key(Qt.Key.Key_A)
        assert field.text() == "a"
        field.clear()
    rig.advance(0.03)
    assert rig.controller.now_playing is None
    rig.desk.window.view.setFocus()
    rig.key(Qt.Key.Key_A, widget=rig.desk.window.view)
    rig.advance(0.03)
    assert rig.controller.now_playing is not None


# ------------------------------------------------------------------------------ modes


def test_interrupt_mode_replaces_the_playing_utterance(rig_desk, qtbot):
    rig = rig_desk()
    rig.start_session()
    assert not rig.panel.queue_box.isChecked()
    qtbot.mouseClick(rig.panel.buttons["greet_name"], Qt.MouseButton.LeftButton)
    rig.advance(0.5)
    qtbot.mouseClick(rig.panel.buttons["bc_okay"], Qt.MouseButton.LeftButton)
    rig.advance(1.5)
    interrupt = rig.events("utterance_interrupt")
    assert len(interrupt) == 1
    assert interrupt[0].fields["id"] == "greet_name" and interrupt[0].fields["by"] == "bc_okay"
    assert 0.4 < interrupt[0].fields["played_s"] < 0.55


def test_queue_mode_plays_in_turn_and_shows_the_queue(rig_desk, qtbot):
    rig = rig_desk()
    rig.start_session()
    rig.key(Qt.Key.Key_K, Qt.KeyboardModifier.ControlModifier)
    assert rig.panel.queue_box.isChecked()
    for cue in ("bc_okay", "bc_yeah", "bc_wow"):
        qtbot.mouseClick(rig.panel.buttons[cue], Qt.MouseButton.LeftButton)
    queue = [rig.panel.queue_list.item(i).text() for i in range(rig.panel.queue_list.count())]
    assert [q.split(":")[0] for q in queue] == ["bc_yeah", "bc_wow"]
    rig.advance(3.0)
    assert rig.panel.queue_list.count() == 0
    starts = rig.events("utterance_start")
    assert [e.fields["id"] for e in starts] == ["bc_okay", "bc_yeah", "bc_wow"]


def test_stop_and_panic(rig_desk, qtbot):
    rig = rig_desk()
    rig.start_session()
    assert not rig.panel.stop_button.isEnabled()
    rig.panel.queue_box.click()
    qtbot.mouseClick(rig.panel.buttons["greet_name"], Qt.MouseButton.LeftButton)
    qtbot.mouseClick(rig.panel.buttons["bc_okay"], Qt.MouseButton.LeftButton)
    rig.advance(0.3)
    assert rig.panel.stop_button.isEnabled()
    qtbot.mouseClick(rig.panel.stop_button, Qt.MouseButton.LeftButton)
    rig.advance(0.3)
    assert rig.controller.now_playing is None and rig.controller.queue == ()
    rig.key(Qt.Key.Key_F2)
    rig.advance(0.3)
    rig.desk.clip_player.play("wave")
    rig.key(Qt.Key.Key_Escape)
    assert rig.desk.clip_player.playing is None  # panic stops the operator's clip too
    rig.advance(0.3)
    assert rig.controller.now_playing is None
    by = [(e.fields["id"], e.fields["by"]) for e in rig.events("utterance_interrupt")]
    assert by == [("bc_okay", "stop"), ("greet_name", "stop"), ("greet_name", "panic")]
    # (the log order: the queued one is dropped first, then the playing one)


def test_the_stop_key_and_the_panic_button(rig_desk, qtbot):
    rig = rig_desk()
    rig.start_session()
    rig.key(Qt.Key.Key_F4)
    rig.advance(0.2)
    rig.key(Qt.Key.Key_Period, Qt.KeyboardModifier.ControlModifier)
    rig.advance(0.2)
    rig.key(Qt.Key.Key_F4)
    rig.advance(0.2)
    qtbot.mouseClick(rig.panel.panic_button, Qt.MouseButton.LeftButton)
    rig.advance(0.2)
    ends = [e.fields["reason"] for e in rig.events("utterance_end")]
    assert ends == ["interrupted", "panic"]


# ------------------------------------------------------------------------------ disabled, filter


def test_a_disabled_button_says_why(rig_desk, tmp_path):
    rig = rig_desk(utterances=_small_library(tmp_path / "lib", broken=True))
    panel = rig.panel
    assert panel.buttons["hi"].isEnabled()
    no = panel.buttons["no"]
    assert not no.isEnabled() and no.text().startswith("⚠ F2")
    assert "Cannot play: audio" in no.toolTip() and "no.wav" in no.toolTip()
    rig.start_session()
    rig.key(Qt.Key.Key_F2)
    assert "cannot play" in panel.error_label.text()
    assert any("cannot play" in m.text for m in rig.desk.controller.messages)
    assert rig.events("utterance_trigger") == []


def test_the_filter_narrows_the_buttons_and_enter_plays_the_first(rig_desk, qtbot):
    rig = rig_desk()
    rig.start_session()
    rig.key(Qt.Key.Key_F, Qt.KeyboardModifier.ControlModifier)
    assert QApplication.focusWidget() is rig.panel.filter
    qtbot.keyClicks(rig.panel.filter, "sorry")
    visible = [i for i, b in rig.panel.buttons.items() if not b.isHidden()]
    assert visible == ["emp_sorry"]
    assert [c for c, box in rig.panel._groups.items() if not box.isHidden()] == ["Empathy"]
    rig.key(Qt.Key.Key_Return, widget=rig.panel.filter)
    rig.advance(0.05)
    qtbot.keyClicks(rig.panel.filter, "zzz")
    rig.key(Qt.Key.Key_Return, widget=rig.panel.filter)
    assert "No utterance matches" in rig.panel.error_label.text()
    rig.panel.filter.clear()
    assert all(not b.isHidden() for b in rig.panel.buttons.values())
    assert [e.fields["id"] for e in rig.events("utterance_trigger")] == ["emp_sorry"]


# ------------------------------------------------------------------------------ free text


def test_free_text_is_spoken_with_the_synthesizers_own_lips(rig_desk, qtbot):
    rig = rig_desk()
    rig.start_session()
    say = rig.panel.say_field
    rig.key(Qt.Key.Key_L, Qt.KeyboardModifier.ControlModifier)
    assert QApplication.focusWidget() is say.text
    assert rig.desk.utterances.speech.wait_ready(10.0)
    qtbot.keyClicks(say.text, "How are you feeling")
    rig.key(Qt.Key.Key_Return, widget=say.text)
    assert say.text.text() == ""
    qtbot.waitUntil(lambda: rig.voice.texts == ["How are you feeling"], timeout=10_000)
    qtbot.waitUntil(lambda: rig.controller.now_playing is not None, timeout=10_000)
    rig.advance(0.3)
    playing = rig.controller.now_playing
    assert playing is not None and playing.free_text and playing.id == "say-1"
    drawn = rig.desk.window.view.pose
    assert drawn.weight("aa") > 0.5  # AA, from the fake synthesizer's phones
    rig.advance(1.2)
    events = rig.events()
    trigger = next(e for e in events if e.type == "utterance_trigger")
    assert trigger.fields["text"] == "How are you feeling" and trigger.fields["free_text"]
    start = next(e for e in events if e.type == "utterance_start")
    assert start.fields["id"] == "say-1" and start.fields["text"] == "How are you feeling"
    assert next(e for e in events if e.type == "utterance_end").fields["reason"] == "finished"


def test_an_empty_sentence_is_refused_with_a_message(rig_desk):
    rig = rig_desk()
    say = rig.panel.say_field
    say.text.setFocus()
    rig.key(Qt.Key.Key_Return, widget=say.text)
    assert "Type something" in say.error_label.text()


# ------------------------------------------------------------------------------ keyboard only


def test_a_whole_conversation_with_the_keyboard_alone(rig_desk, qtbot):
    """Start a session, greet, ask, backchannel, say something typed, close, stop, panic."""
    rig = rig_desk()
    window = rig.desk.window
    session = window.session_panel
    session.participant.setFocus()
    for ch in "P42":
        rig.key(getattr(Qt.Key, f"Key_{ch}"), widget=session.participant)
    start = session.start_button
    for _ in range(12):  # Tab to the Start button, then Space
        if QApplication.focusWidget() is start:
            break
        rig.key(Qt.Key.Key_Tab)
    assert QApplication.focusWidget() is start
    rig.key(Qt.Key.Key_Space, widget=start)
    assert rig.desk.controller.state is DeskState.RUNNING
    window.view.setFocus()
    for key, modifier, seconds in (
        (Qt.Key.Key_F1, Qt.KeyboardModifier.NoModifier, 2.0),  # greet_hello
        (Qt.Key.Key_F5, Qt.KeyboardModifier.NoModifier, 1.9),  # day_how
        (Qt.Key.Key_2, Qt.KeyboardModifier.ControlModifier, 0.8),  # bc_i_see
    ):
        rig.key(key, modifier)
        rig.advance(seconds)
    rig.key(Qt.Key.Key_L, Qt.KeyboardModifier.ControlModifier)
    assert rig.desk.utterances.speech.wait_ready(10.0)
    for ch in "Nice":
        rig.key(getattr(Qt.Key, f"Key_{ch.upper()}"))
    rig.key(Qt.Key.Key_Return)
    qtbot.waitUntil(lambda: rig.controller.now_playing is not None, timeout=10_000)
    rig.advance(0.5)
    window.view.setFocus()
    rig.key(Qt.Key.Key_F3, Qt.KeyboardModifier.ShiftModifier)  # close_goodbye
    rig.advance(0.5)
    rig.key(Qt.Key.Key_Escape)
    rig.advance(0.3)
    ids = [e.fields["id"] for e in rig.events("utterance_trigger")]
    assert ids == ["greet_hello", "day_how", "bc_i_see", "say-1", "close_goodbye"]


def test_a_character_without_the_librarys_gestures_still_speaks(rig_desk, testdata):
    rig = rig_desk(character=testdata / "vrm" / "vrm1" / "basic_armature_vrm1.vrm")
    hello = rig.panel.buttons["greet_hello"]
    assert hello.isEnabled()
    assert "Note: utterance 'greet_hello': the character has no clip 'wave'" in hello.toolTip()
    told = [m.text for m in rig.desk.controller.messages if "play without" in m.text]
    assert len(told) == 1
    rig.key(Qt.Key.Key_F1)
    rig.advance(0.3)
    assert rig.controller.now_playing is not None


def test_a_hotkey_that_is_a_desk_key_is_not_bound_and_its_tooltip_says_why(rig_desk, tmp_path):
    folder = tmp_path / "lib"
    write_library(
        folder,
        '[[utterance]]\nid = "a"\ntext = "Ah"\nhotkey = "Ctrl+M"\n'
        '[[utterance]]\nid = "b"\ntext = "Be"\nhotkey = "F2"\n',
    )
    panel = rig_desk(utterances=folder).panel
    assert set(panel.shortcuts) == {"b"}
    # Ctrl+M is the desk's marker key: not bound, and the tooltip says so
    assert "the desk's key for the marker field" in panel.unbound["a"]
    assert "not bound" in panel.buttons["a"].toolTip()
