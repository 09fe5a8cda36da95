"""Render a contact sheet of a character's 15 Oculus visemes (offscreen, EGL, no window).

    PYOPENGL_PLATFORM=egl .venv/bin/python scripts/viseme_sheet.py \
        [--character characters/ada] [--out docs/images/visemes.png] [--cell 200]

Each cell is a close-up of the mouth posed with the viseme's morph weights from the
character's ``character.toml`` ``[visemes]`` table, from the front and a little above, as a
participant at eye height sees it (``--yaw``/``--pitch`` turn the camera, degrees, + towards
the character's left / upwards; ``--distance`` in metres), rendered at twice the size and
downsampled (``--supersample``), labelled with the viseme's name.  The sheet is five cells wide
and three high, in the Oculus order (sil PP FF TH DD kk CH SS nn RR aa E ih oh ou).
``--single NAME --out FILE`` renders one viseme without a label instead.  The defaults make
``docs/images/visemes.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from woz_app.motion import Pose
from woz_app.motion.names import VISEMES

ROOT = Path(__file__).resolve().parents[1]
MOUTH_TARGET = (0.0, 1.512, 0.06)
"""The point the close-up looks at (metres, character space: Ada's mouth)."""


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    for name in ("DejaVuSans-Bold.ttf", "DejaVuSans.ttf"):
        try:
            return ImageFont.truetype(name, size)
        except OSError:
            continue
    return ImageFont.load_default()


def render_visemes(
    character_dir: Path,
    cell_px: int,
    supersample: int,
    yaw_deg: float,
    distance_m: float,
    pitch_deg: float = 0.0,
    names: tuple[str, ...] = tuple(VISEMES),
) -> dict[str, np.ndarray]:
    """Return one ``(cell_px, cell_px, 3)`` uint8 close-up per viseme name."""
    from woz_app.render import ensure_gl_platform

    ensure_gl_platform()
    from woz_app.character.character_file import load_character
    from woz_app.render import character_mesh, offscreen, orbit, scene

    character = load_character(character_dir)
    table = character.settings.get("visemes", {})
    out: dict[str, np.ndarray] = {}
    with offscreen.OffscreenRenderer(
        cell_px, cell_px, supersample=supersample, shadows=False
    ) as renderer:
        drawable = character_mesh.CharacterMesh(character)
        cam = orbit.OrbitCamera(
            target=MOUTH_TARGET,
            distance_m=distance_m,
            yaw_deg=yaw_deg,
            pitch_deg=pitch_deg,
            yfov_deg=12.0,
        )
        sc = scene.CharacterScene(drawable, cam, floor=False)
        for name in names:
            sc.update(Pose.from_channels(weights=dict(table.get(name, {}))))
            out[name] = renderer.render(sc)
    return out


def contact_sheet(images: dict[str, np.ndarray], columns: int = 5) -> Image.Image:
    """Return the labelled grid of ``images`` (in their order), ``columns`` wide."""
    names = list(images)
    h, w = next(iter(images.values())).shape[:2]
    rows = (len(names) + columns - 1) // columns
    gap = max(2, w // 64)
    sheet = Image.new("RGB", (columns * w + (columns + 1) * gap, rows * h + (rows + 1) * gap))
    draw = ImageDraw.Draw(sheet)
    font = _font(max(10, w // 9))
    for i, name in enumerate(names):
        x = gap + (i % columns) * (w + gap)
        y = gap + (i // columns) * (h + gap)
        sheet.paste(Image.fromarray(images[name]), (x, y))
        draw.text(
            (x + gap * 2, y + gap),
            name,
            fill=(255, 255, 255),
            font=font,
            stroke_width=2,
            stroke_fill=(0, 0, 0),
        )
    return sheet


def main(argv: list[str]) -> int:
    """Render the sheet (or one viseme with ``--single``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--character", type=Path, default=ROOT / "characters" / "ada")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images" / "visemes.png")
    parser.add_argument("--cell", type=int, default=200, help="cell size in pixels")
    parser.add_argument("--supersample", type=int, default=2)
    parser.add_argument("--yaw", type=float, default=0.0, help="camera yaw (degrees)")
    parser.add_argument("--pitch", type=float, default=4.0, help="camera pitch (degrees, + above)")
    parser.add_argument("--distance", type=float, default=0.34, help="camera distance (m)")
    parser.add_argument("--single", choices=VISEMES, default=None)
    args = parser.parse_args(argv)
    names = (args.single,) if args.single else tuple(VISEMES)
    images = render_visemes(
        args.character, args.cell, args.supersample, args.yaw, args.distance, args.pitch, names
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.single:
        Image.fromarray(images[args.single]).save(args.out)
    else:
        contact_sheet(images).save(args.out, optimize=True)
    sys.stdout.write(f"wrote {args.out}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
