"""BVH parser: real files from ../shared/testdata/bvh and hand-written edge cases."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.paths import TESTDATA
from woz_app.character.bvh import load_bvh, parse_bvh
from woz_app.motion.errors import ClipError

BVH_DIR = TESTDATA / "bvh"

# file, joints (ROOT+JOINT), frames, frame time text, root channels, joint rotation order
FILES = [
    ("01_01.bvh", 31, 2752, ".0083333", "XYZ+ZYX", "ZYX"),
    ("cmu_12_01_walk.bvh", 31, 524, ".0083333", "XYZ+ZYX", "ZYX"),
    ("bvh_test2.bvh", 23, 61, "0.008333", "XYZ+YXZ", "YXZ"),
    ("full_precision_frame_time.bvh", 2, 3, "0.0417083750417", "XYZ+ZYX", "ZYX"),
    ("test_freebvh.bvh", 55, 69, "0.0333333", "XYZ+ZYX", "ZYX"),
]


def _file(name: str) -> Path:
    path = BVH_DIR / name
    if not path.exists():
        pytest.fail(f"test data {path} not present")
    return path


@pytest.mark.parametrize(("name", "n_joints", "n_frames", "dt_text", "root", "order"), FILES)
def test_real_files(
    name: str, n_joints: int, n_frames: int, dt_text: str, root: str, order: str
) -> None:
    path = _file(name)
    bvh = load_bvh(path)
    text = path.read_text()
    # independent counts straight from the text
    assert len(re.findall(r"^\s*(ROOT|JOINT)\s", text, re.M)) == n_joints
    assert bvh.n_joints == n_joints
    assert bvh.n_frames == n_frames
    assert bvh.frame_time == float(dt_text)  # full double precision of the text
    assert bvh.duration == (n_frames - 1) * float(dt_text)
    pos = "".join(c[0] for c in bvh.joints[0].channels if c.endswith("position"))
    assert f"{pos}+{bvh.joints[0].rotation_order}" == root
    assert {j.rotation_order for j in bvh.joints[1:]} == {order}
    assert bvh.frames.shape == (n_frames, 6 + 3 * (n_joints - 1))
    assert bvh.parents[0] == -1 and all(0 <= p < i for i, p in enumerate(bvh.parents) if i)
    # the last frame line, parsed independently
    last = [ln for ln in text.splitlines() if ln.strip()][-1]
    np.testing.assert_array_equal(bvh.frames[-1], [float(v) for v in last.split()])


def test_colon_names_are_kept_whole() -> None:
    bvh = load_bvh(_file("test_freebvh.bvh"))
    assert bvh.names[0] == "mixamorig:Hips"
    assert "mixamorig:LeftHandThumb1" in bvh.names
    assert all(n.startswith("mixamorig:") for n in bvh.names)


def test_full_precision_frame_time_values() -> None:
    bvh = load_bvh(_file("full_precision_frame_time.bvh"))
    assert bvh.frame_time == 0.0417083750417
    assert repr(bvh.frame_time) == "0.0417083750417"
    assert bvh.duration == pytest.approx(2 * 0.0417083750417, abs=0, rel=1e-15)
    np.testing.assert_array_equal(bvh.frames[1], [1, 91, 1, 2, 3, 4, 5, 6, 7])
    np.testing.assert_array_equal(bvh.offsets[1], [0, 12, 0])
    assert bvh.joints[1].end_site is not None
    np.testing.assert_array_equal(bvh.joints[1].end_site, [0, 3, 0])


def test_cmu_offsets_and_end_sites() -> None:
    bvh = load_bvh(_file("01_01.bvh"))
    j = bvh.index("LeftLeg")
    np.testing.assert_allclose(bvh.offsets[j], [2.44811, -6.72613, 0.0])
    assert bvh.names[bvh.parents[j]] == "LeftUpLeg"
    assert bvh.joints[bvh.index("LeftToeBase")].end_site is not None
    assert bvh.joints[bvh.index("LeftLeg")].end_site is None


# ---------------------------------------------------------------------- hand-written files

TWO = """HIERARCHY
ROOT Hips
{{
  OFFSET 0 0 0
  CHANNELS {root}
  JOINT Chest
  {{
    OFFSET 0 10 0
    CHANNELS {joint}
    End Site
    {{
      OFFSET 0 5 0
    }}
  }}
}}
MOTION
Frames: {n}
Frame Time: 0.1
{data}
"""


def _two(root: str, joint: str, data: list[list[float]]) -> str:
    rows = "\n".join(" ".join(str(v) for v in row) for row in data)
    return TWO.format(root=root, joint=joint, n=len(data), data=rows)


@pytest.mark.parametrize("order", ["".join(p) for p in itertools.permutations("XYZ")])
def test_every_channel_order_is_intrinsic_in_listed_order(order: str) -> None:
    angles = [30.0, -50.0, 70.0]
    chans = " ".join(f"{a}rotation" for a in order)
    text = _two(
        "6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
        f"3 {chans}",
        [[0, 0, 0, 0, 0, 0, *angles]],
    )
    bvh = parse_bvh(text)
    assert bvh.joints[1].rotation_order == order
    expected = Rotation.from_euler(order, angles, degrees=True)
    # the matrix is the product in listed order: R = R1 · R2 · R3
    product = np.eye(3)
    for axis, angle in zip(order, angles, strict=True):
        product = product @ Rotation.from_euler(axis, angle, degrees=True).as_matrix()
    got = Rotation.from_quat(bvh.local_rotations()[0, 1])
    np.testing.assert_allclose(got.as_matrix(), expected.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(got.as_matrix(), product, atol=1e-12)


def test_rotations_before_positions_on_the_root() -> None:
    text = _two(
        "6 Zrotation Xrotation Yrotation Xposition Yposition Zposition",
        "3 Zrotation Yrotation Xrotation",
        [[10, 20, 30, 1, 2, 3, 0, 0, 0]],
    )
    bvh = parse_bvh(text)
    np.testing.assert_allclose(bvh.local_translations()[0, 0], [1, 2, 3])
    expected = Rotation.from_euler("ZXY", [10, 20, 30], degrees=True).as_quat()
    got = bvh.local_rotations()[0, 0]
    assert abs(abs(float(np.dot(got, expected))) - 1.0) < 1e-12


def test_position_channels_on_a_joint_add_to_or_replace_the_offset() -> None:
    # median close to zero → displacement added to OFFSET (0 10 0)
    text = _two(
        "3 Xposition Yposition Zposition",
        "6 Xposition Yposition Zposition Xrotation Yrotation Zrotation",
        [[0, 0, 0, 1, 0.5, 0, 0, 0, 0]],
    )
    np.testing.assert_allclose(parse_bvh(text).local_translations()[0, 1], [1, 10.5, 0])
    # values around the OFFSET → absolute
    text = _two(
        "3 Xposition Yposition Zposition",
        "6 Xposition Yposition Zposition Xrotation Yrotation Zrotation",
        [[0, 0, 0, 0, 10.2, 0, 0, 0, 0]],
    )
    np.testing.assert_allclose(parse_bvh(text).local_translations()[0, 1], [0, 10.2, 0])


def test_forward_kinematics_of_a_tiny_chain() -> None:
    text = _two(
        "6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
        "3 Zrotation Yrotation Xrotation",
        [[1, 2, 3, 90, 0, 0, 0, 0, 0]],
    )
    _g_rot, g_pos = parse_bvh(text).forward_kinematics()
    # hips turned 90° about Z: the chest offset (0, 10, 0) points along −X
    np.testing.assert_allclose(g_pos[0, 1], [1 - 10, 2, 3], atol=1e-12)


def test_tabs_crlf_trailing_whitespace_braces_on_name_lines() -> None:
    text = (
        "HIERARCHY\r\nROOT\tmy root {\t\r\n\tOFFSET\t0\t0\t0   \r\n"
        "\tCHANNELS\t3\tXPOSITION\typosition\tZposition\r\n"
        "\tJOINT mixamorig:Left Arm\r\n\t{\r\n\t\tOFFSET 1 0 0\r\n"
        "\t\tCHANNELS 1 zRotation\r\n\t\tEnd Site { OFFSET 1 0 0 }\r\n\t}\r\n}\r\n"
        "MOTION\r\nFrames:\t2\r\nFrame Time:\t0.0417083750417  \r\n"
        "1\t2\t3\t45 \r\n4 5 6 90\t\r\n\r\n"
    )
    bvh = parse_bvh("\ufeff" + text)
    assert bvh.names == ("my root", "mixamorig:Left Arm")
    assert bvh.joints[0].channels == ("Xposition", "Yposition", "Zposition")
    assert bvh.joints[1].rotation_order == "Z"
    assert bvh.frame_time == 0.0417083750417
    np.testing.assert_array_equal(bvh.frames, [[1, 2, 3, 45], [4, 5, 6, 90]])


def test_several_roots_keep_the_first_and_warn() -> None:
    second = "ROOT Other\n{\n OFFSET 0 0 0\n CHANNELS 2 Xrotation Yrotation\n}\n"
    text = _two("3 Xposition Yposition Zposition", "1 Xrotation", [[1, 2, 3, 4]])
    text = text.replace(
        "MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 4",
        second + "MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 4 8 9",
    )
    bvh = parse_bvh(text)
    assert bvh.names == ("Hips", "Chest")
    assert bvh.warnings and "2 ROOT" in bvh.warnings[0]
    np.testing.assert_array_equal(bvh.frames, [[1, 2, 3, 4]])


def test_zero_frames_and_frame_data_wrapped_over_lines() -> None:
    empty = parse_bvh(_two("3 Xposition Yposition Zposition", "1 Xrotation", []))
    assert empty.n_frames == 0 and empty.duration == 0.0
    wrapped = _two("3 Xposition Yposition Zposition", "1 Xrotation", [[1, 2], [3, 4]])
    wrapped = wrapped.replace("Frames: 2", "Frames: 1")
    assert parse_bvh(wrapped).frames.tolist() == [[1, 2, 3, 4]]


GOOD = _two(
    "3 Xposition Yposition Zposition",
    "3 Zrotation Xrotation Yrotation",
    [[0, 0, 0, 1, 2, 3], [0, 0, 0, 4, 5, 6]],
)
# (description, text transformation, expected substrings of the message)
MALFORMED = [
    ("empty", lambda s: "", ["empty file"]),
    ("not bvh", lambda s: "hello\n", ["<string>:1", "HIERARCHY"]),
    (
        "truncated data",
        lambda s: s.replace("\n0 0 0 4 5 6\n", "\n"),
        ["truncated", "Frames: 2", "only 1"],
    ),
    (
        "short frame line",
        lambda s: s.replace("0 0 0 4 5 6", "0 0 0 4 5"),
        ["<string>:20", "frame 2 has 5 values", "expected 6"],
    ),
    (
        "bad number",
        lambda s: s.replace("0 0 0 4 5 6", "0 0 0 4 x 6"),
        ["<string>:20:9:", "not a finite number"],
    ),
    ("nan", lambda s: s.replace("0 0 0 4 5 6", "0 0 0 4 nan 6"), [":20:9:", "not a finite"]),
    ("inf", lambda s: s.replace("0 0 0 4 5 6", "0 0 0 inf 5 6"), [":20:7:", "not a finite"]),
    ("overflow", lambda s: s.replace("0 0 0 4 5 6", "0 0 0 4 5 1e309"), [":20:11:", "finite"]),
    ("no frames line", lambda s: s.replace("Frames: 2", "Frams 2"), ["<string>:17", "Frames: N"]),
    (
        "bad frame count",
        lambda s: s.replace("Frames: 2", "Frames: two"),
        [":17", "frame count is not a whole number"],
    ),
    (
        "bad frame time",
        lambda s: s.replace("Frame Time: 0.1", "Frame Time: 0"),
        [":18", "frame time must be positive"],
    ),
    (
        "frame time nan",
        lambda s: s.replace("Frame Time: 0.1", "Frame Time: nan"),
        [":18", "frame time is not a finite number"],
    ),
    (
        "frame time inf",
        lambda s: s.replace("Frame Time: 0.1", "Frame Time: inf"),
        [":18", "frame time is not a finite number"],
    ),
    (
        "negative frame count",
        lambda s: s.replace("Frames: 2", "Frames: -2"),
        [":17", "not a whole number >= 0"],
    ),
    (
        "exponent frame count",
        lambda s: s.replace("Frames: 2", "Frames: 1e12"),
        [":17", "not a whole number >= 0"],
    ),
    (
        "declared frames beyond the data",
        lambda s: s.replace("Frames: 2", "Frames: 300000"),
        [":20", "truncated", "Frames: 300000", "only 2 frames"],
    ),
    ("missing frame time", lambda s: s.split("Frame Time")[0], ["without 'Frame Time:'"]),
    (
        "unknown channel",
        lambda s: s.replace("Zrotation Xrotation", "Zrotation Wrotation"),
        ["<string>:9:26:", "unknown channel name", "expected Xposition"],
    ),
    (
        "channel twice",
        lambda s: s.replace("Zrotation Xrotation", "Zrotation zROTATION"),
        ["<string>:9:26:", "channel Zrotation listed twice"],
    ),
    (
        "channel count",
        lambda s: s.replace("CHANNELS 3 Zrot", "CHANNELS 4 Zrot"),
        [":9", "CHANNELS 4 lists 3"],
    ),
    (
        "offset short",
        lambda s: s.replace("OFFSET 0 10 0", "OFFSET 0 10"),
        [":8", "OFFSET needs 3 numbers"],
    ),
    (
        "offset text",
        lambda s: s.replace("OFFSET 0 10 0", "OFFSET 0 ten 0"),
        [":8:14:", "OFFSET value 2 is not a finite number"],
    ),
    (
        "offset nan",
        lambda s: s.replace("OFFSET 0 10 0", "OFFSET 0 10 nan"),
        [":8:17:", "OFFSET value 3 is not a finite number"],
    ),
    (
        "missing brace",
        lambda s: s.replace("  }\n}\nMOTION", "  }\nMOTION"),
        [":15", "MOTION inside joint 'Hips'"],
    ),
    ("extra brace", lambda s: s.replace("}\nMOTION", "}\n}\nMOTION"), [":16", "unmatched '}'"]),
    (
        "no open brace",
        lambda s: s.replace("JOINT Chest\n  {", "JOINT Chest\n"),
        [":8", "expected '{' after JOINT 'Chest'"],
    ),
    (
        "no channels",
        lambda s: s.replace("    CHANNELS 3 Zrotation Xrotation Yrotation\n", ""),
        ["joint 'Chest' has no CHANNELS"],
    ),
    ("no motion", lambda s: s.split("MOTION")[0], ["ends before 'MOTION'"]),
    (
        "stray word",
        lambda s: s.replace("  OFFSET 0 0 0", "  OFFSET 0 0 0\n  Bogus"),
        [":5:3:", "unexpected word in HIERARCHY", "expected ROOT"],
    ),
    ("joint outside", lambda s: s.replace("ROOT Hips", "JOINT Hips"), [":2", "outside a joint"]),
]


@pytest.mark.parametrize(("what", "edit", "needles"), MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_input_names_the_problem(what: str, edit: object, needles: list[str]) -> None:
    assert callable(edit)
    assert parse_bvh(GOOD).n_frames == 2  # the base text is fine
    with pytest.raises(ClipError) as info:
        parse_bvh(edit(GOOD))
    for needle in needles:
        assert needle in str(info.value), (what, str(info.value))


def test_missing_file_is_a_clip_error(tmp_path: Path) -> None:
    with pytest.raises(ClipError, match=r"nope\.bvh: no such BVH file"):
        load_bvh(tmp_path / "nope.bvh")
