"""BVH files that declare more than they hold, or more than the limits allow, and messages
that never quote the file's text."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from woz_app.character.bvh import load_bvh, parse_bvh
from woz_app.character.bvh_clip import bvh_to_clip
from woz_app.errors import InputLimitError
from woz_app.limits import Limits, use_limits
from woz_app.motion.errors import ClipError

# One root with no channels: a frame line is empty, so only the line count can back 'Frames:'.
NO_CHANNELS = (
    "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: {n}\nFrame Time: 0.033\n"
)
ONE_CHANNEL = (
    "HIERARCHY\nROOT Hips\n{{\n  OFFSET 0 0 0\n  CHANNELS 1 Yrotation\n}}\nMOTION\n"
    "Frames: {n}\nFrame Time: {dt}\n{data}"
)


def _one(n: int | str, rows: list[str], dt: str = "0.1") -> str:
    return ONE_CHANNEL.format(n=n, dt=dt, data="".join(r + "\n" for r in rows))


def _chain(joints: int, channels: str = "CHANNELS 1 Xrotation") -> str:
    text = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\n" + channels + "\n"
    for k in range(1, joints):
        text += f"JOINT j{k}\n{{\nOFFSET 0 1 0\n{channels}\n"
    return text + "}\n" * joints + "MOTION\nFrames: 0\nFrame Time: 0.1\n"


# (case, text, limit overrides, error type, needles in the message)
DECLARED_BEYOND_DATA = [
    (
        "94-byte header with 300 million frames",
        NO_CHANNELS.replace("{n}", "300000000"),
        {},
        InputLimitError,
        ["<string>:8", "bvh_max_frames=1000000", "WOZ_APP_LIMITS"],
    ),
    (
        "300 million frames, raised limit, no data",
        NO_CHANNELS.replace("{n}", "300000000"),
        {"bvh_max_frames": "400000000", "max_duration_s": "1e8"},
        ClipError,
        ["truncated", "Frames: 300000000", "only 0"],
    ),
    (
        "1e12 frames",
        NO_CHANNELS.replace("{n}", "1000000000000"),
        {},
        InputLimitError,
        ["bvh_max_frames"],
    ),
    (
        "a 40-digit frame count",
        NO_CHANNELS.replace("{n}", "9" * 40),
        {},
        InputLimitError,
        ["bvh_max_frames"],
    ),
    (
        "frames beyond two data lines",
        _one(500_000, ["1", "2"]),
        {},
        ClipError,
        ["<string>:11", "truncated", "only 2 frames"],
    ),
    (
        "frames beyond the data, no channels",
        NO_CHANNELS.replace("{n}", "3"),
        {},
        ClipError,
        ["truncated", "only 0 frames"],
    ),
    (
        "values but no channels",
        NO_CHANNELS.replace("{n}", "1") + "1 2 3\n",
        {},
        ClipError,
        ["<string>:10", "no joint has CHANNELS"],
    ),
    (
        "a day and more",
        _one(2, ["0", "1"], dt="86401"),
        {},
        InputLimitError,
        ["<string>:9", "max_duration_s=86400"],
    ),
    (
        "a long file of short frames",
        _one(1000, ["0"] * 1000, dt="100"),
        {},
        InputLimitError,
        ["max_duration_s"],
    ),
    ("frame time 1e309", _one(1, ["0"], dt="1e309"), {}, ClipError, [":9", "not a finite"]),
    ("frame time -0.1", _one(1, ["0"], dt="-0.1"), {}, ClipError, [":9", "must be positive"]),
    (
        "frames over the array limit",
        _one(3, ["0", "0", "0"]),
        {"max_array_mb": "0.00001"},
        InputLimitError,
        ["max_array_mb"],
    ),
    (
        "more joints than allowed",
        _chain(6),
        {"bvh_max_joints": "5"},
        InputLimitError,
        ["bvh_max_joints=5", "<string>:"],
    ),
    (
        "more channels than allowed",
        _chain(3, "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation"),
        {"bvh_max_channels": "12"},
        InputLimitError,
        ["bvh_max_channels=12"],
    ),
    (
        "a huge channel count",
        _chain(1, "CHANNELS 99999999999999 Xrotation"),
        {},
        ClipError,
        [":5:10:", "CHANNELS count is not a whole number 0 to 6"],
    ),
    (
        "an OFFSET of 1e300",
        _chain(1).replace("OFFSET 0 0 0", "OFFSET 0 1e300 0"),
        {},
        InputLimitError,
        ["<string>:4:1", "max_coordinate"],
    ),
    (
        "a position channel of 1e300",
        ONE_CHANNEL.replace("1 Yrotation", "1 Yposition").format(n=2, dt="0.1", data="0\n1e300\n"),
        {},
        InputLimitError,
        ["frame 2", "Yposition", "max_coordinate"],
    ),
]


@pytest.mark.parametrize(
    ("case", "text", "overrides", "error", "needles"),
    DECLARED_BEYOND_DATA,
    ids=[c[0] for c in DECLARED_BEYOND_DATA],
)
def test_declared_counts_are_checked_against_data_and_limits(
    case: str, text: str, overrides: dict[str, str], error: type[Exception], needles: list[str]
) -> None:
    limits = Limits.from_text(",".join(f"{k}={v}" for k, v in overrides.items()))
    with use_limits(limits), pytest.raises(error) as info:
        parse_bvh(text)
    message = str(info.value)
    assert "\n" not in message
    for needle in needles:
        assert needle in message, (case, message)


def test_the_limits_can_be_raised_and_a_valid_file_at_the_limit_loads() -> None:
    text = _one(3, ["0", "1", "2"])
    with use_limits(Limits.from_text("bvh_max_frames=3")):
        assert parse_bvh(text).n_frames == 3
    with use_limits(Limits.from_text("bvh_max_frames=2")), pytest.raises(InputLimitError):
        parse_bvh(text)


def test_frames_with_no_channels_need_their_lines() -> None:
    bvh = parse_bvh(NO_CHANNELS.replace("{n}", "2") + "\n\n")
    assert bvh.frames.shape == (2, 0)


def test_extra_frames_are_dropped_with_a_warning_even_when_wrapped() -> None:
    bvh = parse_bvh(_one(2, ["1", "2", "3", "4"]))
    assert bvh.frames[:, 0].tolist() == [1, 2]
    assert bvh.warnings == ("<string>: 2 frame lines beyond 'Frames: 2' ignored",)


SECRET = "PATH=/secret/bin HOME=/home/agent TOKEN=hunter2-do-not-print"


@pytest.mark.parametrize(
    "text",
    [
        SECRET,
        SECRET.replace(" ", "\0"),
        f"HIERARCHY {SECRET}",
        f"HIERARCHY\nROOT a\n{{\nOFFSET 0 0 0\nCHANNELS 2 {SECRET}\n}}\n",
        f"HIERARCHY\nROOT a\n{{\nOFFSET {SECRET}\n}}\n",
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION " + SECRET,
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\n" + SECRET,
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: " + SECRET,
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\n" + SECRET,
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\n"
        "Frame Time: " + SECRET.split()[0],
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\n"
        "Frame Time: 0.1\n" + SECRET.split()[0],
    ],
)
def test_messages_never_quote_the_file(text: str) -> None:
    with pytest.raises(ClipError) as info:
        parse_bvh(text)
    message = str(info.value)
    for word in ("secret", "hunter2", "home", "PATH"):
        assert word not in message, message
    assert re.match(r"^<string>(:\d+(:\d+)?)?: ", message), message


def test_a_joint_name_is_shown_sanitised_and_short() -> None:
    name = "x\x1b[31m" + "y" * 200
    text = f"HIERARCHY\nROOT {name}\n{{\nCHANNELS 0\n}}\nMOTION\nFrames: 0\nFrame Time: 1\n"
    with pytest.raises(ClipError) as info:
        parse_bvh(text)
    message = str(info.value)
    assert "\x1b" not in message and "y" * 50 not in message
    assert "has no OFFSET" in message


def test_the_environment_through_a_bvh_symlink_is_not_printed(tmp_path: Path) -> None:
    link = tmp_path / "env.bvh"
    link.symlink_to("/proc/self/environ")
    with pytest.raises(ClipError) as info:
        load_bvh(link)
    message = str(info.value)
    assert message.startswith(f"{link}:1:1: expected 'HIERARCHY'")
    for key in ("PATH", "HOME"):
        value = os.environ.get(key)
        if value:
            assert value not in message


def test_devices_fifos_and_folders_are_not_read(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.bvh"
    os.mkfifo(fifo)
    (tmp_path / "zero.bvh").symlink_to("/dev/zero")
    (tmp_path / "dir.bvh").mkdir()
    for name in ("pipe.bvh", "zero.bvh", "dir.bvh"):
        with pytest.raises(ClipError, match="not a regular file"):
            load_bvh(tmp_path / name)


def test_a_file_over_the_size_limit_is_refused_before_reading(tmp_path: Path) -> None:
    path = tmp_path / "big.bvh"
    path.write_bytes(b"HIERARCHY\n" + b" " * 4096)
    with use_limits(Limits.from_text("max_motion_mb=0.001")):
        with pytest.raises(InputLimitError, match="max_motion_mb"):
            load_bvh(path)


def test_a_file_that_is_not_utf8_reads_as_latin1(tmp_path: Path) -> None:
    path = tmp_path / "latin.bvh"
    path.write_bytes(_one(1, ["5"]).replace("Hips", "H\xfcfte").encode("latin-1"))
    assert load_bvh(path).names == ("H\xfcfte",)


def test_a_long_valid_file_is_parsed_in_chunks() -> None:
    rows = [f"{k % 360}" for k in range(10_001)]
    bvh = parse_bvh(_one(len(rows), rows, dt="0.01"))
    np.testing.assert_array_equal(bvh.frames[:, 0], np.arange(10_001) % 360)
    assert bvh_to_clip(bvh).duration == pytest.approx(100.0)


def test_a_bad_value_far_into_the_data_is_located() -> None:
    rows = ["1"] * 9000
    rows[8765] = "1.5.5"
    with pytest.raises(ClipError) as info:
        parse_bvh(_one(len(rows), rows))
    assert str(info.value).startswith(f"<string>:{10 + 8765}:1: a frame value is not a finite")
