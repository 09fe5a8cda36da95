"""ClipLayer and ClipPlayer: operator clips over the behaviour, without Qt or GL."""

from __future__ import annotations

import itertools
import math
import shutil
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest

from woz_app.control import (
    ClipLayer,
    ClipPlayer,
    DeskConfig,
    DeskController,
    DeskInputError,
    SessionForm,
    behaviour_path,
    idle_motion,
    load_character_motion,
)
from woz_app.motion import ClipData, Keyframes, Pose, Zero
from woz_app.motion.quat import from_euler
from woz_app.session import ManualClock, load_session

REPO = Path(__file__).resolve().parents[2]
ADA = REPO / "characters" / "ada"
FPS = 90.0


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    dot = abs(float(np.dot(a, b)))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))


def _raise_arm(duration: float = 1.0, angle: float = 80.0) -> ClipData:
    """rightUpperArm held at ``angle`` about Z for ``duration`` s, and ``happy`` at 1.

    It starts far from the base pose, so only the cross-fade keeps the start from popping.
    """
    q1 = from_euler((0.0, 0.0, angle))
    return Keyframes.from_keys(
        rotations={"rightUpperArm": [(0.0, q1), (duration, q1)]},
        weights={"happy": [(0.0, 1.0), (duration, 1.0)]},
        duration=duration,
        name="raise",
    ).clip


def _base() -> Keyframes:
    """A 'behaviour' keying head and rightUpperArm at small angles, looping forever."""
    return Keyframes.from_keys(
        rotations={
            "head": [(0.0, from_euler((0.0, 10.0, 0.0))), (1.0, from_euler((0.0, 10.0, 0.0)))],
            "rightUpperArm": [(0.0, from_euler((0.0, 0.0, 5.0))), (1.0, from_euler((0, 0, 5)))],
        }
    )


def _run(layer: ClipLayer, t0: float, t1: float) -> list[tuple[float, Pose]]:
    n = round((t1 - t0) * FPS)
    return [(t0 + i / FPS, layer.sample(t0 + i / FPS)) for i in range(n + 1)]


def _max_step_deg(frames: list[tuple[float, Pose]], joint: str) -> float:
    rots = [p.rotation(joint) for _, p in frames]
    return max(_angle_deg(a, b) for a, b in itertools.pairwise(rots))


def test_without_a_clip_the_layer_returns_the_base_pose():
    base = idle_motion()
    layer = ClipLayer(idle_motion())
    for t in (0.0, 0.5, 3.2):
        got, want = layer.sample(t), base.sample(t)
        for joint in want.joints:
            np.testing.assert_allclose(got.rotation(joint), want.rotation(joint), atol=1e-12)
    assert layer.playing is None and not layer.fading


def test_a_clip_overrides_its_channels_and_the_base_fills_the_rest():
    layer = ClipLayer(_base(), blend=0.2)
    layer.sample(0.0)
    layer.play(_raise_arm(2.0), t=1.0)
    pose = layer.sample(1.5)  # past the fade-in
    assert _angle_deg(pose.rotation("rightUpperArm"), from_euler((0, 0, 80.0))) < 1e-6
    assert _angle_deg(pose.rotation("head"), from_euler((0, 10.0, 0))) < 1e-6  # base
    assert pose.weight("happy") == pytest.approx(1.0)
    assert layer.playing == "raise"


def test_play_and_the_end_of_a_one_shot_fade_without_popping():
    layer = ClipLayer(_base(), blend=0.3)
    _run(layer, 0.0, 1.0)
    layer.play(_raise_arm(1.0))  # at the next frame
    frames = _run(layer, 1.0 + 1 / FPS, 3.0)
    # fade in over 0.3 s (of a 1 s clip), hold, then fade back over 0.3 s after its end
    assert _max_step_deg(frames, "rightUpperArm") < 75.0 * 3.0 / (0.3 * FPS)
    by_t = dict(frames)
    arm = {t: _angle_deg(p.rotation("rightUpperArm"), from_euler((0, 0, 5.0))) for t, p in frames}
    assert arm[min(arm)] < 1.0  # starts at the base pose
    mid = min(by_t, key=lambda t: abs(t - 1.6))
    assert arm[mid] == pytest.approx(75.0, abs=1e-6)  # fully the clip
    assert arm[max(arm)] < 1e-6  # back to the base after end + fade
    assert layer.playing is None


def test_stop_fades_back_and_listeners_hear_only_natural_ends():
    ended: list[str] = []
    layer = ClipLayer(_base(), blend=0.25)
    layer.add_end_listener(ended.append)
    layer.sample(0.0)
    layer.play(_raise_arm(5.0), t=0.0)
    _run(layer, 0.0, 1.0)
    layer.stop()
    frames = _run(layer, 1.0 + 1 / FPS, 2.0)
    assert layer.playing is None
    assert _max_step_deg(frames, "rightUpperArm") < 75.0 * 3.0 / (0.25 * FPS)
    assert _angle_deg(frames[-1][1].rotation("rightUpperArm"), from_euler((0, 0, 5.0))) < 1e-6
    assert ended == []
    layer.play(_raise_arm(0.5), t=2.0)
    _run(layer, 2.0, 3.0)
    assert ended == ["raise"]


def test_a_looping_clip_wraps_smoothly_until_stopped():
    wave = Keyframes.from_keys(
        rotations={
            "rightUpperArm": [
                (0.0, from_euler((0, 0, 0.0))),
                (0.5, from_euler((0, 0, 60.0))),
                (1.0, from_euler((0, 0, 30.0))),
            ]
        },
        name="wave",
    ).clip
    layer = ClipLayer(Zero(), blend=0.2)
    layer.play(wave, loop=True, t=0.0)
    frames = _run(layer, 0.0, 3.5)
    assert layer.playing == "wave" and layer.looping
    # a hard wrap would jump 30° in one frame; the faded wrap moves at most a few degrees
    assert _max_step_deg(frames, "rightUpperArm") < 6.0
    layer.set_loop(False)
    _run(layer, 3.5, 5.0)
    assert layer.playing is None


def test_a_new_clip_replaces_the_playing_one_with_a_fade():
    layer = ClipLayer(_base(), blend=0.3)
    layer.play(_raise_arm(3.0, 80.0), t=0.0)
    _run(layer, 0.0, 1.0)
    other = ClipData(
        name="other",
        rotations=_raise_arm(3.0, -40.0).rotations,
        weights={},
        duration=3.0,
    )
    layer.play(other)
    frames = _run(layer, 1.0 + 1 / FPS, 2.0)
    assert layer.playing == "other"
    assert _max_step_deg(frames, "rightUpperArm") < 120.0 * 3.0 / (0.3 * FPS)
    assert _angle_deg(frames[-1][1].rotation("rightUpperArm"), from_euler((0, 0, -40.0))) < 1e-6


def test_a_clip_with_channels_outside_the_base_layout_grows_the_layout():
    clip = Keyframes.from_keys(
        rotations={"Bone.001": [(0.0, from_euler((30.0, 0, 0))), (1.0, from_euler((30, 0, 0)))]},
        name="own",
    ).clip
    layer = ClipLayer(idle_motion(), blend=0.1)
    layer.sample(0.0)
    layer.play(clip, t=0.5)
    pose = layer.sample(0.8)
    assert "Bone.001" in pose.joints
    assert _angle_deg(pose.rotation("Bone.001"), from_euler((30.0, 0, 0))) < 1e-6
    assert "head" in pose.joints  # the base still runs
    # a clip with yet another new channel during a fade in progress
    other = Keyframes.from_keys(
        rotations={"Bone.002": [(0.0, from_euler((0, 20.0, 0))), (1.0, from_euler((0, 20, 0)))]},
        name="other",
    ).clip
    layer.play(_raise_arm(1.0), t=1.0)
    layer.play(other, t=1.03)
    frames = _run(layer, 1.03, 1.5)
    assert _angle_deg(frames[-1][1].rotation("Bone.002"), from_euler((0, 20.0, 0))) < 1e-6
    assert _max_step_deg(frames, "Bone.002") < 20.0 * 3.0 / (0.1 * FPS)


def _step(distance: float = 0.3, turn_deg: float = 0.0) -> ClipData:
    return Keyframes.from_keys(
        root_position=[(0.0, (0.0, 0.0, 0.0)), (1.0, (0.0, 0.0, distance))],
        root_rotation=[(0.0, from_euler((0, 0, 0))), (1.0, from_euler((0, turn_deg, 0)))],
        rotations={"hips": [(0.0, from_euler((0, 0, 0))), (1.0, from_euler((0, 0, 0)))]},
        interpolation="linear",
        name="step",
    ).clip


def _standing_base() -> Keyframes:
    """A base that defines the root at the origin (like Ada's idle) and the head."""
    q = from_euler((0.0, 10.0, 0.0))
    return Keyframes.from_keys(
        rotations={"head": [(0.0, q), (1.0, q)]},
        root_position=[(0.0, (0.0, 0.0, 0.0)), (1.0, (0.0, 0.0, 0.0))],
        root_rotation=[(0.0, from_euler((0, 0, 0))), (1.0, from_euler((0, 0, 0)))],
    )


def test_a_step_leaves_the_character_where_it_ends_without_sliding_back():
    layer = ClipLayer(_standing_base(), blend=0.2)
    layer.play(_step(0.3), t=0.0)
    frames = _run(layer, 0.0, 2.0)
    z = [p.root_position[2] for _, p in frames]
    assert z[0] == pytest.approx(0.0, abs=1e-9)
    assert z[-1] == pytest.approx(0.3, abs=1e-6)  # stays forward after the fade back
    after = [v for (t, _), v in zip(frames, z, strict=True) if t >= 1.0]
    # never slides back; the fade carries the step's speed on for a moment (velocity-continuous)
    assert min(after) >= 0.3 - 1e-6 and max(after) < 0.3 + 0.02
    steps = [abs(b - a) for a, b in itertools.pairwise(z)]
    assert max(steps) < 0.3 / FPS * 2.0  # no jump of the root
    layer.play(_step(0.3), t=2.0)  # a second step starts from there
    frames = _run(layer, 2.0, 4.0)
    assert frames[-1][1].root_position[2] == pytest.approx(0.6, abs=1e-6)


def test_a_turn_keeps_its_heading_and_the_next_step_goes_that_way():
    layer = ClipLayer(_standing_base(), blend=0.2)
    layer.play(_step(0.0, 90.0), t=0.0)
    _run(layer, 0.0, 2.0)
    heading = layer.sample(2.0).root_rotation
    assert _angle_deg(heading, from_euler((0, 90.0, 0))) < 1e-6
    layer.play(_step(0.5), t=2.0)
    end = _run(layer, 2.0, 4.0)[-1][1]
    np.testing.assert_allclose(end.root_position, [0.5, 0.0, 0.0], atol=1e-6)  # +Z turned to +X
    offset_p, _ = layer.root_offset
    np.testing.assert_allclose(offset_p, [0.5, 0.0, 0.0], atol=1e-6)


# ---------------------------------------------------------------------- ClipPlayer
@pytest.fixture
def desk(tmp_path):
    clock = ManualClock()
    controller = DeskController(
        DeskConfig(tmp_path / "sessions"), clock, lambda: datetime(2026, 12, 13, 15, 0)
    )
    yield controller, clock
    controller.shutdown()


def test_the_player_lists_plays_loops_stops_and_logs_gestures(desk):
    controller, clock = desk
    layer = ClipLayer(_base(), blend=0.1)
    player = ClipPlayer(
        layer, {"raise": _raise_arm(1.0), "wave": _raise_arm(2.0)}, controller.log_gesture
    )
    changes: list[str | None] = []
    player.add_listener(lambda: changes.append(player.playing))
    assert [c.name for c in player.clips] == ["raise", "wave"]
    assert player.clips[1].duration_s == pytest.approx(2.0)
    assert "2.00 s" in player.clips[1].label
    with pytest.raises(DeskInputError, match="Choose a clip"):
        player.play("")
    with pytest.raises(DeskInputError, match="no clip named"):
        player.play("dance")
    player.play("raise")  # no session: plays, nothing logged
    assert player.playing == "raise" and player.can_stop
    controller.start_session(SessionForm(participant="P1"))
    clock.advance(1.5)
    player.set_loop(True)
    player.play("wave", t=0.1)
    assert player.playing == "wave" and layer.looping
    assert layer.sample(0.5).rotation("rightUpperArm") is not None
    player.stop(t=0.6)
    assert player.playing is None and not player.can_stop
    player.stop()  # nothing to stop: no error
    folder = controller.stop_session()
    gestures = load_session(folder).log.of_type("gesture")
    assert [(g.fields["clip"], g.source.value, g.t) for g in gestures] == [
        ("wave", "operator", 1.5)
    ]
    assert changes[:2] == ["raise", "raise"] and changes[-1] is None


def test_a_one_shot_end_reaches_the_player_listeners():
    layer = ClipLayer(Zero(), blend=0.1)
    player = ClipPlayer(layer, {"raise": _raise_arm(0.5)})
    seen: list[str | None] = []
    player.add_listener(lambda: seen.append(player.playing))
    player.play("raise", t=0.0)
    _run(layer, 0.0, 1.0)
    assert seen[-1] is None and player.playing is None


# ---------------------------------------------------------------------- character motion
def test_the_bundled_behaviour_loads_with_fitted_loaders():
    from woz_app.character.character_file import load_character

    character = load_character(ADA)
    path = behaviour_path(character, ADA)
    assert path == ADA / "behaviour.xml"
    messages: list[str] = []
    motion = load_character_motion(path, character, messages.append)
    assert messages == []
    assert math.isinf(motion.duration)
    assert motion.sample(1.0).joints  # the idle clip keys the body


def test_a_bvh_clip_in_a_behaviour_is_fitted_to_the_character(tmp_path, testdata):
    from woz_app.character.character_file import load_character

    character = load_character(ADA)
    shutil.copy(testdata / "bvh" / "01_01.bvh", tmp_path / "walk.bvh")  # inside its folder
    xml = tmp_path / "behaviour.xml"
    xml.write_text(
        '<Behaviour version="1"><Loop name="main"><Keyframes src="walk.bvh"/></Loop></Behaviour>'
    )
    messages: list[str] = []
    motion = load_character_motion(xml, character, messages.append)
    assert messages == []
    assert {"hips", "leftUpperLeg"} <= motion.sample(0.5).joints


def test_a_broken_behaviour_is_reported_and_the_idle_motion_runs(tmp_path):
    xml = tmp_path / "behaviour.xml"
    xml.write_text('<Behaviour version="1"><Keyframes name="main" src="nope.bvh"/></Behaviour>')
    messages: list[str] = []
    motion = load_character_motion(xml, None, messages.append)
    assert len(messages) == 1 and "cannot be loaded" in messages[0]
    assert motion.name == "idle"
    assert behaviour_path(None, tmp_path) == xml
    assert behaviour_path(None, None) is None
