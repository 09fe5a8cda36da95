"""The character view: a ``QOpenGLWidget`` in which pyrender draws into the widget's own FBO.

pyrender normally binds framebuffer 0; here
:class:`~woz_app.render.framebuffer.FramebufferRenderer` binds
``defaultFramebufferObject()`` instead, so the frame lands directly in the widget (no offscreen
copy).  Each view owns its scene, drawable and renderer, created in :meth:`initializeGL` with
the view's context current.  A view that cannot get a usable GL context (or whose drawable
fails to build) paints a dark red background and emits :attr:`CharacterView.gl_failed` with a
message; a frame that fails to draw emits :attr:`CharacterView.draw_failed` once per distinct
message, and the next frame is tried as usual.

A view can *follow* a default framing (:meth:`CharacterView.follow`): after each frame's
deformation a :class:`~woz_app.render.framing_tracker.FramingTracker` moves the camera with
the character's hips, head and hands, driven by the frame times handed to
:meth:`CharacterView.set_frame_time` (the desk passes the frame loop's).  Orbiting, panning
or zooming with the mouse stops following (the wizard's camera stays as placed).  While
following, a frame in which nothing of the character's bounds lies in the view frustum emits
:attr:`CharacterView.out_of_view` once (again only after the character was back in view).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import numpy as np
from PySide6.QtCore import QPointF, Qt, Signal
from PySide6.QtGui import QMouseEvent, QWheelEvent
from PySide6.QtOpenGLWidgets import QOpenGLWidget
from PySide6.QtWidgets import QWidget

from woz_app.control import FrameStats
from woz_app.gui.surface import is_software_renderer
from woz_app.motion import Pose
from woz_app.render import OrbitCamera
from woz_app.render.framebuffer import FramebufferRenderer
from woz_app.render.framing import FigureHeights, Framing, box_in_view, character_box
from woz_app.render.framing_tracker import (
    FramingTracker,
    drawable_points,
    drawable_rest_points,
)
from woz_app.render.scene import CharacterScene, Drawable, root_matrix

__all__ = ["CharacterView"]

_log = logging.getLogger(__name__)


class CharacterView(QOpenGLWidget):
    """Draws the character.

    Parameters
    ----------
    drawable_factory
        Makes this view's drawable (called once, in ``initializeGL``).
    camera
        Initial camera.
    interactive
        Whether the mouse orbits (left drag), pans (right/middle drag) and zooms (wheel).
    shadows
        Whether the key light casts shadows: ``True``, ``False`` or ``None`` (default: only
        with hardware OpenGL; software rendering is too slow for the extra pass).
    """

    gl_failed = Signal(str)
    """The view cannot draw at all (no GL context, GL too old, drawable failed)."""
    draw_failed = Signal(str)
    """One frame failed to draw (reported once per distinct message)."""
    camera_changed = Signal()
    gl_ready = Signal(str)
    """GL and the scene are set up; the argument is ``"<GL version> / <renderer>"``."""
    out_of_view = Signal(str)
    """Nothing of the character is in view of the followed framing (its name)."""

    def __init__(
        self,
        drawable_factory: Callable[[], Drawable],
        camera: OrbitCamera | None = None,
        *,
        interactive: bool = True,
        shadows: bool | None = None,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self._factory = drawable_factory
        self._camera = camera or OrbitCamera()
        self._interactive = interactive
        self._shadows = shadows
        self._renderer: FramebufferRenderer | None = None
        self._scene: CharacterScene | None = None
        self._pose: Pose | None = None
        self._last_mouse: QPointF | None = None
        self._failure: str | None = None
        self._last_draw_error: str | None = None
        self.gl_info = ""
        self.stats = FrameStats()
        self.sample_ms = 0.0
        self.samples = max(self.format().samples(), 0)
        """Multisampling the view asked for (0 = off)."""
        self._follow: tuple[FigureHeights, Framing, float] | None = None
        self._tracker: FramingTracker | None = None
        self._frame_t: float | None = None
        self._in_view = True
        self.setMinimumSize(320, 240)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)

    # ------------------------------------------------------------------ state
    @property
    def failure(self) -> str | None:
        """Why the view cannot draw, or ``None`` when it can."""
        return self._failure

    @property
    def software_gl(self) -> bool:
        """Whether OpenGL runs on the CPU (Mesa llvmpipe/softpipe): expect low frame rates."""
        return is_software_renderer(self.gl_info)

    @property
    def ready(self) -> bool:
        """Whether GL and the scene are set up."""
        return self._scene is not None and self._failure is None

    @property
    def pose(self) -> Pose | None:
        """The pose the view draws next (the last one :meth:`set_pose` handed it)."""
        return self._pose

    @property
    def camera(self) -> OrbitCamera:
        """The current camera."""
        return self._camera

    def set_camera(self, camera: OrbitCamera) -> None:
        """Move the camera and repaint."""
        self._camera = camera
        if self._scene is not None:
            self._scene.set_camera(camera)
        self.camera_changed.emit()
        self.update()

    @property
    def following(self) -> Framing | None:
        """The framing the camera follows, or ``None`` (a fixed or hand-placed camera)."""
        return None if self._follow is None else self._follow[1]

    @property
    def tracker(self) -> FramingTracker | None:
        """The tracker moving the camera (made at the first frame after :meth:`follow`)."""
        return self._tracker

    def follow(self, heights: FigureHeights, framing: Framing | str, yaw_deg: float) -> None:
        """Move the camera with the character in ``framing`` from the next frame on."""
        self._follow = (heights, Framing(framing), float(yaw_deg))
        self._tracker = None
        self._in_view = True

    def stop_following(self) -> None:
        """Keep the camera where it is from now on."""
        self._follow = None
        self._tracker = None

    def set_frame_time(self, t: float) -> None:
        """Set the time (seconds, the frame loop's clock) of the pose handed next."""
        self._frame_t = float(t)

    def set_pose(self, pose: Pose, sample_ms: float = 0.0) -> None:
        """Show ``pose`` at the next paint (``sample_ms``: time spent producing it)."""
        self._pose = pose
        self.sample_ms = sample_ms
        self.update()

    def check_gl(self) -> bool:
        """Report (``gl_failed``) a view whose GL context never came up; return readiness.

        Qt does not call :meth:`initializeGL` when it cannot create the context at all, so the
        desk calls this shortly after showing the window.
        """
        if self.ready:
            return True
        if self._failure is None and self.isVisible():
            ctx = self.context()
            if ctx is None or not ctx.isValid():
                self._fail(
                    "No OpenGL context could be created for the character view: the display "
                    "offers no OpenGL 3.3 core profile (check the graphics driver, or run "
                    "with QT_XCB_GL_INTEGRATION=xcb_glx)."
                )
        return False

    # ------------------------------------------------------------------ GL
    def initializeGL(self) -> None:
        """Create the renderer and the scene with this view's context current."""
        ctx = self.context()
        if ctx is None or not ctx.isValid():
            self._fail("No OpenGL context could be created for the character view.")
            return
        fmt = ctx.format()
        if (fmt.majorVersion(), fmt.minorVersion()) < (3, 3):
            self._fail(
                f"The character view needs OpenGL 3.3 or newer; this display offers "
                f"{fmt.majorVersion()}.{fmt.minorVersion()}."
            )
            return
        try:
            ratio = self.devicePixelRatioF()
            self.gl_info = FramebufferRenderer.gl_info()
            shadows = not self.software_gl if self._shadows is None else self._shadows
            self._renderer = FramebufferRenderer(
                max(1, int(self.width() * ratio)),
                max(1, int(self.height() * ratio)),
                shadows=shadows,
            )
            self._scene = CharacterScene(self._factory(), self._camera)
        except Exception as exc:  # GL/driver/drawable failures: shown, not fatal
            self._fail(f"The character view cannot be set up: {exc}")
            return
        ctx.aboutToBeDestroyed.connect(self._release)
        _log.info("character view: OpenGL %s", self.gl_info)
        self.gl_ready.emit(self.gl_info)

    def paintGL(self) -> None:
        """Draw the current pose into the widget's framebuffer."""
        from OpenGL import GL

        if self._renderer is None or self._scene is None:
            GL.glClearColor(0.3, 0.05, 0.05, 1.0)
            GL.glClear(GL.GL_COLOR_BUFFER_BIT)
            return
        start = time.perf_counter()
        try:
            if self._pose is not None:
                self._scene.update(self._pose)
                self._track(self._scene, self._pose)
            ratio = self.devicePixelRatioF()
            self._renderer.draw(
                self._scene,
                self.defaultFramebufferObject(),
                int(self.width() * ratio),
                int(self.height() * ratio),
            )
        except Exception as exc:  # the frame boundary: report, keep the loop running
            message = f"A frame could not be drawn: {exc}"
            if message != self._last_draw_error:
                self._last_draw_error = message
                _log.exception("frame draw failed")
                self.draw_failed.emit(message)
            return
        self._last_draw_error = None
        self.stats.add(start, (time.perf_counter() - start) * 1e3 + self.sample_ms)

    def _track(self, scene: CharacterScene, pose: Pose) -> None:
        """Move a following camera after this frame's deformation; check the view."""
        if self._follow is None or self._frame_t is None:
            return
        heights, framing, yaw = self._follow
        aspect = self.width() / max(self.height(), 1)
        if self._tracker is None:
            rest = drawable_rest_points(scene.drawable)
            self._tracker = FramingTracker(heights, framing, rest=rest, yaw_deg=yaw, aspect=aspect)
        tracker = self._tracker
        tracker.set_view(aspect=aspect)
        points = drawable_points(scene.drawable, pose, tracker.rest)
        camera = tracker.update(self._frame_t, points)
        self._camera = camera
        scene.set_camera(camera)
        world = root_matrix(pose)
        if points is not None:  # the hips' displacement: root motion in the root or the hips
            world = np.eye(4)
            world[:3, 3] = np.subtract(points.root, tracker.rest.root)
        box = character_box(scene.heights, world)  # the drawable's own measured bounds
        seen = box_in_view(camera, box, aspect=aspect, pose=scene.scene.get_pose(scene.camera_node))
        if not seen and self._in_view:
            self.out_of_view.emit(framing.value)
        self._in_view = seen

    def _fail(self, message: str) -> None:
        self._failure = message
        self._renderer = None
        self._scene = None
        _log.error("%s", message)
        self.gl_failed.emit(message)

    def _release(self) -> None:
        renderer = self._renderer
        self._renderer = None
        if renderer is not None and self.context() is not None:
            self.makeCurrent()
            try:
                renderer.delete()
            except Exception as exc:  # releasing GL objects at shutdown must not crash
                _log.debug("releasing the renderer failed: %s", exc)
            self.doneCurrent()

    # ------------------------------------------------------------------ mouse
    def mousePressEvent(self, event: QMouseEvent) -> None:
        """Start a drag."""
        self._last_mouse = event.position()
        event.accept()

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        """Orbit (left button) or pan (right/middle button)."""
        if not self._interactive or self._last_mouse is None:
            return
        pos = event.position()
        dx, dy = pos.x() - self._last_mouse.x(), pos.y() - self._last_mouse.y()
        self._last_mouse = pos
        buttons = event.buttons()
        if buttons & Qt.MouseButton.LeftButton:
            self.stop_following()
            self.set_camera(self._camera.orbited(dx, dy))
        elif buttons & (Qt.MouseButton.RightButton | Qt.MouseButton.MiddleButton):
            self.stop_following()
            scale = self._camera.distance_m / max(self.height(), 1)
            self.set_camera(self._camera.panned(-dx * scale, dy * scale))
        event.accept()

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        """End a drag."""
        self._last_mouse = None
        event.accept()

    def wheelEvent(self, event: QWheelEvent) -> None:
        """Zoom: one notch (120 units) = 10 % closer or further."""
        if self._interactive:
            self.stop_following()
            self.set_camera(self._camera.zoomed(event.angleDelta().y() / 120.0))
        event.accept()
