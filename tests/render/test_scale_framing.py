"""Characters of any size and unit render framed: cm copies, 0.6 m and 2.5 m figures.

The copies are built from the bundled Ada in ``tmp_path`` (tests/character/scaled_models.py):
a real centimetre rewrite (translations, inverse binds, vertices × 100) and root-scaled
copies that are 0.6 m and 2.5 m tall in metres.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.character.scaled_models import ADA, rescaled_copy, root_scaled_copy
from tests.render.in_process import woz_app
from woz_app.motion import Pose
from woz_app.render import ensure_gl_platform
from woz_app.render.framing import (
    DESK_YAW_DEG,
    FigureHeights,
    Framing,
    clip_planes,
    framing_camera,
)

pytestmark = pytest.mark.gl

ADA_TOP_M = 1.705
SIZE = (160, 120)


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scaled")
    return {
        "ada": ADA,
        "centimetres": rescaled_copy(ADA, folder / "ada_cm.glb", 100.0),
        "millimetres": rescaled_copy(ADA, folder / "ada_mm.glb", 1000.0),
        "small_0.6m": root_scaled_copy(ADA, folder / "ada_small.glb", 0.6 / ADA_TOP_M),
        "tall_2.5m": root_scaled_copy(ADA, folder / "ada_tall.glb", 2.5 / ADA_TOP_M),
    }


def _cli_render(capsys, path, out, *extra):
    """``woz-app render`` of ``path`` (in this process: tests/render/in_process.py)."""
    from PIL import Image

    size = f"{SIZE[0]}x{SIZE[1]}"
    status, stderr = woz_app(
        capsys, "render", "--character", str(path), "--out", str(out), "--size", size, *extra
    )
    assert status == 0, stderr
    with Image.open(out) as image:
        return np.asarray(image.convert("RGB"), dtype=np.int32)


def _figure_mask(path, framing):
    """Pixels of the character alone (no floor), and the scene, at rest with ``framing``."""
    ensure_gl_platform()
    from woz_app.render.character_mesh import load_character_drawable
    from woz_app.render.framing import drawable_heights
    from woz_app.render.offscreen import OffscreenRenderer
    from woz_app.render.scene import CharacterScene

    drawable = load_character_drawable(path)
    heights = drawable_heights(drawable)
    camera = framing_camera(heights, framing, yaw_deg=DESK_YAW_DEG, aspect=SIZE[0] / SIZE[1])
    bg = (0.0, 0.0, 0.0, 1.0)
    scene = CharacterScene(drawable, camera, floor=False, bg_color=bg)
    scene.update(Pose.empty())
    with OffscreenRenderer(*SIZE, shadows=False) as renderer:
        image = renderer.render(scene).astype(np.int32)
    return image.sum(axis=-1) > 6, scene, heights


def _coverage(image):
    return float((np.abs(image - image[0, 0]).sum(axis=-1) > 12).mean())


@pytest.mark.parametrize("unit", ["centimetres", "millimetres"])
def test_render_command_draws_a_centimetre_model_as_it_draws_ada(models, tmp_path, unit, capsys):
    ada = _cli_render(capsys, models["ada"], tmp_path / "ada.png")
    copy = _cli_render(capsys, models[unit], tmp_path / "copy.png")
    assert 0.05 < _coverage(copy) < 0.6
    assert np.abs(copy - ada).mean() < 0.5  # the same picture, not a few giant triangles


@pytest.mark.parametrize("name", ["small_0.6m", "tall_2.5m"])
def test_render_command_frames_small_and_tall_figures(models, tmp_path, name, capsys):
    image = _cli_render(capsys, models[name], tmp_path / "fig.png", "--framing", "full")
    assert 0.05 < _coverage(image) < 0.75  # figure and floor (the figure alone: see below)
    differs = np.abs(image - image[0, 0]).sum(axis=-1) > 12
    assert not differs[:3].any()  # a margin above the head: nothing cut at the top
    column = differs[:, SIZE[0] // 2]
    assert column[SIZE[1] // 8 : SIZE[1] // 2].mean() > 0.8  # head and torso in the middle


@pytest.mark.parametrize("name", ["ada", "centimetres", "small_0.6m", "tall_2.5m"])
def test_full_framing_shows_the_whole_figure_between_the_clip_planes(models, name):
    mask, scene, heights = _figure_mask(models[name], Framing.FULL)
    share = float(mask.mean())
    assert 0.05 < share < 0.6
    # nothing cut by the image border: the figure does not touch the top or bottom rows
    rows = np.flatnonzero(mask.any(axis=1))
    assert rows.min() > 0 and rows.max() < SIZE[1] - 1
    # the figure's bounding sphere (about the camera target) lies between near and far
    camera = scene.camera
    radius = 0.5 * math.hypot(heights.height_m, 2.0 * heights.width_m)
    near, far = scene._pcam.znear, scene._pcam.zfar
    assert near < camera.distance_m - radius and far > camera.distance_m + radius
    assert scene.size_m == pytest.approx(heights.height_m)


def test_same_share_of_pixels_for_every_size(models):
    shares = {n: float(_figure_mask(p, Framing.FULL)[0].mean()) for n, p in models.items()}
    for name, share in shares.items():
        assert share == pytest.approx(shares["ada"], abs=0.02), name


@pytest.mark.parametrize("size", [0.05, 0.5, 1.7, 2.5, 9.0, 25.0])
@pytest.mark.parametrize("framing", list(Framing))
def test_clip_planes_follow_the_character_size(size, framing):
    heights = FigureHeights(bottom_y=0.0, top_y=size, hips_y=0.53 * size, eye_y=0.93 * size)
    camera = framing_camera(heights, framing, aspect=0.5)
    near, far = clip_planes(camera.distance_m, size)
    # a figure of depth and width up to its height, centred on the target, fits between them
    assert 0.0 < near < camera.distance_m - 0.5 * size or camera.distance_m <= 0.5 * size
    assert near <= 0.05 * camera.distance_m
    assert far > camera.distance_m + 4 * size
    assert far >= camera.distance_m + 8.0  # the floor's corners


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_clip_planes_survive_degenerate_input(bad):
    near, far = clip_planes(bad, bad)
    assert 0.0 < near < far and math.isfinite(far)


def test_bundled_figure_keeps_its_old_clip_planes():
    # the golden images were drawn with near 0.05 m and far 60 m; an adult keeps about those
    heights = FigureHeights(bottom_y=0.0, top_y=1.705, hips_y=0.935, eye_y=1.578)
    camera = framing_camera(heights, Framing.CONVERSATION, aspect=4 / 3)
    near, far = clip_planes(camera.distance_m, heights.height_m)
    assert near == pytest.approx(0.05, abs=0.015) and far == pytest.approx(60.0, rel=0.1)
