"""Bounds on the size of an offscreen frame: :func:`check_frame_size`.

A frame is rendered at ``size × supersample`` pixels before it is downsampled, so both the
requested size and the supersampling factor decide the memory a frame takes (colour, depth and
the 4× multisampled buffers: about 50 bytes per rendered pixel).  The rendered frame may have at
most :data:`MAX_SIDE_PX` pixels per side and :data:`MAX_PIXELS` pixels in all (an 8K UHD frame,
7680 × 4320, fits; 8192 × 8192 × 64 does not).  No GL here, so the command line can check a
size before it starts a GL context.
"""

from __future__ import annotations

from woz_app.render.errors import RenderError

__all__ = ["MAX_PIXELS", "MAX_SIDE_PX", "MAX_SUPERSAMPLE", "check_frame_size"]

MAX_SIDE_PX = 8192
"""Pixels per side of the rendered (supersampled) frame."""

MAX_PIXELS = 8192 * 4096
"""Pixels of the rendered (supersampled) frame in all (about 1.6 GiB of buffers)."""

MAX_SUPERSAMPLE = 8
"""The largest supersampling factor."""


def check_frame_size(width_px: int, height_px: int, supersample: int = 1) -> None:
    """Raise :class:`RenderError` unless the frame and its supersampled render are in bounds.

    Parameters
    ----------
    width_px, height_px
        Output size in pixels (each at least 1).
    supersample
        Render this many times larger per side, then downsample (1 to :data:`MAX_SUPERSAMPLE`).
    """
    if width_px < 1 or height_px < 1:
        raise RenderError(f"frame size {width_px}x{height_px}: both sides must be at least 1 px")
    if not 1 <= supersample <= MAX_SUPERSAMPLE:
        raise RenderError(f"supersample {supersample}: it must be 1 to {MAX_SUPERSAMPLE}")
    w, h = width_px * supersample, height_px * supersample
    if max(w, h) > MAX_SIDE_PX:
        raise RenderError(
            f"frame {width_px}x{height_px} supersampled {supersample}x renders {w}x{h} px, "
            f"more than {MAX_SIDE_PX} px per side"
        )
    if w * h > MAX_PIXELS:
        raise RenderError(
            f"frame {width_px}x{height_px} supersampled {supersample}x renders {w * h} px, "
            f"more than {MAX_PIXELS} px in all"
        )
