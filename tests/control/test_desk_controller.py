from __future__ import annotations

from datetime import datetime

import pytest

from woz_app.control import (
    DeskConfig,
    DeskController,
    DeskInputError,
    DeskState,
    DeskStateError,
    Level,
    SessionForm,
)
from woz_app.session import ManualClock, SessionFileError, load_session

WHEN = datetime(2026, 12, 13, 14, 0, 0)


@pytest.fixture
def make_desk(tmp_path):
    desks: list[DeskController] = []

    def make(sessions_dir=None, **config) -> tuple[DeskController, ManualClock]:
        clock = ManualClock(wall_time_s=1_765_000_000.0)
        cfg = DeskConfig(sessions_dir or tmp_path / "sessions", app_version="0.1.0", **config)
        desk = DeskController(cfg, clock, lambda: WHEN)
        desks.append(desk)
        return desk, clock

    yield make
    for desk in desks:
        desk.shutdown()


def test_a_session_logs_start_markers_parameters_and_stop(make_desk):
    desk, clock = make_desk(seed=3)
    states = []
    desk.add_state_listener(states.append)
    session = desk.start_session(SessionForm(" P01 ", "A", "op", "first run"))
    assert desk.state is DeskState.RUNNING and not desk.can_start and desk.can_stop
    clock.advance(2.0)
    desk.add_marker("  participant laughs ")
    clock.advance(1.0)
    desk.set_parameter("gaze_rate", 0.5)
    clock.advance(1.0)
    folder = desk.stop_session()
    assert folder == session.folder and states == [DeskState.RUNNING, DeskState.IDLE]
    loaded = load_session(folder)
    assert folder.name == "20261213-140000_P01"
    assert loaded.metadata["participant"] == "P01" and loaded.metadata["condition"] == "A"
    assert loaded.metadata["seed"] == 3 and loaded.metadata["clock_epoch"] == 1_765_000_000.0
    assert [(e.t, e.type, e.source.value) for e in loaded.events] == [
        (0.0, "session_start", "system"),
        (2.0, "marker", "operator"),
        (3.0, "parameter", "operator"),
        (4.0, "session_end", "system"),
    ]
    assert loaded.events[1].fields == {"text": "participant laughs"}


@pytest.mark.parametrize("participant", ["", "   ", "///"])
def test_starting_without_a_usable_participant_id_is_refused(make_desk, participant):
    desk, _ = make_desk()
    with pytest.raises(DeskInputError, match="participant ID"):
        desk.start_session(SessionForm(participant=participant))
    assert desk.state is DeskState.IDLE


def test_unwritable_sessions_folder_is_a_clear_error(make_desk, tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    desk, _ = make_desk(sessions_dir=blocker)
    with pytest.raises(SessionFileError, match="cannot create"):
        desk.start_session(SessionForm(participant="P1"))
    assert desk.state is DeskState.IDLE


def test_commands_that_need_a_session(make_desk):
    desk, _ = make_desk()
    for command in (
        lambda: desk.add_marker("x"),
        desk.stop_session,
        lambda: desk.set_parameter("a", 1),
    ):
        with pytest.raises(DeskStateError, match="Start a session"):
            command()
    desk.start_session(SessionForm(participant="P1"))
    with pytest.raises(DeskStateError, match="already running"):
        desk.start_session(SessionForm(participant="P2"))


def test_reported_errors_are_shown_and_logged_without_stopping_the_session(make_desk):
    desk, clock = make_desk()
    shown = []
    desk.add_listener(shown.append)
    idle_message = desk.report(Level.ERROR, "GL context lost", "render")
    assert idle_message.t is None
    desk.start_session(SessionForm(participant="P1"))
    clock.advance(1.5)
    desk.report(Level.ERROR, "frame failed: boom", "frame")
    desk.report(Level.WARNING, "slow frame", "frame")
    assert desk.state is DeskState.RUNNING
    folder = desk.stop_session()
    events = load_session(folder).events
    assert [
        (e.type, e.t, e.fields["message"]) for e in events if e.type in ("error", "warning")
    ] == [("error", 1.5, "frame failed: boom"), ("warning", 1.5, "slow frame")]
    assert [m.level for m in shown][:2] == [Level.ERROR, Level.INFO]
    assert list(desk.messages) == shown


def test_files_in_use_are_hashed_into_session_json(make_desk, tmp_path):
    behaviour = tmp_path / "b.xml"
    behaviour.write_text("<Behaviour version='1'/>")
    desk, _ = make_desk(behaviour=behaviour, git_revision="deadbeef")
    folder = desk.start_session(SessionForm(participant="P1")).folder
    desk.stop_session()
    meta = load_session(folder).metadata
    assert meta["behaviour"]["path"] == str(behaviour) and len(meta["behaviour"]["sha256"]) == 64
    assert meta["git_revision"] == "deadbeef" and meta["character"] is None


def test_a_failing_writer_is_reported_once_and_the_session_stays_up(make_desk, tmp_path):
    desk, _ = make_desk()
    session = desk.start_session(SessionForm(participant="P1"))
    session.writer._failure = OSError(28, "No space left on device")  # simulate the thread's fault
    desk.poll()
    desk.poll()
    errors = [m for m in desk.messages if m.level is Level.ERROR]
    assert len(errors) == 1 and "cannot be written" in errors[0].text
    desk.add_marker("still works from the operator's view")
    assert desk.state is DeskState.RUNNING
    desk.stop_session()
    assert desk.state is DeskState.IDLE


def test_desk_settings_are_logged_only_during_a_session(make_desk):
    desk, clock = make_desk()
    assert desk.note_setting("participant_window", "open") is None
    desk.start_session(SessionForm(participant="P1"))
    clock.advance(0.5)
    event = desk.note_setting("participant_window", "open on screen 2")
    assert event is not None and event.t == 0.5 and event.fields["name"] == "participant_window"
    folder = desk.stop_session()
    assert [e.type for e in load_session(folder).events].count("parameter") == 1


def test_character_state_is_logged_at_the_tick_time_given_during_a_session(make_desk):
    from woz_app.motion import Pose

    desk, clock = make_desk()
    assert desk.log_character_state(0.0, Pose.neutral()) is None  # no session: nothing
    desk.start_session(SessionForm(participant="P1"))
    clock.advance(0.37)  # the frame loop hands the exact ticks k/10, whatever the frame time
    for k in range(3):
        desk.log_character_state(k / 10, Pose.neutral())
    folder = desk.stop_session()
    states = load_session(folder).log.of_type("character_state")
    assert [s.t for s in states] == [0.0, 0.1, 0.2]
    assert states[0].fields["gaze"] == [0.0, 0.0, 1.0]
