"""CharacterMesh: golden images of test-data models, in-place vertex upload, clips.

Golden PNGs live in ``tests/render/golden/``; regenerate them with
``WOZ_UPDATE_GOLDEN=1 pytest tests/render/test_character_mesh.py`` after a deliberate change
(and look at them).  The comparison tolerates small rasterisation/driver differences.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation

from tests.paths import TESTDATA
from woz_app.motion import Pose
from woz_app.render import ensure_gl_platform

pytestmark = pytest.mark.gl

GOLDEN = Path(__file__).resolve().parent / "golden"
SIZE = (96, 72)


@pytest.fixture(scope="module")
def gl():
    ensure_gl_platform()
    from woz_app.render import character_mesh, offscreen, orbit, scene

    with offscreen.OffscreenRenderer(*SIZE, shadows=False) as renderer:
        yield character_mesh, scene, orbit, renderer


def _model(rel: str):
    path = TESTDATA / rel
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    from woz_app.character.character_file import load_character

    return load_character(path)


def _scene(gl, drawable, target, distance):
    _, scene, orbit, _ = gl
    cam = orbit.OrbitCamera(target=target, distance_m=distance, yaw_deg=0.0, pitch_deg=0.0)
    return scene.CharacterScene(drawable, cam, floor=False)


def _compare(image: np.ndarray, name: str) -> None:
    path = GOLDEN / name
    if os.environ.get("WOZ_UPDATE_GOLDEN") == "1" or not path.is_file():
        GOLDEN.mkdir(parents=True, exist_ok=True)
        Image.fromarray(image).save(path)
        if os.environ.get("WOZ_UPDATE_GOLDEN") != "1":
            pytest.fail(f"golden image {name} was missing and has been written; check it")
    golden = np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)
    diff = np.abs(golden - image.astype(np.int16))
    assert diff.mean() < 3.0, f"{name}: mean difference {diff.mean():.2f}"
    assert np.mean(diff.max(axis=2) > 48) < 0.01, f"{name}: too many differing pixels"


CASES = [
    ("gltf/RiggedFigure.glb", None, 0.0, (0.0, 0.75, 0.0), 3.5, "rigged_figure_rest.png"),
    ("gltf/RiggedFigure.glb", "animation_0", 0.5, (0.0, 0.75, 0.0), 3.5, "rigged_figure_t0.5.png"),
    ("vrm/vrm0/custom_normal.vrm", None, 0.0, (0.0, 1.6, 0.0), 6.0, "custom_normal_rest.png"),
    (
        "gltf/MorphStressTest/MorphStressTest.gltf",
        "TheWave",
        1.0,
        (0.0, 0.3, 0.0),
        6.0,
        "morph_stress_wave_t1.png",
    ),
]


@pytest.mark.parametrize(
    ("rel", "clip", "t", "target", "distance", "golden"), CASES, ids=[c[-1] for c in CASES]
)
def test_golden_images(gl, rel, clip, t, target, distance, golden) -> None:
    character_mesh, _, _, renderer = gl
    drawable = character_mesh.CharacterMesh(_model(rel))
    scene = _scene(gl, drawable, target, distance)
    pose = Pose.neutral() if clip is None else drawable.clip_pose(clip, t)
    scene.update(pose)
    _compare(renderer.render(scene), golden)


def test_in_place_upload_matches_a_fresh_mesh(gl) -> None:
    character_mesh, _, _, renderer = gl
    char = _model("vrm/vrm0/custom_normal.vrm")
    head = Rotation.from_euler("x", 35, degrees=True).as_quat()
    pose = Pose.from_channels(rotations={"head": head}, weights={"blinkLeft": 1.0})
    drawable = character_mesh.CharacterMesh(char)
    scene = _scene(gl, drawable, (0.0, 1.6, 0.0), 6.0)
    scene.update(Pose.neutral())
    rest = renderer.render(scene)  # uploads the buffers
    prims = [p for node in drawable.nodes for p in node.mesh.primitives]
    assert all(p._buffers for p in prims)
    scene.update(pose)  # glBufferSubData into the existing buffers
    posed = renderer.render(scene)
    assert [p for node in drawable.nodes for p in node.mesh.primitives] == prims
    fresh = character_mesh.CharacterMesh(char)
    fresh_scene = _scene(gl, fresh, (0.0, 1.6, 0.0), 6.0)
    fresh_scene.update(pose)
    assert np.abs(renderer.render(fresh_scene).astype(int) - posed).max() <= 1
    assert np.abs(posed.astype(int) - rest).mean() > 1.0
    assert drawable.deform_ms > 0.0 and drawable.upload_ms > 0.0


def test_loader_hook_and_clip_errors(gl) -> None:
    character_mesh, scene, _, _ = gl
    from woz_app.render import RenderError
    from woz_app.render.loading import load_drawable

    path = TESTDATA / "gltf" / "RiggedSimple.glb"
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    drawable = load_drawable(path)
    assert isinstance(drawable, character_mesh.CharacterMesh)
    assert isinstance(drawable, scene.Drawable)
    assert drawable.clip_names == ["animation_0"]
    with pytest.raises(RenderError, match="no clip named 'x'"):
        drawable.clip_pose("x", 0.0)


def test_mask_materials_bake_the_cutoff(gl) -> None:
    import io

    from woz_app.character.model import Material, Texture

    character_mesh = gl[0]
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., 3] = [[10, 200], [127, 255]]
    buf = io.BytesIO()
    Image.fromarray(rgba, "RGBA").save(buf, format="PNG")
    mat = Material(
        "m",
        base_color_factor=(1, 1, 1, 1),
        alpha_mode="MASK",
        alpha_cutoff=0.5,
        base_color_texture=Texture("t", buf.getvalue(), "image/png"),
    )
    out = character_mesh._material(mat, with_uvs=True)
    assert out.alphaMode == "BLEND"
    assert out.baseColorTexture.source[..., 3].tolist() == [[0, 255], [0, 255]]
    plain = character_mesh._material(Material("p", (1, 1, 1, 0.7), alpha_mode="MASK"), False)
    assert plain.alphaMode == "OPAQUE"
