"""The top-down view against a fake runtime: mapping, heading, rings, staleness, dragging."""

from __future__ import annotations

import math

import pytest
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QWheelEvent
from PySide6.QtWidgets import QApplication

from tests.gui.fake_runtime import FakeRuntime
from woz_app.errors import WozError
from woz_app.gui.floor_items import PARTICIPANT_COLOR, STALE_COLOR
from woz_app.gui.topdown_view import TopDownView

pytestmark = [pytest.mark.gui]


@pytest.fixture
def rig(qtbot):
    runtime = FakeRuntime(participant_position=(0.3, 1.6, 1.5), participant_present=True)
    drags: list[tuple[float, float]] = []
    view = TopDownView(runtime, on_drag=lambda x, z: drags.append((x, z)))
    qtbot.addWidget(view)
    view.resize(400, 400)
    view.show()
    qtbot.waitExposed(view)
    return runtime, view, drags


def _pixel(view, x, z) -> QPoint:
    return view.metres_to_view(x, z).toPoint()


def test_the_floor_is_seen_from_above_with_x_right_and_z_down(rig):
    _, view, _ = rig
    origin = view.metres_to_view(0.0, 0.0)
    right = view.metres_to_view(1.0, 0.0)
    towards = view.metres_to_view(0.0, 1.0)
    assert right.x() - origin.x() == pytest.approx(view.pixels_per_metre)
    assert right.y() == pytest.approx(origin.y())
    assert towards.y() - origin.y() == pytest.approx(view.pixels_per_metre)  # +Z: down
    assert towards.x() == pytest.approx(origin.x())
    assert view.pixels_per_metre == pytest.approx(view.viewport().height() / 5.0, rel=0.05)
    for x, z in [(0.0, 0.0), (1.25, -0.5), (-2.0, 3.0)]:
        back = view.view_to_metres(view.metres_to_view(x, z))
        assert back == pytest.approx((x, z), abs=1e-9)


def test_refresh_puts_character_and_participant_where_the_runtime_says(rig):
    runtime, view, _ = rig
    assert (view.floor.participant.pos().x(), view.floor.participant.pos().y()) == (0.3, 1.5)
    assert view.floor.participant.isVisible() and not view.floor.stale
    runtime.character_root = (-0.4, 0.0, 0.7)
    runtime.participant_position = (1.0, 1.7, 2.2)
    view.refresh()
    assert (view.floor.character.pos().x(), view.floor.character.pos().y()) == (-0.4, 0.7)
    assert (view.floor.participant.pos().x(), view.floor.participant.pos().y()) == (1.0, 2.2)


@pytest.mark.parametrize(
    ("heading", "direction"),
    [
        (0.0, (0.0, 1.0)),
        (90.0, (1.0, 0.0)),
        (-90.0, (-1.0, 0.0)),
        (180.0, (0.0, -1.0)),
        (45.0, (math.sqrt(0.5), math.sqrt(0.5))),
    ],
)
def test_the_heading_wedge_points_along_the_heading(rig, heading, direction):
    runtime, view, _ = rig
    runtime.character_heading_deg = heading
    view.refresh()
    tip = view.floor.heading.mapToScene(QPointF(0.0, 1.0)) - view.floor.heading.mapToScene(
        QPointF(0, 0)
    )
    assert (tip.x(), tip.y()) == pytest.approx(direction, abs=1e-9)


def test_the_rings_show_halls_zones_and_the_target_distance(rig):
    runtime, view, _ = rig
    radii = {name: ring.rect().width() / 2 for name, ring in view.floor.zones.items()}
    assert radii == {"intimate": 0.45, "personal": 1.2, "social": 3.6}
    assert (
        view.floor.target_ring.isVisible()
        and view.floor.target_ring.rect().width() == pytest.approx(2.4)
    )
    runtime.values["proxemics.target_distance"] = 2.0
    view.refresh()
    assert view.floor.target_ring.rect().width() == pytest.approx(4.0)
    runtime.character_root = (1.0, 0.0, 0.0)  # the rings go with the character
    view.refresh()
    centre = view.floor.target_ring.mapToScene(view.floor.target_ring.rect().center())
    assert (centre.x(), centre.y()) == pytest.approx((1.0, 0.0))


def test_without_proxemics_there_is_no_target_ring(qtbot):
    runtime = FakeRuntime()
    del runtime.specs["proxemics"]
    view = TopDownView(runtime)
    qtbot.addWidget(view)
    assert not view.floor.target_ring.isVisible()
    assert not view.floor.participant.isVisible()  # no sample yet


def test_a_stale_participant_is_grey_and_turns_back_when_fresh(rig):
    runtime, view, _ = rig
    assert view.floor.participant.brush().color() == PARTICIPANT_COLOR
    runtime.participant_present = False
    view.refresh()
    assert view.floor.stale
    assert view.floor.participant.brush().color() == STALE_COLOR
    assert "stale" in view.floor.participant.toolTip()
    runtime.participant_present = True
    view.refresh()
    assert view.floor.participant.brush().color() == PARTICIPANT_COLOR


def test_dragging_the_participant_reports_metres(rig, qtbot):
    runtime, view, drags = rig
    viewport = view.viewport()
    start = _pixel(view, 0.3, 1.5)
    qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=start)
    assert view.dragging
    middle = _pixel(view, 0.8, 1.0)
    qtbot.mouseMove(viewport, pos=middle)
    runtime.participant_position = (0.31, 1.6, 1.49)  # the tracker lags behind the drag
    view.refresh()
    assert view.floor.participant.pos().x() == pytest.approx(0.8, abs=0.02)  # the drag wins
    end = _pixel(view, -1.0, 2.5)
    qtbot.mouseMove(viewport, pos=end)
    qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=end)
    assert not view.dragging
    tolerance = 1.5 / view.pixels_per_metre  # a pixel's rounding
    assert drags[0] == pytest.approx((0.3, 1.5), abs=tolerance)
    assert (0.8, 1.0) in [pytest.approx(d, abs=tolerance) for d in drags]
    assert drags[-1] == pytest.approx((-1.0, 2.5), abs=tolerance)
    runtime.participant_position = (-1.0, 1.6, 2.5)
    view.refresh()
    assert (view.floor.participant.pos().x(), view.floor.participant.pos().y()) == (-1.0, 2.5)


def test_a_press_away_from_the_participant_does_not_move_it(rig, qtbot):
    _, view, drags = rig
    qtbot.mousePress(view.viewport(), Qt.MouseButton.LeftButton, pos=_pixel(view, -1.5, -1.0))
    qtbot.mouseRelease(view.viewport(), Qt.MouseButton.LeftButton, pos=_pixel(view, -1.5, -1.0))
    assert drags == [] and not view.dragging


def test_before_any_sample_a_press_places_the_participant(qtbot):
    drags = []
    view = TopDownView(FakeRuntime(), on_drag=lambda x, z: drags.append((x, z)))
    qtbot.addWidget(view)
    view.resize(300, 300)
    view.show()
    qtbot.waitExposed(view)
    qtbot.mouseClick(view.viewport(), Qt.MouseButton.LeftButton, pos=_pixel(view, 0.0, 1.2))
    assert drags and drags[-1] == pytest.approx((0.0, 1.2), abs=2 / view.pixels_per_metre)
    assert view.floor.participant.isVisible()


def test_a_view_without_on_drag_only_shows(qtbot):
    runtime = FakeRuntime(participant_position=(0.0, 1.6, 1.0), participant_present=True)
    view = TopDownView(runtime)
    qtbot.addWidget(view)
    view.resize(300, 300)
    view.show()
    qtbot.waitExposed(view)
    pixel = _pixel(view, 0.0, 1.0)
    qtbot.mousePress(view.viewport(), Qt.MouseButton.LeftButton, pos=pixel)
    assert not view.dragging
    qtbot.mouseRelease(view.viewport(), Qt.MouseButton.LeftButton, pos=pixel)


def test_arrow_keys_nudge_the_participant(rig, qtbot):
    _, view, drags = rig
    qtbot.keyClick(view, Qt.Key.Key_Right)
    assert drags[-1] == pytest.approx((0.4, 1.5))
    qtbot.keyClick(view, Qt.Key.Key_Up, Qt.KeyboardModifier.ShiftModifier)
    assert drags[-1] == pytest.approx((0.4, 1.0))


def test_a_refused_drag_is_shown(qtbot):
    def refuse(x, z):
        raise WozError("the simulated tracker is not running")

    runtime = FakeRuntime(participant_position=(0.0, 1.6, 1.0), participant_present=True)
    view = TopDownView(runtime, on_drag=refuse)
    qtbot.addWidget(view)
    shown = []
    view.error_shown.connect(shown.append)
    qtbot.keyClick(view, Qt.Key.Key_Down)
    assert shown == ["the simulated tracker is not running"]


def test_the_view_scales_with_its_size_and_refresh_adds_no_items(rig, qtbot):
    runtime, view, _ = rig
    small = view.pixels_per_metre
    view.resize(800, 800)
    qtbot.waitUntil(lambda: view.pixels_per_metre > 1.5 * small)
    items = len(view.scene().items())
    for k in range(50):
        runtime.participant_position = (0.01 * k, 1.6, 1.5)
        runtime.participant_present = k % 2 == 0
        runtime.values["proxemics.target_distance"] = 1.0 + 0.01 * k
        view.refresh()
    assert len(view.scene().items()) == items
    view.grab()  # paints, legend included, without error


def test_the_wheel_zooms_the_floor_extent_within_limits(rig):
    _, view, _ = rig

    def wheel(delta: int) -> None:
        centre = QPointF(view.viewport().rect().center())
        event = QWheelEvent(
            centre,
            view.viewport().mapToGlobal(centre),
            QPoint(0, 0),
            QPoint(0, delta),
            Qt.MouseButton.NoButton,
            Qt.KeyboardModifier.NoModifier,
            Qt.ScrollPhase.NoScrollPhase,
            False,
        )
        QApplication.sendEvent(view.viewport(), event)

    before = view.pixels_per_metre
    wheel(120)  # away from the user: zoom in
    assert view.extent.width() == pytest.approx(5.0 / 1.15)
    assert view.pixels_per_metre == pytest.approx(before * 1.15, rel=0.01)
    for _ in range(40):
        wheel(-120)
    assert view.extent.width() == pytest.approx(20.0)
    assert view.extent.center().y() == pytest.approx(1.0)  # about the extent's centre
