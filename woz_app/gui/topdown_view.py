"""The top-down view: the character and the participant on the floor, seen from above.

Orientation (shown in the view's corner): scene +X points right and scene +Z points *down*
the screen, towards the participant's side (the character starts at the origin facing +Z, so
it faces down the screen, and its left is the screen's right, as for a person facing you).
This is the floor seen from above (+Y towards the viewer's eye), not a mirror image.  The
grid is 1 m; the view keeps a floor extent (default 5 m × 5 m) fitted to the widget, and the
mouse wheel zooms it.

Drawn: the character as a circle with a wedge pointing along its heading (0° = +Z, positive
turns towards +X), Hall's zones around it (intimate 0.45 m, personal 1.2 m, social 3.6 m),
the proxemics target distance (dashed, from the ``proxemics.target_distance`` parameter when
there is one) and the participant's head as a circle — grey while the tracker is stale.
When ``on_drag`` is given, the wizard drags the participant with the left mouse button
(or, before any sample, presses where they should be); every move calls
``on_drag(x, z)`` in metres, and the arrow keys nudge it by 0.1 m (Shift: 0.5 m).  The
widget holds no rules: :meth:`TopDownView.refresh` moves the existing items to what the
runtime says (call it from the frame loop at 15–30 Hz); it creates no items.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

from PySide6.QtCore import QPointF, QRect, QRectF, Qt, Signal
from PySide6.QtGui import (
    QBrush,
    QColor,
    QKeyEvent,
    QMouseEvent,
    QPainter,
    QResizeEvent,
    QWheelEvent,
)
from PySide6.QtWidgets import QGraphicsScene, QGraphicsView, QWidget

from woz_app.behaviour.automatic import ParameterSpec
from woz_app.errors import WozError
from woz_app.gui.floor_items import PARTICIPANT_RADIUS_M, FloorItems, draw_legend

__all__ = ["FloorRuntime", "TopDownView"]

Vec3 = tuple[float, float, float]

TARGET_PARAMETER = "proxemics.target_distance"
GRAB_PX = 14.0
"""A press this close to the participant (in pixels) grabs it, however small it is drawn."""
NUDGE_M, BIG_NUDGE_M = 0.1, 0.5
_ARROWS = {
    Qt.Key.Key_Left: (-1, 0),
    Qt.Key.Key_Right: (1, 0),
    Qt.Key.Key_Up: (0, -1),
    Qt.Key.Key_Down: (0, 1),
}


class _Parameter(Protocol):
    @property
    def name(self) -> str: ...
    @property
    def spec(self) -> ParameterSpec: ...
    @property
    def value(self) -> float: ...


class FloorRuntime(Protocol):
    """The part of ``LivingCharacter`` the view reads."""

    @property
    def participant_position(self) -> Vec3 | None:
        """The participant's head (m), ``None`` before any sample."""

    @property
    def participant_present(self) -> bool:
        """Whether the tracker is fresh."""

    @property
    def character_root(self) -> Vec3:
        """The character's root (m)."""

    @property
    def character_heading_deg(self) -> float:
        """The character's heading about +Y (0 = facing +Z)."""

    def parameters(self) -> Sequence[_Parameter]:
        """Return the live parameters (for the proxemics target distance)."""


class TopDownView(QGraphicsView):
    """A floor plan of character and participant (see the module docstring).

    Parameters
    ----------
    runtime
        The living character (see :class:`FloorRuntime`).
    on_drag
        Called with ``(x, z)`` metres while the wizard drags the participant (``None``: the
        view only shows).
    extent
        The floor shown, ``(x_min, z_min, width, depth)`` metres.
    """

    error_shown = Signal(str)

    def __init__(
        self,
        runtime: FloorRuntime,
        on_drag: Callable[[float, float], object] | None = None,
        parent: QWidget | None = None,
        *,
        extent: tuple[float, float, float, float] = (-2.5, -1.5, 5.0, 5.0),
    ) -> None:
        super().__init__(parent)
        self._runtime = runtime
        self._on_drag = on_drag
        self.extent = QRectF(*extent)
        self.dragging = False
        """Whether the wizard is dragging the participant (refresh then leaves it alone)."""
        self.setScene(QGraphicsScene(self))
        self.setRenderHint(QPainter.RenderHint.Antialiasing)
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.setVerticalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.setBackgroundBrush(QBrush(QColor("#1f2226")))
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setMinimumSize(160, 160)
        self.setToolTip(
            "Floor seen from above: +X right, +Z down (towards the participant); grid 1 m."
            + ("\nDrag the participant (or use the arrow keys)." if on_drag else "")
        )
        self.floor = FloorItems(self.scene())
        """The floor's items (character, zones, target ring, participant)."""
        self.refresh()

    # ------------------------------------------------------------------ mapping
    def metres_to_view(self, x: float, z: float) -> QPointF:
        """Return the viewport pixel (float) of floor point ``(x, z)`` m."""
        return self.viewportTransform().map(QPointF(x, z))

    def view_to_metres(self, point: QPointF) -> tuple[float, float]:
        """Return the floor point ``(x, z)`` m under viewport pixel ``point``."""
        inverted, ok = self.viewportTransform().inverted()
        scene = inverted.map(point) if ok else QPointF(0.0, 0.0)
        return scene.x(), scene.y()

    @property
    def pixels_per_metre(self) -> float:
        """The current scale."""
        return float(self.viewportTransform().m11())

    def _fit(self) -> None:
        self.fitInView(self.extent, Qt.AspectRatioMode.KeepAspectRatio)

    # ------------------------------------------------------------------ showing
    def refresh(self) -> None:
        """Move the items to the runtime's positions, heading, staleness and target distance."""
        rt, floor = self._runtime, self.floor
        root = rt.character_root
        floor.place_character(root[0], root[2], rt.character_heading_deg)
        target = next((p.value for p in rt.parameters() if p.name == TARGET_PARAMETER), None)
        floor.set_target(target, TARGET_PARAMETER)
        if self.dragging:
            return  # the wizard's hand wins over the (lagging) tracker
        position = rt.participant_position
        if position is None:
            floor.participant.setVisible(False)
            return
        floor.place_participant(position[0], position[2])
        floor.set_stale(not rt.participant_present)

    def drawForeground(self, painter: QPainter, rect: QRectF | QRect) -> None:
        """Draw the orientation legend in the bottom-left corner (pixels, not metres)."""
        super().drawForeground(painter, rect)
        draw_legend(painter, float(self.viewport().height()))

    # ------------------------------------------------------------------ events
    def resizeEvent(self, event: QResizeEvent) -> None:
        """Keep the floor extent fitted to the widget."""
        super().resizeEvent(event)
        self._fit()

    def wheelEvent(self, event: QWheelEvent) -> None:
        """Zoom the floor extent about its centre (2 … 20 m wide)."""
        steps = event.angleDelta().y() / 120.0
        factor = 1.15 ** (-steps)
        centre = self.extent.center()
        width = min(20.0, max(2.0, self.extent.width() * factor))
        height = width * self.extent.height() / max(self.extent.width(), 1e-9)
        self.extent = QRectF(centre.x() - width / 2, centre.y() - height / 2, width, height)
        self._fit()
        event.accept()

    def _grabs(self, pixel: QPointF) -> bool:
        participant = self.floor.participant
        if not participant.isVisible():
            return True  # no participant yet: a press places one
        centre = self.metres_to_view(participant.pos().x(), participant.pos().y())
        reach = max(GRAB_PX, PARTICIPANT_RADIUS_M * self.pixels_per_metre)
        return math.hypot(pixel.x() - centre.x(), pixel.y() - centre.y()) <= reach

    def mousePressEvent(self, event: QMouseEvent) -> None:
        """Start dragging the participant (left button on it)."""
        if (
            self._on_drag is not None
            and event.button() == Qt.MouseButton.LeftButton
            and self._grabs(event.position())
        ):
            self.dragging = True
            self._drag_to(*self.view_to_metres(event.position()))
            event.accept()
            return
        super().mousePressEvent(event)

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        """Move the dragged participant."""
        if self.dragging:
            self._drag_to(*self.view_to_metres(event.position()))
            event.accept()
            return
        super().mouseMoveEvent(event)

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        """End the drag (the runtime's position is shown again from the next refresh)."""
        if self.dragging and event.button() == Qt.MouseButton.LeftButton:
            self._drag_to(*self.view_to_metres(event.position()))
            self.dragging = False
            event.accept()
            return
        super().mouseReleaseEvent(event)

    def keyPressEvent(self, event: QKeyEvent) -> None:
        """Arrow keys nudge the participant (0.1 m, with Shift 0.5 m)."""
        move = _ARROWS.get(Qt.Key(event.key()))
        participant = self.floor.participant
        if self._on_drag is None or move is None or not participant.isVisible():
            super().keyPressEvent(event)
            return
        shift = event.modifiers() & Qt.KeyboardModifier.ShiftModifier
        step = BIG_NUDGE_M if shift else NUDGE_M
        here = participant.pos()
        self._drag_to(here.x() + move[0] * step, here.y() + move[1] * step)
        event.accept()

    def _drag_to(self, x: float, z: float) -> None:
        self.floor.place_participant(x, z)
        if self._on_drag is None:
            return
        try:
            self._on_drag(x, z)
        except WozError as exc:
            self.error_shown.emit(str(exc))
