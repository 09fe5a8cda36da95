"""Errors of the renderer."""

from __future__ import annotations

from woz_app.errors import WozError

__all__ = ["RenderError"]


class RenderError(WozError, RuntimeError):
    """The scene cannot be built or drawn (no GL context, wrong GL platform, bad drawable)."""
