"""``woz-app render``: one offscreen frame of a character to PNG (EGL, no window needed).

``woz-app render [--character DIR|FILE] --out frame.png [--clip NAME --time T]
[--size 640x480] [--framing conversation|full]`` (DESIGN §4).  The camera frames the
character's head and torso by default (:mod:`woz_app.render.framing`); ``--framing full``
shows the whole body; the framing is settled on the posed character (where its clip has
carried it, with room above a raised hand: :func:`woz_app.render.framing_tracker.posed_camera`),
and a frame with nothing of the character in view says so on stderr (``woz-app render:
warning: …``).  Without ``--character`` the bundled character is drawn (the
stand-in figure when none is bundled).  ``--clip``/``--time`` pose the character from one of
its clips; without ``--clip`` a character that has a behaviour file is drawn as its behaviour
poses it at ``--time`` (so the bundled character stands at idle, not in its T-pose rest), and
one without a behaviour in its rest pose.

A character that cannot be loaded never stops the frame: the message goes to stderr, the
stand-in figure is drawn in its rest pose and written, and the exit status is 1 (bad input).
A motion file (BVH, woz clip JSON, VRMA) given as ``--character`` is refused before anything is
drawn: one line saying how to play it with ``[clips]``, exit status 1.
``--time`` must be finite (at most ``max_duration_s``); the rendered size, ``--size`` times
``--supersample``, is bounded by :func:`woz_app.render.frame_size.check_frame_size`.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from woz_app.motion import Pose
    from woz_app.render.scene import CharacterScene

__all__ = ["add_arguments", "parse_size", "run"]


def parse_size(text: str) -> tuple[int, int]:
    """Parse ``"640x480"`` into ``(640, 480)`` (1..8192 each)."""
    match = re.fullmatch(r"\s*(\d{1,5})\s*[xX×]\s*(\d{1,5})\s*", text)
    if not match:
        raise argparse.ArgumentTypeError(f"size must look like 640x480, got {text!r}")
    width, height = int(match.group(1)), int(match.group(2))
    if not (1 <= width <= 8192 and 1 <= height <= 8192):
        raise argparse.ArgumentTypeError(f"size must be between 1 and 8192 pixels, got {text!r}")
    return width, height


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    parser.add_argument("--out", "-o", type=Path, required=True, help="PNG file to write")
    parser.add_argument(
        "--size", type=parse_size, default=(640, 480), help="WIDTHxHEIGHT (default 640x480)"
    )
    parser.add_argument(
        "--character", type=Path, default=None, help="character file or folder (default: bundled)"
    )
    parser.add_argument("--clip", default=None, help="clip to pose the character from")
    parser.add_argument(
        "--time",
        type=float,
        default=0.0,
        help="time in the clip (or in the behaviour without --clip), seconds (default 0)",
    )
    parser.add_argument(
        "--supersample", type=int, default=1, help="render N× larger and downsample (default 1)"
    )
    parser.add_argument("--no-shadows", action="store_true", help="turn shadows off")
    parser.add_argument(
        "--framing",
        choices=("conversation", "full"),
        default="conversation",
        help="conversation: head and torso (default); full: the whole body",
    )


def run(args: argparse.Namespace) -> int:
    """Render the frame; return 0, or 1 with a message on stderr."""
    from woz_app.character.character_file import check_not_a_motion
    from woz_app.commands.inspect import check_time
    from woz_app.errors import WozError
    from woz_app.render import ensure_gl_platform
    from woz_app.render.frame_size import check_frame_size

    def report(message: str) -> None:
        print(f"woz-app render: {' '.join(message.split())}", file=sys.stderr)

    width, height = args.size
    try:
        check_frame_size(width, height, args.supersample)
        time_s = check_time(float(args.time))
        if args.character is not None:
            check_not_a_motion(args.character)  # a BVH is a clip: refused, no stand-in
        ensure_gl_platform()
        from woz_app.motion import Pose
        from woz_app.render.framing import DESK_YAW_DEG, drawable_heights, framing_camera
        from woz_app.render.loading import load_drawable_or_stand_in
        from woz_app.render.offscreen import OffscreenRenderer, save_png
        from woz_app.render.scene import CharacterScene

        drawable, loaded = load_drawable_or_stand_in(args.character, report)
        camera = framing_camera(
            drawable_heights(drawable),
            args.framing,
            yaw_deg=DESK_YAW_DEG,
            aspect=width / height,
        )
        scene = CharacterScene(drawable, camera)
        pose = _pose(drawable, args.character, args.clip, time_s) if loaded else Pose.neutral()
        scene.update(pose)
        warning = _follow_pose(scene, args.framing, pose, width / height)
        if warning is not None:
            report(f"warning: {warning}")
        with OffscreenRenderer(
            width, height, supersample=args.supersample, shadows=not args.no_shadows
        ) as renderer:
            image = renderer.render(scene)
        save_png(image, args.out)
    except (WozError, OSError, ValueError) as exc:
        report(str(exc))
        return 1
    print(f"wrote {args.out} ({width}x{height})" + ("" if loaded else " with the stand-in figure"))
    return 0 if loaded else 1


def _follow_pose(scene: CharacterScene, framing: str, pose: Pose, aspect: float) -> str | None:
    """Settle the framing on the posed character; return a warning if none of it is in view."""
    from woz_app.render.framing import DESK_YAW_DEG
    from woz_app.render.framing_tracker import posed_camera, view_warning
    from woz_app.render.scene import root_matrix

    camera = posed_camera(
        scene.drawable, scene.heights, framing, pose, yaw_deg=DESK_YAW_DEG, aspect=aspect
    )
    scene.set_camera(camera)
    return view_warning(camera, scene.heights, framing, root_matrix(pose), aspect=aspect)


def _pose(drawable: object, path: Path | None, clip: str | None, time_s: float) -> Pose:
    """Return the pose to draw: the clip's, else the behaviour's, else rest; then secondary.

    Without a behaviour (and under a clip) the character's base stages (its relaxed stance)
    fill what the pose leaves alone, as on the desk.
    """
    from woz_app.character.character_stages import apply_stages, secondary_stages

    character = getattr(drawable, "character", None)
    secondary = secondary_stages(character)
    return apply_stages(_base_pose(drawable, path, clip, time_s), time_s, secondary)


def _base_pose(drawable: object, path: Path | None, clip: str | None, time_s: float) -> Pose:
    """Return the clip's pose, else the character's behaviour's, else rest (no secondary)."""
    from woz_app.character.character_stages import apply_stages, base_stages
    from woz_app.control.character_motion import behaviour_path, load_character_motion
    from woz_app.motion import Pose
    from woz_app.render.loading import pose_for

    character = getattr(drawable, "character", None)
    if character is None:
        return pose_for(drawable, clip, time_s)  # type: ignore[arg-type]
    if clip is not None:
        clip_pose = pose_for(drawable, clip, time_s)  # type: ignore[arg-type]
        return apply_stages(clip_pose, time_s, base_stages(character))
    folder = path if path is not None and path.is_dir() else None
    if folder is None and path is None:
        from woz_app.character.bundled import bundled_character_path

        folder = bundled_character_path()
    behaviour = behaviour_path(character, folder)
    if behaviour is None:
        return apply_stages(Pose.empty(), time_s, base_stages(character))

    def report(message: str) -> None:
        print(f"woz-app render: {message}", file=sys.stderr)

    return load_character_motion(behaviour, character, report).sample(time_s)
