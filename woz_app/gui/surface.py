"""The OpenGL surface format the desk asks for (call before creating the QApplication)."""

from __future__ import annotations

from PySide6.QtGui import QOffscreenSurface, QOpenGLContext, QSurfaceFormat

__all__ = [
    "GL_VERSION",
    "SOFTWARE_RENDERERS",
    "default_surface_format",
    "install_default_surface_format",
    "is_software_renderer",
    "probe_gl_renderer",
]

GL_VERSION = (4, 1)
"""pyrender's shaders need an OpenGL 3.3+ core profile; 4.1 is what macOS and Mesa offer."""


def default_surface_format(samples: int = 4) -> QSurfaceFormat:
    """Return a core-profile format with depth, stencil and ``samples``-× multisampling."""
    fmt = QSurfaceFormat()
    fmt.setRenderableType(QSurfaceFormat.RenderableType.OpenGL)
    fmt.setVersion(*GL_VERSION)
    fmt.setProfile(QSurfaceFormat.OpenGLContextProfile.CoreProfile)
    fmt.setDepthBufferSize(24)
    fmt.setStencilBufferSize(8)
    fmt.setSamples(samples)
    fmt.setSwapInterval(0)  # the frame loop paces frames, not vsync
    return fmt


def install_default_surface_format(samples: int = 4) -> None:
    """Make :func:`default_surface_format` the default for every GL widget."""
    QSurfaceFormat.setDefaultFormat(default_surface_format(samples))


SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast")
"""Mesa's CPU rasterisers (their ``GL_RENDERER`` strings contain one of these)."""


def is_software_renderer(info: str) -> bool:
    """Whether a ``GL_RENDERER`` (or ``"<version> / <renderer>"``) string is software GL."""
    text = info.lower()
    return any(name in text for name in SOFTWARE_RENDERERS)


def probe_gl_renderer() -> str:
    """Return the ``GL_RENDERER`` of a throw-away context in the default format (``""`` if none).

    Needs the ``QApplication``; used to choose defaults (multisampling) before any view exists.
    """
    ctx = QOpenGLContext()
    ctx.setFormat(QSurfaceFormat.defaultFormat())
    if not ctx.create():
        return ""
    surface = QOffscreenSurface()
    surface.setFormat(ctx.format())
    surface.create()
    try:
        if not surface.isValid() or not ctx.makeCurrent(surface):
            return ""
        from OpenGL import GL

        try:
            raw = GL.glGetString(GL.GL_RENDERER)
        finally:
            ctx.doneCurrent()
    finally:
        surface.destroy()
    return raw.decode(errors="replace") if isinstance(raw, bytes) else ""
