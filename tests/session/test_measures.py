"""The report's measures (woz_app.session.measures): hand-built logs → expected numbers.

Each table row is a small log written as a researcher would read it, and the numbers the
definitions in the module docstring (and the report's Definitions section) give for it,
worked out by hand.
"""

from __future__ import annotations

import doctest
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from woz_app.session import Event, Source
from woz_app.session import measures as m
from woz_app.session.measures import Geometry, Share, Span, Spread, Step

OP, A, IN, S = Source.OPERATOR, Source.AUTO, Source.INPUT, Source.SYSTEM


def ev(t: float, kind: str, source: Source = OP, **fields: object) -> Event:
    return Event(t, kind, source, fields)  # type: ignore[arg-type]


def speaking(t: float, on: bool) -> Event:
    return ev(t, "participant_speaking", IN, speaking=on)


def state(t: float, root=(0.0, 0.0, 0.0), heading=0.0, gaze=(0.0, 0.0, 1.0)) -> Event:
    return ev(t, "character_state", A, root=list(root), heading_deg=heading, gaze=list(gaze))


def test_the_module_examples_hold():
    assert doctest.testmod(m).failed == 0


# ------------------------------------------------------------------------------ lengths, rates

LENGTHS = [
    pytest.param([ev(1.0, "marker", text="a"), ev(9.0, "session_end", S)], 12.5, 12.5, id="json"),
    pytest.param([ev(1.0, "marker"), ev(9.0, "session_end", S)], None, 9.0, id="session-end"),
    pytest.param([ev(1.0, "marker"), ev(4.5, "blink", A)], None, 4.5, id="crash-latest-event"),
    pytest.param([], None, 0.0, id="empty-log"),
    pytest.param([ev(3.0, "session_end", S)], -1.0, 3.0, id="negative-json-ignored"),
    pytest.param([ev(3.0, "session_end", S)], True, 3.0, id="bool-is-not-a-number"),
    pytest.param([ev(3.0, "session_end", S)], "60", 3.0, id="text-is-not-a-number"),
]


@pytest.mark.parametrize(("events", "duration", "expected"), LENGTHS)
def test_session_length(events, duration, expected):
    assert m.session_length(events, duration) == expected


@pytest.mark.parametrize(
    ("count", "seconds", "expected"),
    [(2, 60.0, 2.0), (3, 30.0, 6.0), (0, 60.0, 0.0), (5, 0.0, None), (1, -2.0, None)],
)
def test_per_minute(count, seconds, expected):
    assert m.per_minute(count, seconds) == expected


def test_blinks_and_nods_are_picked_by_type_and_clip():
    log = [
        ev(3.0, "blink", A, double=True),
        ev(1.0, "blink", A),
        ev(2.0, "nod", A, cause="speech_pause"),
        ev(2.5, "gesture", OP, clip="nod_small"),
        ev(2.6, "gesture", OP, clip="Big_NOD"),
        ev(2.7, "gesture", OP, clip="wave"),
        ev(2.8, "gesture", OP),  # no clip
        ev(2.9, "expression", OP, name="nod"),  # not a gesture
    ]
    assert m.blink_times(log) == [1.0, 3.0]  # a double blink is one blink
    assert m.nod_times(log) == [2.0, 2.5, 2.6]


# ------------------------------------------------------------------------------ who speaks

SPEECH = [
    pytest.param(
        [speaking(1.0, True), speaking(2.5, False), speaking(4.0, True), speaking(5.0, False)],
        [Span(1.0, 2.5), Span(4.0, 5.0)],
        id="two-turns",
    ),
    pytest.param(
        [speaking(1.0, True), speaking(1.5, True), speaking(3.0, False), speaking(3.5, False)],
        [Span(1.0, 3.0)],
        id="repeats-ignored",
    ),
    pytest.param(
        [speaking(2.0, True), ev(6.0, "session_end", S)],
        [Span(2.0, 6.0, ended=False)],
        id="open-turn-lasts-to-session-end",
    ),
    pytest.param([speaking(2.0, False)], [], id="end-without-start"),
]


@pytest.mark.parametrize(("events", "expected"), SPEECH)
def test_participant_speech(events, expected):
    assert m.participant_speech(events) == expected


def test_character_speech_merges_an_interrupted_sound_with_its_successor():
    log = [
        ev(1.0, "utterance_start", id="a"),
        ev(1.5, "utterance_start", id="b"),
        ev(1.6, "utterance_end", id="a", reason="interrupted"),
        ev(3.0, "utterance_end", id="b", reason="finished"),
        ev(5.0, "utterance_start", id="c"),
        ev(8.0, "session_end", S),
    ]
    assert m.character_speech(log) == [Span(1.0, 3.0), Span(5.0, 8.0, ended=False)]
    assert m.total_length(m.character_speech(log)) == 5.0


# ------------------------------------------------------------------------------ reaction times

END = speaking  # readability in the table below


def trigger(t: float, source: Source = OP) -> Event:
    return ev(t, "utterance_trigger", source, id="x", queued=False)


REACTIONS = [
    pytest.param([END(1.0, True), END(2.0, False), trigger(2.75)], [0.75], id="answered"),
    pytest.param(
        [END(1.0, True), trigger(1.5), END(2.0, False), trigger(2.5), trigger(3.0)],
        [0.5],
        id="trigger-during-speech-ignored-first-after-counts",
    ),
    pytest.param(
        [END(1.0, True), END(2.0, False), END(3.0, True), END(4.0, False), trigger(5.0)],
        [1.0],
        id="unanswered-before-next-onset-gives-nothing",
    ),
    pytest.param(
        [END(1.0, True), END(2.0, False), trigger(2.5, A), trigger(3.0)],
        [1.0],
        id="automatic-trigger-ignored",
    ),
    pytest.param([END(1.0, True), trigger(2.0)], [], id="speech-never-ended"),
    pytest.param([END(1.0, True), END(2.0, False), trigger(2.0)], [0.0], id="same-instant"),
    pytest.param([trigger(1.0)], [], id="no-speech"),
]


@pytest.mark.parametrize(("events", "expected"), REACTIONS)
def test_reaction_times(events, expected):
    assert m.reaction_times(events) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        ([], None),
        ([0.4], Spread(1, 0.4, 0.4, 0.4)),
        ([3.0, 1.0], Spread(2, 2.0, 1.5, 2.5)),
        ([4.0, 1.0, 3.0, 2.0], Spread(4, 2.5, 1.75, 3.25)),  # R's quantile type 7
        ([1.0, 2.0, 3.0, 4.0, 100.0], Spread(5, 3.0, 2.0, 4.0)),
    ],
)
def test_spread_is_median_and_inclusive_quartiles(values, expected):
    assert m.spread(values) == expected


@given(st.lists(st.floats(0, 1e3), min_size=1, max_size=40))
def test_spread_orders_its_quartiles(values):
    s = m.spread(values)
    assert s is not None and s.n == len(values)
    assert min(values) <= s.q1 <= s.median <= s.q3 <= max(values) and s.iqr >= 0


# ------------------------------------------------------------------------------ geometry

HEAD = {"t": [0.0], "x": [0.0], "y": [1.6], "z": [2.0]}

GEOMETRY = [
    pytest.param(state(1.0), HEAD, (2.0, 0.0, 0.0), id="ahead-looked-at"),
    pytest.param(
        state(1.0),
        {"t": [0.0], "x": [2.0], "y": [1.6], "z": [2.0]},
        (math.sqrt(8), 45.0, None),
        id="front-left-45",
    ),
    pytest.param(
        state(1.0, heading=90.0, gaze=(1.0, 0.0, 0.0)),
        {"t": [0.0], "x": [3.0], "y": [1.6], "z": [0.0]},
        (3.0, 0.0, None),
        id="heading-90-faces-plus-x",
    ),
    pytest.param(
        state(1.0, root=(0.0, 0.0, 3.0)), HEAD, (1.0, 180.0, 180.0), id="participant-behind"
    ),
    pytest.param(state(1.0, gaze=(0.0, 1.0, 0.0)), HEAD, (2.0, 0.0, None), id="looking-up-90"),
    pytest.param(state(1.0), None, (None, None, None), id="no-tracker"),
    pytest.param(
        state(1.0),
        {"t": [2.0], "x": [0.0], "y": [1.6], "z": [2.0]},
        (None, None, None),
        id="before-first-sample",
    ),
    pytest.param(
        state(1.0),
        {"t": [0.5], "x": [None], "y": [None], "z": [None]},
        (None, None, None),
        id="sample-without-position",
    ),
]


@pytest.mark.parametrize(("event", "tracker", "expected"), GEOMETRY)
def test_geometry_at_one_state(event, tracker, expected):
    geo = m.geometry([event], tracker)
    assert geo.t == (1.0,)
    distance, facing, _ = expected
    got = (geo.distance_m[0], geo.facing_error_deg[0])
    assert got == (
        pytest.approx(distance) if distance is not None else None,
        pytest.approx(facing, abs=1e-9) if facing is not None else None,
    )
    if expected[2] is not None:
        assert geo.gaze_error_deg[0] == pytest.approx(expected[2], abs=1e-6)


def test_gaze_error_is_measured_from_the_eyes():
    # head at eye height 2 m ahead; gaze straight ahead from eyes 1.6 m up, 5 cm in front
    geo = m.geometry([state(0.0)], {"t": [0.0], "x": [0.0], "y": [1.6], "z": [2.0]})
    assert geo.gaze_error_deg[0] == pytest.approx(0.0, abs=1e-9)
    # looking 1 m right of the head at 1.95 m: atan(1 / 1.95)
    geo = m.geometry([state(0.0, gaze=(1.0, 0.0, 1.95))], HEAD)
    assert geo.gaze_error_deg[0] == pytest.approx(math.degrees(math.atan(1 / 1.95)))
    looking_up = m.geometry([state(0.0, gaze=(0.0, 1.0, 0.0))], HEAD).gaze_error_deg[0]
    assert looking_up == pytest.approx(90.0)


def test_geometry_uses_the_newest_sample_at_or_before_each_state():
    tracker = {"t": [0.0, 1.0, 2.0], "x": [0.0, 0.0, 0.0], "y": [1.6] * 3, "z": [1.0, 2.0, 3.0]}
    geo = m.geometry([state(0.5), state(1.0), state(1.9), state(5.0)], tracker)
    assert geo.distance_m == pytest.approx((1.0, 2.0, 2.0, 3.0))
    assert geo.known == 4


def test_geometry_skips_states_it_cannot_read():
    odd = [
        ev(0.0, "character_state", A, root="here", heading_deg=0.0),
        ev(0.1, "character_state", A, root=[0, 0, 0], heading_deg="north"),
        ev(0.2, "character_state", A, root=[0, 0], heading_deg=0.0),
        ev(0.3, "character_state", A, root=[0, 0, 0], heading_deg=0.0, gaze=[0, 0, 0]),
        ev(0.4, "character_state", A, root=[0, 0, 0], heading_deg=0.0, gaze=None),
    ]
    geo = m.geometry(odd, HEAD)
    assert geo.t == (0.3, 0.4)
    assert geo.distance_m == (2.0, 2.0) and geo.gaze_error_deg == (None, None)


# ------------------------------------------------------------------------------ mutual gaze


def test_mutual_gaze_share_counts_samples_below_the_threshold_inside_the_phase():
    geo = Geometry(
        t=(0.0, 1.0, 2.0, 3.0, 4.0, 5.0),
        distance_m=(1.0,) * 6,
        facing_error_deg=(0.0,) * 6,
        gaze_error_deg=(2.0, 9.9, 10.0, None, 30.0, 1.0),
    )
    assert m.mutual_gaze_share(geo, [Span(0.0, 4.0)]) == Share(2, 4)  # None left out
    assert m.mutual_gaze_share(geo, [Span(0.0, 4.0)], outside=[Span(0.5, 1.5)]) == Share(1, 3)
    assert m.mutual_gaze_share(geo, [Span(0.0, 5.0)], threshold_deg=31.0) == Share(5, 5)
    assert m.mutual_gaze_share(geo, []) == Share(0, 0)
    assert Share(0, 0).share is None and Share(1, 4).share == 0.25


def test_steps_hold_a_state_until_the_next_change():
    log = [
        ev(1.0, "gaze", A, target="participant"),
        ev(2.0, "gaze", A, target="participant"),  # a repeat extends the step
        ev(3.0, "gaze", A, target="away"),
        ev(4.0, "gaze", A),  # no target: skipped
        ev(5.0, "gaze", A, target="participant"),
    ]
    assert m.steps(log, "gaze", "target", 8.0) == [
        Step(1.0, 3.0, "participant"),
        Step(3.0, 5.0, "away"),
        Step(5.0, 8.0, "participant"),
    ]
    assert m.steps(log, "posture_shift", "posture", 8.0) == []


@given(
    st.lists(st.tuples(st.floats(0, 100), st.floats(0, 20)), max_size=12),
    st.lists(st.floats(-5, 130), max_size=30),
)
def test_cover_answers_as_inside_does(pairs, times):
    spans = [Span(a, a + d) for a, d in pairs]
    cover = m.Cover(spans)
    for t in times + [s.start for s in spans] + [s.end for s in spans]:
        assert (t in cover) == m.inside(t, spans)
