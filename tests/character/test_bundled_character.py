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

from tools.character_builder.clips import BASE, CLIPS
from tools.character_builder.files import VISEME_MAP
from tools.character_builder.head import EYE_RADIUS, MOUTH_HALF_WIDTH, MOUTH_Y
from tools.character_builder.kinematics import forward
from tools.character_builder.rig import REST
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
    "tongueOut",
    "tongueUp",
}
MAX_VERTICES = 36_000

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
    assert len(data) < 4_000_000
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
    assert 15_000 <= n <= MAX_VERTICES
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
    # the upper lip stays, only lifting a little in the middle to show the upper teeth
    assert np.abs(rest[upper_lip] - p[upper_lip])[:, [0, 2]].max() < 0.0015
    assert 0.0 <= (p[upper_lip, 1] - rest[upper_lip, 1]).min()
    assert (p[upper_lip, 1] - rest[upper_lip, 1]).max() < 0.003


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


# ---------------------------------------------------------------- inside the mouth
#
# The parts are told apart by what they are, not by where the builder put them: the teeth by
# material (the upper set is the higher one), the tongue as the part ``tongueOut`` moves, the
# cavity as the "mouth" part that shares its border with the lips, the gums as the rest.


class Mouth:
    """Rows of the deformer's buffer and triangles of each part of the face."""

    def __init__(self, character, deformer):
        rest = _rest(deformer)
        out = np.array(deformer.deform_pose(_pose(weights={"tongueOut": 1.0}))[0])
        self.rows: dict[str, np.ndarray] = {}
        self.tris: dict[str, np.ndarray] = {}
        face = next(mi for mi, m in enumerate(character.meshes) if m.target_names)
        heads, teeth, soft = [], [], []
        for pi, prim in enumerate(character.meshes[face].primitives):
            sl = deformer.slices[(face, pi)]
            rows = np.arange(sl.start, sl.stop)
            tri = prim.indices.reshape(-1, 3).astype(np.int64) + sl.start
            kind = character.materials[prim.material].name
            {"head": heads, "teeth": teeth, "mouth": soft}.get(kind, []).append((rows, tri))
        teeth.sort(key=lambda rt: float(rest[rt[0], 1].mean()))
        (
            (self.rows["lower_teeth"], self.tris["lower_teeth"]),
            (
                self.rows["upper_teeth"],
                self.tris["upper_teeth"],
            ),
        ) = teeth
        moved = [float(np.abs(out[r] - rest[r]).max()) for r, _ in soft]
        self.rows["tongue"], self.tris["tongue"] = soft.pop(int(np.argmax(moved)))
        lips = next(rt for rt in heads if np.abs(rest[rt[0], 1] - MOUTH_Y).max() < 0.015)
        lip_points = {tuple(v) for v in rest[lips[0]].round(7).tolist()}
        shares = [len({tuple(v) for v in rest[r].round(7).tolist()} & lip_points) for r, _ in soft]
        self.rows["cavity"], self.tris["cavity"] = soft.pop(int(np.argmax(shares)))
        soft.sort(key=lambda rt: float(rest[rt[0], 1].mean()))
        (
            (self.rows["lower_gum"], self.tris["lower_gum"]),
            (
                self.rows["upper_gum"],
                self.tris["upper_gum"],
            ),
        ) = soft
        self.rows["lips"], self.tris["lips"] = lips
        skin = max(heads, key=lambda rt: rt[0].size)
        self.rows["skin"], self.tris["skin"] = skin
        self.rest = rest
        # the slit's edges: lip vertices on the lip line (the lips overlap 0.4 mm at rest)
        lr = lips[0]
        on_line = lr[(np.abs(rest[lr, 1] - MOUTH_Y) < 3e-4) & (rest[lr, 2] > 0.066)]
        opened = np.array(deformer.deform_pose(_pose(weights={"aa": 1.0}))[0])
        drops = rest[on_line, 1] - opened[on_line, 1]
        self.rows["lower_edge"] = on_line[drops > 0.004]
        self.rows["upper_edge"] = on_line[drops < 0.002]
        self.occluders = np.concatenate(
            [self.tris[k] for k in self.tris]  # every part of the face round the mouth
        )

    def tongue_tip(self, p: np.ndarray) -> np.ndarray:
        """The tongue's front-most point (the tip at rest, wherever it is moved)."""
        rows = self.rows["tongue"]
        return p[rows[np.argmax(self.rest[rows, 2])]]


@pytest.fixture(scope="module")
def mouth(character, deformer):
    return Mouth(character, deformer)


def _viseme(deformer, viseme: str) -> np.ndarray:
    weights = tomllib.loads((ADA / "character.toml").read_text(encoding="utf-8"))["visemes"]
    return np.array(deformer.deform_pose(_pose(weights=weights[viseme]))[0])


def _covered(p: np.ndarray, tris: np.ndarray, rows: np.ndarray, eps: float = 2e-4) -> np.ndarray:
    """Per row: is the point hidden, seen from the front (+Z, orthographic), by a triangle?"""
    q = p[rows]
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    lo = np.minimum(np.minimum(a, b), c)[:, :2]
    hi = np.maximum(np.maximum(a, b), c)[:, :2]
    keep = (hi >= q[:, :2].min(axis=0)).all(axis=1) & (lo <= q[:, :2].max(axis=0)).all(axis=1)
    a, b, c = a[keep], b[keep], c[keep]
    out = np.zeros(rows.size, dtype=bool)
    for start in range(0, rows.size, 256):
        pt = q[start : start + 256, None, :]
        d, e, f = b[None, :, :2] - a[None, :, :2], c[None, :, :2] - a[None, :, :2], pt[..., :2]
        f = f - a[None, :, :2]
        den = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
        ok = np.abs(den) > 1e-14
        den = np.where(ok, den, 1.0)
        u = (f[..., 0] * e[..., 1] - f[..., 1] * e[..., 0]) / den
        v = (d[..., 0] * f[..., 1] - d[..., 1] * f[..., 0]) / den
        inside = ok & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0)
        z = (
            a[None, :, 2]
            + u * (b[None, :, 2] - a[None, :, 2])
            + v * (c[None, :, 2] - a[None, :, 2])
        )
        out[start : start + 256] = (inside & (z > pt[..., 2] + eps)).any(axis=1)
    return out


def _visible(mouth, p: np.ndarray, part: str) -> np.ndarray:
    rows = mouth.rows[part]
    return rows[~_covered(p, mouth.occluders, rows)]


def _welded(p: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(points, triangles)`` with the vertices at one position made one vertex."""
    points, inverse = np.unique(p.round(7), axis=0, return_inverse=True)
    return points, inverse.ravel()[tris]


def _winding(p: np.ndarray, tris: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Generalised winding number of points ``q`` about the closed surface ``tris`` (1 inside)."""
    out = np.zeros(q.shape[0])
    for start in range(0, q.shape[0], 64):
        a, b, c = (p[tris[:, k]][None] - q[start : start + 64, None] for k in range(3))
        la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
        det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("ijk,ijk->ij", a, b) * lc
            + np.einsum("ijk,ijk->ij", b, c) * la
            + np.einsum("ijk,ijk->ij", c, a) * lb
        )
        out[start : start + 64] = 2.0 * np.arctan2(det, den).sum(axis=1) / (4.0 * np.pi)
    return out


def test_the_mouth_parts_are_found(mouth):
    for part in ("upper_teeth", "lower_teeth", "tongue", "cavity", "upper_gum", "lower_gum"):
        assert mouth.rows[part].size > 100, part
    assert mouth.rows["upper_edge"].size > 10 and mouth.rows["lower_edge"].size > 10


def test_skin_and_cavity_are_one_closed_surface_facing_out(mouth):
    """No opening anywhere: an open mouth shows the cavity, never the back of the head."""
    tris = np.concatenate([mouth.tris[k] for k in ("skin", "lips", "cavity")])
    p, tris = _welded(mouth.rest.astype(np.float64), tris)
    half = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    _, count = np.unique(np.sort(half, axis=1), axis=0, return_counts=True)
    assert (count >= 2).all(), f"{(count == 1).sum()} open edges"
    # every edge is used once in each direction: consistently wound
    directed, dcount = np.unique(half, axis=0, return_counts=True)
    assert (dcount == 1).sum() > 0.999 * directed.shape[0]
    volume = np.einsum("ij,ij->i", p[tris[:, 0]], np.cross(p[tris[:, 1]], p[tris[:, 2]])).sum()
    assert volume > 0.0  # outward: the cavity's triangles face into the mouth


def test_the_cavity_lies_behind_the_lips_inside_the_head(mouth, deformer):
    for viseme in ("sil", "aa", "oh"):
        p = _viseme(deformer, viseme)
        cav = p[mouth.rows["cavity"]]
        lip_front = p[mouth.rows["lips"], 2].max()
        assert cav[:, 2].max() < lip_front - 0.004, viseme
        # small: it never reaches the back of the head or out of the cheeks
        assert cav[:, 2].min() > -0.015 and np.abs(cav[:, 0]).max() < 0.035, viseme
        assert np.abs(cav[:, 1] - MOUTH_Y).max() < 0.045, viseme


@pytest.mark.parametrize("viseme", ["sil", "PP"])
def test_closed_lips_hide_the_whole_inside_of_the_mouth(mouth, deformer, viseme):
    p = _viseme(deformer, viseme)
    for part in ("upper_teeth", "lower_teeth", "tongue", "upper_gum", "lower_gum", "cavity"):
        shown = _visible(mouth, p, part)
        assert shown.size == 0, f"{viseme}: {shown.size} {part} vertices show"


def test_PP_presses_the_lips_together(mouth, deformer):
    p = _viseme(deformer, "PP")
    up, lo = mouth.rows["upper_edge"], mouth.rows["lower_edge"]
    xs = np.linspace(-0.7, 0.7, 15) * MOUTH_HALF_WIDTH
    y_up = np.interp(xs, np.sort(p[up, 0]), p[up[np.argsort(p[up, 0])], 1])
    y_lo = np.interp(xs, np.sort(p[lo, 0]), p[lo[np.argsort(p[lo, 0])], 1])
    assert (y_lo >= y_up - 5e-5).all(), "the lips part along the mouth line"
    assert (y_lo - y_up < 0.005).all(), "one lip slides far over the other"


@pytest.mark.parametrize(
    "viseme,upper,lower",
    [
        ("aa", 80, 40),
        ("oh", 50, 12),
        ("E", 60, 0),
        ("ih", 50, 0),
        ("SS", 50, 0),
        ("DD", 50, 0),
        ("TH", 50, 0),
        ("FF", 10, 0),  # the upper incisors rest on the lower lip
    ],
)
def test_open_mouths_show_the_teeth_between_the_lips(mouth, deformer, viseme, upper, lower):
    p = _viseme(deformer, viseme)
    assert _visible(mouth, p, "upper_teeth").size >= upper
    assert _visible(mouth, p, "lower_teeth").size >= lower
    # each set is behind its lip (compared across the middle of the mouth)
    for part, lip in (("upper_teeth", "upper_edge"), ("lower_teeth", "lower_edge")):
        edge = mouth.rows[lip][np.abs(mouth.rest[mouth.rows[lip], 0]) < 0.01]
        rows = mouth.rows[part][np.abs(mouth.rest[mouth.rows[part], 0]) < 0.01]
        assert p[rows, 2].max() < p[edge, 2].min() - 0.002, part


@pytest.mark.parametrize("viseme", ["sil", "aa"])
def test_the_crowns_stand_in_the_mouth_and_the_roots_in_the_gums(mouth, deformer, viseme):
    """Biting edges are in the mouth's air (outside the closed skin-and-cavity surface)."""
    p = _viseme(deformer, viseme).astype(np.float64)
    tris = np.concatenate([mouth.tris[k] for k in ("skin", "lips", "cavity")])
    up, lo = mouth.rows["upper_teeth"], mouth.rows["lower_teeth"]
    rest = mouth.rest
    edges = np.concatenate([up[rest[up, 1] < MOUTH_Y + 0.001], lo[rest[lo, 1] > MOUTH_Y - 0.003]])
    assert edges.size > 50
    w = _winding(p, tris, p[edges])
    assert np.abs(w).max() < 0.05, (
        f"{viseme}: a biting edge inside the head ({np.abs(w).max():.2f})"
    )
    # the check can fail: points in the lips are inside
    lips = mouth.rows["lips"]
    assert np.median(_winding(p, tris, p[lips[::20]] - [0.0, 0.0, 0.002])) > 0.95


def test_the_lower_teeth_follow_the_jaw_and_the_upper_teeth_the_head(mouth, deformer):
    rest = mouth.rest
    turn = Rotation.from_euler("XYZ", (12.0, 0.0, 0.0), degrees=True)
    p = np.array(deformer.deform_pose(_pose({"jaw": (12.0, 0.0, 0.0)}))[0])
    lo, up = mouth.rows["lower_teeth"], mouth.rows["upper_teeth"]
    expect = turn.apply(rest[lo] - REST["jaw"]) + REST["jaw"]
    np.testing.assert_allclose(p[lo], expect, atol=2e-5)
    np.testing.assert_allclose(p[up], rest[up], atol=1e-6)
    for part in ("lower_gum", "tongue"):
        rows = mouth.rows[part]
        np.testing.assert_allclose(
            p[rows], turn.apply(rest[rows] - REST["jaw"]) + REST["jaw"], atol=2e-5
        )
    # the visemes open the jaw as morphs: the lower teeth drop with the lower lip
    a = _viseme(deformer, "aa")
    teeth_drop = (rest[lo, 1] - a[lo, 1]).mean()
    lip_drop = (rest[mouth.rows["lower_edge"], 1] - a[mouth.rows["lower_edge"], 1]).max()
    assert teeth_drop > 0.01 and abs(teeth_drop - lip_drop) < 0.005
    np.testing.assert_allclose(a[up], rest[up], atol=1e-6)


@pytest.mark.parametrize(
    "viseme", ["sil", "PP", "FF", "kk", "CH", "SS", "RR", "aa", "E", "ih", "oh", "ou"]
)
def test_the_tongue_stays_behind_the_teeth(mouth, deformer, viseme):
    p = _viseme(deformer, viseme)
    tip = mouth.tongue_tip(p)
    lo = mouth.rows["lower_teeth"]
    incisors = lo[np.abs(mouth.rest[lo, 0]) < 0.004]
    assert tip[2] < p[incisors, 2].max() - 0.001, f"{viseme}: the tip is past the lower incisors"
    assert tip[1] < p[mouth.rows["upper_teeth"], 1].min(), f"{viseme}: the tip is up"


def test_the_tongue_tip_comes_forward_between_the_teeth_for_TH(mouth, deformer):
    rest, p = mouth.rest, _viseme(deformer, "TH")
    tip = mouth.tongue_tip(p)
    up, lo = mouth.rows["upper_teeth"], mouth.rows["lower_teeth"]
    up, lo = up[np.abs(rest[up, 0]) < 0.004], lo[np.abs(rest[lo, 0]) < 0.004]  # incisors
    assert tip[2] > p[lo, 2].max() + 0.001  # past the lower incisors
    assert tip[2] > mouth.tongue_tip(rest)[2] + 0.006
    assert p[lo, 1].max() < tip[1] < p[up, 1].min() + 0.001  # between the biting edges
    assert _visible(mouth, p, "tongue").size >= 10


@pytest.mark.parametrize("viseme", ["DD", "nn"])
def test_the_tongue_tip_rises_behind_the_upper_teeth_for_DD_and_nn(mouth, deformer, viseme):
    rest, p = mouth.rest, _viseme(deformer, viseme)
    tip = mouth.tongue_tip(p)
    up = mouth.rows["upper_teeth"]
    incisors = up[np.abs(rest[up, 0]) < 0.004]
    assert tip[1] > p[incisors, 1].min() + 0.003  # up behind the upper incisors
    assert tip[2] < p[incisors, 2].min()  # and behind them, not through them
    assert tip[1] > mouth.tongue_tip(rest)[1] + 0.008
    assert _visible(mouth, p, "tongue").size >= 10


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
    from woz_app.behaviour import load_behaviour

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
    assert 15_000 <= doc["vertices"] <= MAX_VERTICES
    assert main(["inspect", str(ADA), "--json", "--clip", "wave", "--time", "1.2"]) == 0
    waving = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert waving["bounds"][1][1] > hi[1] + 0.1  # the hand goes up above the head
