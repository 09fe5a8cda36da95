"""The top-down view's drawing: grid, character, Hall's zones, target ring, participant.

Scene coordinates are floor metres: scene x = +X, scene y = +Z (so +Z points down the
screen; see :mod:`woz_app.gui.topdown_view`).  :class:`FloorItems` makes every item once;
its methods move, rotate and restyle them, and restyle only on a change.
"""

from __future__ import annotations

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QBrush, QColor, QPainter, QPainterPath, QPen
from PySide6.QtWidgets import (
    QGraphicsEllipseItem,
    QGraphicsItem,
    QGraphicsPathItem,
    QGraphicsScene,
)

__all__ = [
    "CHARACTER_RADIUS_M",
    "HALL_ZONES_M",
    "PARTICIPANT_COLOR",
    "PARTICIPANT_RADIUS_M",
    "STALE_COLOR",
    "FloorItems",
    "draw_legend",
]

HALL_ZONES_M: tuple[tuple[str, float], ...] = (
    ("intimate", 0.45),
    ("personal", 1.2),
    ("social", 3.6),
)
"""Hall's proxemic zones: outer radius of each (m)."""
CHARACTER_RADIUS_M = 0.22
PARTICIPANT_RADIUS_M = 0.15
GRID_HALF_M = 20

CHARACTER_COLOR = QColor("#3d7ea6")
PARTICIPANT_COLOR = QColor("#e0a040")
STALE_COLOR = QColor("#6d727a")
ZONE_COLOR = QColor("#4a5058")
TARGET_COLOR = QColor("#60c080")
GRID_COLOR = QColor("#33373d")
TEXT_COLOR = QColor("#b0b8c0")
_ItemFlag = QGraphicsItem.GraphicsItemFlag


def _pen(color: QColor, width: float = 1.0, style: Qt.PenStyle = Qt.PenStyle.SolidLine) -> QPen:
    pen = QPen(color, width, style)
    pen.setCosmetic(True)  # widths in pixels whatever the zoom
    return pen


def _circle(radius: float) -> QRectF:
    return QRectF(-radius, -radius, 2 * radius, 2 * radius)


class FloorItems:
    """Every item of the floor plan, added to ``scene`` once."""

    def __init__(self, scene: QGraphicsScene) -> None:
        half = GRID_HALF_M
        scene.setSceneRect(QRectF(-2.5 * half, -2.5 * half, 5.0 * half, 5.0 * half))
        grid = _pen(GRID_COLOR)
        for k in range(-half, half + 1):
            scene.addLine(k, -half, k, half, grid)
            scene.addLine(-half, k, half, k, grid)
        self.character = QGraphicsEllipseItem(_circle(CHARACTER_RADIUS_M))
        self.character.setBrush(QBrush(CHARACTER_COLOR))
        self.character.setPen(_pen(CHARACTER_COLOR.lighter(140), 1.5))
        self.character.setZValue(2)
        self.character.setToolTip("The character")
        self.zones: dict[str, QGraphicsEllipseItem] = {}
        for name, radius in HALL_ZONES_M:
            ring = QGraphicsEllipseItem(_circle(radius), self.character)
            ring.setPen(_pen(ZONE_COLOR, 1.0, Qt.PenStyle.DotLine))
            ring.setToolTip(f"Hall's {name} zone: {radius:g} m")
            ring.setFlag(_ItemFlag.ItemStacksBehindParent)
            self.zones[name] = ring
        self.target_ring = QGraphicsEllipseItem(_circle(1.0), self.character)
        self.target_ring.setPen(_pen(TARGET_COLOR, 1.5, Qt.PenStyle.DashLine))
        self.target_ring.setFlag(_ItemFlag.ItemStacksBehindParent)
        self.target_ring.setVisible(False)
        r = CHARACTER_RADIUS_M
        wedge = QPainterPath()
        wedge.moveTo(0.0, 2.2 * r)  # the tip, along +Z at heading 0
        wedge.lineTo(-0.6 * r, 0.55 * r)
        wedge.lineTo(0.6 * r, 0.55 * r)
        wedge.closeSubpath()
        self.heading = QGraphicsPathItem(wedge, self.character)
        self.heading.setBrush(QBrush(CHARACTER_COLOR.lighter(160)))
        self.heading.setPen(_pen(CHARACTER_COLOR.lighter(160)))
        scene.addItem(self.character)
        self.participant = QGraphicsEllipseItem(_circle(PARTICIPANT_RADIUS_M))
        self.participant.setZValue(3)
        self.participant.setVisible(False)
        scene.addItem(self.participant)
        self._target: float | None = None
        self._stale: bool | None = None
        self.set_stale(False)

    def place_character(self, x: float, z: float, heading_deg: float) -> None:
        """Put the character (and its rings) at ``(x, z)`` m, the wedge along ``heading_deg``.

        Heading 0 faces +Z; a positive heading turns +Z towards +X (a rotation about +Y),
        which on this screen is a counter-clockwise turn, hence the minus sign.
        """
        self.character.setPos(x, z)
        self.heading.setRotation(-heading_deg)

    def set_target(self, distance_m: float | None, label: str = "target distance") -> None:
        """Show the target-distance ring at ``distance_m`` (``None`` or ≤ 0: hide it)."""
        if distance_m == self._target:
            return
        self._target = distance_m
        shown = distance_m is not None and distance_m > 0
        if distance_m is not None and shown:
            self.target_ring.setRect(_circle(distance_m))
            self.target_ring.setToolTip(f"{label} = {distance_m:g} m")
        self.target_ring.setVisible(shown)

    def place_participant(self, x: float, z: float) -> None:
        """Show the participant at ``(x, z)`` m."""
        self.participant.setPos(x, z)
        self.participant.setVisible(True)

    def set_stale(self, stale: bool) -> None:
        """Draw the participant grey and dashed while the tracker is stale."""
        if stale == self._stale:
            return
        self._stale = stale
        color = STALE_COLOR if stale else PARTICIPANT_COLOR
        style = Qt.PenStyle.DashLine if stale else Qt.PenStyle.SolidLine
        self.participant.setBrush(QBrush(color))
        self.participant.setPen(_pen(color.lighter(130), 1.5, style))
        self.participant.setToolTip(
            "Participant: tracker stale (the character idles)" if stale else "Participant"
        )

    @property
    def stale(self) -> bool:
        """Whether the participant is drawn as stale."""
        return bool(self._stale)


def draw_legend(painter: QPainter, height: float) -> None:
    """Draw the axes legend in the bottom-left corner of a viewport ``height`` px high."""
    painter.save()
    painter.resetTransform()
    painter.setPen(_pen(TEXT_COLOR))
    x0, y0 = 10.0, height - 40.0
    painter.drawLine(QPointF(x0, y0), QPointF(x0 + 24, y0))
    painter.drawLine(QPointF(x0, y0), QPointF(x0, y0 + 24))
    painter.drawText(QPointF(x0 + 28, y0 + 4), "+X")
    painter.drawText(QPointF(x0 + 6, y0 + 32), "+Z")
    painter.drawText(QPointF(x0 + 50, y0 + 4), "grid 1 m")
    painter.restore()
