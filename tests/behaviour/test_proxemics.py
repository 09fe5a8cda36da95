"""Proxemics: distance band, facing, hysteresis, live target, root accumulation, feet, XML."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pytest

from tests.paths import REPO_ROOT
from woz_app.behaviour.automatic import (
    PARTICIPANT_POSITION,
    PARTICIPANT_PRESENT,
    Decision,
    DecisionLog,
)
from woz_app.behaviour.proxemics import ROLES, Proxemics, horizontal_distance, xml_tags
from woz_app.motion import (
    Add,
    BehaviourError,
    ClipData,
    Input,
    Keyframes,
    Loop,
    Motion,
    MotionError,
    Pose,
    SubMotion,
    load_clip_json,
    parse_behaviour,
    quat,
)

ADA = REPO_ROOT / "characters" / "ada"
FPS = 30.0
BAND = (0.95, 1.45)  # default target 1.2 ± 0.25 m

Path = Callable[[float], tuple[float, float, float]]


@functools.cache
def _clip(role: str) -> ClipData:
    return load_clip_json(ADA / "clips" / f"{role}.clip.json")


def _clip_step(role: str) -> np.ndarray:
    """The clip's own root displacement, end minus start (m)."""
    m = Keyframes(_clip(role))
    return np.asarray(m.sample(m.duration).root_position) - np.asarray(m.sample(0).root_position)


@dataclass
class Rig:
    prox: Proxemics
    position: Input
    present: Input
    log: DecisionLog


def _rig(roles: Sequence[str] = ROLES, **options: object) -> Rig:
    log = DecisionLog(100_000)
    position = Input(PARTICIPANT_POSITION, np.full(3, np.nan))
    present = Input(PARTICIPANT_PRESENT, 0.0)
    clips = {r: Keyframes(_clip(r)) for r in roles}
    prox = Proxemics(clips, position, present, decisions=log, **options)  # type: ignore[arg-type]
    return Rig(prox, position, present, log)


@dataclass
class Run:
    t: np.ndarray
    root: np.ndarray  # (n, 3)
    heading: np.ndarray  # (n,) degrees
    distance: np.ndarray  # (n,) horizontal distance to the participant
    facing: np.ndarray  # (n,) bearing error, degrees
    decisions: list[Decision]
    poses: list[Pose]


def _heading_deg(q: np.ndarray) -> float:
    y = quat.yaw(np.asarray(q))
    return math.degrees(2.0 * math.atan2(float(y[1]), float(y[3])))


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def _run(
    rig: Rig,
    path: Path,
    seconds: float,
    *,
    fps: float = FPS,
    motion: Motion | None = None,
    present: Callable[[float], float] = lambda t: 1.0,
    changes: Sequence[tuple[float, str, float]] = (),
    keep_poses: bool = False,
    start: float = 0.0,
) -> Run:
    """Feed the participant and sample ``motion`` (default the proxemics) at ``fps``."""
    m = motion if motion is not None else rig.prox
    n = round(seconds * fps)
    ts = start + np.arange(n) / fps
    root = np.empty((n, 3))
    heading = np.empty(n)
    dist = np.empty(n)
    facing = np.empty(n)
    poses: list[Pose] = []
    pending = sorted(changes)
    for k, t in enumerate(ts.tolist()):
        while pending and pending[0][0] <= t + 1e-9:
            _, name, value = pending.pop(0)
            rig.prox.set_parameter(name, value, t)
        p = path(t)
        rig.position.feed(t, p)
        rig.present.feed(t, present(t))
        pose = m.sample(t)
        root[k] = pose.root_position
        heading[k] = _heading_deg(pose.root_rotation)
        dist[k] = horizontal_distance(pose.root_position, p)
        bearing = math.degrees(math.atan2(p[0] - root[k, 0], p[2] - root[k, 2]))
        facing[k] = _wrap_deg(bearing - heading[k])
        if keep_poses:
            poses.append(pose)
    return Run(ts, root, heading, dist, facing, rig.log.drain(), poses)


def _at(before: tuple[float, float, float], after: tuple[float, float, float], t0: float) -> Path:
    return lambda t: before if t < t0 else after


def _ahead(d: float) -> tuple[float, float, float]:
    return (0.0, 1.6, d)


def _time_to_band(run: Run, since: float, band: tuple[float, float] = BAND) -> float:
    """Seconds after ``since`` until the distance is in band and stays there to the end."""
    inside = (run.distance >= band[0]) & (run.distance <= band[1])
    out = np.flatnonzero(~inside & (run.t >= since))
    if out.size == 0:
        return 0.0
    last_out = out[-1]
    assert last_out + 1 < run.t.size, "never back in the band"
    return float(run.t[last_out + 1] - since)


def _directions(run: Run) -> list[str]:
    return [str(d.fields["direction"]) for d in run.decisions]


# ---------------------------------------------------------------------- the distance band
def test_steps_back_when_the_participant_steps_in() -> None:
    rig = _rig()
    run = _run(rig, _at(_ahead(1.2), _ahead(0.6), 2.0), 15.0)
    assert _directions(run) == ["back", "back"]
    # measured: 4.2 s (settle 0.6 s + 1.5 s step, twice)
    assert _time_to_band(run, 2.0) <= 5.0
    assert run.distance[-1] == pytest.approx(0.6 + 2 * abs(_clip_step("step_back")[2]), abs=1e-6)
    first = run.decisions[0]
    assert first.t == pytest.approx(2.0 + 0.6, abs=1.5 / FPS)
    assert first.type == "proxemic_step" and first.behaviour == "proxemics"
    assert first.fields["distance_m"] == pytest.approx(0.6)
    assert first.fields["step_m"] == pytest.approx(_clip_step("step_back")[2], abs=1e-4)


def test_steps_forward_until_in_band_when_the_participant_steps_away() -> None:
    rig = _rig()
    run = _run(rig, _at(_ahead(1.2), _ahead(2.5), 2.0), 20.0)
    assert _directions(run) == ["forward"] * 4
    # measured: 8.4 s (four 0.3 m steps from 2.5 m to 1.3 m)
    assert _time_to_band(run, 2.0) <= 9.0
    assert BAND[0] <= run.distance[-1] <= BAND[1]


@pytest.mark.parametrize(
    ("new_distance", "expected"),
    [
        (0.3, ["back"] * 3),
        (0.6, ["back"] * 2),
        (0.9, ["back"]),
        (1.0, []),
        (1.2, []),
        (1.4, []),
        (1.6, ["forward"]),
        (1.9, ["forward"] * 2),
        (2.02, ["forward"] * 3),  # 1.42 is in band but not hysteresis_m inside: one more
        (2.25, ["forward"] * 3),
        (3.0, ["forward"] * 6),
    ],
)
def test_steps_taken_for_each_new_distance(new_distance: float, expected: list[str]) -> None:
    rig = _rig()
    run = _run(rig, _at(_ahead(1.2), _ahead(new_distance), 1.0), 18.0)
    assert _directions(run) == expected
    assert BAND[0] <= run.distance[-1] <= BAND[1]


def test_settle_delay_ignores_a_brief_approach() -> None:
    rig = _rig(values={"settle_s": 0.6})
    brief: Path = lambda t: _ahead(0.6) if 2.0 <= t < 2.4 else _ahead(1.2)  # noqa: E731
    assert _run(rig, brief, 8.0).decisions == []
    rig = _rig(values={"settle_s": 2.0})
    run = _run(rig, _at(_ahead(1.2), _ahead(0.6), 1.0), 8.0)
    assert run.decisions[0].t == pytest.approx(3.0, abs=1.5 / FPS)


def test_never_steps_while_a_step_plays() -> None:
    rig = _rig()
    far: Path = lambda t: (0.0, 1.6, 3.5 + 0.05 * math.sin(t))  # noqa: E731
    run = _run(rig, far, 30.0)
    starts = [d.t for d in run.decisions]
    lengths = [float(d.fields["duration_s"]) for d in run.decisions]  # type: ignore[arg-type]
    assert len(starts) >= 5
    for a, d, b in zip(starts, lengths, starts[1:], strict=False):
        assert b - a >= d + 0.6 - 1e-6  # the step's length plus the settle delay


# ---------------------------------------------------------------------- facing
@pytest.mark.parametrize(
    ("angle", "turns", "final_error"),
    [
        (60.0, [45.0], 15.0),
        (-60.0, [-45.0], -15.0),
        (35.0, [35.0], 0.0),
        (100.0, [45.0, 45.0], 10.0),
        (170.0, [45.0, 45.0, 45.0, 35.0], 0.0),
        (25.0, [], 25.0),
    ],
)
def test_turns_to_face_a_participant_who_moves_aside(
    angle: float, turns: list[float], final_error: float
) -> None:
    a = math.radians(angle)
    aside = (1.2 * math.sin(a), 1.6, 1.2 * math.cos(a))
    rig = _rig()
    run = _run(rig, _at(_ahead(1.2), aside, 1.0), 15.0)
    assert [d.fields["turn_deg"] for d in run.decisions] == pytest.approx(turns)
    assert {d.fields["direction"] for d in run.decisions} <= {"turn_left", "turn_right"}
    assert run.facing[-1] == pytest.approx(final_error, abs=1e-6)
    assert abs(run.facing[-1]) < 30.0  # below the turn threshold afterwards
    assert run.distance[-1] == pytest.approx(1.2, abs=0.01)  # turning in place


def test_a_large_angle_turns_first_then_steps() -> None:
    a = math.radians(80.0)
    rig = _rig()
    run = _run(rig, _at(_ahead(1.2), (2.5 * math.sin(a), 1.6, 2.5 * math.cos(a)), 1.0), 25.0)
    directions = _directions(run)
    assert directions[:2] == ["turn_left", "turn_left"]
    assert set(directions[2:]) == {"forward"}
    assert abs(run.facing[-1]) < 30.0
    assert BAND[0] <= run.distance[-1] <= BAND[1]


def test_turn_threshold_parameter() -> None:
    a = math.radians(40.0)
    aside = (1.2 * math.sin(a), 1.6, 1.2 * math.cos(a))
    assert (
        _run(_rig(values={"turn_threshold_deg": 45.0}), _at(_ahead(1.2), aside, 1), 8).decisions
        == []
    )
    assert (
        len(
            _run(_rig(values={"turn_threshold_deg": 30.0}), _at(_ahead(1.2), aside, 1), 8).decisions
        )
        == 1
    )


# ---------------------------------------------------------------------- live target, hysteresis
def test_target_distance_changed_live_makes_the_character_back_off_and_return() -> None:
    rig = _rig()
    changes = [(2.0, "target_distance", 2.0), (14.0, "target_distance", 1.2)]
    run = _run(rig, lambda t: _ahead(1.2), 26.0, changes=changes)
    directions = _directions(run)
    assert directions[:3] == ["back"] * 3
    backed = run.distance[run.t < 14.0][-1]
    assert 1.75 <= backed <= 2.25
    # measured: 6.9 s from the change to the new band
    inside = (run.distance >= 1.75) & (run.distance <= 2.25) & (run.t >= 2.0)
    assert run.t[np.flatnonzero(inside)[0]] - 2.0 <= 7.5
    assert set(directions[3:]) == {"forward"}
    assert BAND[0] <= run.distance[-1] <= BAND[1]


@pytest.mark.parametrize("edge", [BAND[1], BAND[0]])
def test_no_oscillation_at_the_band_edge_with_tracker_jitter(edge: float) -> None:
    jitter = np.random.default_rng(11).normal(0.0, 0.01, size=round(120 * FPS) + 1)
    rig = _rig()
    run = _run(rig, lambda t: _ahead(edge + float(jitter[round(t * FPS)])), 120.0)
    assert len(run.decisions) <= 1  # one step inside at most, never a see-saw
    assert BAND[0] - 0.03 <= run.distance[-1] <= BAND[1] + 0.03


def test_a_band_narrower_than_a_step_does_not_ping_pong() -> None:
    # band 1.1..1.3, participant at 1.35: a whole 0.3 m step would land at 1.05, no better
    values = {"tolerance": 0.1}
    run = _run(_rig(values=values), _at(_ahead(1.2), _ahead(1.35), 1.0), 30.0)
    assert run.decisions == []
    # with partial steps allowed it takes one half step to the target
    run = _run(
        _rig(values=values, min_step_fraction=0.5), _at(_ahead(1.2), _ahead(1.35), 1.0), 30.0
    )
    assert _directions(run) == ["forward"]
    assert run.decisions[0].fields["scale"] == pytest.approx(0.5, abs=1e-6)
    assert run.distance[-1] == pytest.approx(1.2, abs=1e-6)


def test_a_participant_walking_back_and_forth_gives_no_oscillation() -> None:
    # the participant paces 0.1 m around the target: inside the band, never a step
    rig = _rig()
    run = _run(rig, lambda t: _ahead(1.2 + 0.1 * math.sin(t)), 60.0)
    assert run.decisions == []


# ---------------------------------------------------------------------- absent participant
def test_stale_participant_gives_no_steps() -> None:
    run = _run(_rig(), lambda t: _ahead(0.4), 10.0, present=lambda t: 0.0)
    assert run.decisions == []
    assert np.all(run.root == 0.0)


def test_never_fed_position_gives_no_steps() -> None:
    rig = _rig()
    for k in range(300):
        rig.present.feed(k / FPS, 1.0)
        pose = rig.prox.sample(k / FPS)
        assert np.all(pose.root_position == 0.0)
    assert rig.log.drain() == []
    assert rig.prox.distance_m is None


def test_a_step_that_plays_finishes_when_the_tracker_goes_stale() -> None:
    rig = _rig()
    run = _run(rig, lambda t: _ahead(0.8), 6.0, present=lambda t: 1.0 if t < 1.0 else 0.0)
    assert _directions(run) == ["back"]
    assert run.root[-1, 2] == pytest.approx(_clip_step("step_back")[2], abs=1e-9)


def test_presence_comes_back_and_the_character_adapts() -> None:
    run = _run(_rig(), lambda t: _ahead(0.6), 14.0, present=lambda t: float(t >= 5.0))
    assert run.decisions[0].t >= 5.6 - 1e-9
    assert BAND[0] <= run.distance[-1] <= BAND[1]


# ---------------------------------------------------------------------- root accumulation
def test_root_displacement_is_the_clips_own_rotated_into_the_heading() -> None:
    rig = _rig(start_heading_deg=90.0)  # facing +X
    run = _run(rig, _at((1.2, 1.6, 0.0), (1.65, 1.6, 0.0), 1.0), 6.0)
    assert _directions(run) == ["forward"]
    step = _clip_step("step_forward")
    expected = np.array([step[2], 0.0, -step[0]])  # the clip's +Z is the scene's +X here
    np.testing.assert_allclose(run.root[-1], expected, atol=1e-9)
    assert run.heading[-1] == pytest.approx(90.0)


def test_root_is_continuous_across_clip_boundaries() -> None:
    a = math.radians(70.0)

    def path(t: float) -> tuple[float, float, float]:
        if t < 1.0:
            return _ahead(1.2)
        if t < 8.0:
            return _ahead(0.5)
        return (2.0 * math.sin(a), 1.6, 2.0 * math.cos(a))

    rig = _rig()
    run = _run(rig, path, 25.0, fps=90.0)
    assert {"back", "turn_left"} <= set(_directions(run))
    step = np.linalg.norm(np.diff(run.root, axis=0), axis=1)
    turn = np.abs(np.diff(run.heading))
    # Ada's steps peak near 0.6 m/s and turns near 60 °/s: per 90 Hz frame
    assert step.max() < 0.01
    assert turn.max() < 1.5
    for d in run.decisions:  # no jump where a clip starts or ends
        for edge in (d.t, d.t + float(d.fields["duration_s"])):  # type: ignore[arg-type]
            k = int(np.searchsorted(run.t, edge - 1e-9))
            if 0 < k < run.t.size:
                assert np.linalg.norm(run.root[k] - run.root[k - 1]) < 0.002
                assert abs(run.heading[k] - run.heading[k - 1]) < 0.2


def test_joints_are_deltas_only_while_a_step_plays() -> None:
    rig = _rig()
    run = _run(rig, _at(_ahead(1.2), _ahead(0.8), 0.5), 4.0, fps=90.0, keep_poses=True)
    (decision,) = run.decisions
    start, end = decision.t, decision.t + 1.5
    legs = ("leftUpperLeg", "leftLowerLeg", "leftFoot", "rightUpperLeg")
    for t, pose in zip(run.t, run.poses, strict=True):
        if t < start - 1e-9 or t > end + 1e-9:
            assert pose.joints == frozenset()
        elif t < end - 1e-9:
            assert set(legs) <= pose.joints
    at_start = run.poses[int(np.searchsorted(run.t, start - 1e-9))]
    for j in legs:
        assert quat.angle(at_start.rotation(j), quat.IDENTITY) < 1e-6
    mid = run.poses[int(np.searchsorted(run.t, start + 0.4))]
    assert max(math.degrees(float(quat.angle(mid.rotation(j), quat.IDENTITY))) for j in legs) > 5
    rot = np.array([[p.rotation(j) for j in legs] for p in run.poses])
    per_frame = quat.angle(rot[1:].reshape(-1, 4), rot[:-1].reshape(-1, 4))
    assert math.degrees(float(per_frame.max())) < 5.0  # no pop into or out of the step


# ---------------------------------------------------------------------- feet (Ada's skeleton)
@functools.cache
def _skeleton():  # type: ignore[no-untyped-def]
    from woz_app.character.character_file import load_character

    return load_character(ADA).skeleton


def _feet_world(pose: Pose) -> np.ndarray:
    sk = _skeleton()
    g = sk.pose_globals(pose)
    out = []
    for name in ("leftFoot", "rightFoot"):
        local = g[sk.node(name)][:3, 3]
        q = np.asarray(pose.root_rotation)
        u, w = q[:3], q[3]
        t = 2.0 * np.cross(u, local)
        out.append(np.asarray(pose.root_position) + local + w * t + np.cross(u, t))
    return np.array(out)


def _planted_drift(feet: np.ndarray) -> float:
    """Largest horizontal drift (m) of a foot while the other one is lifted (> 5 mm)."""
    rest = feet[0, :, 1]
    worst = 0.0
    for f in (0, 1):
        lifted = feet[:, 1 - f, 1] > rest[1 - f] + 0.005
        start: int | None = None
        for k in range(len(feet)):
            if lifted[k]:
                start = k if start is None else start
                drift = np.linalg.norm(feet[k, f, [0, 2]] - feet[start, f, [0, 2]])
                worst = max(worst, float(drift))
            else:
                start = None
    return worst


def _feet_scenario(rig: Rig, below: Motion) -> tuple[Run, np.ndarray]:
    a = math.radians(50.0)

    def path(t: float) -> tuple[float, float, float]:
        if t < 1.0:
            return _ahead(1.2)
        if t < 8.0:
            return _ahead(0.6)
        return (1.2 * math.sin(a), 1.6, 1.2 * math.cos(a) - 0.5)

    run = _run(rig, path, 14.0, fps=90.0, motion=Add(rig.prox, below), keep_poses=True)
    return run, np.array([_feet_world(p) for p in run.poses])


def test_planted_foot_does_not_skate_over_the_clips_start_pose() -> None:
    rig = _rig()
    start_pose = SubMotion(Keyframes(_clip("step_back")), 0.0, 0.0)
    run, feet = _feet_scenario(rig, start_pose)
    assert _directions(run) == ["back", "back", "turn_left"]
    # measured 0.3 mm (the clips' own authoring precision; 1.8 mm with fade_s = 0.2)
    assert _planted_drift(feet) < 0.001
    assert feet[:, :, 1].min() > feet[0, 0, 1] - 0.002  # never through the floor
    # the feet really travelled with the root: two steps back, then a turn in place
    assert feet[-1, :, 2].mean() - feet[0, :, 2].mean() == pytest.approx(
        2 * _clip_step("step_back")[2], abs=0.03
    )


def test_planted_foot_does_not_skate_over_the_idle_loop() -> None:
    rig = _rig()
    run, feet = _feet_scenario(rig, Loop(Keyframes(load_clip_json(ADA / "clips/idle.clip.json"))))
    assert len(run.decisions) == 3
    assert _planted_drift(feet) < 0.005  # measured 2.8 mm: the idle sways the legs under it


# ---------------------------------------------------------------------- switch, restart, time
def test_switched_off_it_finishes_the_step_and_holds_where_it_stands() -> None:
    rig = _rig()
    changes = [(2.0, "enabled", 0.0)]
    run = _run(rig, _at(_ahead(1.2), _ahead(0.5), 1.0), 12.0, changes=changes)
    assert _directions(run) == ["back"]  # the step decided at 1.6 s finishes, no more
    held = run.root[-1]
    assert held[2] == pytest.approx(_clip_step("step_back")[2], abs=1e-9)
    assert np.all(run.root[run.t > 3.2] == held)  # never snaps back
    run = _run(rig, lambda t: _ahead(0.5), 6.0, changes=[(12.0, "enabled", 1.0)], start=12.0)
    assert run.decisions  # on again: it adapts from where it stood
    assert run.root[0, 2] == pytest.approx(held[2])


def test_restart_returns_to_the_start_pose() -> None:
    rig = _rig(start_position=(1.0, 0.0, -2.0), start_heading_deg=180.0)
    run = _run(rig, _at((1.0, 1.6, -3.2), (1.0, 1.6, -2.6), 1.0), 8.0)
    assert run.decisions and rig.prox.stepping is None
    assert not np.allclose(rig.prox.root_position, (1.0, 0.0, -2.0))
    rig.prox.restart()
    pose = rig.prox.sample(0.0)
    np.testing.assert_allclose(pose.root_position, (1.0, 0.0, -2.0))
    assert abs(_wrap_deg(_heading_deg(pose.root_rotation) - 180.0)) < 1e-9
    assert rig.prox.heading_deg == pytest.approx(180.0)


def test_earlier_times_are_clamped() -> None:
    rig = _rig()
    _run(rig, _at(_ahead(1.2), _ahead(0.6), 0.0), 1.0)  # a step starts at 0.6 s
    late = rig.prox.sample(1.2)
    early = rig.prox.sample(0.1)
    np.testing.assert_array_equal(early.root_position, late.root_position)


def test_same_inputs_give_the_same_steps() -> None:
    a = math.radians(120.0)

    def path(t: float) -> tuple[float, float, float]:
        return (2.4 * math.sin(a * t / 20), 1.6, 2.4 * math.cos(a * t / 20) + 0.1 * math.sin(t))

    first = _run(_rig(), path, 20.0)
    second = _run(_rig(), path, 20.0)
    assert [(d.t, d.fields) for d in first.decisions] == [(d.t, d.fields) for d in second.decisions]
    np.testing.assert_array_equal(first.root, second.root)
    assert len(first.decisions) >= 3


def test_missing_roles_are_never_taken() -> None:
    rig = _rig(roles=("step_back",))
    run = _run(rig, _at(_ahead(1.2), _ahead(2.5), 1.0), 6.0)
    assert run.decisions == []
    assert rig.prox.roles == ("step_back",)


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        ({"clips": {}}, "at least one clip"),
        ({"clips": {"jump": None}}, "unknown clip role"),
        ({"min_step_fraction": 0.0}, "min_step_fraction"),
        ({"min_turn_fraction": 1.5}, "min_turn_fraction"),
        ({"fade_s": -1.0}, "fade_s"),
        ({"start_position": (0.0, math.nan, 0.0)}, "start_position"),
        ({"values": {"target_distance": 9.0}}, "target_distance"),
    ],
)
def test_bad_constructor_arguments(options: dict[str, object], needle: str) -> None:
    clips = options.pop("clips", {"step_back": Keyframes(_clip("step_back"))})
    with pytest.raises(MotionError, match=needle):
        Proxemics(clips, **options)  # type: ignore[arg-type]


def test_a_clip_without_root_motion_is_refused() -> None:
    blink = Keyframes(load_clip_json(ADA / "clips" / "blink.clip.json"))
    with pytest.raises(MotionError, match="no root track"):
        Proxemics({"step_back": blink})


def test_parameters_and_kind() -> None:
    prox = _rig().prox
    assert prox.kind == "proxemics" and prox.label == "proxemics"
    assert set(prox.specs) == {
        "enabled",
        "target_distance",
        "tolerance",
        "turn_threshold_deg",
        "settle_s",
    }
    assert prox.parameter("target_distance") == 1.2
    assert prox.specs["target_distance"].units == "m"
    assert not prox.random_access and not prox.uses_rng


# ---------------------------------------------------------------------- XML
XML = """<Behaviour version="1" seed="3">
  <Keyframes name="idle" src="clips/idle.clip.json"/>
  <Add name="main">
    <Proxemics name="proxemics" {attrs}>
      <Keyframes src="clips/step_forward.clip.json"/>
      <Keyframes src="clips/step_back.clip.json"/>
      <Keyframes name="left" src="clips/turn_left.clip.json" role="turn_left"/>
      <Keyframes src="clips/turn_right.clip.json"/>
    </Proxemics>
    <Loop><Use name="idle"/></Loop>
  </Add>
</Behaviour>"""


def _find(motion: Motion) -> Proxemics:
    stack = [motion]
    while stack:
        m = stack.pop()
        if isinstance(m, Proxemics):
            return m
        stack.extend(m.children)
    raise AssertionError("no Proxemics in the tree")


def test_xml_builds_with_default_inputs_and_steps() -> None:
    log = DecisionLog()
    behaviour = parse_behaviour(XML.format(attrs='target_distance="1.5"'), ADA, tags=xml_tags(log))
    assert {PARTICIPANT_POSITION, PARTICIPANT_PRESENT} <= behaviour.inputs
    main = behaviour.main
    prox = _find(main)
    assert prox.roles == ROLES
    assert prox.parameter("target_distance") == 1.5
    assert prox.decisions is log
    for k in range(round(8 * FPS)):
        t = k / FPS
        behaviour.feed(PARTICIPANT_POSITION, t, (0.0, 1.6, 0.6))
        behaviour.feed(PARTICIPANT_PRESENT, t, 1.0)
        pose = main.sample(t)
    assert [d.fields["direction"] for d in log.drain()] == ["back"] * 3
    assert pose.root_position[2] == pytest.approx(3 * _clip_step("step_back")[2], abs=0.01)


def test_xml_without_presence_input_stands_still() -> None:
    log = DecisionLog()
    behaviour = parse_behaviour(XML.format(attrs=""), ADA, tags=xml_tags(log))
    main = behaviour.main
    for k in range(round(4 * FPS)):
        behaviour.feed(PARTICIPANT_POSITION, k / FPS, (0.0, 1.6, 0.4))
        main.sample(k / FPS)
    assert log.drain() == []


def test_xml_explicit_signals() -> None:
    log = DecisionLog()
    attrs = 'participant="0 1.6 3" present="1" start_heading_deg="0" settle_s="0"'
    behaviour = parse_behaviour(XML.format(attrs=attrs), ADA, tags=xml_tags(log))
    assert PARTICIPANT_POSITION not in behaviour.inputs
    main = behaviour.main
    for k in range(round(3 * FPS)):
        main.sample(k / FPS)
    assert [d.fields["direction"] for d in log.drain()] == ["forward", "forward"]


def _build(text: str) -> Motion:
    """Parse ``text`` with the tag and build its main motion."""
    return parse_behaviour(text, ADA, tags=xml_tags(DecisionLog())).main


@pytest.mark.parametrize(
    ("attrs", "needle"),
    [
        ('target_distance="9"', "target_distance"),
        ('tolerance="wide"', "tolerance"),
        ('settle_s="uniform(0, 1)"', "cannot be random"),
        ('enabled="2"', "enabled"),
        ('min_step_fraction="0"', "min_step_fraction"),
        ('start_position="1 2"', "start_position"),
        ('colour="red"', "unknown attribute"),
    ],
)
def test_xml_rejects_bad_attributes(attrs: str, needle: str) -> None:
    with pytest.raises(BehaviourError, match=needle):
        _build(XML.format(attrs=attrs))


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ('role="turn_left"', 'role="turn_around"', "not one of"),
        ('role="turn_left"', 'role="step_back"', "two clips for the role step_back"),
        (' role="turn_left"', "", "cannot tell which step"),
    ],
)
def test_xml_rejects_bad_roles(old: str, new: str, needle: str) -> None:
    text = XML.format(attrs="").replace(old, new)
    with pytest.raises(BehaviourError, match=needle):
        _build(text)


def test_xml_needs_a_clip() -> None:
    text = '<Behaviour version="1"><Proxemics name="main"/></Behaviour>'
    with pytest.raises(BehaviourError, match="Proxemics"):
        _build(text)
