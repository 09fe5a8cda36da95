"""Offscreen frames of a :class:`~woz_app.render.scene.CharacterScene` (EGL, no window).

Call :func:`woz_app.render.platform.ensure_gl_platform` before importing this module in a
fresh process (the ``woz-app render`` command does).  pyrender draws into a 4× multisampled
framebuffer and resolves it, so edges are anti-aliased; ``supersample=2`` additionally renders
at twice the size and downsamples (for documentation images).
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType

import numpy as np
import numpy.typing as npt
import pyrender
from PIL import Image

from woz_app.render.errors import RenderError
from woz_app.render.frame_size import check_frame_size
from woz_app.render.scene import CharacterScene
from woz_app.render.toon import install_toon

__all__ = ["OffscreenRenderer", "save_png"]

RGBImage = npt.NDArray[np.uint8]


class OffscreenRenderer:
    """Render scenes to ``(height, width, 3)`` uint8 RGB arrays.

    Parameters
    ----------
    width_px, height_px
        Output size in pixels (both ≥ 1).
    supersample
        Integer factor to render larger and downsample (1 = off).
    shadows
        Whether the directional lights cast shadows.

    Raises
    ------
    RenderError
        If no GL context can be created (no EGL, no driver), or the size is out of the bounds
        of :func:`~woz_app.render.frame_size.check_frame_size`.
    """

    def __init__(
        self, width_px: int, height_px: int, *, supersample: int = 1, shadows: bool = True
    ) -> None:
        check_frame_size(width_px, height_px, supersample)
        self.width_px, self.height_px, self.supersample = width_px, height_px, supersample
        self._flags = pyrender.RenderFlags.SHADOWS_DIRECTIONAL if shadows else 0
        try:
            self._renderer = pyrender.OffscreenRenderer(
                width_px * supersample, height_px * supersample
            )
        except Exception as exc:  # pyrender raises bare exceptions from several GL back ends
            raise RenderError(f"cannot create an offscreen GL context: {exc}") from exc

    def render(self, scene: CharacterScene) -> RGBImage:
        """Draw one frame of ``scene`` and return it as RGB."""
        scene.set_aspect(self.width_px, self.height_px)
        install_toon(self._renderer._renderer)  # MToon materials (idempotent; re-created GL)
        color, _depth = self._renderer.render(scene.scene, flags=self._flags)
        image = np.asarray(color, dtype=np.uint8)[..., :3]
        if self.supersample > 1:
            pil = Image.fromarray(image).resize(
                (self.width_px, self.height_px), Image.Resampling.LANCZOS
            )
            image = np.asarray(pil, dtype=np.uint8)
        return image

    def close(self) -> None:
        """Release the GL context (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.delete()
            self._renderer = None

    def __enter__(self) -> OffscreenRenderer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def save_png(image: RGBImage, path: Path) -> Path:
    """Write an RGB array as PNG (parent folders are created) and return the path.

    Raises
    ------
    RenderError
        If the file cannot be written.
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(image).save(path, format="PNG")
    except OSError as exc:
        raise RenderError(f"cannot write {path}: {exc}") from exc
    return path
