"""glTF / VRMA animations → ClipData: names, durations, morph tracks, the rest-relative
convention, exact CUBICSPLINE conversion, folding and the root split.

Expected names and durations are read from the files' JSON here (accessor ``max`` of the
sampler inputs), independently of the loader.
"""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.paths import TESTDATA
from woz_app.character.clip_files import clip_loaders, load_clip, split_src
from woz_app.character.gltf import load_model
from woz_app.character.gltf_clips import animation_clip, character_clips, sample_channel_at
from woz_app.character.model import Animation, AnimationChannel, Character
from woz_app.character.skeleton import Skeleton
from woz_app.character.vrma import load_vrma
from woz_app.motion.clip import Interpolation, Track
from woz_app.motion.errors import ClipError
from woz_app.motion.pose import Pose

FILES = [
    "gltf/RiggedSimple.glb",
    "gltf/RiggedFigure.glb",
    "gltf/AnimatedMorphCube.glb",
    "gltf/MorphStressTest/MorphStressTest.gltf",
    "gltf/SimpleMorph/SimpleMorph.gltf",
    "gltf/SimpleSkin.gltf",
    "vrm/vrma/nop.vrma",
]


def _path(rel: str) -> Path:
    path = TESTDATA / rel
    if not path.exists():
        pytest.fail(f"test data {path} not present")
    return path


def _json(path: Path) -> dict[str, Any]:
    raw = path.read_bytes()
    if raw[:4] == b"glTF":
        length = struct.unpack_from("<I", raw, 12)[0]
        doc: dict[str, Any] = json.loads(raw[20 : 20 + length])
        return doc
    doc = json.loads(raw)
    return doc


def _expected_clips(doc: dict[str, Any]) -> dict[str, float]:
    out: dict[str, float] = {}
    for i, anim in enumerate(doc.get("animations", [])):
        name = anim.get("name") or f"animation_{i}"
        inputs = {s["input"] for s in anim["samplers"]}
        out[name] = max(doc["accessors"][a]["max"][0] for a in inputs)
    return out


@pytest.mark.parametrize("rel", FILES)
def test_clip_names_and_durations(rel: str) -> None:
    path = _path(rel)
    expected = _expected_clips(_json(path))
    character = load_model(path)
    clips = character_clips(character, joints="all")
    assert set(clips) == set(expected)
    for name, duration in expected.items():
        assert clips[name].name == name
        assert clips[name].length == pytest.approx(duration, rel=1e-6, abs=1e-7)
        # the same through the src= loader
        src = str(path) if rel.endswith(".vrma") else f"{path}#{name}"
        via = load_clip(src)
        assert via.length == pytest.approx(duration, rel=1e-6, abs=1e-7)


@pytest.mark.parametrize(
    ("rel", "names"),
    [
        ("gltf/MorphStressTest/MorphStressTest.gltf", [f"Key {i}" for i in range(1, 9)]),
        ("gltf/SimpleMorph/SimpleMorph.gltf", None),
        ("gltf/AnimatedMorphCube.glb", None),
    ],
)
def test_weights_channels_become_morph_tracks_by_target_name(
    rel: str, names: list[str] | None
) -> None:
    path = _path(rel)
    doc = _json(path)
    character = load_model(path)
    mesh_names = list(character.meshes[0].target_names)
    if names is not None:
        assert mesh_names == names == doc["meshes"][0]["extras"]["targetNames"]
    for clip in character_clips(character).values():
        assert sorted(clip.weights) == sorted(mesh_names)
        assert not clip.rotations


def test_weight_values_equal_the_raw_sampler_output() -> None:
    path = _path("gltf/SimpleMorph/SimpleMorph.gltf")
    doc = _json(path)
    anim = doc["animations"][0]
    sampler = anim["samplers"][anim["channels"][0]["sampler"]]

    def accessor(index: int) -> np.ndarray:
        acc = doc["accessors"][index]
        view = doc["bufferViews"][acc["bufferView"]]
        data = (path.parent / doc["buffers"][view["buffer"]]["uri"]).read_bytes()
        width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        arr = np.frombuffer(data, "<f4", acc["count"] * width, start)
        return arr.reshape(acc["count"], width).astype(np.float64)

    times = accessor(sampler["input"])[:, 0]
    values = accessor(sampler["output"]).reshape(times.size, -1)
    clip = animation_clip(load_model(path), "animation_0")
    names = load_model(path).meshes[0].target_names
    for i, name in enumerate(names):
        track = clip.weights[name]
        np.testing.assert_allclose(track.times, times)
        np.testing.assert_allclose(track.values[:, 0], values[:, i])
        assert track.interpolation is Interpolation.LINEAR


@pytest.mark.parametrize("rel", ["gltf/RiggedFigure.glb", "gltf/SimpleSkin.gltf"])
def test_own_clip_replays_the_file_animation_on_its_own_skeleton(rel: str) -> None:
    """Pose rotations through the convention give back the file's local node rotations."""
    from woz_app.character.animation import animated_state

    character = load_model(_path(rel))
    anim = character.animations[0]
    clip = animation_clip(character, anim, joints="all")
    skel = character.skeleton
    rot_nodes = {c.node for c in anim.channels if c.path == "rotation"}
    key_times = sorted({float(t) for c in anim.channels for t in c.times})
    for t in [*key_times[:3], key_times[-1]]:
        # every track has a key here: read its value directly (no interpolation involved)
        rotations = {}
        for name, track in clip.rotations.items():
            k = int(np.argmin(np.abs(track.times - t)))
            if abs(track.times[k] - t) < 1e-9:
                rotations[name] = track.values[k]
        local_expected, _ = animated_state(character, anim.name, t)
        got = skel.local_rotations(Pose.from_channels(rotations=rotations))
        checked = 0
        bone_of = {node: bone for bone, node in skel.humanoid.items()}
        for node in rot_nodes:
            name = bone_of.get(node, skel.names[node])  # humanoid nodes: channel named by bone
            assert name in clip.rotations
            if name == "hips" and clip.root_rotation is not None:
                continue  # its heading went to the root channel, which local rotations omit
            if name in rotations:
                a = Rotation.from_quat(got[node])
                b = Rotation.from_quat(local_expected.rotations[node])
                assert (a.inv() * b).magnitude() < 1e-6, (rel, t, name)
                checked += 1
        assert checked > 0


def test_nop_vrma_is_the_rest_pose() -> None:
    path = _path("vrm/vrma/nop.vrma")
    ext = _json(path)["extensions"]["VRMC_vrm_animation"]
    clip = load_vrma(path)
    assert clip.name == "nop"
    assert clip.length == 0.0
    bones = set(ext["humanoid"]["humanBones"])
    assert set(clip.rotations) <= bones
    assert len(clip.rotations) == 11  # 12 channels: 11 rotations + the hips translation
    for name, track in clip.rotations.items():
        assert abs(abs(track.values[0, 3]) - 1.0) < 1e-6, name
    assert clip.root_position is not None and clip.root_rotation is not None
    np.testing.assert_allclose(clip.root_position.values, 0.0, atol=1e-6)
    assert not clip.weights  # the file's expression maps are empty


# ---------------------------------------------------------------------- synthetic models


def _quat(axis: str, deg: float) -> np.ndarray:
    return Rotation.from_euler(axis, deg, degrees=True).as_quat()


def _character(
    names: list[str],
    parents: list[int],
    translations: list[list[float]],
    rotations: list[np.ndarray],
    channels: list[AnimationChannel],
    humanoid: dict[str, int],
) -> Character:
    skel = Skeleton(names, parents, translations, np.array(rotations), humanoid=humanoid)
    duration = max(float(c.times[-1]) for c in channels)
    anim = Animation("clip", tuple(channels), duration)
    return Character(
        name="synthetic", path=None, format="gltf", skeleton=skel, skins=(), meshes=(),
        materials=(), animations=(anim,),
    )  # fmt: skip


def _hermite(track: Track, t: float) -> np.ndarray:
    """Independent Hermite of a track with explicit tangents (normalised for quaternions)."""
    assert track.in_tangents is not None and track.out_tangents is not None
    k = int(np.searchsorted(track.times, t, side="right")) - 1
    t0, t1 = track.times[k], track.times[k + 1]
    h = t1 - t0
    u = (t - t0) / h
    v = (
        (2 * u**3 - 3 * u**2 + 1) * track.values[k]
        + h * (u**3 - 2 * u**2 + u) * track.out_tangents[k]
        + (-2 * u**3 + 3 * u**2) * track.values[k + 1]
        + h * (u**3 - u**2) * track.in_tangents[k + 1]
    )
    return np.asarray(v / np.linalg.norm(v))


def test_cubicspline_rotation_converts_exactly_with_tangents() -> None:
    rest_spine = _quat("z", 90)  # arbitrary local bone axes
    rest_head = _quat("x", -30)
    times = np.array([0.0, 0.5, 1.2])
    keys = np.array([_quat("x", 0), _quat("x", 40), _quat("y", 30)])
    keys = np.array([Rotation.from_quat(rest_head) * Rotation.from_quat(k) for k in keys])
    keys = np.array([r.as_quat() for r in keys])
    rng = np.random.default_rng(3)
    tin, tout = rng.normal(size=(3, 4)) * 0.3, rng.normal(size=(3, 4)) * 0.3
    ch = AnimationChannel(2, "rotation", times, np.stack([tin, keys, tout], axis=1), "CUBICSPLINE")
    character = _character(
        ["hips", "spine", "head"], [-1, 0, 1], [[0, 1, 0], [0, 0.2, 0], [0, 0.4, 0]],
        [_quat("y", 0), rest_spine, rest_head], [ch], {"hips": 0, "spine": 1, "head": 2},
    )  # fmt: skip
    clip = animation_clip(character, "clip")
    track = clip.rotations["head"]
    assert track.interpolation is Interpolation.CUBIC
    np.testing.assert_array_equal(track.times, times)
    g_head = Rotation.from_quat(rest_spine) * Rotation.from_quat(rest_head)
    for t in (0.0, 0.2, 0.5, 0.77, 1.2):
        local = Rotation.from_quat(sample_channel_at(ch, np.array([t]))[0])
        expected = g_head * Rotation.from_quat(rest_head).inv() * local * g_head.inv()
        got = Rotation.from_quat(_hermite(track, t) if t < 1.2 else track.values[-1])
        assert (got.inv() * expected).magnitude() < 1e-9, t


def test_animated_intermediate_node_is_folded_and_resampled() -> None:
    # hips → twist (not humanoid, animated) → spine (animated)
    t = np.array([0.0, 1.0])
    twist = AnimationChannel(1, "rotation", t, np.array([_quat("y", 0), _quat("y", 60)]), "LINEAR")
    spine = AnimationChannel(2, "rotation", t, np.array([_quat("x", 0), _quat("x", 50)]), "LINEAR")
    character = _character(
        ["hips", "twist", "spine"], [-1, 0, 1], [[0, 1, 0], [0, 0.1, 0], [0, 0.1, 0]],
        [_quat("y", 0), _quat("z", 20), _quat("x", 10)], [twist, spine], {"hips": 0, "spine": 2},
    )  # fmt: skip
    clip = animation_clip(character, "clip", rate=10.0)
    track = clip.rotations["spine"]
    assert track.times.size == 11  # 10 Hz grid over 1 s
    for i, time in enumerate(track.times):
        lt = Rotation.from_quat(sample_channel_at(twist, np.array([time]))[0])
        ls = Rotation.from_quat(sample_channel_at(spine, np.array([time]))[0])
        g_twist = Rotation.from_quat(_quat("z", 20))
        g_spine = g_twist * Rotation.from_quat(_quat("x", 10))
        expected = lt * ls * g_spine.inv()  # G_hips = 1: q = local_twist · local_spine · G⁻¹
        got = Rotation.from_quat(track.values[i])
        assert (got.inv() * expected).magnitude() < 1e-9


def test_hips_heading_and_translation_go_to_the_root() -> None:
    times = np.array([0.0, 1.0, 2.0])
    rot = np.array([_quat("y", 0), _quat("y", 90), (Rotation.from_euler("YX", [90, 20],
                    degrees=True)).as_quat()])  # fmt: skip
    tra = np.array([[0, 0.9, 0], [0, 0.8, 0.5], [1, 0.9, 0.5]])
    character = _character(
        ["Hips"], [-1], [[0, 0.9, 0]], [_quat("y", 0)],
        [AnimationChannel(0, "rotation", times, rot, "LINEAR"),
         AnimationChannel(0, "translation", times, tra, "LINEAR")],
        {"hips": 0},
    )  # fmt: skip
    clip = animation_clip(character, "clip")
    assert clip.root_rotation is not None and clip.root_position is not None
    np.testing.assert_array_equal(clip.root_rotation.times, times)  # split per key
    heading = Rotation.from_quat(clip.root_rotation.values)
    hips = Rotation.from_quat(clip.rotations["hips"].values)
    np.testing.assert_allclose(heading.as_rotvec()[:, [0, 2]], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.degrees(heading.as_rotvec()[:, 1]), [0, 90, 90], atol=1e-9)
    assert (hips[2].inv() * Rotation.from_euler("x", 20, degrees=True)).magnitude() < 1e-9
    # root position: hips world position − heading · rest hips position
    for i in range(3):
        expected = tra[i] - heading[i].apply([0, 0.9, 0])
        np.testing.assert_allclose(clip.root_position.values[i], expected, atol=1e-12)


def test_translation_only_hips_keep_cubic_tangents() -> None:
    times = np.array([0.0, 1.0])
    vals = np.zeros((2, 3, 3))
    vals[:, 1] = [[0, 1, 0], [0, 1.2, 1]]
    vals[:, 0] = [[0, 0, 0], [0, 0.5, 0]]
    vals[:, 2] = [[0, 0.1, 0.3], [0, 0, 0]]
    character = _character(
        ["Hips"], [-1], [[0, 1, 0]], [_quat("y", 0)],
        [AnimationChannel(0, "translation", times, vals, "CUBICSPLINE")], {"hips": 0},
    )  # fmt: skip
    clip = animation_clip(character, "clip")
    assert clip.root_rotation is None and "hips" not in clip.rotations
    track = clip.root_position
    assert track is not None and track.interpolation is Interpolation.CUBIC
    np.testing.assert_allclose(track.values, [[0, 0, 0], [0, 0.2, 1]])
    assert track.out_tangents is not None
    np.testing.assert_allclose(track.out_tangents[0], [0, 0.1, 0.3])


# ---------------------------------------------------------------------- VRMA with expressions


def _write_vrma(path: Path) -> None:
    times = np.array([0.0, 0.5, 1.0], np.float32)
    hips_rot = np.array([_quat("y", 0), _quat("y", 45), _quat("y", 90)], np.float32)
    expr = np.array([[0, 0, 0], [0.5, 0, 0], [1.5, 0, 0]], np.float32)
    blob = times.tobytes() + hips_rot.tobytes() + expr.tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "extensionsUsed": ["VRMC_vrm_animation"],
        "nodes": [
            {"name": "Hips", "translation": [0, 1, 0], "children": [1]},
            {"name": "Spine", "translation": [0, 0.1, 0]},
            {"name": "happy"},
        ],
        "scenes": [{"nodes": [0, 2]}],
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(blob).decode()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 12},
            {"buffer": 0, "byteOffset": 12, "byteLength": 48},
            {"buffer": 0, "byteOffset": 60, "byteLength": 36},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "SCALAR",
             "min": [0.0], "max": [1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC4"},
            {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3"},
        ],
        "animations": [{
            "name": "wave",
            "samplers": [{"input": 0, "output": 1}, {"input": 0, "output": 2}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}},
                         {"sampler": 1, "target": {"node": 2, "path": "translation"}}],
        }],
        "extensions": {"VRMC_vrm_animation": {
            "specVersion": "1.0",
            "humanoid": {"humanBones": {"hips": {"node": 0}, "spine": {"node": 1}}},
            "expressions": {"preset": {"happy": {"node": 2}}, "custom": {}},
        }},
    }  # fmt: skip
    path.write_text(json.dumps(doc))


def test_vrma_expression_weight_is_the_x_translation_clamped(tmp_path: Path) -> None:
    path = tmp_path / "wave.vrma"
    _write_vrma(path)
    clip = load_vrma(path)
    assert clip.name == "wave"
    np.testing.assert_allclose(clip.weights["happy"].values[:, 0], [0, 0.5, 1.0])
    assert clip.root_rotation is not None
    yaw = np.degrees(Rotation.from_quat(clip.root_rotation.values).as_rotvec()[:, 1])
    np.testing.assert_allclose(yaw, [0, 45, 90], atol=1e-5)
    by_src = load_clip("wave.vrma", tmp_path)
    assert set(by_src.weights) == {"happy"}
    with pytest.raises(ClipError, match="no animation 'nope'"):
        load_vrma(path, "nope")


def test_not_a_vrma(tmp_path: Path) -> None:
    path = tmp_path / "x.vrma"
    path.write_text(json.dumps({"asset": {"version": "2.0"}}))
    with pytest.raises(ClipError, match="VRMC_vrm_animation"):
        load_vrma(path)


# ---------------------------------------------------------------------- src= resolution


def test_split_src_and_loader_table(tmp_path: Path) -> None:
    assert split_src("a/b.glb#wave", tmp_path) == (tmp_path / "a" / "b.glb", "wave")
    assert split_src("/x/walk.bvh") == (Path("/x/walk.bvh"), None)
    odd = tmp_path / "odd#name.bvh"
    odd.write_text("")
    assert split_src("odd#name.bvh", tmp_path) == (odd, None)
    assert {".bvh", ".vrma", ".glb", ".gltf", ".vrm", ".clip.json", ".json"} <= set(clip_loaders())


def test_load_clip_errors(tmp_path: Path) -> None:
    with pytest.raises(ClipError, match="no clip loader"):
        load_clip("x.txt", tmp_path)
    with pytest.raises(ClipError, match="holds one clip"):
        load_clip("walk.bvh#x", tmp_path)
    path = _path("gltf/MorphStressTest/MorphStressTest.gltf")
    with pytest.raises(ClipError, match="Individuals, TheWave, Pulse"):
        load_clip(path)


def test_bvh_and_json_through_load_clip(tmp_path: Path) -> None:
    from woz_app.motion.clip import ClipData, save_clip_json

    bvh = _path("bvh/cmu_12_01_walk.bvh")
    clip = load_clip(bvh.name, bvh.parent)
    assert clip.name == "cmu_12_01_walk" and "leftUpperLeg" in clip.rotations
    save_clip_json(ClipData("nod", {"head": Track([0, 1], [[0, 0, 0, 1], _quat("x", 9)])}),
                   tmp_path / "nod.clip.json")  # fmt: skip
    assert load_clip("nod.clip.json", tmp_path).rotations.keys() == {"head"}


@pytest.mark.parametrize(
    "rel", ["gltf/RiggedFigure.glb", "gltf/SimpleSkin.gltf", "gltf/RiggedSimple.glb"]
)
def test_own_clip_through_keyframes_between_keys(rel: str) -> None:
    """Played by Keyframes at arbitrary times, the clip matches the file's own evaluation."""
    from woz_app.character.animation import animated_state
    from woz_app.motion.keyframes import Keyframes

    character = load_model(_path(rel))
    anim = character.animations[0]
    motion = Keyframes(animation_clip(character, anim, joints="all"))
    rot_nodes = {c.node for c in anim.channels if c.path == "rotation"}
    for t in np.linspace(0.0, anim.duration, 23):
        expected, _ = animated_state(character, anim.name, float(t))
        got = character.skeleton.local_rotations(motion.sample(float(t)))
        for node in rot_nodes:
            a = Rotation.from_quat(got[node])
            b = Rotation.from_quat(expected.rotations[node])
            assert (a.inv() * b).magnitude() < 1e-3, (rel, t, node)


def test_vrm0_root_turn_is_part_of_the_rest_frame() -> None:
    """A VRM 0.x skeleton (root_matrix = 180° about +Y): file-space motion, character-space Pose."""
    skel = Skeleton(
        ["Hips", "Head"], [-1, 0], [[0, 1, 0], [0, 0.5, 0]], humanoid={"hips": 0, "head": 1},
        root_matrix=np.diag([-1.0, 1.0, -1.0, 1.0]),
    )  # fmt: skip
    times = np.array([0.0, 1.0])
    ch = AnimationChannel(1, "rotation", times, np.array([_quat("x", 0), _quat("x", 20)]), "LINEAR")
    anim = Animation("nod", (ch,), 1.0)
    character = Character(
        name="v0", path=None, format="vrm0", skeleton=skel, skins=(), meshes=(), materials=(),
        animations=(anim,),
    )  # fmt: skip
    clip = animation_clip(character, "nod")
    got = Rotation.from_quat(clip.rotations["head"].values[1])
    # +20° about the file's X is −20° about the character's X (the model was turned round)
    assert (got.inv() * Rotation.from_euler("x", -20, degrees=True)).magnitude() < 1e-12
    # and the skeleton applies it back to the file's local rotation
    local = skel.local_rotations(Pose.from_channels(rotations={"head": got.as_quat()}))
    assert (
        Rotation.from_quat(local[1]).inv() * Rotation.from_quat(_quat("x", 20))
    ).magnitude() < 1e-12


@pytest.mark.parametrize("rel", FILES[:6])
def test_vectorised_sampler_agrees_with_the_loader_sampler(rel: str) -> None:
    from woz_app.character.animation import sample_channel

    character = load_model(_path(rel))
    for anim in character.animations:
        ts = np.linspace(-0.1, anim.duration + 0.1, 41)
        for ch in anim.channels:
            mine = sample_channel_at(ch, ts)
            for k, t in enumerate(ts):
                np.testing.assert_allclose(mine[k], sample_channel(ch, float(t)), atol=1e-9)


def test_cubicspline_hips_are_resampled_with_the_heading_split() -> None:
    times = np.array([0.0, 1.0])
    vals = np.zeros((2, 3, 4))
    vals[:, 1] = [_quat("y", 0), Rotation.from_euler("YX", [120, 15], degrees=True).as_quat()]
    vals[0, 2] = [0.0, 0.6, 0.0, 0.0]
    ch = AnimationChannel(0, "rotation", times, vals, "CUBICSPLINE")
    character = _character(["Hips"], [-1], [[0, 1, 0]], [_quat("y", 0)], [ch], {"hips": 0})
    clip = animation_clip(character, "clip", rate=30.0)
    assert clip.root_rotation is not None and clip.root_position is not None
    track = clip.rotations["hips"]
    assert track.interpolation is Interpolation.LINEAR and track.times.size == 31
    for k, t in enumerate(track.times):
        expected = Rotation.from_quat(sample_channel_at(ch, np.array([t]))[0])
        heading = Rotation.from_quat(clip.root_rotation.values[k])
        total = heading * Rotation.from_quat(track.values[k])
        assert (total.inv() * expected).magnitude() < 1e-9
        np.testing.assert_allclose(heading.as_rotvec()[[0, 2]], 0.0, atol=1e-12)
    np.testing.assert_allclose(clip.root_position.values[:, 1], 0.0, atol=1e-12)


def test_constant_rest_scale_channel_does_not_force_resampling() -> None:
    times = np.array([0.0, 1.0])
    rot = np.array([_quat("y", 0), _quat("y", 90)])
    scale = np.ones((2, 3))
    character = _character(
        ["Hips"], [-1], [[0, 1, 0]], [_quat("y", 0)],
        [AnimationChannel(0, "rotation", times, rot, "LINEAR"),
         AnimationChannel(0, "scale", times, scale, "LINEAR")],
        {"hips": 0},
    )  # fmt: skip
    clip = animation_clip(character, "clip")
    assert clip.root_rotation is not None
    np.testing.assert_array_equal(clip.root_rotation.times, times)
    scale[1] = 2.0
    moved = animation_clip(character, "clip")  # same arrays: now the scale moves the hips
    assert moved.root_rotation is not None and moved.root_rotation.times.size == 61


def test_character_clips_all_lists_own_and_configured_clips(tmp_path: Path) -> None:
    from woz_app.character.clip_files import character_clips_all

    character = load_model(_path("vrm/vrm1/basic_armature_vrm1.vrm"))
    walk = _path("bvh/cmu_12_01_walk.bvh")
    character.settings["clips"] = {"walk": str(walk), "broken": str(tmp_path / "nope.bvh")}
    clips, problems = character_clips_all(character)
    assert set(clips) == {"walk"}
    assert clips["walk"].name == "walk"
    assert "upperChest" not in clips["walk"].rotations  # fitted: this VRM has no upperChest
    assert len(problems) == 1 and "clip 'broken'" in problems[0] and "nope.bvh" in problems[0]
