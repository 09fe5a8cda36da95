"""The log writer never dies and never lies: failures are reported, events rescued, files honest."""

from __future__ import annotations

import os
import select
import shutil
import threading
import time
from datetime import datetime
from pathlib import Path

import pytest

from woz_app.session import (
    EventLogWriter,
    ManualClock,
    Session,
    SessionFileError,
    SessionMetadata,
    load_session,
    marker,
    read_events,
    read_session_json,
)

WHEN = datetime(2026, 12, 13, 10, 0, 0)
needs_dev_full = pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")


def _wait(condition, what: str, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.005)


def _open(tmp_path: Path) -> tuple[Session, ManualClock]:
    clock = ManualClock()
    spare = tmp_path / "spare"
    spare.mkdir(exist_ok=True)
    session = Session.open(
        tmp_path / "sessions", SessionMetadata(participant="P1"), clock, WHEN, spare_dir=spare
    )
    return session, clock


def _log_fd(path: Path) -> int:
    """The descriptor this process holds open on ``path`` (the writer's)."""
    for name in os.listdir("/proc/self/fd"):
        try:
            if os.readlink(f"/proc/self/fd/{name}") == str(path):
                return int(name)
        except OSError:
            continue
    raise AssertionError(f"{path} is not open")


def _make_disk_full(path: Path) -> None:
    full = os.open("/dev/full", os.O_WRONLY)
    os.dup2(full, _log_fd(path))  # from now on every write to the log fails with ENOSPC
    os.close(full)


def test_a_lone_surrogate_is_logged_and_the_session_ends_complete(tmp_path):
    """The outside tester's case: a pasted note with U+D800 used to kill the writer."""
    session, clock = _open(tmp_path)
    clock.advance(1.0)
    session.log(marker(session.now(), "pasted \ud800 note"))
    clock.advance(1.0)
    session.log(marker(session.now(), "later"))
    session.close()
    loaded = load_session(session.folder)
    assert [e.type for e in loaded.events] == ["session_start", "marker", "marker", "session_end"]
    assert loaded.log.of_type("marker")[0].fields["text"] == "pasted \ufffd note"
    assert loaded.metadata["log_complete"] is True and loaded.metadata["events_written"] == 4
    assert loaded.log_complete and loaded.fallback is None


@needs_dev_full
def test_disk_full_is_reported_at_once_and_events_go_to_the_fallback(tmp_path):
    session, clock = _open(tmp_path)
    session.log(marker(0.5, "before"))
    _wait(lambda: session.status().written == 2, "the first lines")
    _make_disk_full(session.events_path)
    clock.advance(1.0)
    session.log(marker(1.0, "refused by the disk"))  # accepted: log() does not raise
    _wait(lambda: session.failure is not None, "the failure")
    assert "No space left on device" in session.failure
    assert str(session.folder / "events.fallback.jsonl") in session.failure
    clock.advance(1.0)
    session.log(marker(2.0, "after the failure"))  # this call records the failure
    meta = read_session_json(session.folder)
    assert meta["log_complete"] is False and "No space left" in meta["log_error"]
    assert "duration_s" not in meta, "not closed yet: must not look finished"
    with pytest.raises(SessionFileError, match="No space left"):
        session.close()

    loaded = load_session(session.folder)
    meta = loaded.metadata
    assert meta["duration_s"] == 2.0 and meta["end_reason"] == "operator"
    assert meta["log_complete"] is False and meta["events_written"] == 2
    assert meta["events_in_fallback"] == 3 and meta["events_lost"] == 0
    assert meta["events_fallback"] == str(session.folder / "events.fallback.jsonl")
    assert meta["participant"] == "P1" and "clock_epoch" in meta  # §7 fields kept
    assert [e.type for e in loaded.events] == ["session_start", "marker"]
    assert loaded.fallback is not None
    assert [(e.t, e.type) for e in loaded.fallback] == [
        (1.0, "error"),
        (1.0, "marker"),
        (2.0, "marker"),
        (2.0, "session_end"),
    ]
    error = loaded.fallback.events[0].fields
    assert error["where"] == "session_log" and error["log_lines"] == 2
    assert error["log"] == str(session.events_path)
    assert not loaded.log_complete


def test_a_removed_session_folder_sends_events_to_the_spare_folder(tmp_path):
    session, clock = _open(tmp_path)
    _wait(lambda: session.status().written == 1, "session_start")
    shutil.rmtree(session.folder)
    clock.advance(1.0)
    session.log(marker(1.0, "into the void?"))
    _wait(lambda: session.failure is not None, "the failure")
    assert "was removed" in session.failure
    spare = tmp_path / "spare" / f"woz-app-{session.folder.name}.events.fallback.jsonl"
    assert str(spare) in session.failure
    with pytest.raises(SessionFileError):
        session.close()  # session.json cannot be written either: an error, not a silent end
    fallback = read_events(spare)
    assert [e.type for e in fallback] == ["error", "marker", "session_end"]
    assert not session.folder.exists(), "a removed folder is not recreated"


def test_a_removed_log_file_is_noticed(tmp_path):
    session, _ = _open(tmp_path)
    _wait(lambda: session.status().written == 1, "session_start")
    session.events_path.unlink()
    session.log(marker(0.5, "after the unlink"))
    _wait(lambda: session.failure is not None, "the failure")
    with pytest.raises(SessionFileError, match="was removed"):
        session.close()
    meta = read_session_json(session.folder)
    assert meta["log_complete"] is False
    fallback = read_events(session.folder / "events.fallback.jsonl")
    assert [e.type for e in fallback] == ["error", "marker", "session_end"]


@needs_dev_full
def test_with_no_fallback_possible_the_loss_is_counted(tmp_path):
    clock = ManualClock()
    session = Session.open(
        tmp_path / "s", SessionMetadata(participant="P1"), clock, WHEN, spare_dir=tmp_path / "no"
    )
    (session.folder / "events.fallback.jsonl").mkdir()  # cannot be opened as a file
    _wait(lambda: session.status().written == 1, "session_start")
    _make_disk_full(session.events_path)
    for i in range(5):
        session.log(marker(float(i), f"lost {i}"))
    _wait(lambda: session.status().lost == 5, "the lost count")
    assert "no fallback file could be written" in str(session.failure)
    with pytest.raises(SessionFileError):
        session.close()
    meta = read_session_json(session.folder)
    assert meta["log_complete"] is False and meta["events_fallback"] is None
    assert meta["events_lost"] == 6 and meta["events_written"] == 1  # session_end lost too


def _drain(fd: int, got: bytearray, stop: threading.Event) -> None:
    while True:
        ready, _, _ = select.select([fd], [], [], 0.05)
        if ready:
            chunk = os.read(fd, 65536)
            if not chunk:
                return
            got.extend(chunk)
        elif stop.is_set():
            return


def test_a_stalled_disk_is_reported_and_recovers(tmp_path):
    fifo = tmp_path / "log.fifo"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # a disk that takes nothing for now
    clock = ManualClock()
    clock.start()
    writer = EventLogWriter(
        fifo, now=clock.now, stall_timeout_s=0.2, max_queued_lines=20, spare_dir=tmp_path
    ).start()
    big = "x" * 10_000
    for i in range(40):  # 400 kB: far more than the pipe holds
        clock.advance(0.01)
        writer.write(marker(clock.now(), f"{i} {big}"))
    assert writer.stalled, "write() gave up waiting and says so"
    status = writer.status()
    assert status.lost > 0 and not status.complete and status.failure is None
    got = bytearray()
    stop = threading.Event()
    drain = threading.Thread(target=_drain, args=(reader, got, stop))
    drain.start()
    try:
        _wait(lambda: not writer.stalled, "the writer to move again")
        writer.close()
    finally:
        stop.set()
        drain.join(10)
        os.close(reader)
    lines = bytes(got).splitlines()
    assert len(lines) == 40 - status.lost == writer.status().written
    assert writer.status().lost == status.lost


def test_the_session_says_when_its_disk_stalls(tmp_path):
    session, clock = _open(tmp_path)
    _wait(lambda: session.status().written == 1, "session_start")
    fifo = tmp_path / "hung.fifo"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    hung = os.open(fifo, os.O_WRONLY)
    os.dup2(hung, _log_fd(session.events_path))  # a disk that takes 64 kB, then hangs
    os.close(hung)
    got = bytearray()
    stop = threading.Event()
    drain = threading.Thread(target=_drain, args=(reader, got, stop))
    try:
        for i in range(20):
            clock.advance(0.01)
            session.log(marker(clock.now(), f"{i} " + "x" * 10_000))
        assert session.failure is not None and "has not been written" in session.failure
        drain.start()
        _wait(lambda: session.failure is None, "the disk to come back")
        session.close()
    finally:
        stop.set()
        if drain.is_alive():
            drain.join(10)
        os.close(reader)
    assert session.status().complete and session.status().lost == 0
