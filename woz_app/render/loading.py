"""Turning a character path into a :class:`~woz_app.render.scene.Drawable`.

This is the hook the characters work plugs into: :func:`load_drawable` asks
``woz_app.render.character_mesh`` for a drawable when that module provides
``load_character_drawable(path: Path | None, *, clip: str | None, time_s: float) -> Drawable``
(``path`` ``None`` = the bundled character); until then, or when no character is asked for and
none is bundled, the :class:`~woz_app.render.figure.PrimitiveFigure` stands in.

:func:`pose_for` gives the pose a one-off frame shows: the rest pose, or a clip's pose at a
time when the drawable offers ``clip_pose(name: str, time_s: float) -> Pose``.

:func:`load_drawable_or_stand_in` never fails on a character: a file that cannot be loaded is
reported (one line) and the stand-in figure is drawn instead, as ``woz-app render`` and the
desk do.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable
from pathlib import Path

from woz_app.errors import WozError
from woz_app.motion import Pose
from woz_app.render.errors import RenderError
from woz_app.render.figure import PrimitiveFigure
from woz_app.render.scene import Drawable

__all__ = ["DrawableFactory", "load_drawable", "load_drawable_or_stand_in", "pose_for"]

_log = logging.getLogger(__name__)

DrawableFactory = Callable[[], Drawable]
"""Makes a fresh drawable; each view (GL context) calls it once."""


def load_drawable(path: Path | None = None) -> Drawable:
    """Return a drawable for the character at ``path`` (file or character folder).

    Parameters
    ----------
    path
        A ``.glb``/``.gltf``/``.vrm`` file or a ``characters/<name>/`` folder; ``None`` for the
        bundled character (or the primitive figure while none is bundled).

    Raises
    ------
    RenderError
        If ``path`` is given but does not exist, or no loader for characters is available yet.
    """
    if path is not None and not path.exists():
        raise RenderError(f"character {path} does not exist")
    loader = _character_loader()
    if loader is not None:
        drawable = loader(path)
        if not isinstance(drawable, Drawable):
            raise RenderError(f"the character loader returned {type(drawable).__name__}")
        return drawable
    if path is not None:
        raise RenderError(f"cannot load {path}: character loading is not available in this build")
    return PrimitiveFigure()


def load_drawable_or_stand_in(
    path: Path | None, report: Callable[[str], object]
) -> tuple[Drawable, bool]:
    """Return ``(drawable, True)`` for the character at ``path``, else the stand-in figure.

    A character that cannot be loaded (missing, unreadable, invalid, beyond a limit) is
    reported with the loader's one-line message through ``report`` and
    ``(PrimitiveFigure(), False)`` is returned.
    """
    try:
        return load_drawable(path), True
    except (WozError, OSError, ValueError) as exc:  # ValueError: numpy's LinAlgError included
        report(f"the character cannot be loaded ({exc}); showing the stand-in figure")
        return PrimitiveFigure(), False


def pose_for(drawable: Drawable, clip: str | None = None, time_s: float = 0.0) -> Pose:
    """Return the rest pose, or the pose of ``clip`` at ``time_s`` seconds.

    Raises
    ------
    RenderError
        If a clip is asked for and the drawable has no clips (or not that one).
    """
    if clip is None:
        return Pose.neutral()
    clip_pose = getattr(drawable, "clip_pose", None)
    if clip_pose is None:
        raise RenderError(f"clip {clip!r}: this character ({type(drawable).__name__}) has no clips")
    pose = clip_pose(clip, time_s)
    if not isinstance(pose, Pose):
        raise RenderError(f"clip {clip!r} did not give a Pose")
    return pose


def _character_loader() -> Callable[[Path | None], object] | None:
    try:
        module = importlib.import_module("woz_app.render.character_mesh")
    except ModuleNotFoundError as exc:
        if exc.name != "woz_app.render.character_mesh":
            raise
        return None
    loader = getattr(module, "load_character_drawable", None)
    if loader is None:
        _log.debug("woz_app.render.character_mesh has no load_character_drawable yet")
        return None
    return loader  # type: ignore[no-any-return]
