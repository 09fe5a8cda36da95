"""Replaying a session's tracker.tsv against the desk clock."""

from __future__ import annotations

import pytest

from tests.devices.tracker_fakes import FakeClock, wait_for
from woz_app.devices import ReplayTracker, TrackerFileError
from woz_app.errors import InputFileError
from woz_app.session.stream_file import StreamFile

COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")


def record(folder, rows, columns=COLUMNS):
    """Write ``tracker.tsv`` the way a live session does (StreamFile)."""
    folder.mkdir(exist_ok=True)
    stream = StreamFile.create(folder / "tracker.tsv", columns)
    for row in rows:
        stream.write(row)
    stream.close()
    return folder


def write(folder, text):
    folder.mkdir(exist_ok=True)
    (folder / "tracker.tsv").write_text(text)
    return folder


ROWS = [
    (0.5, 0.0, 1.6, 1.2, None, None, None, None),
    (1.0, 0.1, 1.6, 1.2, 0.0, 0.0, 0.0, 1.0),
    (2.0, 0.2, 1.6, 1.1, None, None, None, None),
]


def test_rows_are_delivered_as_the_desk_clock_passes_their_times(tmp_path) -> None:
    clock = FakeClock(100.0)
    source = ReplayTracker(clock, record(tmp_path / "s", ROWS))
    assert source.rows == 3 and not source.finished
    source.start()
    try:
        clock.t = 100.7  # session time 0.7: only the first row is due
        assert wait_for(lambda: source.health().accepted == 1)
        clock.t = 101.5
        assert wait_for(lambda: source.health().accepted == 2)
        assert source.health().accepted == 2
        clock.t = 103.0
        assert wait_for(lambda: source.finished)
        samples = source.drain()
    finally:
        source.stop()
    assert [s.t for s in samples] == [100.5, 101.0, 102.0]  # stamped with their due times
    assert [s.position for s in samples] == [r[1:4] for r in ROWS]
    assert [s.orientation for s in samples] == [None, (0.0, 0.0, 0.0, 1.0), None]
    clock.t = 103.0 + 0.6
    assert source.health().stale  # the recording ended, the participant is gone


def test_a_given_start_time_and_a_restart_from_the_beginning(tmp_path) -> None:
    clock = FakeClock(0.0)
    source = ReplayTracker(clock, record(tmp_path / "s", ROWS), start_t=-10.0)
    source.start()
    try:
        assert wait_for(lambda: source.finished)  # all are long due
        assert [s.t for s in source.drain()] == [-9.5, -9.0, -8.0]
    finally:
        source.stop()
    source.start_t = None
    clock.t = 50.0
    source.start()
    try:
        clock.t = 51.0
        assert wait_for(lambda: source.health().accepted == 5)
        assert [s.t for s in source.drain()] == [50.5, 51.0]
    finally:
        source.stop()


def test_columns_in_another_order_and_extra_ones_are_read(tmp_path) -> None:
    text = "note\tz\ty\tx\tt\nhello\t1.2\t1.6\t0.3\t0.25\n"
    clock = FakeClock(0.0)
    source = ReplayTracker(clock, write(tmp_path / "s", text))
    source.start()
    try:
        clock.t = 1.0
        assert wait_for(lambda: source.finished)
        (sample,) = source.drain()
    finally:
        source.stop()
    assert sample.t == 0.25 and sample.position == (0.3, 1.6, 1.2)
    assert sample.orientation is None


def test_bad_rows_are_counted_and_skipped(tmp_path) -> None:
    text = (
        "t\tx\ty\tz\tqx\tqy\tqz\tqw\n"
        "0.1\t0\t1.6\t1.2\t\t\t\t\n"  # good, no orientation
        "0.2\t0\t1.6\n"  # too few cells: malformed
        "0.3\tleft\t1.6\t1.2\t\t\t\t\n"  # text: malformed
        "0.4\t0\t1.6\t1.2\t0\t0\t\t\n"  # half an orientation: malformed
        "nan\t0\t1.6\t1.2\t\t\t\t\n"  # no time: nan
        "1e12\t0\t1.6\t1.2\t\t\t\t\n"  # beyond max_duration_s
        "\n"  # blank: ignored
        "0.5\tnan\t1.6\t1.2\t\t\t\t\n"  # nan position: the gate drops it at delivery
        "0.6\t0.1\t1.6\t1.2\t\t\t\t\n"  # good
        "0.6\t0.1\t1.6\t1.2\t\t\t\t\n"  # the same again: duplicate
        "0.55\t0.2\t1.6\t1.2\t\t\t\t\n"  # earlier: out of order
        "0.7\t0.3\t1.6\t1.2\t0\t0\t0\t0\n"  # zero quaternion: malformed
    )
    clock = FakeClock(0.0)
    source = ReplayTracker(clock, write(tmp_path / "s", text))
    assert source.rows_total == 11 and source.rows == 6
    assert source.health().dropped == {"malformed": 3, "nan": 1, "out_of_range": 1}
    source.start()
    try:
        clock.t = 2.0
        assert wait_for(lambda: source.finished)
        samples = source.drain()
    finally:
        source.stop()
    assert [s.t for s in samples] == [0.1, 0.6]
    assert source.health().dropped == {
        "malformed": 4,
        "nan": 2,
        "out_of_range": 1,
        "duplicate": 1,
        "out_of_order": 1,
    }


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty"),
        ("\n0\t1\t2\t3\n", "empty"),
        ("t\tx\ty\n0\t1\t2\n", "no column z"),
        ("t\tx\ty\tz\tx\n", "column 'x' twice"),
        ("t\tx\ty\tz\tqx\tqw\n", "only some of qx qy qz qw"),
        ("time,x,y,z\n", "no column t"),
    ],
)
def test_a_file_without_a_usable_header_is_refused(tmp_path, text, message) -> None:
    folder = write(tmp_path / "s", text)
    with pytest.raises(TrackerFileError, match=message) as caught:
        ReplayTracker(FakeClock(), folder)
    assert str(caught.value).startswith(str(folder / "tracker.tsv"))


def test_a_session_without_tracker_tsv_is_refused(tmp_path) -> None:
    (tmp_path / "s").mkdir()
    with pytest.raises(InputFileError, match="no such tracker stream"):
        ReplayTracker(FakeClock(), tmp_path / "s")
