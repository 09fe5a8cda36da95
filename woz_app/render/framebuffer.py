"""A pyrender renderer that draws into a given framebuffer object (for Qt GL widgets).

pyrender's on-screen pass binds framebuffer 0, the window system's default.  A
``QOpenGLWidget`` draws into its own FBO (``defaultFramebufferObject()``), which is not 0, so
:class:`FramebufferRenderer` overrides the one method that binds the draw framebuffer.  It must
be created and used with the target context current (inside ``initializeGL``/``paintGL``).
"""

from __future__ import annotations

import time

import pyrender
from OpenGL import GL
from pyrender.constants import RenderFlags
from pyrender.renderer import Renderer

from woz_app.render.errors import RenderError
from woz_app.render.scene import CharacterScene
from woz_app.render.toon import install_toon

__all__ = ["FramebufferRenderer"]


class FramebufferRenderer(Renderer):  # type: ignore[misc]
    """pyrender's renderer, drawing into :attr:`target_fbo` instead of framebuffer 0.

    Parameters
    ----------
    width_px, height_px
        Initial viewport in device pixels.
    shadows
        Whether directional lights cast shadows (costs one depth pass per light).
    """

    def __init__(self, width_px: int, height_px: int, *, shadows: bool = False) -> None:
        super().__init__(width_px, height_px)
        install_toon(self)  # MToon materials get the toon program
        self.target_fbo = 0
        self.flags = RenderFlags.SHADOWS_DIRECTIONAL if shadows else RenderFlags.NONE
        self.last_render_ms = 0.0
        self.finish = False
        """Wait for the GPU (``glFinish``) before timing ends: true frame times, for benchmarks."""

    @staticmethod
    def gl_info() -> str:
        """Return ``"<version> / <renderer>"`` of the current context."""
        version = GL.glGetString(GL.GL_VERSION) or b"?"
        renderer = GL.glGetString(GL.GL_RENDERER) or b"?"
        return f"{version.decode(errors='replace')} / {renderer.decode(errors='replace')}"

    def draw(self, scene: CharacterScene, fbo: int, width_px: int, height_px: int) -> None:
        """Draw ``scene`` into ``fbo`` at the given size (device pixels); record the time.

        Raises
        ------
        RenderError
            On a GL error.
        """
        start = time.perf_counter()
        self.target_fbo = fbo
        self.viewport_width, self.viewport_height = max(width_px, 1), max(height_px, 1)
        scene.set_aspect(width_px, height_px)
        try:
            self.render(scene.scene, self.flags)
            if self.finish:
                GL.glFinish()
        except GL.GLError as exc:
            raise RenderError(f"OpenGL error while drawing: {exc}") from exc
        finally:
            # Hand the widget's framebuffer back to Qt bound, as it expects after paintGL.
            GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
        self.last_render_ms = (time.perf_counter() - start) * 1e3

    def _configure_forward_pass_viewport(self, flags: int) -> None:
        if flags & RenderFlags.OFFSCREEN:
            super()._configure_forward_pass_viewport(flags)
            return
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self.target_fbo)
        GL.glViewport(0, 0, self.viewport_width, self.viewport_height)
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthMask(GL.GL_TRUE)
        GL.glDepthFunc(GL.GL_LESS)
        GL.glDepthRange(0.0, 1.0)


_ = pyrender  # the import documents the dependency; Renderer comes from it
