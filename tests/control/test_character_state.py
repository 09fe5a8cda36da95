from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from woz_app.control import CharacterStateSampler, character_state, gaze_direction, heading_deg
from woz_app.motion import Pose


def about(axis, deg):
    h = math.radians(deg) / 2
    a = np.asarray(axis, dtype=float)
    return [*(a * math.sin(h)), math.cos(h)]


Y, X = (0, 1, 0), (1, 0, 0)


@pytest.mark.parametrize(
    ("pose", "heading", "gaze"),
    [
        (Pose.neutral(), 0.0, [0, 0, 1]),
        (Pose.from_channels(root_rotation=about(Y, 90)), 90.0, [1, 0, 0]),
        (Pose.from_channels(root_rotation=about(Y, -90)), -90.0, [-1, 0, 0]),
        (Pose.from_channels(root_rotation=about(Y, 180)), 180.0, [0, 0, -1]),
        # +10° about X nods the head down: the face's +Z turns towards −Y
        (
            Pose.from_channels(rotations={"head": about(X, 10)}),
            0.0,
            [0, -math.sin(math.radians(10)), math.cos(math.radians(10))],
        ),
        # head and eyes add up: 30° (neck) + 20° (eyes) to the character's left (+X)
        (
            Pose.from_channels(
                rotations={"neck": about(Y, 30), "leftEye": about(Y, 20), "rightEye": about(Y, 20)}
            ),
            0.0,
            [math.sin(math.radians(50)), 0, math.cos(math.radians(50))],
        ),
        # root heading and head turn compose
        (
            Pose.from_channels(root_rotation=about(Y, 90), rotations={"head": about(Y, 45)}),
            90.0,
            [math.sin(math.radians(135)), 0, math.cos(math.radians(135))],
        ),
    ],
)
def test_heading_and_gaze_table(pose, heading, gaze):
    assert heading_deg(pose) == pytest.approx(heading, abs=1e-9) or abs(heading) == 180
    np.testing.assert_allclose(gaze_direction(pose), gaze, atol=1e-9)


def test_character_state_event_fields():
    pose = Pose.from_channels(root_position=[0.5, 0, 1.0], root_rotation=about(Y, 30))
    event = character_state(2.0, pose)
    assert event.type == "character_state" and event.source.value == "auto" and event.t == 2.0
    f = event.fields
    assert f["root"] == [0.5, 0.0, 1.0] and f["heading_deg"] == pytest.approx(30.0)
    assert f["facing"] == pytest.approx([0.5, 0.0, math.cos(math.radians(30))], abs=1e-4)
    assert np.linalg.norm(f["gaze"]) == pytest.approx(1.0, abs=1e-3)


@given(st.floats(-179, 179), st.floats(-60, 60))
def test_gaze_is_a_unit_vector(yaw, pitch):
    pose = Pose.from_channels(root_rotation=about(Y, yaw), rotations={"head": about(X, pitch)})
    assert np.linalg.norm(gaze_direction(pose)) == pytest.approx(1.0)


def test_sampler_emits_at_10_hz_whatever_the_frame_rate():
    sampler = CharacterStateSampler(0.1)
    pose = Pose.neutral()
    times = [i / 90.0 for i in range(90 * 2)]
    emitted = [t for t in times if sampler.sample(t, pose) is not None]
    assert len(emitted) == 20
    gaps = [b - a for a, b in itertools.pairwise(emitted)]
    assert max(gaps) <= 0.1 + 1 / 90 + 1e-9  # at least 10 Hz, on the 0.1 s grid
    # a stall emits once, not a burst
    assert sampler.sample(5.0, pose) is not None
    assert sampler.sample(5.01, pose) is None
    with pytest.raises(ValueError):
        CharacterStateSampler(0)
