"""Choosing PyOpenGL's platform before anything imports ``OpenGL``.

PyOpenGL fixes its platform (GLX, EGL, OSMesa) when ``OpenGL`` is first imported, from the
``PYOPENGL_PLATFORM`` environment variable.  woz_app uses **EGL everywhere**: for offscreen
frames (no window, no X server) and, with ``QT_XCB_GL_INTEGRATION=xcb_egl``, for the Qt GL
widgets of the desk too, so that one process can do both.  :func:`ensure_gl_platform` must run
before the first import of ``pyrender`` or ``OpenGL``; the command layer (``woz_app.commands``)
and the composition root (``woz_app.app``) call it.  Importing this module has no side effects.
"""

from __future__ import annotations

import os
import sys

from woz_app.render.errors import RenderError

__all__ = ["DEFAULT_PLATFORM", "ensure_gl_platform"]

DEFAULT_PLATFORM = "egl"


def ensure_gl_platform(platform: str | None = None, *, qt: bool = False) -> str:
    """Set ``PYOPENGL_PLATFORM`` (and for Qt ``QT_XCB_GL_INTEGRATION``) if not set yet.

    Parameters
    ----------
    platform
        The wanted PyOpenGL platform; default: the environment's ``PYOPENGL_PLATFORM`` if set,
        else ``"egl"``.
    qt
        Also ask Qt's xcb platform to make its GL contexts with EGL when the platform is EGL
        (a value the user set is kept).

    Returns
    -------
    str
        The platform in effect.

    Raises
    ------
    RenderError
        If ``OpenGL`` was already imported with a different platform than requested.
    """
    wanted = platform or os.environ.get("PYOPENGL_PLATFORM") or DEFAULT_PLATFORM
    if "OpenGL" in sys.modules:
        current = os.environ.get("PYOPENGL_PLATFORM", "")
        if current and current != wanted:
            raise RenderError(
                f"OpenGL was imported with PYOPENGL_PLATFORM={current!r}; {wanted!r} is needed"
            )
        return current or wanted
    os.environ["PYOPENGL_PLATFORM"] = wanted
    if qt and wanted == "egl":
        os.environ.setdefault("QT_XCB_GL_INTEGRATION", "xcb_egl")
    return wanted
