"""The OpenGL surface format the desk asks for (call before creating the QApplication)."""

from __future__ import annotations

from PySide6.QtGui import QSurfaceFormat

__all__ = ["GL_VERSION", "default_surface_format", "install_default_surface_format"]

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
