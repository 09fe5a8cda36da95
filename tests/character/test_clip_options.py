"""``[clips]`` options in ``character.toml``: parsing, refusals and what each option does.

Real clips: the CMU walk (``tests/data/bvh/cmu_12_01_walk.bvh``, 4.36 s, walks 4.3 m along +Z)
played on Ada, and woz clip JSON written here.  Root modes are defined in
``woz_app.character.clip_options``: ``in_place`` removes the horizontal travel (X, Z pinned to
the first frame) and keeps the height; ``horizontal`` keeps the travel and pins the height.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from tests.paths import REPO_ROOT, TESTDATA
from woz_app.character.character_file import load_character, read_character_file
from woz_app.character.clip_files import character_clips_all, load_character_clip, load_clip
from woz_app.character.clip_options import ClipOptions, trim_clip
from woz_app.character.errors import CharacterError
from woz_app.character.model import Character
from woz_app.errors import OutsideFolderError
from woz_app.motion.clip import ClipData, Interpolation, Track
from woz_app.motion.errors import ClipError
from woz_app.motion.keyframes import Keyframes

WALK = TESTDATA / "bvh" / "cmu_12_01_walk.bvh"


def _toml(tmp_path: Path, clips: str) -> Path:
    (tmp_path / "m.glb").write_bytes(b"")
    (tmp_path / "clips").mkdir(exist_ok=True)
    shutil.copy(WALK, tmp_path / "clips" / "walk.bvh")
    path = tmp_path / "character.toml"
    path.write_text(f'model = "m.glb"\n[clips]\n{clips}\n', encoding="utf-8")
    return path


# ---------------------------------------------------------------------- parsing


@pytest.mark.parametrize(
    ("entry", "expected"),
    [
        ('"clips/walk.bvh"', ClipOptions()),
        ('{ file = "clips/walk.bvh" }', ClipOptions()),
        ('{ file = "clips/walk.bvh", heading = "auto", root = "keep", scale = "auto" }',
         ClipOptions()),
        ('{ file = "clips/walk.bvh", heading = 180 }', ClipOptions(heading=180.0)),
        ('{ file = "clips/walk.bvh", heading = -90.5 }', ClipOptions(heading=-90.5)),
        ('{ file = "clips/walk.bvh", heading = 1e300 }', ClipOptions(heading=1e300)),
        ('{ file = "clips/walk.bvh", root = "in_place" }', ClipOptions(root="in_place")),
        ('{ file = "clips/walk.bvh", root = "horizontal" }', ClipOptions(root="horizontal")),
        ('{ file = "clips/walk.bvh", scale = 1 }', ClipOptions(scale=1.0)),
        ('{ file = "clips/walk.bvh", scale = 0.5 }', ClipOptions(scale=0.5)),
        ('{ file = "clips/walk.bvh", trim = [0.5, 2] }', ClipOptions(trim=(0.5, 2.0))),
    ],
)  # fmt: skip
def test_clip_entries_parse(tmp_path: Path, entry: str, expected: ClipOptions) -> None:
    settings = read_character_file(_toml(tmp_path, f"walk = {entry}"))
    assert settings["clips"] == {"walk": str(tmp_path / "clips" / "walk.bvh")}
    assert settings["clip_options"] == {"walk": expected}


@pytest.mark.parametrize(
    ("entry", "needles"),
    [
        ('{ file = "clips/walk.bvh", heding = 90 }',
         ["clips.walk.heding", "unknown clip option 'heding'", "did you mean 'heading'?"]),
        ('{ file = "clips/walk.bvh", rot = "keep" }',
         ["unknown clip option 'rot'", "did you mean 'root'?"]),
        ('{ file = "clips/walk.bvh", zzz = 1 }', ["unknown clip option 'zzz'", "known: file"]),
        ('{ file = "clips/walk.bvh", root = "inplace" }',
         ["clips.walk.root", "unknown root mode 'inplace'", "did you mean 'in_place'?"]),
        ('{ file = "clips/walk.bvh", root = 1 }', ["clips.walk.root", "not a number"]),
        ('{ file = "clips/walk.bvh", scale = nan }', ["clips.walk.scale", "not a positive finite"]),
        ('{ file = "clips/walk.bvh", scale = inf }', ["clips.walk.scale", "not a positive finite"]),
        ('{ file = "clips/walk.bvh", scale = 0 }', ["clips.walk.scale", "0 is not a positive"]),
        ('{ file = "clips/walk.bvh", scale = -2 }', ["clips.walk.scale", "-2 is not a positive"]),
        ('{ file = "clips/walk.bvh", scale = "big" }', ["clips.walk.scale", '"auto" or a']),
        ('{ file = "clips/walk.bvh", scale = true }', ["clips.walk.scale", "not a boolean"]),
        ('{ file = "clips/walk.bvh", scale = 1e300 }', ["clips.walk.scale", "at most 100"]),
        ('{ file = "clips/walk.bvh", heading = "north" }',
         ["clips.walk.heading", "'north'", '"auto" or a finite number of degrees']),
        ('{ file = "clips/walk.bvh", heading = inf }', ["clips.walk.heading", "finite number"]),
        ('{ file = "clips/walk.bvh", trim = [2, 1] }', ["clips.walk.trim", "0 <= start < end"]),
        ('{ file = "clips/walk.bvh", trim = [-1, 1] }', ["clips.walk.trim", "0 <= start < end"]),
        ('{ file = "clips/walk.bvh", trim = [1] }', ["clips.walk.trim", "[start_s, end_s]"]),
        ('{ file = "clips/walk.bvh", trim = [0, nan] }', ["clips.walk.trim", "finite"]),
        ('{ file = "clips/walk.bvh", trim = "0-1" }', ["clips.walk.trim", "[start_s, end_s]"]),
        ('{ heading = 90 }', ["clips.walk.file", "required: the clip file name"]),
        ('{ file = "" }', ["clips.walk.file", "required"]),
        ('""', ["clips.walk", "must be a clip file name"]),
        ("3", ["clips.walk", "a clip file name or a table", "not a number"]),
    ],
)  # fmt: skip
def test_bad_clip_entries_are_refused(tmp_path: Path, entry: str, needles: list[str]) -> None:
    path = _toml(tmp_path, f"walk = {entry}")
    with pytest.raises(CharacterError) as info:
        read_character_file(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    for needle in needles:
        assert needle in message, message


def test_a_table_entry_s_file_must_lie_inside_the_folder(tmp_path: Path) -> None:
    path = _toml(tmp_path, 'walk = { file = "../walk.bvh", root = "in_place" }')
    with pytest.raises(OutsideFolderError, match=r"clips\.walk\.file: '\.\./walk\.bvh' is outside"):
        read_character_file(path)


def test_existing_readers_see_name_to_file(tmp_path: Path) -> None:
    """``settings["clips"]`` stays name → file for both forms (summary, check, render read it)."""
    path = _toml(
        tmp_path, 'a = "clips/walk.bvh"\nb = { file = "clips/walk.bvh", root = "in_place" }'
    )
    settings = read_character_file(path)
    assert settings["clips"] == {n: str(tmp_path / "clips" / "walk.bvh") for n in ("a", "b")}
    assert all(isinstance(v, str) for v in settings["clips"].values())
    assert set(settings["clip_options"]) == {"a", "b"}


# ---------------------------------------------------------------------- effects on a clip


@pytest.fixture(scope="module")
def ada() -> Character:
    return load_character(REPO_ROOT / "characters" / "ada")


def _walk(ada: Character, options: ClipOptions) -> ClipData:
    ada.settings["clips"] = {"walk": str(WALK)}
    ada.settings["clip_options"] = {"walk": options}
    return load_character_clip(ada, "walk")


def _root(clip: ClipData) -> np.ndarray:
    assert clip.root_position is not None
    return clip.root_position.values


def test_plain_string_means_the_defaults(ada: Character) -> None:
    ada.settings["clips"] = {"walk": str(WALK)}
    ada.settings["clip_options"] = {}
    plain = load_character_clip(ada, "walk")
    default = _walk(ada, ClipOptions())
    np.testing.assert_array_equal(_root(plain), _root(default))
    assert plain.name == "walk" and plain.length == pytest.approx(523 * 0.0083333)


def test_root_modes(ada: Character) -> None:
    keep = _root(_walk(ada, ClipOptions()))
    in_place = _root(_walk(ada, ClipOptions(root="in_place")))
    horizontal = _root(_walk(ada, ClipOptions(root="horizontal")))
    assert keep[-1, 2] - keep[0, 2] > 3.0  # the walk travels along +Z
    # in_place: X and Z stay at the first frame's; the height (the walk's bob) is kept
    np.testing.assert_array_equal(
        in_place[:, [0, 2]], np.broadcast_to(keep[0, [0, 2]], (len(keep), 2))
    )
    np.testing.assert_array_equal(in_place[:, 1], keep[:, 1])
    assert np.ptp(keep[:, 1]) > 0.02
    # horizontal: the travel is kept, the height stays the first frame's
    np.testing.assert_array_equal(horizontal[:, [0, 2]], keep[:, [0, 2]])
    np.testing.assert_array_equal(horizontal[:, 1], np.full(len(keep), keep[0, 1]))


def test_scale_multiplies_the_clip_s_own_root_translation(ada: Character) -> None:
    one = _root(_walk(ada, ClipOptions(scale=1.0)))
    two = _root(_walk(ada, ClipOptions(scale=2.0)))
    auto = _root(_walk(ada, ClipOptions()))
    raw = load_clip(WALK)
    np.testing.assert_allclose(one, _root(raw), atol=1e-12)  # a number: no leg fitting
    np.testing.assert_allclose(two, 2.0 * one, atol=1e-12)
    ratio = auto[1:, 2] / np.where(one[1:, 2] == 0, np.nan, one[1:, 2])
    ratio = ratio[np.isfinite(ratio) & (np.abs(one[1:, 2]) > 0.1)]
    assert ratio.size and np.ptp(ratio) < 1e-9 and abs(ratio[0] - 1.0) > 0.01  # fitted to Ada


def test_heading_in_degrees_turns_the_root(ada: Character) -> None:
    zero = _walk(ada, ClipOptions(heading=0.0))
    turned = _walk(ada, ClipOptions(heading=90.0))
    rz, rt = _root(zero), _root(turned)
    # +90° about +Y: (x, y, z) → (z, y, −x)
    np.testing.assert_allclose(rt, np.stack([rz[:, 2], rz[:, 1], -rz[:, 0]], axis=1), atol=1e-9)
    assert zero.root_rotation is not None and turned.root_rotation is not None
    q = turned.root_rotation.values[0]
    q0 = zero.root_rotation.values[0]
    yaw = math.degrees(2 * math.atan2(q[1], q[3])) - math.degrees(2 * math.atan2(q0[1], q0[3]))
    assert yaw == pytest.approx(90.0, abs=1e-6)
    for bone, track in zero.rotations.items():  # the body's own rotations are untouched
        np.testing.assert_allclose(turned.rotations[bone].values, track.values, atol=1e-12)


def test_trim_shortens_and_shifts_the_clip(ada: Character) -> None:
    whole = _walk(ada, ClipOptions(heading=0.0))
    part = _walk(ada, ClipOptions(heading=0.0, trim=(1.0, 2.5)))
    assert part.length == pytest.approx(1.5)
    a, b = Keyframes(whole), Keyframes(part)
    for t in (0.0, 0.33, 1.0, 1.5):
        pa, pb = a.sample(1.0 + t), b.sample(t)
        for bone in ("hips", "leftUpperLeg", "rightLowerArm"):
            np.testing.assert_allclose(
                np.abs(pb.rotation(bone) @ pa.rotation(bone)), 1.0, atol=1e-9
            )
        offset = a.sample(1.0).root_position * np.array([1.0, 0.0, 1.0])
        np.testing.assert_allclose(pb.root_position, pa.root_position - offset, atol=1e-9)
    assert _root(part)[0, 0] == 0.0 and _root(part)[0, 2] == 0.0  # starts at the origin


def test_trim_of_cubic_tracks_keeps_their_shape() -> None:
    times = [0.0, 0.4, 1.0, 1.7, 2.0]
    angles = np.radians([0.0, 30.0, -10.0, 45.0, 0.0])
    quats = np.stack([np.zeros(5), np.sin(angles / 2), np.zeros(5), np.cos(angles / 2)], axis=1)
    clip = ClipData(
        "c",
        {"head": Track(times, quats, Interpolation.CUBIC)},
        {"smile": Track(times, [0.0, 0.5, 1.0, 0.2, 0.0], Interpolation.CUBIC)},
        root_position=Track(times, np.outer(np.arange(5.0), [1, 0.1, 2]), Interpolation.CUBIC),
    )
    part = trim_clip(clip, 0.25, 1.8)
    a, b = Keyframes(clip), Keyframes(part)
    for t in np.linspace(0.0, 1.55, 32):
        pa, pb = a.sample(0.25 + t), b.sample(t)
        dot = min(1.0, abs(float(pa.rotation("head") @ pb.rotation("head"))))
        assert 2.0 * math.acos(dot) < math.radians(0.05)
        assert pb.weight("smile") == pytest.approx(pa.weight("smile"), abs=1e-4)


@pytest.mark.parametrize("trim", [(0.0, 9.0), (5.0, 6.0)])
def test_trim_outside_the_clip_is_refused_naming_the_file(
    ada: Character, trim: tuple[float, float]
) -> None:
    with pytest.raises(ClipError) as info:
        _walk(ada, ClipOptions(trim=trim))
    message = str(info.value)
    assert str(WALK) in message and "lies outside the clip (0 to 4.358" in message
    assert "\n" not in message


def test_heading_auto_never_turns_woz_clip_json(tmp_path: Path, ada: Character) -> None:
    from woz_app.motion.clip import save_clip_json

    half = math.sqrt(0.5)
    clip = ClipData(
        "side",
        {"hips": Track([0, 1], [[0, 0, 0, 1], [0, 0, 0, 1]])},
        root_rotation=Track([0, 1], [[0, half, 0, half], [0, half, 0, half]]),
    )
    save_clip_json(clip, tmp_path / "side.clip.json")
    loaded = load_clip(tmp_path / "side.clip.json", target=ada.skeleton, options=ClipOptions())
    assert loaded.root_rotation is not None
    np.testing.assert_allclose(loaded.root_rotation.values[0], [0, half, 0, half], atol=1e-12)


def test_character_toml_to_the_desk_s_clip_list(tmp_path: Path) -> None:
    """End to end: a character folder whose ``[clips]`` turns and holds a walk on the spot."""
    from tests.character.bvh_turned import write_turned_bvh

    shutil.copy(REPO_ROOT / "characters" / "ada" / "ada.glb", tmp_path / "ada.glb")
    (tmp_path / "clips").mkdir()
    write_turned_bvh(WALK, tmp_path / "clips" / "walk_minus_z.bvh", 180.0)
    (tmp_path / "character.toml").write_text(
        'model = "ada.glb"\n[clips]\n'
        'away = "clips/walk_minus_z.bvh"\n'
        'spot = { file = "clips/walk_minus_z.bvh", root = "in_place", trim = [0.5, 2.5] }\n'
        'raw = { file = "clips/walk_minus_z.bvh", heading = 0 }\n',
        encoding="utf-8",
    )
    character = load_character(tmp_path)
    clips, problems = character_clips_all(character)
    assert problems == []
    away, spot, raw = clips["away"], clips["spot"], clips["raw"]
    assert _root(away)[-1, 2] > 3.0  # turned: walks towards +Z
    assert _root(raw)[-1, 2] < -3.0  # heading = 0: walks away along −Z as recorded
    assert spot.length == pytest.approx(2.0)
    assert np.ptp(_root(spot)[:, [0, 2]]) == 0.0 and np.ptp(_root(spot)[:, 1]) > 0.01


# ---------------------------------------------------------------------- skeleton not matched

_TAIL_BVH = """HIERARCHY
ROOT Base
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Seg1
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Seg2
    {
      OFFSET 0 10 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 10 0
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.1
0 0 0 0 0 0 0 0 0 0 0 0
0 0 0 10 0 0 5 0 0 5 0 0
"""


def test_a_clip_whose_skeleton_cannot_be_matched_names_the_missing_bones(
    tmp_path: Path, ada: Character
) -> None:
    path = tmp_path / "snake.bvh"
    path.write_text(_TAIL_BVH, encoding="utf-8")
    ada.settings["clips"] = {"snake": str(path), "walk": str(WALK)}
    ada.settings["clip_options"] = {}
    with pytest.raises(ClipError) as info:
        load_character_clip(ada, "snake")
    message = str(info.value)
    assert message == (
        f"{path}: the clip's skeleton matches only 1 of the character's 15 required humanoid "
        "bones; missing: spine, head, leftUpperLeg, leftLowerLeg, leftFoot (+9 more) (name its "
        "joints in the usual way, e.g. LeftArm/LeftForeArm, or map them)"
    )
    clips, problems = character_clips_all(ada)  # the desk's list: reported, the others load
    assert "walk" in clips and "snake" not in clips
    assert len(problems) == 1 and problems[0].startswith("clip 'snake': ")
    with pytest.raises(ClipError, match="matches only 1 of"):  # behaviour-file loaders too
        load_clip(path, target=ada.skeleton)


def test_an_upper_body_clip_still_fits(tmp_path: Path, ada: Character) -> None:
    """Half the required bones are enough: a clip without legs is not refused."""
    from woz_app.character.fitting import check_matched

    clip = ClipData("arms", {})
    upper = ["hips", "spine", "head", "leftUpperArm", "leftLowerArm", "leftHand",
             "rightUpperArm", "rightLowerArm", "rightHand"]  # fmt: skip
    check_matched(clip, ada.skeleton.humanoid, upper, "x.bvh")
    expected = r"x\.bvh: .* only 7 of .*; missing: leftUpperLeg, .* \(\+3 more\)"
    with pytest.raises(ClipError, match=expected):
        check_matched(clip, ada.skeleton.humanoid, upper[:7], "x.bvh")
    check_matched(clip, {}, [], "x.bvh")  # a target without humanoid bones is not checked
    check_matched(clip, {"hips": 0, "spine": 1, "head": 2}, ["hips", "spine"], "x.bvh")


def test_an_unclear_facing_is_left_as_it_is_and_said(ada: Character) -> None:
    """Shoulders twisted 150° against the hips: the cues disagree, ``auto`` turns nothing."""
    from woz_app.character.clip_files import adapt_clip
    from woz_app.character.fitting import skeleton_rest_positions

    def yaw(deg: float) -> list[float]:
        h = math.radians(deg) / 2
        return [0.0, math.sin(h), 0.0, math.cos(h)]

    clip = ClipData(
        "twist",
        {"chest": Track([0.0, 1.0], [yaw(150.0), yaw(150.0)])},
        root_rotation=Track([0.0, 1.0], [yaw(60.0), yaw(60.0)]),
        root_position=Track([0.0, 1.0], [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    )
    rest = skeleton_rest_positions(ada.skeleton)
    notes: list[str] = []
    out = adapt_clip(clip, rest, None, ClipOptions(), source="twist.bvh", notes=notes)
    assert len(notes) == 1 and notes[0].startswith("twist.bvh: the facing is unclear")
    assert "not turned" in notes[0]
    assert out.root_rotation is not None
    np.testing.assert_allclose(out.root_rotation.values[0], yaw(60.0), atol=1e-12)
    # the same clip without the twist is read clearly and turned back by 60°
    plain = ClipData("plain", {}, root_rotation=clip.root_rotation)
    notes.clear()
    turned = adapt_clip(plain, rest, None, ClipOptions(), source="plain.bvh", notes=notes)
    assert "turned by -60° to face +Z" in notes[0]
    assert turned.root_rotation is not None
    np.testing.assert_allclose(np.abs(turned.root_rotation.values[0]), [0, 0, 0, 1], atol=1e-12)
