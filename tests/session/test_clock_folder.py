from __future__ import annotations

import os
from datetime import datetime

import pytest

from woz_app.session import (
    ManualClock,
    SessionClock,
    SessionFileError,
    SessionStateError,
    create_session_folder,
    sanitise_participant,
    session_folder_name,
)

WHEN = datetime(2026, 12, 13, 9, 5, 7)


class FakeCounter:
    def __init__(self) -> None:
        self.ns = 5_000_000_000

    def __call__(self) -> int:
        return self.ns


def test_session_clock_is_zero_at_start_and_records_the_wall_epoch():
    counter = FakeCounter()
    clock = SessionClock(monotonic_ns=counter, wall_time_s=lambda: 1234.5)
    with pytest.raises(SessionStateError):
        clock.now()
    epoch = clock.start()
    assert epoch.wall_time_s == 1234.5 and epoch.monotonic_ns == 5_000_000_000
    assert clock.now() == 0.0
    counter.ns += 1_500_000_000
    assert clock.now() == pytest.approx(1.5)


def test_real_session_clock_is_monotonic():
    clock = SessionClock()
    clock.start()
    readings = [clock.now() for _ in range(1000)]
    assert readings == sorted(readings) and readings[0] >= 0.0


def test_manual_clock():
    clock = ManualClock(wall_time_s=10.0)
    assert clock.start().wall_time_s == 10.0
    clock.advance(0.25)
    assert clock.now() == 0.25
    with pytest.raises(ValueError):
        clock.advance(-1)


@pytest.mark.parametrize(
    ("raw", "safe"),
    [
        ("P01", "P01"),
        (" P 07 ", "P_07"),
        ("../../etc", "etc"),
        ("Zoë/ä", "Zoe_a"),
        ("a:b*c?", "a_b_c"),
        ("x" * 80, "x" * 64),
        (".hidden", "hidden"),
    ],
)
def test_sanitise_participant(raw, safe):
    assert sanitise_participant(raw) == safe


@pytest.mark.parametrize("raw", ["", "   ", "///", "…"])
def test_unusable_participant_ids_are_errors(raw):
    with pytest.raises(SessionFileError):
        sanitise_participant(raw)


def test_folder_name_format():
    assert session_folder_name(WHEN, "P01") == "20261213-090507_P01"


def test_existing_folders_are_never_reused(tmp_path):
    first = create_session_folder(tmp_path, "P01", WHEN)
    (first / "events.jsonl").write_text("keep me\n")
    second = create_session_folder(tmp_path, "P01", WHEN)
    third = create_session_folder(tmp_path, "P01", WHEN)
    assert [first.name, second.name, third.name] == [
        "20261213-090507_P01",
        "20261213-090507_P01-2",
        "20261213-090507_P01-3",
    ]
    assert (first / "events.jsonl").read_text() == "keep me\n"
    with pytest.raises(SessionFileError, match="exists"):
        create_session_folder(tmp_path, "P01", WHEN, collision="error")


def test_root_is_created(tmp_path):
    folder = create_session_folder(tmp_path / "a" / "b", "P1", WHEN)
    assert folder.is_dir()


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only folders")
def test_unwritable_root_is_a_clear_error(tmp_path):
    tmp_path.chmod(0o500)
    try:
        with pytest.raises(SessionFileError, match="cannot create"):
            create_session_folder(tmp_path / "sessions", "P1", WHEN)
    finally:
        tmp_path.chmod(0o700)


def test_root_that_is_a_file_is_a_clear_error(tmp_path):
    blocker = tmp_path / "sessions"
    blocker.write_text("")
    with pytest.raises(SessionFileError, match="cannot create the sessions folder"):
        create_session_folder(blocker, "P1", WHEN)
