"""Every model of the test data renders framed and facing the camera (issue 12, "Done when").

Each glTF and VRM file in ``tests/data`` (the negative VRM files excepted: they are refused)
and the bundled Ada are drawn offscreen at the full and the conversational framing, without
floor, on black:

* full framing: the whole figure is in the picture (no pixel of it on the border) and it
  fills a sensible share of it (its screen height or width is 35–98.5 % of the image's);
* conversational framing: something of it is in view, and a humanoid's head is in the upper
  half with headroom above it;
* a humanoid faces the camera: in character space its left shoulder is on +X (it faces +Z,
  and the camera looks at it from +Z).

A model without any mesh (an armature only) has nothing to draw and is left out of the
renders; a test checks which models are armatures only and which are humanoids.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from woz_app.motion import Pose

pytestmark = pytest.mark.gl

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
SIZE = (160, 120)


def _models() -> list[Path]:
    found = [
        *sorted((DATA / "gltf").rglob("*.glb")),
        *sorted((DATA / "gltf").rglob("*.gltf")),
        *sorted(p for p in (DATA / "vrm").rglob("*.vrm") if p.parent.name != "negative"),
        ROOT / "characters" / "ada",
    ]
    return found


MODELS = _models()
NO_MESH = frozenset({"basic_armature.vrm", "basic_armature_vrm1.vrm"})
"""Armatures only: nothing to draw (the partition is checked below)."""
NOT_HUMANOID = frozenset(
    {
        "AnimatedMorphCube.glb",
        "AnimatedMorphCube.gltf",
        "MorphPrimitivesTest.gltf",
        "MorphStressTest.gltf",
        "RiggedSimple.glb",
        "SimpleMorph.gltf",
        "SimpleSkin.gltf",
        "SimpleSparseAccessor.gltf",
    }
)
"""Models without humanoid arms (cubes, planes, a two-bone cylinder)."""
DRAWN = [p for p in MODELS if p.name not in NO_MESH]
HUMANOIDS = [p for p in MODELS if p.name not in NOT_HUMANOID]


def _name(path: Path) -> str:
    return str(path.relative_to(ROOT))


@pytest.fixture(scope="module")
def renderer():
    from woz_app.render import ensure_gl_platform

    ensure_gl_platform()
    from woz_app.render.offscreen import OffscreenRenderer

    with OffscreenRenderer(*SIZE, shadows=False) as r:
        yield r


def _render(renderer, drawable, framing: str) -> np.ndarray:
    from woz_app.render.framing import DESK_YAW_DEG, drawable_heights, framing_camera
    from woz_app.render.scene import CharacterScene

    camera = framing_camera(
        drawable_heights(drawable), framing, yaw_deg=DESK_YAW_DEG, aspect=SIZE[0] / SIZE[1]
    )
    scene = CharacterScene(drawable, camera, floor=False, bg_color=(0.0, 0.0, 0.0, 1.0))
    scene.update(Pose.empty())
    image = renderer.render(scene).astype(np.int32)
    return image.sum(axis=-1) > 6


def _drawable(path: Path):
    from woz_app.render.character_mesh import load_character_drawable

    return load_character_drawable(path)


def test_the_sweep_covers_every_model_file():
    assert len(MODELS) >= 20
    assert {p.suffix for p in MODELS} >= {".glb", ".gltf", ".vrm"}


@pytest.mark.parametrize("path", MODELS, ids=_name)
def test_the_partition_into_drawn_and_humanoid_models_is_right(path):
    from woz_app.character.character_file import load_character

    character = load_character(path)
    has_mesh = any(m.primitives for m in character.meshes)
    assert has_mesh == (path.name not in NO_MESH)
    has_arms = {"leftUpperArm", "rightUpperArm"} <= set(character.skeleton.humanoid)
    assert has_arms == (path.name not in NOT_HUMANOID)


@pytest.mark.parametrize("path", DRAWN, ids=_name)
def test_full_framing_shows_the_whole_model(renderer, path):
    mask = _render(renderer, _drawable(path), "full")
    assert mask.any(), "nothing of the model is in view"
    border = mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any()
    assert not border, "the model is cut by the image border"
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    tall = (rows.max() - rows.min() + 1) / SIZE[1]
    wide = (cols.max() - cols.min() + 1) / SIZE[0]
    assert 0.35 <= max(tall, wide) <= 0.985, (tall, wide)


@pytest.mark.parametrize("path", DRAWN, ids=_name)
def test_conversational_framing_shows_the_model_with_headroom(renderer, path):
    drawable = _drawable(path)
    mask = _render(renderer, drawable, "conversation")
    assert 0.02 < mask.mean() < 0.9
    if "head" in drawable.character.humanoid:
        rows = np.flatnonzero(mask.any(axis=1))
        assert rows.min() > 0, "the head is cut at the top"
        assert rows.min() < SIZE[1] // 2


@pytest.mark.parametrize("path", HUMANOIDS, ids=_name)
def test_a_humanoid_faces_the_camera(path):
    from woz_app.character.character_file import load_character

    character = load_character(path)
    humanoid = character.skeleton.humanoid
    globals_ = character.skeleton.pose_globals(Pose.empty())
    left = globals_[int(humanoid["leftUpperArm"]), :3, 3]
    right = globals_[int(humanoid["rightUpperArm"]), :3, 3]
    assert left[0] > right[0], "the character faces away from +Z (the camera)"
