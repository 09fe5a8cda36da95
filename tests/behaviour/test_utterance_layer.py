"""The utterance layer: the behaviour goes on, the audio clock drives the lips, no pops."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from tests.behaviour.test_utterance_motion import ADA, CUES, HAPPY, _arm_swing
from woz_app.behaviour import (
    PANIC_FADE_S,
    MouthCue,
    TimedGesture,
    UtteranceLayer,
    utterance_layer,
)
from woz_app.motion import Keyframes, Loop, Pose
from woz_app.motion.quat import angle, from_euler

FPS = 90.0


def _breathing() -> Loop:
    """A behaviour: the chest sways, and a blink every second (blink 0 → 1 → 0)."""
    q0, q1 = from_euler((0.0, 0.0, 0.0)), from_euler((4.0, 0.0, 0.0))
    clip = Keyframes.from_keys(
        rotations={"chest": [(0.0, q0), (0.5, q1), (1.0, q0)]},
        weights={"blink": [(0.0, 0.0), (0.1, 1.0), (0.2, 0.0), (1.0, 0.0)]},
        interpolation="linear",
        duration=1.0,
        name="breathe",
    )
    return Loop(clip)


def _layer(**options) -> UtteranceLayer:
    return UtteranceLayer(
        _breathing(), ADA, morphs=["happy", "browsUp"], clips=[_arm_swing().clip], **options
    )


def _speech(layer: UtteranceLayer, gesture_at: float = 0.1, duration: float = 0.8):
    return layer.timeline(
        CUES,
        duration,
        gestures=[TimedGesture(_arm_swing(0.6).clip, gesture_at)],
        expression=HAPPY,
        name="papa",
    )


class AudioClock:
    """The audio time heard: ``None`` before ``onset``, then ``rate`` · (t − onset)."""

    def __init__(self, onset: float, rate: float = 1.0) -> None:
        self.onset = onset
        self.rate = rate
        self.calls: list[float] = []

    def __call__(self, t: float) -> float | None:
        self.calls.append(t)
        return None if t < self.onset else self.rate * (t - self.onset)


def _frames(layer: UtteranceLayer, start: float, stop: float) -> list[tuple[float, Pose]]:
    n = round((stop - start) * FPS)
    return [(start + k / FPS, layer.sample(start + k / FPS)) for k in range(n)]


def _step(a: Pose, b: Pose) -> tuple[float, float]:
    """Largest joint rotation (degrees) and morph weight change between two poses."""
    deg = float(np.degrees(np.max(angle(a.rotations, b.rotations))))
    return deg, float(np.max(np.abs(a.weights - b.weights)))


def test_without_an_utterance_the_layer_is_the_behaviour():
    layer = _layer()
    reference = _breathing()
    reference.set_layout(layer.layout)
    for t in np.arange(0.0, 2.0, 1 / FPS):
        a, b = layer.sample(float(t)), reference.sample(float(t))
        np.testing.assert_array_equal(a.rotations, b.rotations)
        np.testing.assert_array_equal(a.weights, b.weights)
    assert layer.playing is None and "docstring" not in utterance_layer.__doc__


def test_the_lips_follow_the_audio_clock_not_the_frames():
    layer = _layer()
    motion = _speech(layer)
    clock = AudioClock(onset=1.03, rate=1.0)
    layer.begin(motion, clock)
    assert layer.playing is motion
    for t, pose in _frames(layer, 1.0, 1.8):
        u = clock(t)
        expected = motion.apply(layer.base.sample(t), u) if u is not None else None
        if expected is None:
            assert pose.weight("aa") == 0.0 and pose.weight("happy") == 0.0
            continue
        for morph in (*ADA.morphs, "happy", "browsUp"):
            assert pose.weight(morph) == pytest.approx(expected.weight(morph), abs=1e-12)
    # a clock that runs slow (the device's crystal) slows the lips, not the other way round
    slow = _layer()
    slow_clock = AudioClock(onset=0.0, rate=0.5)
    slow.begin(_speech(slow), slow_clock, t=0.0)
    assert slow.sample(0.52).weight("aa") == pytest.approx(ADA.weights("aa")["aa"])  # u = 0.26
    assert slow.sample(0.76).weight("lipsClosed") == pytest.approx(1.0)  # u = 0.38: PP


def test_the_behaviour_goes_on_under_the_utterance():
    layer = _layer()
    layer.begin(_speech(layer), AudioClock(onset=0.0), t=0.0)
    reference = _breathing()
    reference.set_layout(layer.layout)
    for t, pose in _frames(layer, 0.0, 0.8):
        base = reference.sample(t)
        assert pose.weight("blink") == base.weight("blink")
        np.testing.assert_array_equal(pose.rotation("chest"), base.rotation("chest"))


def test_the_utterance_ends_by_itself_back_into_the_behaviour():
    layer = _layer()
    motion = _speech(layer)
    layer.begin(motion, AudioClock(onset=0.0), t=0.0)
    reference = _breathing()
    reference.set_layout(layer.layout)
    handed_back = None
    for k in range(round((motion.duration + 0.3) * FPS)):
        t = k / FPS
        pose = layer.sample(t)
        base = reference.sample(t)
        if layer.playing is None and handed_back is None:
            handed_back = t
        if handed_back is not None:  # from the end on it is the behaviour, exactly
            np.testing.assert_array_equal(pose.weights, base.weights)
            np.testing.assert_array_equal(pose.rotations, base.rotations)
        elif t > 0.2:
            deg, dw = _step(pose, base)
            last = (deg, dw)
    assert handed_back == pytest.approx(motion.duration, abs=1.5 / FPS)
    assert last[0] < 1e-6 and last[1] < 0.005  # the last frame before it is all but the base


@pytest.mark.parametrize("fade_s", [0.2, PANIC_FADE_S])
def test_an_interrupt_returns_mouth_gesture_and_face_smoothly_to_rest(fade_s):
    layer = _layer()
    motion = _speech(layer, gesture_at=0.0, duration=0.8)
    layer.begin(motion, AudioClock(onset=0.0), t=0.0)
    before = _frames(layer, 0.0, 0.3)  # mid-gesture, mouth open on "aa", happy rising
    cut = 0.3
    layer.interrupt(fade_s=fade_s)
    after = _frames(layer, cut, cut + fade_s + 0.1)
    assert layer.playing is None
    joint_steps = [_step(a, b)[0] for (_, a), (_, b) in itertools.pairwise(before)]
    # the step across the interrupt is no larger than the motion's own steps (no pop) ...
    deg, _ = _step(before[-1][1], after[0][1])
    assert deg <= max(joint_steps) * 1.5 + 1e-9
    # ... and the return is spread over the fade: no frame moves the arm more than 1.5 the
    # average needed, nor a weight more than the smoothstep's steepest slope allows
    arm_before = float(
        np.degrees(
            angle(
                before[-1][1].rotation("rightUpperArm"),
                layer.base.sample(cut).rotation("rightUpperArm"),
            )
        )
    )
    per_frame = max(
        float(np.degrees(angle(a.rotation("rightUpperArm"), b.rotation("rightUpperArm"))))
        for (_, a), (_, b) in itertools.pairwise(after)
    )
    assert per_frame <= 1.5 * arm_before / (fade_s * FPS) * 1.6 + 1e-9
    for morph in ("aa", "happy"):
        steps = [
            abs(a.weight(morph) - b.weight(morph)) for (_, a), (_, b) in itertools.pairwise(after)
        ]
        assert max(steps) <= 1.5 / (fade_s * FPS) * 1.2 + 0.02
    t_end, rest = after[-1]
    base = layer.base.sample(t_end)
    np.testing.assert_allclose(rest.rotations, base.rotations, atol=1e-12)
    np.testing.assert_allclose(rest.weights, base.weights, atol=1e-12)
    # a blink during the fade is the behaviour's own, not damped
    for t, pose in after:
        assert pose.weight("blink") == layer.base.sample(t).weight("blink")


def test_a_new_utterance_cross_fades_from_the_one_it_replaces():
    layer = _layer()
    first = _speech(layer, gesture_at=0.0)
    layer.begin(first, AudioClock(onset=0.0), t=0.0)
    before = _frames(layer, 0.0, 0.3)
    second = layer.timeline([MouthCue("oh", 0.0, 1.0)], 1.0, name="oh")
    layer.begin(second, AudioClock(onset=0.33))
    after = _frames(layer, 0.3, 0.9)
    assert layer.playing is second
    w_steps = [abs(a.weight("oh") - b.weight("oh")) for (_, a), (_, b) in itertools.pairwise(after)]
    assert max(w_steps) < 0.2
    assert after[-1][1].weight("oh") == pytest.approx(1.0)
    assert after[-1][1].weight("happy") == pytest.approx(0.0, abs=1e-12)  # the first's face is gone
    deg, _ = _step(before[-1][1], after[0][1])
    assert deg < 5.0


def test_sampling_twice_at_one_time_gives_one_pose_and_time_never_goes_back():
    layer = _layer()
    layer.begin(_speech(layer), AudioClock(onset=0.0), t=0.0)
    a = layer.sample(0.25)
    b = layer.sample(0.25)
    np.testing.assert_array_equal(a.weights, b.weights)
    c = layer.sample(0.1)  # earlier: clamped to 0.25
    np.testing.assert_array_equal(a.weights, c.weights)


def test_bad_requests_are_refused():
    layer = _layer()
    other = UtteranceLayer(_breathing(), ADA).timeline(CUES, 0.8)
    with pytest.raises(ValueError, match="layout"):
        layer.begin(other, AudioClock(0.0))
    with pytest.raises(ValueError, match="fade"):
        layer.interrupt(fade_s=0.0)
    with pytest.raises(ValueError, match="channels"):
        layer.timeline((), 1.0, expression=HAPPY.__class__("angryEyes"))
    assert math.isinf(layer.duration)
