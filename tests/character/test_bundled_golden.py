"""Golden images of the bundled character: neutral face, blink, aa, happy, a wave frame, and a
close-up of the mouth for each of the 15 visemes (``ada_viseme_<name>.png``, posed with the
morph weights of ``character.toml`` ``[visemes]``).

Regenerate after a deliberate change to the character with
``WOZ_UPDATE_GOLDEN=1 pytest tests/character/test_bundled_golden.py`` and look at the PNGs in
``tests/character/golden/`` (``scripts/viseme_sheet.py`` draws the visemes as one sheet).  The
comparison tolerates small rasterisation differences.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from woz_app.motion import Pose
from woz_app.motion.names import VISEMES

pytestmark = pytest.mark.gl

ROOT = Path(__file__).resolve().parents[2]
ADA = ROOT / "characters" / "ada"
GOLDEN = Path(__file__).resolve().parent / "golden"
SIZE = (128, 128)


@pytest.fixture(scope="module")
def gl():
    if not (ADA / "ada.glb").is_file():
        pytest.fail("character not built")
    from woz_app.render import ensure_gl_platform

    ensure_gl_platform()
    from woz_app.character.character_file import load_character
    from woz_app.render import character_mesh, offscreen, orbit, scene

    character = load_character(ADA)
    with offscreen.OffscreenRenderer(*SIZE, shadows=False) as renderer:
        yield character, character_mesh, scene, orbit, renderer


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


FACE = ((0.0, 1.56, 0.0), 0.45)
BODY = ((0.0, 1.0, 0.0), 3.2)
CASES = [
    ("neutral", {}, None, 0.0, FACE),
    ("blink", {"blink": 1.0}, None, 0.0, FACE),
    ("aa", {"aa": 1.0}, None, 0.0, FACE),
    ("happy", {"happy": 1.0}, None, 0.0, FACE),
    ("wave", {}, "wave", 1.2, BODY),
]


@pytest.mark.parametrize(("name", "weights", "clip", "t", "view"), CASES, ids=[c[0] for c in CASES])
def test_golden(gl, name, weights, clip, t, view) -> None:
    character, character_mesh, scene_mod, orbit, renderer = gl
    drawable = character_mesh.CharacterMesh(character)
    target, distance = view
    cam = orbit.OrbitCamera(
        target=target, distance_m=distance, yaw_deg=0.0, pitch_deg=0.0, yfov_deg=30.0
    )
    scene = scene_mod.CharacterScene(drawable, cam, floor=False)
    pose = drawable.clip_pose(clip, t) if clip else Pose.from_channels(weights=weights)
    scene.update(pose)
    _compare(renderer.render(scene), f"ada_{name}.png")


def test_blink_and_aa_differ_from_neutral() -> None:
    paths = {n: GOLDEN / f"ada_{n}.png" for n in ("neutral", "blink", "aa", "happy")}
    if not all(p.is_file() for p in paths.values()):
        pytest.fail("golden images not generated")
    img = {n: np.asarray(Image.open(p).convert("RGB"), dtype=np.int16) for n, p in paths.items()}
    for n in ("blink", "aa", "happy"):
        assert np.abs(img[n] - img["neutral"]).max(axis=2).astype(bool).mean() > 0.005, n


MOUTH = (0.0, 1.512, 0.06)
"""The close-ups look at the mouth from 0.3 m, straight ahead, with a 12° field of view."""


def _mouth_image(gl, viseme: str) -> np.ndarray:
    character, character_mesh, scene_mod, orbit, renderer = gl
    drawable = character_mesh.CharacterMesh(character)
    cam = orbit.OrbitCamera(target=MOUTH, distance_m=0.3, yaw_deg=0.0, pitch_deg=0.0, yfov_deg=12.0)
    scene = scene_mod.CharacterScene(drawable, cam, floor=False)
    scene.update(Pose.from_channels(weights=dict(character.settings["visemes"][viseme])))
    return renderer.render(scene)


@pytest.mark.parametrize("viseme", VISEMES)
def test_viseme_golden(gl, viseme) -> None:
    _compare(_mouth_image(gl, viseme), f"ada_viseme_{viseme}.png")


def _teeth_pixels(image: np.ndarray) -> int:
    """Pixels of enamel: bright and nearly grey (skin, lips, tongue and gums are saturated)."""
    rgb = image.astype(np.int16)
    bright = rgb.min(axis=2) > 150
    grey = (rgb.max(axis=2) - rgb.min(axis=2)) < 45
    return int(np.count_nonzero(bright & grey))


@pytest.mark.parametrize(
    ("viseme", "least", "most"),
    [("sil", 0, 0), ("PP", 0, 0), ("aa", 250, None), ("E", 120, None), ("ih", 60, None)],
)
def test_the_teeth_show_only_when_the_lips_part(gl, viseme, least, most) -> None:
    count = _teeth_pixels(_mouth_image(gl, viseme))
    assert count >= least, f"{viseme}: {count} enamel pixels"
    assert most is None or count <= most, f"{viseme}: {count} enamel pixels"
