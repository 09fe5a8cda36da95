from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from tests.render.in_process import woz_app
from woz_app.motion import Pose
from woz_app.render import RenderError, ensure_gl_platform

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def render_modules():
    ensure_gl_platform()
    from woz_app.render import figure, loading, offscreen, scene

    return scene, figure, offscreen, loading


def _quat_y(deg: float) -> list[float]:
    h = np.radians(deg) / 2
    return [0.0, float(np.sin(h)), 0.0, float(np.cos(h))]


def test_offscreen_frame_is_lit_and_not_blank(render_modules):
    scene_mod, figure, offscreen, _ = render_modules
    scene = scene_mod.CharacterScene(figure.PrimitiveFigure())
    scene.update(Pose.neutral())
    with offscreen.OffscreenRenderer(160, 120, shadows=False) as renderer:
        image = renderer.render(scene)
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert image.std() > 10  # figure, floor and background differ
    background = image[2, 80].astype(int)
    center = image[55, 80].astype(int)
    assert np.abs(center - background).sum() > 60  # something stands in the middle


def test_root_and_head_channels_move_the_figure(render_modules):
    scene_mod, figure, offscreen, _ = render_modules
    scene = scene_mod.CharacterScene(figure.PrimitiveFigure())
    with offscreen.OffscreenRenderer(96, 72, shadows=False) as renderer:
        scene.update(Pose.neutral())
        rest = renderer.render(scene).astype(int)
        scene.update(Pose.from_channels(root_position=[0.8, 0.0, 0.0]))
        moved = renderer.render(scene).astype(int)
        scene.update(Pose.from_channels(rotations={"head": _quat_y(80)}))
        turned = renderer.render(scene).astype(int)
    assert np.abs(moved - rest).mean() > 2
    assert 0 < np.abs(turned - rest).mean() < np.abs(moved - rest).mean()


def test_root_matrix_follows_the_conventions(render_modules):
    scene_mod, *_ = render_modules
    pose = Pose.from_channels(root_position=[1, 0, 2], root_rotation=_quat_y(90))
    m = scene_mod.root_matrix(pose)
    np.testing.assert_allclose(m[:3, 3], [1, 0, 2])
    np.testing.assert_allclose(m[:3, :3] @ [0, 0, 1], [1, 0, 0], atol=1e-12)  # +Z turns to +X


def test_drawable_protocol_and_loading_hook(render_modules, tmp_path):
    scene_mod, figure, _, loading = render_modules
    drawable = loading.load_drawable(None)
    assert isinstance(drawable, scene_mod.Drawable)
    with pytest.raises(RenderError, match="does not exist"):
        loading.load_drawable(tmp_path / "missing.glb")
    assert loading.pose_for(figure.PrimitiveFigure()).has_root
    with pytest.raises(RenderError, match="no clips"):
        loading.pose_for(figure.PrimitiveFigure(), "wave", 1.0)


def test_bad_sizes_are_rejected(render_modules):
    _, _, offscreen, _ = render_modules
    with pytest.raises(RenderError):
        offscreen.OffscreenRenderer(0, 10)


def test_ensure_gl_platform_refuses_to_switch_after_import(render_modules):
    import OpenGL  # noqa: F401 - imported by the fixture already

    with pytest.raises(RenderError, match="imported"):
        ensure_gl_platform("osmesa")
    assert ensure_gl_platform() == os.environ["PYOPENGL_PLATFORM"]


def test_render_command_writes_a_png_of_the_requested_size(tmp_path):
    from PIL import Image

    out = tmp_path / "frames" / "frame.png"
    proc = subprocess.run(
        [sys.executable, "-m", "woz_app.cli", "render", "--out", str(out), "--size", "200x150"],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYOPENGL_PLATFORM": "egl"},
    )
    assert proc.returncode == 0, proc.stderr
    with Image.open(out) as image:
        assert image.size == (200, 150)
        pixels = np.asarray(image.convert("RGB"), dtype=float)
    assert pixels.std() > 10


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--size", "12by7"], "size must look like"), (["--character", "/nonexistent.glb"], "exist")],
)
def test_render_command_errors_are_clear(tmp_path, args, message, capsys):
    status, stderr = woz_app(capsys, "render", "--out", str(tmp_path / "x.png"), *args)
    assert status != 0
    assert message in stderr
