"""The bundled character (characters/ada): skeleton, morphs, eyes, jaw, weights and clips.

Uses the real loader (woz_app.character) and deformer on the committed .glb, and the builder's
own kinematics for foot-planting checks of the step and turn clips.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from woz_app.character.builder.clips import BASE, CLIPS
from woz_app.character.builder.files import VISEME_MAP
from woz_app.character.builder.head import EYE_RADIUS, MOUTH_Y
from woz_app.character.builder.kinematics import forward
from woz_app.character.builder.rig import REST
from woz_app.motion import Pose
from woz_app.motion.clip import load_clip_json
from woz_app.motion.names import HUMANOID_BONES, VISEMES

ROOT = Path(__file__).resolve().parents[2]
ADA = ROOT / "characters" / "ada"
REQUIRED_BONES = set(HUMANOID_BONES)
REQUIRED_MORPHS = {
    "blink",
    "blinkLeft",
    "blinkRight",
    "aa",
    "ih",
    "ou",
    "ee",
    "oh",
    "happy",
    "sad",
    "angry",
    "surprised",
    "relaxed",
    "lipsClosed",
    "lipBite",
    "browsUp",
    "browsConcern",
}

pytestmark = pytest.mark.skipif(not (ADA / "ada.glb").is_file(), reason="character not built")


@pytest.fixture(scope="module")
def character():
    from woz_app.character.character_file import load_character

    return load_character(ADA)


@pytest.fixture(scope="module")
def deformer(character):
    from woz_app.character.deform import Deformer

    return Deformer(character)


def _pose(rotations=None, weights=None) -> Pose:
    rots = {
        k: Rotation.from_euler("XYZ", v, degrees=True).as_quat()
        for k, v in (rotations or {}).items()
    }
    return Pose.from_channels(rotations=rots, weights=weights or {})


def _material_rows(character, deformer, names: set[str]) -> np.ndarray:
    rows = []
    for mi, mesh in enumerate(character.meshes):
        for pi, prim in enumerate(mesh.primitives):
            if prim.material is not None and character.materials[prim.material].name in names:
                sl = deformer.slices[(mi, pi)]
                rows.append(np.arange(sl.start, sl.stop))
    return np.concatenate(rows)


def _rest(deformer) -> np.ndarray:
    return np.array(deformer.deform_pose(Pose.neutral())[0], copy=True)


def _near(points: np.ndarray, centre, radius: float) -> np.ndarray:
    return np.flatnonzero(np.linalg.norm(points - np.asarray(centre), axis=1) < radius)


# ---------------------------------------------------------------- files and structure


def test_folder_has_model_settings_behaviour_and_clips():
    settings = tomllib.loads((ADA / "character.toml").read_text(encoding="utf-8"))
    assert settings["model"] == "ada.glb"
    assert (ADA / settings["behaviour"]).is_file()
    for name in CLIPS:
        assert (ADA / "clips" / f"{name}.clip.json").is_file()
        assert settings["clips"][name] == f"clips/{name}.clip.json"
    assert set(settings["visemes"]) == set(VISEMES)
    for viseme, morphs in settings["visemes"].items():
        assert morphs == VISEME_MAP[viseme]
        assert set(morphs) <= REQUIRED_MORPHS


def test_glb_is_small_and_a_vrm1():
    data = (ADA / "ada.glb").read_bytes()
    assert len(data) < 3_000_000
    length = int.from_bytes(data[12:16], "little")
    doc = json.loads(data[20 : 20 + length])
    vrm = doc["extensions"]["VRMC_vrm"]
    assert vrm["specVersion"] == "1.0"
    assert set(vrm["humanoid"]["humanBones"]) == REQUIRED_BONES
    exprs = set(vrm["expressions"]["preset"]) | set(vrm["expressions"]["custom"])
    assert exprs == REQUIRED_MORPHS
    assert vrm["lookAt"]["type"] == "bone"


def test_loads_as_vrm_with_every_bone_and_morph(character):
    assert REQUIRED_BONES <= set(character.humanoid)
    assert REQUIRED_MORPHS <= set(character.expressions)
    names = {n for mesh in character.meshes for n in mesh.target_names}
    assert names == REQUIRED_MORPHS


def test_vertex_count_and_proportions(character, deformer):
    n = sum(mesh.n_vertices for mesh in character.meshes)
    assert 15_000 <= n <= 32_000
    p = _rest(deformer)
    lo, hi = p.min(axis=0), p.max(axis=0)
    assert abs(lo[1]) < 0.005  # feet on the floor
    assert 1.64 < hi[1] < 1.72  # an adult's height
    assert hi[0] - lo[0] > 1.6  # T-pose: arms along ±X
    head = hi[1] - REST["jaw"][1] + 0.09  # crown to chin, roughly
    assert 6.5 < hi[1] / head < 8.5


def test_skin_weights_are_normalised_and_use_every_bone(character):
    used = set()
    for mesh in character.meshes:
        skin = character.skins[mesh.skin]
        for prim in mesh.primitives:
            assert prim.joints.shape[1] == 4
            np.testing.assert_allclose(prim.weights.sum(axis=1), 1.0, atol=1e-4)
            for j in np.unique(prim.joints[prim.weights > 0.01]):
                used.add(int(skin.joints[j]))
    names = {character.skeleton.names[i] for i in used}
    assert set(HUMANOID_BONES) - {"hips"} <= names | {"leftToes", "rightToes"}


# ---------------------------------------------------------------- eyes and lids


@pytest.mark.parametrize("eye", ["leftEye", "rightEye"])
def test_eye_rotation_turns_the_eyeball_in_its_socket(character, deformer, eye):
    rest = _rest(deformer)
    rows = _material_rows(character, deformer, {"pupil"})
    rows = rows[np.linalg.norm(rest[rows] - REST[eye], axis=1) < 0.02]
    turned = np.array(deformer.deform_pose(_pose({eye: (0.0, 25.0, 0.0)}))[0])
    c = REST[eye]
    before = rest[rows].mean(axis=0) - c
    after = turned[rows].mean(axis=0) - c
    assert after[0] - before[0] > 0.003  # +Y rotation turns the front (+Z) towards +X
    np.testing.assert_allclose(
        np.linalg.norm(turned[rows] - c, axis=1), np.linalg.norm(rest[rows] - c, axis=1), atol=1e-4
    )


def _lid_rows(character, deformer, rest, eye):
    rows = []
    for mi, mesh in enumerate(character.meshes):
        if not mesh.target_names:
            continue
        for pi in range(len(mesh.primitives)):
            sl = deformer.slices[(mi, pi)]
            d = np.linalg.norm(rest[sl] - REST[eye], axis=1)
            if d.max() < 0.025 and d.min() > EYE_RADIUS:
                rows.append(np.arange(sl.start, sl.stop))
    assert rows, "no lid primitive found"
    return np.concatenate(rows)


@pytest.mark.parametrize(
    "eye,morph",
    [
        ("leftEye", "blinkLeft"),
        ("rightEye", "blinkRight"),
        ("leftEye", "blink"),
        ("rightEye", "blink"),
    ],
)
@pytest.mark.parametrize("gaze", [(0.0, 0.0, 0.0), (12.0, 0.0, 0.0), (-10.0, 15.0, 0.0)])
def test_blink_closes_the_lids_without_entering_the_eyeball(character, deformer, eye, morph, gaze):
    rest = _rest(deformer)
    lids = _lid_rows(character, deformer, rest, eye)
    iris = _material_rows(character, deformer, {"pupil", "iris", "irisRing"})
    iris = iris[np.linalg.norm(rest[iris] - REST[eye], axis=1) < 0.02]
    c = REST[eye]
    for w in (0.0, 0.5, 1.0):
        p = np.array(deformer.deform_pose(_pose({eye: gaze}, {morph: w}))[0])
        r = np.linalg.norm(p[lids] - c, axis=1)
        assert r.min() > EYE_RADIUS + 1e-4, f"{morph}={w}: lid inside the eyeball"
    # fully closed: every iris point is hidden behind a lid triangle (seen along +Z)
    p = np.array(deformer.deform_pose(_pose({eye: gaze}, {morph: 1.0}))[0])
    tris = []
    for mi, mesh in enumerate(character.meshes):
        for pi, prim in enumerate(mesh.primitives):
            sl = deformer.slices[(mi, pi)]
            if sl.start <= lids[0] < sl.stop:
                tris.append(prim.indices.astype(np.int64) + sl.start)
    tri = np.concatenate(tris)
    a, b, cc = (p[tri[:, k]][:, :2] for k in range(3))
    q = p[iris][:, None, :2]
    d = b[None] - a[None]
    e = cc[None] - a[None]
    f = q - a[None]
    den = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    u = (f[..., 0] * e[..., 1] - f[..., 1] * e[..., 0]) / den
    v = (d[..., 0] * f[..., 1] - d[..., 1] * f[..., 0]) / den
    covered = ((u >= -1e-6) & (v >= -1e-6) & (u + v <= 1 + 1e-6)).any(axis=1)
    assert covered.mean() > 0.995, f"{covered.mean():.3f} of the iris covered"


def test_open_eyes_show_the_iris(character, deformer):
    rest = _rest(deformer)
    pupil = _material_rows(character, deformer, {"pupil"})
    front = rest[pupil][:, 2].max()
    lids = _lid_rows(character, deformer, rest, "leftEye")
    # no lid vertex in front of the pupil at rest (the eye is open)
    near = np.linalg.norm(rest[lids][:, :2] - REST["leftEye"][:2], axis=1) < 0.002
    assert not np.any(rest[lids][near, 2] > front)


# ---------------------------------------------------------------- mouth and morphs


def test_aa_opens_the_jaw(deformer):
    rest = _rest(deformer)
    p = np.array(deformer.deform_pose(_pose(weights={"aa": 1.0}))[0])
    chin = _near(rest, (0.0, MOUTH_Y - 0.0305, 0.07), 0.008)
    lower_lip = _near(rest, (0.0, MOUTH_Y - 0.0065, 0.073), 0.005)
    upper_lip = _near(rest, (0.0, MOUTH_Y + 0.008, 0.0745), 0.005)
    assert chin.size and lower_lip.size and upper_lip.size
    assert (rest[chin, 1] - p[chin, 1]).mean() > 0.008
    assert (rest[lower_lip, 1] - p[lower_lip, 1]).mean() > 0.008
    assert np.abs(rest[upper_lip] - p[upper_lip]).max() < 0.0015


def test_jaw_bone_also_opens_the_mouth(deformer):
    rest = _rest(deformer)
    p = np.array(deformer.deform_pose(_pose({"jaw": (12.0, 0.0, 0.0)}))[0])
    chin = _near(rest, (0.0, MOUTH_Y - 0.0305, 0.07), 0.008)
    assert (rest[chin, 1] - p[chin, 1]).mean() > 0.006


@pytest.mark.parametrize("morph", sorted(REQUIRED_MORPHS))
def test_every_morph_moves_the_face(deformer, morph):
    rest = _rest(deformer)
    p = np.array(deformer.deform_pose(_pose(weights={morph: 1.0}))[0])
    moved = np.linalg.norm(p - rest, axis=1)
    assert moved.max() > 0.0015
    # only the head moves (nothing below the neck)
    assert moved[rest[:, 1] < 1.36].max() < 1e-6  # nothing below the neck moves


@pytest.mark.parametrize(
    "morph,point,direction",
    [
        ("happy", (0.023, MOUTH_Y + 0.0005, 0.066), (0.0, 1.0, 0.0)),  # mouth corners up
        ("sad", (0.023, MOUTH_Y + 0.0005, 0.066), (0.0, -1.0, 0.0)),  # mouth corners down
        ("browsUp", (0.03, 1.603, 0.07), (0.0, 1.0, 0.0)),
        ("surprised", (0.03, 1.603, 0.07), (0.0, 1.0, 0.0)),
        ("angry", (0.014, 1.6, 0.075), (0.0, -1.0, 0.0)),
        ("browsConcern", (0.014, 1.6, 0.075), (0.0, 1.0, 0.0)),
        ("ee", (0.023, MOUTH_Y + 0.0005, 0.066), (1.0, 0.0, 0.0)),  # corners out
        ("ou", (0.023, MOUTH_Y + 0.0005, 0.066), (-1.0, 0.0, 0.0)),  # corners in
        ("lipsClosed", (0.0, MOUTH_Y - 0.0055, 0.073), (0.0, 1.0, 0.0)),  # lower lip up
        ("lipBite", (0.0, MOUTH_Y - 0.0075, 0.073), (0.0, 0.0, -1.0)),  # lower lip tucks in
    ],
)
def test_morphs_move_the_right_way(deformer, morph, point, direction):
    rest = _rest(deformer)
    p = np.array(deformer.deform_pose(_pose(weights={morph: 1.0}))[0])
    rows = _near(rest, point, 0.006)
    assert rows.size
    assert float(((p[rows] - rest[rows]) @ np.asarray(direction)).mean()) > 0.0005


# ---------------------------------------------------------------- clips


def _clip_rotations(clip, t: float):
    from woz_app.motion.keyframes import Keyframes

    pose = Keyframes(clip).sample(t)
    rots = {j: Rotation.from_quat(pose.rotation(j)) for j in pose.joints}
    root_r = Rotation.from_quat(pose.root_rotation)
    return rots, np.asarray(pose.root_position), root_r, pose


def _angle(a: Rotation, b: Rotation) -> float:
    return float(np.degrees((a.inv() * b).magnitude()))


@pytest.mark.parametrize("name", sorted(CLIPS))
def test_clip_starts_and_ends_at_the_idle_pose(name):
    clip = load_clip_json(ADA / "clips" / f"{name}.clip.json")
    for t in (0.0, clip.length):
        rots, _, _, pose = _clip_rotations(clip, t)
        for joint, q in BASE.items():
            got = rots.get(joint, Rotation.identity())
            limit = 2.5 if name in ("idle",) else 1.0
            if joint.endswith(("UpperLeg", "LowerLeg", "Foot")):
                continue
            assert _angle(got, q) < limit, f"{name} t={t}: {joint}"
        for morph in pose.morphs:
            assert abs(pose.weight(morph)) < 1e-6


@pytest.mark.parametrize("name", sorted(CLIPS))
def test_clip_has_no_pops(name):
    clip = load_clip_json(ADA / "clips" / f"{name}.clip.json")
    ts = np.linspace(0.0, clip.length, max(20, int(clip.length * 60)))
    prev = None
    for t in ts:
        rots, root, _, _ = _clip_rotations(clip, float(t))
        if prev is not None:
            for j, q in rots.items():
                if j in prev[0]:
                    assert _angle(prev[0][j], q) < 12.0, f"{name}: {j} jumps at t={t:.2f}"
            assert np.linalg.norm(root - prev[1]) < 0.03
        prev = (rots, root)


def test_idle_loops_seamlessly():
    clip = load_clip_json(ADA / "clips" / "idle.clip.json")
    a = _clip_rotations(clip, 0.0)
    b = _clip_rotations(clip, clip.length)
    for j, q in a[0].items():
        assert _angle(q, b[0][j]) < 0.05, j
    np.testing.assert_allclose(a[1], b[1], atol=1e-6)


def _feet(clip, t):
    rots, root, root_r, _ = _clip_rotations(clip, t)
    fk = forward(rots, root, root_r)
    return {s: (fk[f"{s}Foot"][0], fk[f"{s}Toes"][0]) for s in ("left", "right")}


STANCE = {
    # clip: (side, [start, end]) windows in which that foot must not move
    "step_forward": [("right", 0.0, 0.75), ("left", 0.6, 1.5)],
    "step_back": [("right", 0.0, 0.75), ("left", 0.6, 1.5)],
    "turn_left": [("right", 0.0, 0.8), ("left", 0.7, 1.6)],
    "turn_right": [("left", 0.0, 0.8), ("right", 0.7, 1.6)],
    "idle": [("left", 0.0, 8.0), ("right", 0.0, 8.0)],
    "posture_weight_left": [("left", 0.0, 5.0), ("right", 0.0, 5.0)],
    "posture_weight_right": [("left", 0.0, 5.0), ("right", 0.0, 5.0)],
    "posture_hands_clasped": [("left", 0.0, 5.0), ("right", 0.0, 5.0)],
}


@pytest.mark.parametrize("name", sorted(STANCE))
def test_planted_feet_do_not_skate(name):
    clip = load_clip_json(ADA / "clips" / f"{name}.clip.json")
    for side, a, b in STANCE[name]:
        ts = np.linspace(a, min(b, clip.length), 40)
        ankles = np.array([_feet(clip, float(t))[side][0] for t in ts])
        toes = np.array([_feet(clip, float(t))[side][1] for t in ts])
        drift = max(np.ptp(ankles, axis=0).max(), np.ptp(toes, axis=0).max())
        assert drift < 0.006, f"{name}: {side} foot drifts {drift * 1000:.1f} mm"


@pytest.mark.parametrize(
    "name,moved,turned",
    [
        ("step_forward", (0.0, 0.0, 0.3), 0.0),
        ("step_back", (0.0, 0.0, -0.25), 0.0),
        ("turn_left", (0.0, 0.0, 0.0), 45.0),
        ("turn_right", (0.0, 0.0, 0.0), -45.0),
    ],
)
def test_steps_and_turns_end_on_a_new_footprint(name, moved, turned):
    clip = load_clip_json(ADA / "clips" / f"{name}.clip.json")
    _, root, root_r, _ = _clip_rotations(clip, clip.length)
    np.testing.assert_allclose(root, moved, atol=1e-3)
    heading = Rotation.from_quat(root_r.as_quat()).as_euler("YXZ", degrees=True)[0]
    assert abs(heading - turned) < 0.5
    feet = _feet(clip, clip.length)
    for side in ("left", "right"):
        expect = root_r.apply(REST[f"{side}Foot"]) + root
        np.testing.assert_allclose(feet[side][0], expect, atol=0.006)


def test_behaviour_file_idles_and_blinks():
    from woz_app.motion import load_behaviour

    behaviour = load_behaviour(ADA / "behaviour.xml", seed=3)
    main = behaviour.main
    blinks = [main.sample(float(t)).weight("blink") for t in np.arange(0.0, 20.0, 0.02)]
    assert max(blinks) > 0.9
    assert min(blinks) == 0.0
    pose = main.sample(1.0)
    assert _angle(Rotation.from_quat(pose.rotation("leftUpperArm")), BASE["leftUpperArm"]) < 3


@pytest.mark.parametrize("name,t", [("step_forward", 0.4), ("turn_left", 1.0), ("wave", 1.2)])
def test_builder_kinematics_agree_with_the_loader(character, name, t):
    """The foot-planting checks use the builder's FK; it must match the real skeleton."""
    clip = load_clip_json(ADA / "clips" / f"{name}.clip.json")
    rots, _, _, pose = _clip_rotations(clip, t)
    mine = forward(rots)
    mats = character.skeleton.pose_globals(pose)
    for bone in ("leftFoot", "rightToes", "rightHand", "head", "leftIndexDistal"):
        node = character.humanoid[bone]
        if isinstance(node, str):
            node = character.skeleton.index[node]
        np.testing.assert_allclose(mats[node][:3, 3], mine[bone][0], atol=2e-4)


@pytest.mark.slow
def test_passes_woz_app_check(capsys):
    from woz_app.cli import main

    assert main(["check", str(ADA)]) == 0
    assert main(["check", str(ADA / "behaviour.xml")]) == 0
    capsys.readouterr()


def test_woz_app_inspect_reports_the_character(capsys):
    from woz_app.cli import main

    capsys.readouterr()
    assert main(["inspect", str(ADA), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(HUMANOID_BONES) <= set(doc["humanoid"])
    assert REQUIRED_MORPHS <= set(doc["morphs"])
    assert set(CLIPS) <= set(doc["clips"])
    lo, hi = np.array(doc["bounds"])
    assert abs(lo[1]) < 0.005 and 1.64 < hi[1] < 1.72
    assert 15_000 <= doc["vertices"] <= 32_000
    assert main(["inspect", str(ADA), "--json", "--clip", "wave", "--time", "1.2"]) == 0
    waving = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert waving["bounds"][1][1] > hi[1] + 0.1  # the hand goes up above the head
