"""Automatic clip heading: real BVH files turned to face +Z, −Z, +X and −X play facing +Z.

Each case is a real file of ``tests/data/bvh`` whose whole performance is turned about +Y
(``bvh_turned.write_turned_bvh``; the copy's forward kinematics is checked to be the turned
original).  Three headings are compared:

* the facing the detector reads (``clip_heading.detect_heading``) must be the file's own facing
  (read here independently from its hip line) plus the turn;
* the turn it returns must bring that facing to +Z, or to the axis it was snapped to;
* the clip played on Ada through ``[clips]`` (defaults: ``heading = "auto"``) must face
  +Z: measured on Ada's own skeleton (hip and shoulder lines of her posed joints, the root
  applied), within 3° of the performer's offset from the axis (0 when not snapped).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tests.character.bvh_turned import hip_line_facing, write_turned_bvh, yaw_matrix
from tests.paths import REPO_ROOT, TESTDATA
from woz_app.character.bvh import load_bvh
from woz_app.character.bvh_clip import bvh_frame, bvh_rest_positions, bvh_to_clip
from woz_app.character.character_file import load_character
from woz_app.character.clip_files import load_character_clip
from woz_app.character.clip_heading import (
    HeadingEstimate,
    clip_bone_positions,
    detect_heading,
    heading_from_positions,
)
from woz_app.character.model import Character
from woz_app.motion.keyframes import Keyframes

# file → its own facing over the first 0.3 s (degrees, read from its hip line), left/right legs
FILES = {
    "01_01.bvh": (-7.0, "LeftUpLeg", "RightUpLeg"),
    "cmu_12_01_walk.bvh": (-2.0, "LeftUpLeg", "RightUpLeg"),
    "bvh_test2.bvh": (159.0, "LeftHip", "RightHip"),
    "test_freebvh.bvh": (3.0, "mixamorig:LeftUpLeg", "mixamorig:RightUpLeg"),
}
AXES = {"+Z": 0.0, "-Z": 180.0, "+X": 90.0, "-X": -90.0}


def _wrap(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


def _off_axis(deg: float) -> float:
    return _wrap(deg - 90.0 * round(deg / 90.0))


# (file, turn): every file turned to face each axis (to within its performer's own offset from
# the axis it faced), and three that face no axis (not snapped: turned exactly onto +Z)
def _to_axis(own: float, axis: float) -> float:
    """The turn that makes a performer facing ``own`` face ``axis`` (or near it, if snapped)."""
    near = own - _off_axis(own) if abs(_off_axis(own)) <= 20.0 else own
    return _wrap(axis - near)


CASES = [
    (f, _to_axis(own, a), name) for f, (own, _, _) in FILES.items() for name, a in AXES.items()
] + [
    ("bvh_test2.bvh", 0.0, "as-is-159"),
    ("cmu_12_01_walk.bvh", 45.0, "43"),
    ("01_01.bvh", -135.0, "-142"),
]


@pytest.fixture(scope="module")
def ada() -> Character:
    return load_character(REPO_ROOT / "characters" / "ada")


def _facing_on(character: Character, clip_name: str) -> float:
    """Facing of ``character`` playing ``clip_name`` over its first 0.3 s (degrees)."""
    clip = load_character_clip(character, clip_name)
    skel = character.skeleton
    motion = Keyframes(clip)
    total = np.zeros(3)
    for t in np.arange(1, 10) / 30.0:
        pose = motion.sample(float(t))
        mats = skel.pose_globals(pose)
        from scipy.spatial.transform import Rotation

        root = Rotation.from_quat(pose.root_rotation)
        for a, b in (("leftUpperLeg", "rightUpperLeg"), ("leftUpperArm", "rightUpperArm")):
            line = root.apply(mats[skel.humanoid[a], :3, 3] - mats[skel.humanoid[b], :3, 3])
            f = np.cross(line, [0.0, 1.0, 0.0])
            f[1] = 0.0
            total += f / np.linalg.norm(f)
    return math.degrees(math.atan2(total[0], total[2]))


def test_the_hand_read_facings_of_the_files_hold() -> None:
    """The table's own facings, read from the files' forward kinematics."""
    for file, (own, left, right) in FILES.items():
        bvh = load_bvh(TESTDATA / "bvh" / file)
        last = round(0.3 / bvh.frame_time)
        frames = [k for k in range(1, last + 1, max(1, last // 9)) if k < bvh.n_frames]
        assert abs(_wrap(hip_line_facing(bvh, left, right, frames) - own)) < 3.0, file


@pytest.mark.parametrize(
    ("file", "turn"), [c[:2] for c in CASES], ids=[f"{f}-{n}" for f, _, n in CASES]
)
def test_turned_bvh_is_detected_and_plays_facing_plus_z(
    tmp_path: Path, ada: Character, file: str, turn: float
) -> None:
    src = TESTDATA / "bvh" / file
    path = write_turned_bvh(src, tmp_path / f"turned_{file}", turn)
    original, turned = load_bvh(src), load_bvh(path)
    _, p0 = original.forward_kinematics()
    _, p1 = turned.forward_kinematics()
    np.testing.assert_allclose(p1, p0 @ yaw_matrix(turn).T, atol=1e-4)  # the fixture is right

    own, _, _ = FILES[file]
    frame = bvh_frame(turned)
    estimate = detect_heading(bvh_to_clip(turned), bvh_rest_positions(turned, frame))
    assert estimate is not None and estimate.confidence > 0.9
    expected_facing = _wrap(own + turn)
    assert abs(_wrap(estimate.facing_deg - expected_facing)) < 3.0, estimate.describe()
    if abs(_off_axis(expected_facing)) <= 20.0:  # near an axis: snapped to it
        axis_deg = expected_facing - _off_axis(expected_facing)
        assert estimate.snapped
        assert abs(_wrap(estimate.turn_deg + axis_deg)) < 1e-9
        residual = _wrap(estimate.facing_deg - axis_deg)
    else:
        assert not estimate.snapped
        assert abs(_wrap(estimate.turn_deg + estimate.facing_deg)) < 1e-9
        residual = 0.0

    ada.settings["clips"] = {"clip": str(path)}
    ada.settings["clip_options"] = {}  # the defaults: heading = "auto"
    played = _facing_on(ada, "clip")
    assert abs(_wrap(played - residual)) < 3.0, (played, residual, estimate.describe())
    assert abs(played) < 20.0


def test_the_bundled_clips_are_not_turned(ada: Character) -> None:
    """Ada's woz clip JSON files are authored facing +Z: ``auto`` leaves them exactly."""
    from woz_app.character.clip_files import load_clip
    from woz_app.character.clip_options import ClipOptions

    for name in ("wave", "step_forward", "turn_left", "idle"):
        src = ada_clip(name)
        raw = load_clip(src, target=ada.skeleton)
        notes: list[str] = []
        adapted = load_clip(src, target=ada.skeleton, options=ClipOptions(), notes=notes)
        assert notes == []
        for joint, track in raw.rotations.items():
            np.testing.assert_array_equal(adapted.rotations[joint].values, track.values)
        for a, b in ((raw.root_position, adapted.root_position),
                     (raw.root_rotation, adapted.root_rotation)):  # fmt: skip
            assert (a is None) == (b is None)
            if a is not None and b is not None:
                np.testing.assert_array_equal(a.values, b.values)


def ada_clip(name: str) -> str:
    return str(REPO_ROOT / "characters" / "ada" / "clips" / f"{name}.clip.json")


def test_files_already_facing_plus_z_play_as_before(ada: Character) -> None:
    """A clip that faced +Z (snapped) gets no turn: ``auto`` gives today's clip exactly."""
    from woz_app.character.clip_files import load_clip
    from woz_app.character.clip_options import ClipOptions

    for file in ("01_01.bvh", "cmu_12_01_walk.bvh", "test_freebvh.bvh"):
        src = TESTDATA / "bvh" / file
        raw = load_clip(src, target=ada.skeleton)
        notes: list[str] = []
        auto = load_clip(src, target=ada.skeleton, options=ClipOptions(), notes=notes)
        assert len(notes) == 1 and "not turned" in notes[0] and "snapped to 0°" in notes[0]
        assert raw.root_rotation is not None and auto.root_rotation is not None
        np.testing.assert_array_equal(auto.root_rotation.values, raw.root_rotation.values)
        assert raw.root_position is not None and auto.root_position is not None
        np.testing.assert_array_equal(auto.root_position.values, raw.root_position.values)


def test_a_turned_walk_walks_along_plus_z(tmp_path: Path, ada: Character) -> None:
    """The CMU walk performed along −X comes out walking along +Z (its travel turned too)."""
    path = write_turned_bvh(TESTDATA / "bvh" / "cmu_12_01_walk.bvh", tmp_path / "w.bvh", -90.0)
    ada.settings["clips"] = {"walk": str(path)}
    ada.settings["clip_options"] = {}
    clip = load_character_clip(ada, "walk")
    assert clip.root_position is not None
    travel = clip.root_position.values[-1] - clip.root_position.values[0]
    assert travel[2] > 2.0 and abs(travel[0]) < 0.2 * travel[2]


# ---------------------------------------------------------------------- the detector alone


def _t_pose(facing_deg: float, *, swap_sides: bool = False) -> dict[str, np.ndarray]:
    """A stick figure facing ``facing_deg`` (left at +X when facing +Z; feet point forward)."""
    side = -1.0 if swap_sides else 1.0
    bones = {
        "hips": [0, 1.0, 0],
        "spine": [0, 1.1, 0],
        "head": [0, 1.6, 0],
        "leftUpperArm": [0.2 * side, 1.4, 0],
        "rightUpperArm": [-0.2 * side, 1.4, 0],
        "leftUpperLeg": [0.1 * side, 0.95, 0],
        "rightUpperLeg": [-0.1 * side, 0.95, 0],
        "leftFoot": [0.1 * side, 0.1, 0],
        "rightFoot": [-0.1 * side, 0.1, 0],
        "leftToes": [0.1 * side, 0.02, 0.12],
        "rightToes": [-0.1 * side, 0.02, 0.12],
    }
    m = yaw_matrix(facing_deg)
    return {b: m @ np.array(p, dtype=float) for b, p in bones.items()}


@pytest.mark.parametrize(
    ("facing", "snapped", "turn"),
    [
        (0.0, True, 0.0),
        (180.0, True, 180.0),
        (90.0, True, -90.0),
        (-90.0, True, 90.0),
        (15.0, True, 0.0),  # within 20° of +Z: snapped, said so
        (-19.0, True, 0.0),
        (25.0, False, -25.0),
        (135.0, False, -135.0),
        (-160.0, True, 180.0),
    ],
)
def test_stick_figure_headings(facing: float, snapped: bool, turn: float) -> None:
    est = heading_from_positions([_t_pose(facing)])
    assert est is not None
    assert abs(_wrap(est.facing_deg - facing)) < 1e-9
    assert est.snapped is snapped
    assert abs(_wrap(est.turn_deg - turn)) < 1e-9
    assert est.confidence == pytest.approx(1.0)
    assert est.cues == ("shoulder line", "hip line", "toes")
    text = est.describe()
    assert ("snapped" in text) is snapped and text.count("\n") == 0


def test_toes_decide_when_the_side_labels_point_backwards() -> None:
    est = heading_from_positions([_t_pose(30.0, swap_sides=True)])
    assert est is not None and est.reversed_by_toes
    assert est.facing_deg == pytest.approx(30.0, abs=1e-9)
    assert "left/right labels" in est.describe()


def test_without_lines_the_hips_to_toes_direction_is_used() -> None:
    pose = {b: p for b, p in _t_pose(-120.0).items() if "Upper" not in b}
    est = heading_from_positions([pose])
    assert est is not None and est.cues == ("hips to toes",)
    assert est.facing_deg == pytest.approx(-120.0, abs=1e-6)


def test_no_cue_gives_none_and_disagreeing_frames_low_confidence() -> None:
    assert heading_from_positions([{"hips": np.zeros(3), "head": np.ones(3)}]) is None
    assert heading_from_positions([]) is None
    frames = [_t_pose(0.0), _t_pose(180.0)]
    frames = [{b: p for b, p in f.items() if "Toes" not in b} for f in frames]
    est = heading_from_positions(frames)
    assert est is None or est.confidence < 0.1


def test_snap_tolerance_zero_never_snaps() -> None:
    est = heading_from_positions([_t_pose(5.0)], snap_deg=0.0)
    assert isinstance(est, HeadingEstimate) and not est.snapped
    assert est.turn_deg == pytest.approx(-5.0)


def test_cmu_first_t_pose_frame_is_skipped() -> None:
    """CMU files start with a frame in the zero pose; the facing is read after it."""
    bvh = load_bvh(TESTDATA / "bvh" / "01_01.bvh")
    clip = bvh_to_clip(bvh)
    rest = bvh_rest_positions(bvh, bvh_frame(bvh))
    at_zero = heading_from_positions(clip_bone_positions(clip, rest, np.zeros(1)))
    assert at_zero is not None and abs(at_zero.facing_deg) < 1.0  # the T-pose frame
    est = detect_heading(clip, rest)
    assert est is not None and -9.0 < est.facing_deg < -4.0  # the performer, ~7° off +Z


@pytest.mark.parametrize("turn", [0.0, 180.0, 90.0, -90.0])
def test_a_vrma_clip_turned_is_read_on_its_own_skeleton(turn: float) -> None:
    """A foreign clip (VRMA: its own rest skeleton) is read the same way as a BVH."""
    from woz_app.character.clip_options import turn_clip
    from woz_app.character.vrma import read_vrma

    clip, rest = read_vrma(TESTDATA / "vrm" / "vrma" / "nop.vrma", None)
    est = detect_heading(turn_clip(clip, turn), rest)
    assert est is not None and est.snapped and est.confidence > 0.99
    assert abs(_wrap(est.facing_deg - turn)) < 1.0
    assert abs(_wrap(est.turn_deg + turn)) < 1e-9
    assert "-0°" not in est.describe()
