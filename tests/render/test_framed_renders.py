"""Renders of unusual models are framed, lit and on the floor (issue 12, "Tests that must exist").

Models, built in ``tmp_path``: a centimetre copy of the bundled Ada (every length × 100), a
synthetic quadruped (:mod:`tests.render.quadruped`, its own ``trot`` clip), Ada with every
node renamed ``Bone_###`` and her VRM humanoid removed (the humanoid is inferred from the
structure), and the test data's robot ``RiggedFigure.glb``.  Each is drawn offscreen on black
without floor at the conversational and the full framing, settled on its pose as
``woz-app render`` settles it, and checked:

* the character covers a sensible share of the image (5–60 % of the pixels);
* at full framing its bounding box touches no edge of the image;
* nothing is clipped by the near or the far plane: the same frame drawn with the planes
  100 times further apart gives the same pixels.

Lights and floor follow the size: 0.5 m and 4 m copies of Ada are lit like Ada and stand on
a visible floor.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.character.glb_json import edited_copy
from tests.character.scaled_models import ADA, rescaled_copy, root_scaled_copy
from tests.render.quadruped import CLIP, write_quadruped
from woz_app.motion import Pose

pytestmark = pytest.mark.gl

ROOT = Path(__file__).resolve().parents[2]
SIZE = (160, 120)
ADA_TOP_M = 1.705


def _renamed_ada(dst: Path) -> Path:
    """Ada with every node named ``Bone_###`` and no VRM extension (nothing maps by name)."""

    def edit(doc):
        for i, node in enumerate(doc["nodes"]):
            if "mesh" not in node:
                node["name"] = f"Bone_{i:03d}"
        extensions = doc.get("extensions", {})
        for key in [k for k in extensions if k.startswith("VRM")]:
            del extensions[key]
        doc["extensionsUsed"] = [
            e for e in doc.get("extensionsUsed", []) if not e.startswith("VRM")
        ]
        for anim in doc.get("animations", []):
            anim["name"] = anim.get("name", "clip")

    return edited_copy(ADA, dst, edit)


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("framed")
    return {
        "centimetres": rescaled_copy(ADA, folder / "ada_cm.glb", 100.0),
        "quadruped": write_quadruped(folder / "dog.glb"),
        "renamed": _renamed_ada(folder / "ada_renamed.glb"),
        "robot": ROOT / "tests" / "data" / "gltf" / "RiggedFigure.glb",
        "small_0.5m": root_scaled_copy(ADA, folder / "ada_small.glb", 0.5 / ADA_TOP_M),
        "tall_4m": root_scaled_copy(ADA, folder / "ada_tall.glb", 4.0 / ADA_TOP_M),
        "ada": ADA,
    }


@pytest.fixture(scope="module")
def renderer():
    from woz_app.render import ensure_gl_platform

    ensure_gl_platform()
    from woz_app.render.offscreen import OffscreenRenderer

    with OffscreenRenderer(*SIZE, shadows=False) as r:
        yield r


def _scene(path: Path, framing: str, *, floor: bool = False, clip: str | None = None, t=0.0):
    from woz_app.render.character_mesh import load_character_drawable
    from woz_app.render.framing import DESK_YAW_DEG, drawable_heights, framing_camera
    from woz_app.render.framing_tracker import posed_camera
    from woz_app.render.scene import CharacterScene

    drawable = load_character_drawable(path)
    heights = drawable_heights(drawable)
    aspect = SIZE[0] / SIZE[1]
    camera = framing_camera(heights, framing, yaw_deg=DESK_YAW_DEG, aspect=aspect)
    scene = CharacterScene(drawable, camera, floor=floor, bg_color=(0.0, 0.0, 0.0, 1.0))
    pose = Pose.empty() if clip is None else drawable.clip_pose(clip, t)
    scene.update(pose)
    scene.set_camera(
        posed_camera(drawable, heights, framing, pose, yaw_deg=DESK_YAW_DEG, aspect=aspect)
    )
    return scene


def _mask(image: np.ndarray) -> np.ndarray:
    return image.astype(np.int32).sum(axis=-1) > 6


@pytest.mark.parametrize("framing", ["conversation", "full"])
@pytest.mark.parametrize("name", ["centimetres", "quadruped", "renamed", "robot"])
def test_unusual_models_render_framed(models, renderer, name, framing):
    scene = _scene(models[name], framing)
    image = renderer.render(scene)
    mask = _mask(image)
    share = float(mask.mean())
    assert 0.05 < share < 0.6, share
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if framing == "full":
        assert rows.min() > 0 and rows.max() < SIZE[1] - 1, "cut at the top or bottom"
        assert cols.min() > 0 and cols.max() < SIZE[0] - 1, "cut at a side"
    else:
        assert rows.min() > 0, "cut at the top"
    # nothing clipped at the near or far plane: planes 100 times further apart, same pixels
    near, far = scene._pcam.znear, scene._pcam.zfar
    scene._pcam.znear, scene._pcam.zfar = near / 10.0, far * 10.0
    wide = _mask(renderer.render(scene))
    assert np.mean(wide != mask) < 0.002


def test_the_quadruped_plays_its_own_clip(models, renderer):
    from woz_app.render.character_mesh import load_character_drawable

    drawable = load_character_drawable(models["quadruped"])
    assert CLIP in drawable.clip_names
    frames = [
        renderer.render(_scene(models["quadruped"], "full", clip=CLIP, t=t)) for t in (0.0, 0.25)
    ]
    moved = np.mean(_mask(frames[0]) != _mask(frames[1]))
    assert moved > 0.005  # the legs swing
    assert _mask(frames[1]).mean() > 0.05  # and the dog stays in frame


@pytest.mark.parametrize("name", ["small_0.5m", "tall_4m", "centimetres"])
def test_small_and_tall_characters_are_lit_like_ada_and_stand_on_the_floor(models, renderer, name):
    def lit(path):
        image = renderer.render(_scene(path, "full")).astype(np.float64)
        mask = _mask(image)
        return image[mask].mean(), mask

    ada, _ = lit(models["ada"])
    other, mask = lit(models[name])
    assert other == pytest.approx(ada, rel=0.12)
    with_floor = renderer.render(_scene(models[name], "full", floor=True)).astype(np.int32)
    below = with_floor[-3:][~mask[-3:]]  # the bottom rows beside the feet: floor, not background
    assert below.sum(axis=-1).mean() > 60


WARN_SCRIPT = """
import sys
from woz_app.render import framing_tracker
from woz_app.render.orbit import OrbitCamera
if sys.argv[1] == "away":  # the camera looks 50 m past the character, who is at the origin
    framing_tracker.posed_camera = lambda *a, **k: OrbitCamera(
        target=(0.0, 1.0, -50.0), yaw_deg=0.0, pitch_deg=0.0, distance_m=3.0
    )
from woz_app.cli import main
sys.exit(main(["render", "--out", sys.argv[2], "--size", "64x48", "--framing", "full"]))
"""


@pytest.mark.parametrize(("camera", "warned"), [("framed", False), ("away", True)])
def test_render_command_warns_when_nothing_is_in_view(tmp_path, camera, warned):
    import os
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-c", WARN_SCRIPT, camera, str(tmp_path / "f.png")],
        capture_output=True,
        text=True,
        timeout=180,
        env={**os.environ, "PYOPENGL_PLATFORM": "egl"},
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr  # a warning, not a failure
    expected = "woz-app render: warning: nothing of the character is in view in the full framing"
    assert (expected in proc.stderr) is warned, proc.stderr


@pytest.mark.parametrize("name", ["small_0.5m", "tall_4m", "centimetres", "ada"])
def test_point_lights_and_floor_scale_with_the_character(models, name):
    from woz_app.render.scene import Lighting

    scene = _scene(models[name], "full", floor=True)
    size = scene.size_m
    chest = np.array([scene.heights.center_x, Lighting.CENTER[1] * size / 1.7, 0.0])
    for light_name, (_, intensity, _) in (
        ("fill_light", Lighting.FILL),
        ("rim_light", Lighting.RIM),
    ):
        node = next(n for n in scene.scene.light_nodes if n.name == light_name)
        distance = np.linalg.norm(scene.scene.get_pose(node)[:3, 3] - chest)
        assert distance / size == pytest.approx(Lighting.POINT_DISTANCE_M / 1.7, rel=1e-6)
        # the same illuminance at the chest for every size: intensity / distance² fixed
        assert node.light.intensity / distance**2 == pytest.approx(
            intensity / Lighting.POINT_DISTANCE_M**2, rel=1e-6
        )
    floor = next(n for n in scene.scene.mesh_nodes if n.name == "floor")
    side = float(np.ptp(floor.mesh.bounds[:, 0]))
    assert side >= 16.0 and side >= 9.0 * size  # a walk of metres (or sizes) stays on it
