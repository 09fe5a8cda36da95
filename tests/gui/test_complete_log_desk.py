"""A live desk session's log is complete (issue 14): ``character_state`` at exact ticks of
the session clock whatever the frame rate, each the pose the tree gave at that tick; the clip
panel's start, loop, stop and end; blinks; the seed used; every file read, hashed."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication

from woz_app.control import SessionForm
from woz_app.control.character_state import character_state
from woz_app.session import file_sha256, load_session

pytestmark = [pytest.mark.gui, pytest.mark.gl]

DESK_OPTIONS = {"microphone": "off"}
"""The simulated tracker and no microphone."""

REPO = Path(__file__).resolve().parents[2]
ADA = REPO / "characters" / "ada"
STEPS = (0.037, 0.13, 0.05, 0.21, 0.011, 0.16, 0.083)
"""Irregular frame intervals (s): 5–90 fps, a mean of about 0.1 s."""


class _Recorder:
    """Stands in for the frame loop's motion: samples it and keeps each time's state."""

    def __init__(self, motion) -> None:
        self.motion = motion
        self.states: dict[float, dict] = {}
        self.times: list[float] = []

    def sample(self, t: float):
        pose = self.motion.sample(t)
        self.times.append(t)
        self.states[t] = character_state(0.0, pose).fields  # the fields do not depend on t
        return pose


def _frames(desk, clock, seconds: float, steps, frames: list[float]) -> None:
    """Tick the loop once per irregular step (the timer paused), painting each frame."""
    loop = desk.loop
    loop.stop()
    try:
        elapsed = 0.0
        while elapsed < seconds:
            dt = next(steps)
            clock.advance(dt)
            frames.append(clock.now())
            elapsed += dt
            ticks = loop.ticks
            loop.tick()
            assert loop.ticks == ticks + 1, [m.text for m in desk.controller.messages]
            QApplication.processEvents()
    finally:
        loop.start()


def test_a_live_session_logs_exact_ticks_clip_events_blinks_seed_and_files(manual_desk, qtbot):
    desk, clock = manual_desk()
    recorder = _Recorder(desk.loop.motion)
    desk.loop.motion = recorder
    steps = itertools.cycle(STEPS)
    frames: list[float] = []
    panel = desk.window.clip_panel
    short = min(desk.clip_player.clips, key=lambda c: c.duration_s)
    assert short.duration_s < 2.0

    folder = desk.controller.start_session(SessionForm(participant="P14")).folder
    desk.living.runtime.set_parameter("blink.rate_per_min", 40.0)
    _frames(desk, clock, 0.4, steps, frames)
    panel.select("wave")
    qtbot.mouseClick(panel.play_button, Qt.MouseButton.LeftButton)
    panel.loop_box.click()  # Loop on while it plays
    _frames(desk, clock, 0.5, steps, frames)
    qtbot.mouseClick(panel.stop_button, Qt.MouseButton.LeftButton)
    panel.loop_box.click()  # Loop off, nothing playing
    panel.select(short.name)
    qtbot.mouseClick(panel.play_button, Qt.MouseButton.LeftButton)
    _frames(desk, clock, short.duration_s + 0.4, steps, frames)
    assert desk.clip_player.playing is None  # the one-shot ended by itself
    origin = desk.loop.state_ticks.origin
    end = clock.now()
    desk.controller.stop_session()

    log = load_session(folder).log
    # character_state: ticks exactly 0.1 s apart, each the tree's pose at origin + k/10
    states = log.of_type("character_state")
    assert len(states) == int((end - origin) * 10 + 1e-9) + 1  # every tick up to the last frame
    for k, state in enumerate(states):
        assert state.t == pytest.approx(k / 10, abs=1e-9)
        near = [t for t in recorder.states if abs(t - (origin + k / 10)) <= 1e-9]
        assert near, f"tick {k} was not sampled at its own time"
        assert state.fields == recorder.states[near[0]]
    assert recorder.times == sorted(recorder.times)  # the tree only went forward
    between = [
        k for k in range(len(states)) if min(abs(f - origin - k / 10) for f in frames) > 1e-6
    ]
    assert len(between) > len(states) // 2  # most ticks fell between frames: sampled there
    # the clip panel: what the operator did and how it ended
    clips = [(e.type, e.fields) for e in log.events if e.type.startswith("clip_")]
    assert clips == [
        ("clip_start", {"clip": "wave", "loop": False}),
        ("clip_loop", {"loop": True, "clip": "wave"}),
        ("clip_stop", {"clip": "wave"}),
        ("clip_loop", {"loop": False, "clip": None}),
        ("clip_start", {"clip": short.name, "loop": False}),
        ("clip_end", {"clip": short.name}),
    ]
    assert [e.fields["clip"] for e in log.of_type("gesture")] == ["wave", short.name]
    # the behaviours' blinks, as decided
    blinks = log.of_type("blink")
    assert blinks and all(b.source.value == "auto" and "double" in b.fields for b in blinks)

    meta = json.loads((folder / "session.json").read_text())
    assert meta["seed"] == 7  # Ada's behaviour.xml says seed="7"
    roles: dict[str, list[Path]] = {}
    for entry in meta["files"]:
        assert entry["sha256"] == file_sha256(Path(entry["path"])), entry
        roles.setdefault(entry["role"], []).append(Path(entry["path"]).resolve())
    assert roles["character"] == [(ADA / "character.toml").resolve()]
    assert roles["model"] == [(ADA / "ada.glb").resolve()]
    assert roles["behaviour"] == [(ADA / "behaviour.xml").resolve()]
    assert (ADA / "clips" / "wave.clip.json").resolve() in roles["clip"]
    assert roles["utterance_audio"] and roles["utterance_track"]
