"""FramingTracker: the default framings follow a moving character (no GL).

Tables of synthetic body-point tracks (steady walks, sway, steps) and two real clips on the
bundled Ada: the CMU walk (root motion carries her 4 m) and ``wave`` (a hand above the head).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from woz_app.motion import Pose
from woz_app.render.framing import (
    STAND_IN,
    FigureHeights,
    Framing,
    box_in_view,
    character_box,
    framing_camera,
    heights_of,
)
from woz_app.render.framing_tracker import (
    DEAD_ZONE_FRACTION,
    BodyPoints,
    FramingTracker,
    body_points,
    rest_points,
    view_warning,
)
from woz_app.render.orbit import DISTANCE_RANGE_M, OrbitCamera, distance_range
from woz_app.render.scene import root_matrix

ROOT = Path(__file__).resolve().parents[2]
REST = rest_points(STAND_IN)
H = STAND_IN.height_m


def _moved(dx: float = 0.0, dy: float = 0.0, dz: float = 0.0, hands=()) -> BodyPoints:
    def shift(p):
        return (p[0] + dx, p[1] + dy, p[2] + dz)

    return BodyPoints(shift(REST.root), shift(REST.head), tuple(hands))


def _run(tracker: FramingTracker, track, rate_hz: float, seconds: float) -> list:
    cams = []
    for t in np.arange(0.0, seconds + 1e-9, 1.0 / rate_hz):
        cams.append((float(t), tracker.update(float(t), track(float(t)))))
    return cams


def _ndc(camera: OrbitCamera, point, aspect: float = 4 / 3) -> tuple[float, float]:
    """Normalised screen position (−1…1 each way; outside: |v| > 1) of a scene point."""
    view = np.linalg.inv(camera.pose())
    p = view @ np.array([*point, 1.0])
    tan = math.tan(math.radians(camera.yfov_deg) / 2)
    depth = max(-p[2], 1e-9)
    return p[0] / (depth * tan * aspect), p[1] / (depth * tan)


@pytest.mark.parametrize("framing", list(Framing))
@pytest.mark.parametrize(("speed", "direction"), [(0.5, (0, 1)), (1.0, (0, 1)), (1.5, (1, 0))])
def test_a_steady_walk_moves_the_target_with_the_hips(framing, speed, direction):
    tracker = FramingTracker(STAND_IN, framing, rest=REST)
    ux, uz = direction

    def walk(t):
        return _moved(dx=speed * t * ux, dz=speed * t * uz)

    cams = _run(tracker, walk, 90, 3.0)
    t, cam = cams[-1]
    rest_target = framing_camera(STAND_IN, framing).target
    lag = math.hypot(
        rest_target[0] + speed * t * ux - cam.target[0],
        rest_target[2] + speed * t * uz - cam.target[2],
    )
    assert lag < DEAD_ZONE_FRACTION * H + 0.01  # only the dead zone's leash behind
    worst = max(math.hypot(*(np.subtract(walk(t).root, (c.target[0], 0, c.target[2]))[[0, 2]]))
                for t, c in cams)  # fmt: skip
    assert worst < 0.25 * H  # never far behind, even while setting off


@pytest.mark.parametrize("framing", list(Framing))
@pytest.mark.parametrize(("amplitude", "axis"), [(0.02, 0), (0.04, 2), (0.03, 1), (0.045, 0)])
def test_sway_inside_the_dead_zone_does_not_move_the_camera(framing, amplitude, axis):
    tracker = FramingTracker(STAND_IN, framing, rest=REST)
    rest_cam = tracker.update(0.0, REST)

    def sway(t):
        d = [0.0, 0.0, 0.0]
        d[axis] = amplitude * math.sin(2 * math.pi * 0.7 * t)
        return _moved(*d)

    for _, cam in _run(tracker, sway, 90, 4.0):
        assert cam == rest_cam


def test_movement_beyond_the_dead_zone_does_move_it():
    tracker = FramingTracker(STAND_IN, "conversation", rest=REST)
    rest_cam = tracker.update(0.0, REST)
    cam = _run(tracker, lambda t: _moved(dx=0.1), 90, 2.0)[-1][1]
    assert cam.target[0] - rest_cam.target[0] == pytest.approx(
        0.1 - DEAD_ZONE_FRACTION * H, abs=2e-3
    )


@pytest.mark.parametrize(("step", "is_cut"), [(0.3, False), (1.0, True), (-0.4, False)])
@pytest.mark.parametrize("rate_hz", [30, 60, 90])
def test_a_step_converges_in_about_the_time_constant(step, is_cut, rate_hz):
    tracker = FramingTracker(STAND_IN, "full", rest=REST, time_constant_s=0.5)
    start = tracker.update(0.0, REST).target[0]
    cams = _run(tracker, lambda t: REST if t <= 0 else _moved(dx=step), rate_hz, 4.0)
    goal = tracker.goal.target[0]
    total = goal - start
    assert abs(total) == pytest.approx(abs(step) - DEAD_ZONE_FRACTION * H, abs=1e-6)
    frac = [(t, (c.target[0] - start) / total) for t, c in cams]
    t63 = next(t for t, f in frac if f >= 0.632)
    t99 = next(t for t, f in frac if f >= 0.99)
    # about the time constant; a small step feeds forward at most a run's speed, so it is
    # a little quicker than a cut and neither overshoots
    assert (0.45 <= t63 <= 0.6) if is_cut else (0.3 <= t63 <= 0.6)
    assert t99 <= 2.0
    assert max(f for _, f in frac) < 1.02
    assert abs(frac[-1][1] - 1.0) < 1e-3


@pytest.mark.parametrize("rate_hz", [30, 60, 90])
def test_frame_rate_changes_little_on_a_walk(rate_hz):
    def walk(t):
        return _moved(dz=min(t, 2.0) * 1.2)

    ref = _run(FramingTracker(STAND_IN, "full", rest=REST), walk, 90, 3.0)[-1][1]
    got = _run(FramingTracker(STAND_IN, "full", rest=REST), walk, rate_hz, 3.0)[-1][1]
    assert np.allclose(got.target, ref.target, atol=0.02)


def test_time_going_back_restarts_at_the_goal_and_bad_input_is_ignored():
    tracker = FramingTracker(STAND_IN, "conversation", rest=REST)
    tracker.update(0.0, REST)
    tracker.update(0.1, _moved(dx=2.0))
    assert tracker.camera != tracker.goal  # still moving
    cam = tracker.update(0.05, _moved(dx=2.0))  # a replay from earlier: snap to the goal
    assert cam == tracker.goal
    same = tracker.update(math.nan, _moved(dx=9.0))
    assert same == cam
    assert tracker.update(0.2, BodyPoints((math.inf, 0, 0), REST.head)) == cam
    assert tracker.update(0.3, None) == cam  # no points: the last goal is kept
    tracker.reset()
    assert tracker.camera == framing_camera(STAND_IN, "conversation")


@pytest.mark.parametrize(
    "kwargs",
    [{"time_constant_s": 0.0}, {"time_constant_s": math.nan}, {"dead_zone_m": -0.1}],
)
def test_bad_settings_are_refused(kwargs):
    with pytest.raises(ValueError):
        FramingTracker(STAND_IN, "full", **kwargs)
    with pytest.raises(ValueError):
        FramingTracker(STAND_IN, "portrait")


def test_a_raised_hand_raises_the_top_of_the_frame():
    tracker = FramingTracker(STAND_IN, "conversation", rest=REST)
    rest_cam = tracker.update(0.0, REST)
    hand = (0.2, STAND_IN.top_y + 0.1, 0.0)
    cam = _run(tracker, lambda t: _moved(hands=[hand]), 90, 3.0)[-1][1]
    assert _ndc(rest_cam, hand)[1] > 1.0  # the rest framing cuts the hand off
    assert _ndc(cam, hand)[1] < 0.8  # the tracked one keeps room above it
    assert _ndc(cam, (0, STAND_IN.hips_y, 0))[1] > -1.0  # and still shows the hips


# --------------------------------------------------------------------- real clips on Ada
@pytest.fixture(scope="module")
def ada():
    from woz_app.character.character_file import load_character

    return load_character(ROOT / "characters" / "ada")


def _clip_track(ada, src: Path):
    from woz_app.character.clip_files import load_clip
    from woz_app.motion.keyframes import Keyframes

    motion = Keyframes(load_clip(src, target=ada.skeleton))
    skel = ada.skeleton

    def points(t: float) -> BodyPoints:
        pose = motion.sample(t)
        found = body_points(skel, skel.pose_globals(pose), root_matrix(pose))
        assert found is not None
        return found

    return motion.duration, points


def test_the_cmu_walk_stays_in_frame_with_the_tracker_and_leaves_it_without(ada):
    duration, track = _clip_track(ada, ROOT / "tests" / "data" / "bvh" / "cmu_12_01_walk.bvh")
    heights = heights_of(ada)
    rest = body_points(ada.skeleton, ada.skeleton.pose_globals(Pose.empty()))
    for framing in Framing:
        static = framing_camera(heights, framing, yaw_deg=12.0)
        tracker = FramingTracker(heights, framing, rest=rest, yaw_deg=12.0)
        worst_tracked, worst_static = 0.0, 0.0
        for t in np.arange(0.0, duration, 1 / 90):
            points = track(float(t))
            cam = tracker.update(float(t), points)
            worst_tracked = max(worst_tracked, abs(_ndc(cam, points.root)[0]))
            worst_static = max(worst_static, abs(_ndc(static, points.root)[0]))
        assert worst_tracked < 0.5, framing  # the hips stay in the middle half
        assert worst_static > 1.0 or framing is Framing.FULL  # she walks out of it


def test_wave_keeps_the_raised_hand_in_the_conversational_frame(ada):
    duration, track = _clip_track(ada, ROOT / "characters" / "ada" / "clips" / "wave.clip.json")
    heights = heights_of(ada)
    rest = body_points(ada.skeleton, ada.skeleton.pose_globals(Pose.empty()))
    static = framing_camera(heights, "conversation", yaw_deg=12.0)
    tracker = FramingTracker(heights, "conversation", rest=rest, yaw_deg=12.0)
    top_tracked, top_static = -9.0, -9.0
    for t in np.arange(0.0, duration, 1 / 90):
        points = track(float(t))
        cam = tracker.update(float(t), points)
        for hand in points.hands:  # the joint is the wrist: the fingertips reach 0.1 h higher
            tips = (hand[0], hand[1] + 0.1 * heights.height_m, hand[2])
            top_tracked = max(top_tracked, _ndc(cam, tips)[1])
            top_static = max(top_static, _ndc(static, tips)[1])
    assert top_static > 1.0  # the rest framing cuts the fingers off
    assert top_tracked < 1.0


# --------------------------------------------------------------------- body points, views
def test_body_points_of_a_quadruped_follow_its_root_node(tmp_path):
    from tests.render.quadruped import write_quadruped
    from woz_app.character.character_file import load_character

    character = load_character(write_quadruped(tmp_path / "dog.glb"))
    skel = character.skeleton
    assert "hips" not in skel.humanoid
    world = np.eye(4)
    world[:3, 3] = (3.0, 0.0, -2.0)
    points = body_points(skel, skel.pose_globals(Pose.empty()), world)
    assert points is not None
    assert points.root == pytest.approx((3.0, 0.6, -2.0))
    assert body_points(skel, np.zeros((2, 4, 4))) is None  # matrices of another skeleton


@pytest.mark.parametrize(
    ("size", "expected"),
    [(1.7, DISTANCE_RANGE_M), (0.5, (0.3 * 0.5 / 1.7, 30 * 0.5 / 1.7)),
     (4.0, (0.3 * 4 / 1.7, 30 * 4 / 1.7)), (0.0, DISTANCE_RANGE_M), (math.nan, DISTANCE_RANGE_M)],
)  # fmt: skip
def test_the_zoom_range_follows_the_character_size(size, expected):
    assert distance_range(size) == pytest.approx(expected)


@pytest.mark.parametrize("size", [0.05, 0.5, 4.0, 25.0])
@pytest.mark.parametrize("framing", list(Framing))
def test_framings_of_any_size_can_zoom_in_and_out_relative_to_it(size, framing):
    heights = FigureHeights(bottom_y=0.0, top_y=size, hips_y=0.53 * size, eye_y=0.93 * size,
                            width_m=0.3 * size, half_x=0.5 * size, half_z=0.15 * size)  # fmt: skip
    camera = framing_camera(heights, framing)
    assert camera.zoomed(-60).distance_m == pytest.approx(30.0 * size / 1.7)
    assert camera.zoomed(60).distance_m == pytest.approx(0.3 * size / 1.7)
    assert camera.distance_m == pytest.approx(
        framing_camera(STAND_IN, framing).distance_m * size / H, rel=0.05
    )


@pytest.mark.parametrize(
    ("offset", "seen"),
    [((0, 0, 0), True), ((1.0, 0, 0), True), ((6.0, 0, 0), False), ((0, 0, -300.0), False),
     ((0, 0, 9.0), False), ((0, 5.0, 0), False)],
)  # fmt: skip
def test_nothing_in_view_is_told_from_a_character_in_view(offset, seen):
    camera = framing_camera(STAND_IN, "full")
    world = np.eye(4)
    world[:3, 3] = offset
    assert box_in_view(camera, character_box(STAND_IN, world), aspect=4 / 3) is seen
    warning = view_warning(camera, STAND_IN, "full", world, aspect=4 / 3)
    assert (warning is None) is seen
    if warning is not None:
        assert "full framing" in warning
