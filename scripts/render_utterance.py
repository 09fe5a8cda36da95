"""Render one utterance of a library as an image sequence: lips, gestures and face over time.

    PYOPENGL_PLATFORM=egl .venv/bin/python scripts/render_utterance.py \
        [--utterance greet_hello] [--library utterances/demo] [--fps 15] [--out DIR]

The utterance is played by the desk's own motion (:class:`woz_app.behaviour.UtteranceLayer`
over the character's behaviour, built by :func:`woz_app.control.cue_motion` from the library's
audio, viseme track, gestures and expression) and sampled at audio times ``k / fps``: the
audio clock of the desk, with the onset at 0.  Each frame is two views side by side — the
conversational framing (the whole upper body, gestures included) and a close-up of the mouth
(the mouth morphs and the expression only, on the rest pose) — labelled with the audio time,
the viseme the track shows at that time and the word being said.  Frames go to
``DIR/frame_NNN.png``, and a contact sheet of every frame to ``DIR/sheet.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

ROOT = Path(__file__).resolve().parents[1]
MOUTH_TARGET = (0.0, 1.512, 0.06)
"""The point the close-up looks at (metres: Ada's mouth)."""


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    for name in ("DejaVuSans-Bold.ttf", "DejaVuSans.ttf"):
        try:
            return ImageFont.truetype(name, size)
        except OSError:
            continue
    return ImageFont.load_default()


def main(argv: list[str]) -> int:
    """Render the frames and the sheet."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--utterance", default="greet_hello")
    parser.add_argument("--library", type=Path, default=ROOT / "utterances" / "demo")
    parser.add_argument("--character", type=Path, default=ROOT / "characters" / "ada")
    parser.add_argument("--fps", type=float, default=15.0, help="frames per second of audio")
    parser.add_argument("--size", type=int, default=320, help="height of each view (pixels)")
    parser.add_argument("--out", type=Path, default=Path("utterance-frames"))
    args = parser.parse_args(argv)

    from woz_app.render import ensure_gl_platform

    ensure_gl_platform()
    from woz_app.behaviour import UtteranceLayer, VisemeMap
    from woz_app.character.character_file import load_character
    from woz_app.character.clip_files import character_clips_all
    from woz_app.control import behaviour_path, cue_motion, load_character_motion
    from woz_app.gui.utterance_media import load_desk_cues
    from woz_app.motion import Pose
    from woz_app.render import character_mesh, offscreen, orbit, scene
    from woz_app.render.framing import Framing, framing_camera, heights_of

    character = load_character(args.character)
    clips, _ = character_clips_all(character)
    base = load_character_motion(
        behaviour_path(character, args.character), character, lambda m: print(m, file=sys.stderr)
    )
    visemes = VisemeMap.for_character(character.settings.get("visemes"), character.morph_names)
    layer = UtteranceLayer(base, visemes, morphs=character.morph_names, clips=clips.values())
    _, cues = load_desk_cues(args.library, 48_000, 1)
    cue = next((c for c in cues if c.id == args.utterance), None)
    if cue is None or not cue.enabled or cue.track is None or cue.sound is None:
        print(f"{args.utterance}: not a playable utterance of {args.library}", file=sys.stderr)
        return 1
    motion, notes = cue_motion(cue, layer, clips)
    for note in notes:
        print(note, file=sys.stderr)
    layer.begin(motion, lambda t: t, t=0.0)  # the audio clock: onset at 0, heard in real time
    face = set(visemes.morphs) | ({cue.expression.name} if cue.expression is not None else set())

    size = args.size
    width = round(size * 4 / 3)
    args.out.mkdir(parents=True, exist_ok=True)
    font = _font(max(11, size // 20))
    frames: list[Image.Image] = []
    with offscreen.OffscreenRenderer(width, size, supersample=2, shadows=False) as renderer:
        body = character_mesh.CharacterMesh(character)
        upper = scene.CharacterScene(
            body,
            framing_camera(heights_of(character), Framing.CONVERSATION, aspect=width / size),
        )
        mouth_mesh = character_mesh.CharacterMesh(character)
        close = scene.CharacterScene(
            mouth_mesh,
            orbit.OrbitCamera(target=MOUTH_TARGET, distance_m=0.34, pitch_deg=4.0, yfov_deg=12.0),
            floor=False,
        )
        n = int(np.ceil(motion.duration * args.fps)) + 1
        for k in range(n):
            t = k / args.fps
            pose = layer.sample(t)
            upper.update(pose)
            left = renderer.render(upper)
            close.update(Pose.from_channels(weights={m: pose.weight(m) for m in face}))
            right = renderer.render(close)
            image = Image.fromarray(np.concatenate([left, right], axis=1))
            viseme = cue.track.viseme_at(t).value if t <= cue.sound.duration_s else "—"
            word = next((w.word for w in cue.track.words if w.start <= t < w.end), "")
            ImageDraw.Draw(image).text(
                (8, 6),
                f"t = {t:.2f} s   viseme {viseme}   {word}",
                fill=(255, 255, 255),
                font=font,
                stroke_width=2,
                stroke_fill=(0, 0, 0),
            )
            image.save(args.out / f"frame_{k:03d}.png")
            frames.append(image)
    columns = 4
    w, h = frames[0].size
    rows = (len(frames) + columns - 1) // columns
    sheet = Image.new("RGB", (columns * w // 2, rows * h // 2))
    for i, image in enumerate(frames):
        sheet.paste(
            image.resize((w // 2, h // 2)), ((i % columns) * w // 2, (i // columns) * h // 2)
        )
    sheet.save(args.out / "sheet.png", optimize=True)
    print(f"wrote {len(frames)} frames and {args.out / 'sheet.png'} ({cue.text!r})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
