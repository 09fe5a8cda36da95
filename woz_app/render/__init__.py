"""Drawing the character with pyrender: scene, stand-in figure, offscreen and FBO renderers.

No Qt here.  Importing this package does not import pyrender or OpenGL, so callers can choose
the GL platform first (:func:`ensure_gl_platform`); then import the modules they need:

* :mod:`woz_app.render.scene`: :class:`CharacterScene` and the :class:`Drawable` protocol;
* :mod:`woz_app.render.figure`: the primitive stand-in figure;
* :mod:`woz_app.render.loading`: :func:`load_drawable`, the hook for character files;
* :mod:`woz_app.render.offscreen`: EGL offscreen frames and PNG output;
* :mod:`woz_app.render.framebuffer`: drawing into a Qt widget's framebuffer object;
* :mod:`woz_app.render.orbit`: orbit-camera maths (no GL).
"""

from __future__ import annotations

from woz_app.render.errors import RenderError
from woz_app.render.orbit import OrbitCamera, look_at
from woz_app.render.platform import ensure_gl_platform

__all__ = ["OrbitCamera", "RenderError", "ensure_gl_platform", "look_at"]
