"""Every BVH of the test data, played on Ada through ``[clips]``, faces the camera and is framed.

Ada's folder is copied with each BVH under ``clips/`` and a ``[clips]`` line with no options
(heading ``auto``, root ``keep``).  At the clip's first frames Ada's shoulders face +Z (the
camera); at several times through the clip the full framing, settled on the pose as
``woz-app render`` settles it, shows all of her (no pixel on the image border).  One file goes
through the real command as well; the one BVH that is not a body (two joints) is refused with
the bones it lacks.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from woz_app.character.character_stages import apply_stages, base_stages

pytestmark = pytest.mark.gl

ROOT = Path(__file__).resolve().parents[2]
ALL_BVH = sorted((ROOT / "tests" / "data" / "bvh").glob("*.bvh"))
NOT_A_BODY = "full_precision_frame_time.bvh"
"""A two-joint file (Hips, Head): refused as a clip for Ada, naming the bones it lacks."""
BVH = [p for p in ALL_BVH if p.name != NOT_A_BODY]
SIZE = (160, 120)


def _clip(path: Path) -> str:
    return "bvh_" + path.stem


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("ada") / "ada"
    shutil.copytree(ROOT / "characters" / "ada", out)
    lines = []
    for path in ALL_BVH:
        shutil.copy(path, out / "clips" / path.name)
        lines.append(f'{_clip(path)} = "clips/{path.name}"\n')
    with (out / "character.toml").open("a", encoding="utf-8") as toml:
        toml.writelines(lines)  # [clips] is the file's last table
    return out


@pytest.fixture(scope="module")
def drawable(folder):
    from woz_app.render import ensure_gl_platform

    ensure_gl_platform()
    from woz_app.render.character_mesh import load_character_drawable

    return load_character_drawable(folder)


@pytest.fixture(scope="module")
def renderer():
    from woz_app.render.offscreen import OffscreenRenderer

    with OffscreenRenderer(*SIZE, shadows=False) as r:
        yield r


def _pose(drawable, name, t):
    return apply_stages(drawable.clip_pose(name, t), t, base_stages(drawable.character))


def test_every_bvh_file_is_tried():
    assert len(BVH) >= 4 and NOT_A_BODY in {p.name for p in ALL_BVH}


def test_a_bvh_that_is_not_a_body_is_refused_naming_the_missing_bones(drawable):
    from woz_app.render.errors import RenderError

    with pytest.raises(RenderError) as caught:
        drawable.clip_pose("bvh_full_precision_frame_time", 0.0)
    message = str(caught.value)
    assert NOT_A_BODY in message and "\n" not in message
    assert "matches only 2 of the character's 15 required humanoid bones" in message
    assert "missing: spine, leftUpperLeg" in message


@pytest.mark.parametrize("path", BVH, ids=lambda p: p.name)
def test_ada_faces_the_camera_at_the_start_of_each_clip(drawable, path):
    character = drawable.character
    humanoid = character.skeleton.humanoid
    pose = _pose(drawable, _clip(path), 0.05)
    globals_ = character.skeleton.pose_globals(pose)
    from woz_app.render.scene import root_matrix

    world = root_matrix(pose) @ globals_[int(humanoid["leftUpperArm"])]
    left = world[:3, 3]
    world = root_matrix(pose) @ globals_[int(humanoid["rightUpperArm"])]
    right = world[:3, 3]
    across = left - right  # points to her left: +X when she faces +Z
    facing_deg = np.degrees(np.arctan2(-across[2], across[0]))
    assert abs(facing_deg) < 35.0, facing_deg


@pytest.mark.parametrize("path", BVH, ids=lambda p: p.name)
def test_the_full_framing_keeps_ada_in_view_through_each_clip(drawable, renderer, path):
    from woz_app.character.clip_files import load_character_clip
    from woz_app.render.framing import DESK_YAW_DEG, drawable_heights
    from woz_app.render.framing_tracker import posed_camera
    from woz_app.render.scene import CharacterScene

    name = _clip(path)
    duration = load_character_clip(drawable.character, name).duration
    heights = drawable_heights(drawable)
    for t in np.linspace(0.0, duration, 5):
        pose = _pose(drawable, name, float(t))
        scene = CharacterScene(drawable, None, floor=False, bg_color=(0.0, 0.0, 0.0, 1.0))
        scene.update(pose)
        camera = posed_camera(
            drawable, heights, "full", pose, yaw_deg=DESK_YAW_DEG, aspect=SIZE[0] / SIZE[1]
        )
        scene.set_camera(camera)
        mask = renderer.render(scene).astype(np.int32).sum(axis=-1) > 6
        assert mask.mean() > 0.03, (float(t), "too little of her in view")
        border = mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any()
        assert not border, (float(t), "cut by the image border")


def test_the_render_command_frames_a_walk(folder, tmp_path):
    out = tmp_path / "walk.png"
    args = [
        *("render", "--character", str(folder), "--clip", "bvh_cmu_12_01_walk"),
        *("--time", "3", "--framing", "full", "--size", "160x120", "--out", str(out)),
    ]
    proc = subprocess.run(
        [sys.executable, "-m", "woz_app.cli", *args],
        capture_output=True,
        text=True,
        timeout=180,
        env={**os.environ, "PYOPENGL_PLATFORM": "egl"},
    )
    assert proc.returncode == 0, proc.stderr
    assert "nothing of the character is in view" not in proc.stderr
    assert out.is_file()
