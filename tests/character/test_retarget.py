"""BVH → ClipData retargeting obeys docs/conventions.md on any skeleton.

The expected values are computed here with plain forward kinematics (scipy Euler angles, the
BVH channel orders, matrix products), independently of the parser's and converter's own maths.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.paths import TESTDATA
from woz_app.character.bvh import BvhFile, load_bvh, parse_bvh
from woz_app.character.bvh_clip import bvh_frame, bvh_skeleton, bvh_to_clip
from woz_app.character.humanoid import guess_humanoid
from woz_app.motion.clip import ClipData
from woz_app.motion.names import HUMANOID_PARENT
from woz_app.motion.pose import Pose

REAL = ["cmu_12_01_walk.bvh", "bvh_test2.bvh", "test_freebvh.bvh"]


def _bvh(name: str) -> BvhFile:
    path = TESTDATA / "bvh" / name
    if not path.exists():
        pytest.fail(f"test data {path} not present")
    return load_bvh(path)


def _fk(bvh: BvhFile, frame: int) -> tuple[list[Rotation], np.ndarray]:
    """Independent FK: global rotations and positions of every joint at one frame."""
    row = bvh.frames[frame]
    rots: list[Rotation] = []
    pos = np.zeros((bvh.n_joints, 3))
    for j, joint in enumerate(bvh.joints):
        start = bvh.channel_start[j]
        vals = dict(zip(joint.channels, row[start : start + len(joint.channels)], strict=True))
        order = joint.rotation_order
        local = (
            Rotation.from_euler(order, [vals[f"{a}rotation"] for a in order], degrees=True)
            if order
            else Rotation.identity()
        )
        t = np.array(joint.offset, dtype=float)
        for axis, comp in enumerate("XYZ"):
            if f"{comp}position" in vals:
                # the files here use OFFSET 0 on channel-bearing joints: add
                t[axis] += vals[f"{comp}position"]
        if joint.parent < 0:
            rots.append(local)
            pos[j] = t
        else:
            rots.append(rots[joint.parent] * local)
            pos[j] = pos[joint.parent] + rots[joint.parent].apply(t)
    return rots, pos


def _clip_pose(clip: ClipData, frame: int) -> Pose:
    return Pose.from_channels(
        rotations={n: t.values[frame] for n, t in clip.rotations.items()},
        root_position=None if clip.root_position is None else clip.root_position.values[frame],
        root_rotation=None if clip.root_rotation is None else clip.root_rotation.values[frame],
    )


def _same_rotation(a: Rotation, b: Rotation, atol: float = 1e-9) -> bool:
    return bool((a.inv() * b).magnitude() < atol)


class Target:
    """A synthetic target skeleton of the mapped bones with random local bone axes.

    Rest joint positions are the BVH's (scaled, metres) but every joint's global rest rotation
    is random, as in a DCC-exported glTF, so only the convention makes the clip transfer.
    """

    def __init__(self, bvh: BvhFile, humanoid: dict[str, str], scale: float, seed: int) -> None:
        rng = np.random.default_rng(seed)
        rest = bvh.rest_positions() * scale
        self.bones = [b for b in HUMANOID_PARENT if b in humanoid]
        self.parent: dict[str, str | None] = {}
        for b in self.bones:
            p = HUMANOID_PARENT[b]
            while p is not None and p not in humanoid:
                p = HUMANOID_PARENT[p]
            self.parent[b] = p
        self.pos = {b: rest[bvh.index(humanoid[b])] for b in self.bones}
        self.g = {b: Rotation.from_quat(rng.normal(size=4)) for b in self.bones}
        self.local_r: dict[str, Rotation] = {}
        self.local_t: dict[str, np.ndarray] = {}
        for b in self.bones:
            p = self.parent[b]
            if p is None:
                self.local_r[b] = self.g[b]
                self.local_t[b] = self.pos[b] - self.pos["hips"] + [0, 0.95, 0]
            else:
                self.local_r[b] = self.g[p].inv() * self.g[b]
                self.local_t[b] = self.g[p].inv().apply(self.pos[b] - self.pos[p])

    def pose(self, pose: Pose) -> tuple[dict[str, Rotation], dict[str, np.ndarray]]:
        """World rotations and positions with local = L · (G⁻¹ q G) and the root applied."""
        root = Rotation.from_quat(pose.root_rotation)
        world_r: dict[str, Rotation] = {}
        world_t: dict[str, np.ndarray] = {}
        for b in self.bones:
            q = Rotation.from_quat(pose.rotation(b))
            local = self.local_r[b] * (self.g[b].inv() * q * self.g[b])
            p = self.parent[b]
            if p is None:
                world_r[b] = root * local
                world_t[b] = pose.root_position + root.apply(self.local_t[b])
            else:
                world_r[b] = world_r[p] * local
                world_t[b] = world_t[p] + world_r[p].apply(self.local_t[b])
        return world_r, world_t


@pytest.mark.parametrize("name", REAL)
def test_clip_reproduces_world_orientations_on_a_skeleton_with_other_bone_axes(name: str) -> None:
    bvh = _bvh(name)
    clip = bvh_to_clip(bvh)
    frame_info = bvh_frame(bvh)
    humanoid = frame_info.humanoid
    c = Rotation.from_quat(frame_info.rotation)
    assert c.magnitude() < 1e-12  # these files are Y-up, facing +Z already
    target = Target(bvh, humanoid, frame_info.scale, seed=len(name))
    for frame in (0, bvh.n_frames // 3, bvh.n_frames - 1):
        rots, pos = _fk(bvh, frame)
        world_r, world_t = target.pose(_clip_pose(clip, frame))
        for bone in target.bones:
            j = bvh.index(humanoid[bone])
            # world delta relative to rest: BVH rest is the zero pose (G_rest = 1)
            expected = rots[j]
            got = world_r[bone] * target.g[bone].inv()
            assert _same_rotation(got, expected, 1e-8), (name, frame, bone)
            # directly connected mapped bones point the same way
            p = target.parent[bone]
            if p is not None and bvh.parents[j] == bvh.index(humanoid[p]):
                d_bvh = pos[j] - pos[bvh.parents[j]]
                if np.linalg.norm(d_bvh) < 1e-9:
                    continue  # zero-length bone (CMU LowerBack, LeftShoulder)
                d_tgt = world_t[bone] - world_t[p]
                np.testing.assert_allclose(
                    d_tgt / np.linalg.norm(d_tgt), d_bvh / np.linalg.norm(d_bvh), atol=1e-8
                )


def test_root_channels_hold_heading_and_hips_translation() -> None:
    bvh = _bvh("cmu_12_01_walk.bvh")
    clip = bvh_to_clip(bvh)
    info = bvh_frame(bvh)
    assert clip.root_position is not None and clip.root_rotation is not None
    hips = bvh.index(info.humanoid["hips"])
    heading = Rotation.from_quat(clip.root_rotation.values)
    # the heading is a pure rotation about +Y
    rv = heading.as_rotvec()
    np.testing.assert_allclose(rv[:, [0, 2]], 0.0, atol=1e-12)
    # hips = heading · remainder = the BVH hips rotation
    for frame in (0, 100, 523):
        rots, _pos = _fk(bvh, frame)
        total = heading[frame] * Rotation.from_quat(clip.rotations["hips"].values[frame])
        assert _same_rotation(total, rots[hips])
    # root position: hips displacement × scale, relative to the first frame horizontally
    p0 = _fk(bvh, 0)[1][hips]
    p1 = _fk(bvh, 523)[1][hips]
    delta = clip.root_position.values[523] - clip.root_position.values[0]
    np.testing.assert_allclose(delta, (p1 - p0) * info.scale, atol=1e-9)
    np.testing.assert_allclose(clip.root_position.values[0, [0, 2]], 0.0, atol=1e-12)
    # a walk: about 4.3 m forward along +Z, the hips staying within ±0.15 m of rest height
    assert 3.5 < delta[2] < 5.0
    assert np.all(np.abs(clip.root_position.values[:, 1]) < 0.15)
    assert info.scale * info.hip_height == pytest.approx(0.95)


def test_default_scale_maps_rest_hip_height_to_095_m() -> None:
    bvh = _bvh("test_freebvh.bvh")
    info = bvh_frame(bvh)
    rest = bvh.rest_positions()
    sites = bvh.rest_end_sites()
    lowest = min(rest[:, 1].min(), sites[:, 1].min())
    assert info.hip_height == pytest.approx(rest[0, 1] - lowest)
    assert info.scale == pytest.approx(0.95 / (rest[0, 1] - lowest))
    assert bvh_frame(bvh, scale=0.01).scale == 0.01


# ---------------------------------------------------------------------- synthetic files

CHAIN = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT LHipJoint
  {
    OFFSET 0 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftUpLeg
    {
      OFFSET 10 -5 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftLeg
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -45 0
        }
      }
    }
  }
  JOINT RightUpLeg
  {
    OFFSET -10 -5 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT RightLeg
    {
      OFFSET 0 -40 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 -45 0
      }
    }
  }
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Head
    {
      OFFSET 0 50 0
      CHANNELS 3 Zrotation Xrotation Yrotation
    }
  }
}
MOTION
Frames: %d
Frame Time: 0.04
%s
"""
# columns: hips xyz + zxy, LHipJoint, LeftUpLeg, LeftLeg, RightUpLeg, RightLeg, Spine, Head
N_COLS = 6 + 3 * 7


def _chain(rows: list[list[float]]) -> BvhFile:
    data = "\n".join(" ".join(f"{v:g}" for v in r) for r in rows)
    return parse_bvh(CHAIN % (len(rows), data))


def _row(**angles: tuple[float, float, float]) -> list[float]:
    order = ["LHipJoint", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg", "Spine", "Head"]
    row = [0.0, 90.0, 0.0, *angles.get("Hips", (0, 0, 0))]
    for joint in order:
        row += list(angles.get(joint, (0, 0, 0)))
    assert len(row) == N_COLS
    return row


def test_rest_frame_gives_identity_rotations_and_zero_root() -> None:
    bvh = _chain([_row(), _row(Spine=(0, 20, 0))])
    clip = bvh_to_clip(bvh)
    assert set(clip.rotations) == {
        "hips",
        "spine",
        "head",
        "leftUpperLeg",
        "leftLowerLeg",
        "rightUpperLeg",
        "rightLowerLeg",
    }
    for name, track in clip.rotations.items():
        q = track.values[0]
        assert abs(abs(q[3]) - 1.0) < 1e-12, name
    assert clip.root_position is not None and clip.root_rotation is not None
    np.testing.assert_allclose(clip.root_position.values[0], 0.0, atol=1e-12)
    assert abs(abs(clip.root_rotation.values[0, 3]) - 1.0) < 1e-12
    assert clip.duration == pytest.approx(0.04)


def test_unmapped_intermediate_joint_is_folded_into_its_mapped_child() -> None:
    bvh = _chain([_row(LHipJoint=(30, 0, 0))])  # 30° about Z on the unmapped joint
    clip = bvh_to_clip(bvh)
    assert "LHipJoint" not in guess_humanoid(bvh.names).values()
    got = Rotation.from_quat(clip.rotations["leftUpperLeg"].values[0])
    assert _same_rotation(got, Rotation.from_euler("z", 30, degrees=True))
    # the child of the mapped joint is unaffected (its delta is relative to leftUpperLeg)
    knee = Rotation.from_quat(clip.rotations["leftLowerLeg"].values[0])
    assert knee.magnitude() < 1e-12


def test_heading_goes_to_root_rotation_and_the_rest_to_hips() -> None:
    # hips: yaw 90° then pitch 20° (intrinsic ZXY order: z=0, x=20, y=90 → R = Rx(20)·Ry(90))
    bvh = _chain([_row(Hips=(0, 0, 90)), _row(Hips=(0, 20, 0))])
    clip = bvh_to_clip(bvh)
    assert clip.root_rotation is not None
    heading = Rotation.from_quat(clip.root_rotation.values)
    assert _same_rotation(heading[0], Rotation.from_euler("y", 90, degrees=True))
    assert Rotation.from_quat(clip.rotations["hips"].values[0]).magnitude() < 1e-12
    # pure pitch: no heading
    assert heading[1].magnitude() < 1e-12
    hips1 = Rotation.from_quat(clip.rotations["hips"].values[1])
    assert _same_rotation(hips1, Rotation.from_euler("x", 20, degrees=True))


def test_root_position_is_scaled_hips_displacement_from_standing() -> None:
    rows = [_row(), _row()]
    rows[1][0:3] = [5.0, 80.0, 20.0]  # moved 5 right, 10 down, 20 forward (file units)
    bvh = _chain(rows)
    info = bvh_frame(bvh)
    assert info.hip_height == pytest.approx(90.0)  # 5 + 40 + 45 down to the foot tips
    clip = bvh_to_clip(bvh, floor=0.0)
    assert clip.root_position is not None
    s = 0.95 / 90.0
    np.testing.assert_allclose(clip.root_position.values[0], [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(clip.root_position.values[1], [5 * s, -10 * s, 20 * s])
    clip2 = bvh_to_clip(bvh, scale=0.01, floor=0.0)
    assert clip2.root_position is not None
    np.testing.assert_allclose(clip2.root_position.values[1], [0.05, -0.1, 0.2])


def test_z_up_file_matches_the_y_up_file() -> None:
    # the same motion authored Z-up (facing −Y): offsets and positions (x, y, z) → (x, −z, y)
    text_y = CHAIN % (1, " ".join(f"{v:g}" for v in _row(Spine=(10, 20, 30))))
    bvh_y = parse_bvh(text_y)

    def to_z(line: str) -> str:
        parts = line.split()
        x, y, z = (float(v) for v in parts[1:4])
        return line.replace(" ".join(parts[1:4]), f"{x:g} {-z:g} {y:g}")

    lines = [to_z(ln) if ln.strip().startswith("OFFSET") else ln for ln in text_y.splitlines()]
    # Spine rotation: the Y-up Euler angles as a Z-up rotation, written as ZXY angles
    conv = Rotation.from_euler("x", 90, degrees=True)
    spine_y = Rotation.from_euler("ZXY", [10, 20, 30], degrees=True)
    spine_z = conv * spine_y * conv.inv()
    row = _row()
    row[0:3] = [0.0, 0.0, 90.0]
    row[6 + 3 * 5 : 6 + 3 * 6] = list(spine_z.as_euler("ZXY", degrees=True))
    lines[-1] = " ".join(f"{v:.12g}" for v in row)
    bvh_z = parse_bvh("\n".join(lines) + "\n")
    clip_y = bvh_to_clip(bvh_y)
    clip_z = bvh_to_clip(bvh_z, up_axis="z")
    for name, track in clip_y.rotations.items():
        a = Rotation.from_quat(track.values[0])
        b = Rotation.from_quat(clip_z.rotations[name].values[0])
        assert _same_rotation(a, b, 1e-9), name
    assert bvh_frame(bvh_z, up_axis="z").scale == pytest.approx(bvh_frame(bvh_y).scale)


def test_facing_auto_turns_a_rig_that_faces_minus_z() -> None:
    # mirror the rig: left leg at −X means it faces −Z
    text = CHAIN % (1, " ".join(f"{v:g}" for v in _row(Spine=(0, 20, 0))))
    text = text.replace("OFFSET 10 -5 0", "OFFSET @ -5 0").replace(
        "OFFSET -10 -5 0", "OFFSET 10 -5 0"
    )
    bvh = parse_bvh(text.replace("OFFSET @ -5 0", "OFFSET -10 -5 0"))
    info = bvh_frame(bvh)
    assert _same_rotation(
        Rotation.from_quat(info.rotation), Rotation.from_euler("y", 180, degrees=True)
    )
    # a +20° pitch about the file's X becomes −20° about scene X after the turn
    clip = bvh_to_clip(bvh)
    got = Rotation.from_quat(clip.rotations["spine"].values[0])
    assert _same_rotation(got, Rotation.from_euler("x", -20, degrees=True))
    keep = bvh_to_clip(bvh, facing="keep")
    got = Rotation.from_quat(keep.rotations["spine"].values[0])
    assert _same_rotation(got, Rotation.from_euler("x", 20, degrees=True))


def test_all_joints_mode_plays_on_the_bvh_skeleton() -> None:
    bvh = _bvh("cmu_12_01_walk.bvh")
    clip = bvh_to_clip(bvh, joints="all")
    assert len(clip.rotations) == bvh.n_joints
    assert "LHipJoint" in clip.rotations and "leftUpperLeg" in clip.rotations
    skel = bvh_skeleton(bvh)
    info = bvh_frame(bvh)
    frame = 200
    rots, pos = _fk(bvh, frame)
    pose = _clip_pose(clip, frame)
    globals_ = skel.pose_globals(pose)
    root = Rotation.from_quat(pose.root_rotation)
    hips = bvh.index(info.humanoid["hips"])
    for j in range(bvh.n_joints):
        world = root * Rotation.from_matrix(globals_[j, :3, :3])
        assert _same_rotation(world, rots[j], 1e-8), bvh.names[j]
        # positions relative to the hips match the scaled BVH
        rel = root.apply(globals_[j, :3, 3] - globals_[hips, :3, 3])
        np.testing.assert_allclose(rel, (pos[j] - pos[hips]) * info.scale, atol=1e-9)


def test_errors() -> None:
    from woz_app.motion.errors import ClipError

    bvh = _chain([_row()])
    with pytest.raises(ClipError, match="up_axis"):
        bvh_to_clip(bvh, up_axis="x")
    with pytest.raises(ClipError, match="names no joint 'Nope'"):
        bvh_to_clip(bvh, humanoid={"hips": "Nope"})
    with pytest.raises(ClipError, match="no frames"):
        bvh_to_clip(parse_bvh(CHAIN % (0, "")))


def test_bvh_clip_on_the_vrm_test_skeleton_keeps_world_orientations() -> None:
    """A CMU walk on basic_armature_vrm1.vrm (53 bones, its own bone axes and rest pose)."""
    from woz_app.character.gltf import load_model

    path = TESTDATA / "vrm" / "vrm1" / "basic_armature_vrm1.vrm"
    if not path.exists():
        pytest.fail(f"test data {path} not present")
    from woz_app.character.fitting import fit_clip_to_bones

    skel = load_model(path).skeleton
    bvh = _bvh("cmu_12_01_walk.bvh")
    raw = bvh_to_clip(bvh)
    assert "upperChest" in raw.rotations and "upperChest" not in skel.humanoid
    clip = fit_clip_to_bones(raw, skel.humanoid)
    assert "upperChest" not in clip.rotations
    humanoid = bvh_frame(bvh).humanoid
    common = [b for b in clip.rotations if b in skel.humanoid]
    assert len(common) >= 20
    g_rest = Rotation.from_quat(skel.rest_global_rotation)
    for frame in (0, 260, 523):
        rots, _ = _fk(bvh, frame)
        pose = _clip_pose(clip, frame)
        mats = skel.pose_globals(pose)
        root = Rotation.from_quat(pose.root_rotation)
        for bone in common:
            node = skel.humanoid[bone]
            world = root * Rotation.from_matrix(mats[node, :3, :3]) * g_rest[node].inv()
            # upperChest (absent on this VRM) is folded into neck and the shoulders
            expected = rots[bvh.index(humanoid[bone])]
            assert _same_rotation(world, expected, 1e-6), (frame, bone)


def test_fit_clip_to_bones_composes_missing_bones_into_children() -> None:
    from woz_app.character.fitting import fit_clip_to_bones
    from woz_app.motion.clip import Track

    a, b = Rotation.from_euler("x", 30, degrees=True), Rotation.from_euler("y", 40, degrees=True)
    c = Rotation.from_euler("z", 10, degrees=True)
    clip = ClipData(
        "c",
        {
            "chest": Track([0, 1], [a.as_quat(), a.as_quat()]),
            "upperChest": Track([0, 1], [b.as_quat(), b.as_quat()]),
            "neck": Track([0, 0.5, 1], [c.as_quat()] * 3),
            "leftThumbDistal": Track([0], [a.as_quat()]),
        },
    )
    bones = {"hips", "spine", "chest", "neck", "head", "leftShoulder"}
    fitted = fit_clip_to_bones(clip, bones)
    assert set(fitted.rotations) == {"chest", "neck", "leftShoulder"}
    assert _same_rotation(Rotation.from_quat(fitted.rotations["neck"].values[1]), b * c)
    np.testing.assert_array_equal(fitted.rotations["neck"].times, [0, 0.5, 1])
    assert _same_rotation(Rotation.from_quat(fitted.rotations["leftShoulder"].values[0]), b)
    assert fit_clip_to_bones(clip, [*bones, "upperChest", "leftThumbDistal"]) is clip


@pytest.mark.parametrize("name", ["bvh_test2.bvh", "cmu_12_01_walk.bvh", "test_freebvh.bvh"])
def test_fitted_clip_reproduces_absolute_bone_directions_on_a_t_pose_vrm(name: str) -> None:
    """Biovision's arms-down and CMU's splayed-legs zero poses still land right on a T-pose."""
    from woz_app.character.clip_files import load_clip
    from woz_app.character.gltf import load_model

    path = TESTDATA / "vrm" / "vrm1" / "basic_armature_vrm1.vrm"
    if not path.exists():
        pytest.fail(f"test data {path} not present")
    skel = load_model(path).skeleton
    bvh = _bvh(name)
    humanoid = bvh_frame(bvh).humanoid
    clip = load_clip(TESTDATA / "bvh" / name, target=skel)
    pairs = [
        (f"{s}{a}", f"{s}{b}")
        for s in ("left", "right")
        for a, b in (("UpperArm", "LowerArm"), ("LowerArm", "Hand"), ("UpperLeg", "LowerLeg"),
                     ("LowerLeg", "Foot"))
    ]  # fmt: skip
    for frame in (0, bvh.n_frames // 2, bvh.n_frames - 1):
        _, pos = _fk(bvh, frame)
        pose = _clip_pose(clip, frame)
        mats = skel.pose_globals(pose)
        root = Rotation.from_quat(pose.root_rotation)
        for a, b in pairs:
            ja, jb = bvh.index(humanoid[a]), bvh.index(humanoid[b])
            assert bvh.parents[jb] == ja
            d_bvh = pos[jb] - pos[ja]
            na, nb = skel.humanoid[a], skel.humanoid[b]
            d_vrm = root.apply(mats[nb, :3, 3] - mats[na, :3, 3])
            np.testing.assert_allclose(
                d_vrm / np.linalg.norm(d_vrm), d_bvh / np.linalg.norm(d_bvh), atol=1e-6,
                err_msg=f"{name} frame {frame} {a}",
            )  # fmt: skip


def test_align_rest_is_the_identity_for_equal_rest_poses() -> None:
    from woz_app.character.fitting import align_rest

    bvh = _bvh("cmu_12_01_walk.bvh")
    clip = bvh_to_clip(bvh)
    from woz_app.character.bvh_clip import bvh_rest_positions

    rest = bvh_rest_positions(bvh, bvh_frame(bvh))
    same = align_rest(clip, rest, rest)
    assert set(same.rotations) == set(clip.rotations)
    for bone, track in clip.rotations.items():
        np.testing.assert_allclose(same.rotations[bone].values, track.values, atol=1e-12)


def test_fit_clip_scales_root_translation_by_leg_length() -> None:
    from woz_app.character.bvh_clip import bvh_rest_positions
    from woz_app.character.fitting import fit_clip, leg_length, skeleton_rest_positions
    from woz_app.character.gltf import load_model

    path = TESTDATA / "vrm" / "vrm1" / "basic_armature_vrm1.vrm"
    if not path.exists():
        pytest.fail(f"test data {path} not present")
    skel = load_model(path).skeleton
    bvh = _bvh("cmu_12_01_walk.bvh")
    clip = bvh_to_clip(bvh)
    src = bvh_rest_positions(bvh, bvh_frame(bvh))
    tgt = skeleton_rest_positions(skel)
    fitted = fit_clip(clip, skel, src)
    assert clip.root_position is not None and fitted.root_position is not None
    src_h = src["hips"][1] - (src["leftFoot"][1] + src["rightFoot"][1]) / 2
    tgt_h = tgt["hips"][1] - (tgt["leftFoot"][1] + tgt["rightFoot"][1]) / 2
    assert leg_length(src) == pytest.approx(src_h)
    np.testing.assert_allclose(
        fitted.root_position.values, clip.root_position.values * (tgt_h / src_h)
    )
    unscaled = fit_clip(clip, skel, src, scale_root=False)
    assert unscaled.root_position is clip.root_position
