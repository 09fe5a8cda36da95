"""Camera framings: conversational (head and torso) and full body, from a character's heights."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tests.render.in_process import woz_app
from woz_app.render.framing import STAND_IN, FigureHeights, Framing, framing_camera, heights_of

ADA = Path(__file__).resolve().parents[2] / "characters" / "ada"
ADULT = FigureHeights(bottom_y=0.0, top_y=1.70, hips_y=0.95, eye_y=1.58)


def _visible_span(camera, y_lo: float, y_hi: float) -> tuple[float, float]:
    """Normalised screen heights (−1 bottom … 1 top) of two points on the camera's target axis."""
    pose = camera.pose()
    view = np.linalg.inv(pose)
    tan = math.tan(math.radians(camera.yfov_deg) / 2)
    out = []
    for y in (y_lo, y_hi):
        p = view @ np.array([camera.target[0], y, camera.target[2], 1.0])
        out.append(p[1] / (-p[2] * tan))
    return out[0], out[1]


@pytest.mark.parametrize(
    ("framing", "lo", "hi"),
    [
        (Framing.CONVERSATION, ADULT.hips_y, ADULT.top_y),  # hips to the top of the head
        (Framing.FULL, ADULT.bottom_y, ADULT.top_y),  # soles to the top of the head
    ],
)
def test_the_framed_span_fills_most_of_the_frame_and_stays_inside(framing, lo, hi):
    camera = framing_camera(ADULT, framing)
    bottom, top = _visible_span(camera, lo, hi)
    assert -1.0 < bottom < -0.7 and 0.8 < top < 1.0, (bottom, top)


def test_the_conversational_camera_is_at_eye_height_about_conversational_distance():
    camera = framing_camera(ADULT, "conversation")
    assert 1.3 <= camera.eye[1] <= 1.55
    assert 1.2 <= camera.distance_m <= 2.2
    assert ADULT.hips_y < camera.target[1] < ADULT.eye_y  # looks at the upper chest
    full = framing_camera(ADULT, "full")
    assert full.distance_m > 1.5 * camera.distance_m


def test_a_narrow_view_backs_off_to_keep_the_shoulders_in():
    wide = framing_camera(ADULT, "conversation", aspect=16 / 9)
    narrow = framing_camera(ADULT, "conversation", aspect=0.4)
    assert narrow.distance_m > wide.distance_m
    half_width = narrow.distance_m * math.tan(math.radians(narrow.yfov_deg) / 2) * 0.4
    assert half_width >= 0.5 * ADULT.width_m - 1e-9


def test_unknown_framings_are_rejected():
    with pytest.raises(ValueError):
        framing_camera(STAND_IN, "portrait")


def test_ada_is_measured_from_her_skinned_mesh_and_bones():
    if not (ADA / "character.toml").is_file():
        pytest.fail("bundled character not built")
    from woz_app.character.character_file import load_character

    character = load_character(ADA)
    heights = heights_of(character)
    assert heights.bottom_y == pytest.approx(0.0, abs=0.02)
    assert 1.6 < heights.top_y < 1.8
    assert 0.85 < heights.hips_y < 1.05 and 1.45 < heights.eye_y < heights.top_y


def test_a_model_without_humanoid_bones_uses_proportions(testdata):
    from woz_app.character.character_file import load_character

    heights = heights_of(load_character(testdata / "gltf" / "RiggedFigure.glb"))
    assert heights.bottom_y < heights.hips_y < heights.eye_y < heights.top_y


def _render(capsys: pytest.CaptureFixture[str], tmp_path: Path, framing: str) -> np.ndarray:
    """``woz-app render`` with ``framing`` (in this process: tests/render/in_process.py)."""
    from PIL import Image

    out = tmp_path / f"{framing}.png"
    args = ["render", "--out", str(out), "--size", "160x120", "--framing", framing, "--no-shadows"]
    status, stderr = woz_app(capsys, *args)
    assert status == 0, stderr
    with Image.open(out) as image:
        return np.asarray(image.convert("RGB"), dtype=float)


def _head_width_px(rgb: np.ndarray) -> int:
    """Figure pixels in the row 6 px below the top of the head (the background is above)."""
    figure = np.abs(rgb - rgb[0, 0]).sum(axis=2) > 40
    rows = np.flatnonzero(figure.any(axis=1))
    assert rows.size and rows.min() < 25, "the head is near the top of the frame"
    return int(figure[rows.min() + 6].sum())


@pytest.mark.gl
def test_render_frames_head_and_torso_by_default_and_the_whole_body_on_request(tmp_path, capsys):
    if not (ADA / "character.toml").is_file():
        pytest.fail("bundled character not built")
    conversation = _head_width_px(_render(capsys, tmp_path, "conversation"))
    full = _head_width_px(_render(capsys, tmp_path, "full"))
    # head to hips fill the frame: the head is drawn about twice as large as in the full view
    assert conversation > 1.4 * full > 0
