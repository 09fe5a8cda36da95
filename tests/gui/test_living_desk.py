"""The living character on the desk: the Floor, Behaviours, Inputs and Events docks wired to
the runtime, its inputs and the session log (issue 11)."""

from __future__ import annotations

import pytest

from tests.gui.frames import FRAME_S, advance_frames
from woz_app.control import SessionForm
from woz_app.session import read_events

pytestmark = [pytest.mark.gui, pytest.mark.gl]


DESK_WINDOW_SIZE = (1200, 800)
"""The window size of the ``manual_desk`` fixture (tests/gui/conftest.py) here."""

DESK_OPTIONS = {"microphone": "off"}
"""The simulated tracker and no microphone."""


@pytest.fixture
def living_desk(manual_desk):
    """A desk on a hand-moved clock (tests/gui/conftest.py's ``manual_desk``)."""
    return manual_desk


def _advance(qtbot, desk, clock, seconds: float, step: float = 0.05) -> None:
    """Move animation time on in frame-sized steps: one loop tick and one paint each."""
    advance_frames(desk, clock, seconds, step)


def _events(folder):
    return read_events(folder / "events.jsonl").events


def test_the_desk_docks_the_living_panels(living_desk):
    desk, _ = living_desk()
    assert set(desk.window.docks) == {"Floor", "Behaviours", "Inputs", "Events"}
    runtime = desk.living.runtime
    names = {p.name for p in runtime.parameters()}
    for name in (
        "proxemics.target_distance",
        "blink.rate_per_min",
        "nod.probability",
        "gaze.mutual_share_listening",
        "posture.enabled",
        "smile.enabled",
    ):
        assert name in names
    assert {"nod_yes", "shake_no"} <= set(runtime.events)
    # Ada's file holds its own <Utterances> layer: the desk plays utterances through it
    from woz_app.behaviour.utterance_tag import find_utterance_layer

    assert find_utterance_layer(desk.loop.motion) is desk.utterances.layer
    assert desk.utterances.motion is not desk.utterances.layer


def test_dragging_the_participant_close_makes_the_character_step_back(living_desk, qtbot):
    desk, clock = living_desk()
    folder = desk.controller.start_session(SessionForm(participant="P01")).folder
    floor = desk.window.docks["Floor"]
    floor.view._on_drag(0.0, 1.2)  # what a mouse drag calls
    _advance(qtbot, desk, clock, 1.0, step=FRAME_S)
    assert desk.living.runtime.participant_present
    floor.view._on_drag(0.0, 0.55)  # steps in far too close
    _advance(qtbot, desk, clock, 6.0, step=FRAME_S)
    desk.controller.stop_session()
    steps = [e for e in _events(folder) if e.type == "proxemic_step"]
    assert steps and steps[0].fields["direction"] == "back"
    assert steps[0].source.value == "auto"
    tracker = (folder / "tracker.tsv").read_text().splitlines()
    assert tracker[0].split("\t")[:4] == ["t", "x", "y", "z"]
    assert len(tracker) > 20
    assert desk.living.runtime.character_root[2] < -0.2  # she stepped back (−Z)


def test_behaviour_panel_switch_and_event_button_are_logged(living_desk, qtbot):
    desk, clock = living_desk()
    folder = desk.controller.start_session(SessionForm(participant="P02")).folder
    panel = desk.window.docks["Behaviours"]
    panel.switches["blink.enabled"].setChecked(False)
    assert desk.living.runtime.behaviours["blink"].enabled is False
    events = desk.window.docks["Events"]
    events.send("nod_yes")
    floor = desk.window.docks["Floor"]
    floor.speaks.setChecked(True)
    _advance(qtbot, desk, clock, 0.5)
    floor.speaks.setChecked(False)
    _advance(qtbot, desk, clock, 0.5)
    desk.controller.stop_session()
    log = _events(folder)
    params = [e.fields for e in log if e.type == "parameter"]
    assert {"name": "blink.enabled", "value": 0.0} in params
    assert any(e.type == "event" and e.fields["name"] == "nod_yes" for e in log)
    speaking = [e.fields["speaking"] for e in log if e.type == "participant_speaking"]
    assert speaking == [True, False]


def test_a_bad_tracker_is_reported_and_the_desk_still_starts(living_desk):
    desk, _ = living_desk(tracker="serial:/dev/ttyUSB0")
    texts = [m.text for m in desk.controller.messages]
    assert any("tracker cannot be opened" in t and "expected simulated" in t for t in texts)
    assert desk.living.tracker is None
    with pytest.raises(Exception, match="--tracker simulated"):
        desk.living.drag(0.0, 1.0)
