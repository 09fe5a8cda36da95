from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path

import pytest

from woz_app.session import (
    EventLogWriter,
    FileRef,
    ManualClock,
    Session,
    SessionFileError,
    SessionLogError,
    SessionMetadata,
    SessionStateError,
    file_sha256,
    load_session,
    marker,
    parameter,
    read_events,
)

WHEN = datetime(2026, 12, 13, 10, 0, 0)


@pytest.fixture
def make_session(tmp_path):
    opened: list[Session] = []

    def make(**meta) -> tuple[Session, ManualClock]:
        clock = ManualClock(wall_time_s=1_800_000_000.25)
        meta.setdefault("participant", "P01")
        s = Session.open(tmp_path / "sessions", SessionMetadata(**meta), clock, WHEN)
        opened.append(s)
        return s, clock

    yield make
    for s in opened:
        if not s.closed:
            s.close(reason="test teardown")


def test_session_writes_metadata_and_events(make_session, tmp_path):
    behaviour = tmp_path / "behaviour.xml"
    behaviour.write_text("<Behaviour version='1'/>")
    s, clock = make_session(
        condition="A",
        operator="op",
        notes="n",
        app_version="0.1.0",
        git_revision="abc123",
        behaviour=FileRef.of(behaviour),
        seed=7,
    )
    clock.advance(1.5)
    s.log(marker(s.now(), "first"))
    clock.advance(0.5)
    s.log(parameter(s.now(), "gaze_rate", 0.3))
    clock.advance(1.0)
    s.close()

    loaded = load_session(s.folder)
    meta = loaded.metadata
    assert meta["participant"] == "P01" and meta["condition"] == "A"
    assert meta["operator"] == "op" and meta["notes"] == "n" and meta["seed"] == 7
    assert meta["app_version"] == "0.1.0" and meta["git_revision"] == "abc123"
    assert meta["clock_epoch"] == 1_800_000_000.25
    assert meta["behaviour"] == {"path": str(behaviour), "sha256": file_sha256(behaviour)}
    assert meta["duration_s"] == 3.0 and meta["end_reason"] == "operator"
    assert [(e.t, e.type) for e in loaded.events] == [
        (0.0, "session_start"),
        (1.5, "marker"),
        (2.0, "parameter"),
        (3.0, "session_end"),
    ]
    assert loaded.log.of_type("marker")[0].fields["text"] == "first"
    assert not loaded.log.truncated
    for line in (s.folder / "events.jsonl").read_text().splitlines():
        record = json.loads(line)
        assert set(record) >= {"t", "type", "source"}


def test_file_sha256_matches_hashlib(tmp_path):
    import hashlib

    f = tmp_path / "x.bin"
    f.write_bytes(b"abc" * 1000)
    assert file_sha256(f) == hashlib.sha256(b"abc" * 1000).hexdigest()
    d = tmp_path / "d"
    d.mkdir()
    (d / "a").write_text("1")
    h1 = file_sha256(d)
    (d / "a").write_text("2")
    assert file_sha256(d) != h1


def test_logging_after_close_is_an_error(make_session):
    s, _ = make_session()
    s.close()
    s.close()  # idempotent
    with pytest.raises(SessionStateError):
        s.log(marker(1.0, "late"))


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_writer_failure_is_surfaced_not_swallowed(tmp_path):
    spare = tmp_path / "spare"
    spare.mkdir()
    writer = EventLogWriter(Path("/dev/full"), spare_dir=spare).start()  # every write: ENOSPC
    writer.write(marker(0.0, "lost"))
    writer.write(marker(1.0, "not refused: it goes to the fallback file"))
    with pytest.raises(SessionFileError, match="No space left") as info:
        writer.close()
    assert isinstance(writer.failure, OSError)
    status = writer.status()
    assert status.written == 0 and status.in_fallback == 2 and status.lost == 0
    assert not status.complete and status.fallback is not None
    assert status.fallback.parent == spare, "never a fallback file next to a device"
    assert str(status.fallback) in str(info.value)
    fallback = read_events(status.fallback)
    assert [e.type for e in fallback] == ["error", "marker", "marker"]
    assert fallback.events[0].fields["where"] == "session_log"


def test_unopenable_log_fails_at_start(tmp_path):
    with pytest.raises(SessionFileError, match="cannot open"):
        EventLogWriter(tmp_path / "missing" / "events.jsonl").start()


def test_write_before_start_is_a_state_error(tmp_path):
    with pytest.raises(SessionStateError):
        EventLogWriter(tmp_path / "e.jsonl").write(marker(0.0, "x"))


def test_bad_event_fails_at_the_call_site(tmp_path):
    with EventLogWriter(tmp_path / "e.jsonl") as writer:
        with pytest.raises(SessionLogError, match="set is not JSON"):
            writer.write(parameter(0.0, "x", {1, 2}))  # type: ignore[arg-type]
        writer.write(parameter(0.0, "x", float("inf")))  # written as null, with a warning
        writer.write(marker(0.0, "fine"))
    log = read_events(tmp_path / "e.jsonl")
    assert [e.type for e in log] == ["parameter", "warning", "marker"]
    assert log.events[0].fields["value"] is None
    assert "value" in str(log.events[1].fields["message"])


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


GOOD = '{"t": 0.0, "type": "session_start", "source": "system"}\n'
MARK = '{"t": 1.0, "type": "marker", "source": "operator", "text": "a"}\n'


@pytest.mark.parametrize(
    ("text", "n", "truncated"),
    [
        (GOOD + MARK, 2, None),
        (GOOD + MARK + '{"t": 2.0, "type": "mar', 2, '{"t": 2.0, "type": "mar'),
        (GOOD + MARK + MARK.rstrip("\n"), 3, None),  # complete but unterminated: kept
        (GOOD + "\n\n" + MARK, 2, None),
        ("", 0, None),
    ],
)
def test_reader_tolerates_a_truncated_last_line(tmp_path, text, n, truncated):
    log = read_events(_write(tmp_path / "events.jsonl", text))
    assert len(log) == n
    assert log.truncated_line == truncated


def test_reader_rejects_corruption_before_the_last_line(tmp_path):
    with pytest.raises(SessionLogError, match=":2:") as info:
        read_events(_write(tmp_path / "e.jsonl", GOOD + "{oops\n" + MARK))
    assert info.value.line == 2
    with pytest.raises(SessionLogError, match="source"):
        read_events(_write(tmp_path / "e.jsonl", '{"t": 0, "type": "x"}\n'))


def test_missing_files_are_file_errors(tmp_path):
    with pytest.raises(SessionFileError):
        read_events(tmp_path / "nope.jsonl")
    with pytest.raises(SessionFileError):
        load_session(tmp_path)
