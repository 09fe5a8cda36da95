"""The living character's runtime: inputs fed, decisions and changes logged, streams written."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.control.automatic_fakes import Probe, fake_tags
from woz_app.behaviour.automatic import (
    CHARACTER_HEADING,
    CHARACTER_ROOT,
    CHARACTER_SPEAKING,
    PARTICIPANT_POSITION,
    PARTICIPANT_POSTURE_SHIFT,
    PARTICIPANT_PRESENT,
    PARTICIPANT_SPEAKING,
    DecisionLog,
    ParameterError,
)
from woz_app.control import DeskInputError, heading_deg
from woz_app.control.input_samples import MicReading, TrackerSample
from woz_app.control.living_character import (
    LivingCharacter,
    listened_events,
    root_heading_deg,
)
from woz_app.motion import Choice, Keyframes, MotionGraph, Pose, Zero, parse_behaviour, quat
from woz_app.session import SessionFileError, Source

XML = """<?xml version="1.0" encoding="utf-8"?>
<Behaviour version="1" seed="3">
  <Add name="main">
    <Probe/>
    <FakeProxemics/>
    <Choice default="still">
      <Zero name="still" duration="1"/><Zero name="wave" duration="1"/>
    </Choice>
    <FSM>
      <State name="upright"><Zero duration="1"/></State>
      <State name="lean"><Zero duration="1"/></State>
      <Transition from="upright" to="lean" on="lean_in"/>
      <Transition from="*" to="upright" on="sit_back"/>
    </FSM>
    <Loop>
      <RandomChoice>
        <Zero name="pick_a" duration="1"/><Zero name="pick_b" duration="2"/>
      </RandomChoice>
    </Loop>
  </Add>
</Behaviour>
"""

Logged = tuple[str, dict, Source, float]


class Rig:
    """A behaviour with a probe, the runtime around it, and what it logged."""

    def __init__(self, *, decide_at=(), stale_after_s=0.5, detector=None, xml=XML) -> None:
        self.decisions = DecisionLog()
        probes: list[Probe] = []
        self.behaviour = parse_behaviour(
            xml, tags=fake_tags(self.decisions, probes=probes, decide_at=decide_at)
        )
        self.probe = probes[-1] if probes else None
        self.log: list[Logged] = []
        self.living = LivingCharacter(
            self.behaviour,
            self.decisions,
            log=lambda kind, fields, source, t: self.log.append((kind, dict(fields), source, t)),
            stale_after_s=stale_after_s,
            posture_detector=detector,
        )

    def frame(self, t: float) -> Pose:
        self.living.tick(t)
        pose = self.living.motion.sample(t)
        self.living.after_sample(t, pose)
        return pose

    def events(self, kind: str) -> list[Logged]:
        return [e for e in self.log if e[0] == kind]


# ------------------------------------------------------------------------------ inputs


def test_every_input_is_fed_at_the_tick_and_read_by_the_behaviour() -> None:
    rig = Rig()
    living = rig.living
    rig.frame(0.0)
    assert rig.probe.at(0.0) == {
        PARTICIPANT_POSITION: (0.0, 0.0, 0.0),  # the input's default: no sample yet
        PARTICIPANT_PRESENT: 0.0,
        PARTICIPANT_SPEAKING: 0.0,
        PARTICIPANT_POSTURE_SHIFT: 0.0,
        CHARACTER_SPEAKING: 0.0,
        CHARACTER_ROOT: (0.0, 0.0, 0.0),
        CHARACTER_HEADING: 0.0,
    }
    living.add_tracker_samples(
        [TrackerSample(0.9, (0.1, 1.6, 2.0)), TrackerSample(1.0, (0.2, 1.6, 1.5))]
    )
    living.set_participant_speaking(0.95, True)
    living.set_character_speaking(0.97, True)
    living.note_posture_shift(0.98)
    rig.frame(1.0)
    seen = rig.probe.at(1.0)
    assert seen[PARTICIPANT_POSITION] == (0.2, 1.6, 1.5)  # the newest sample
    assert seen[PARTICIPANT_PRESENT] == 1.0
    assert seen[PARTICIPANT_SPEAKING] == 1.0
    assert seen[CHARACTER_SPEAKING] == 1.0
    assert seen[PARTICIPANT_POSTURE_SHIFT] == 1.0
    assert living.participant_position == (0.2, 1.6, 1.5)
    assert living.inputs == frozenset(seen)


@pytest.mark.parametrize(
    ("tick_t", "present"),
    [
        (1.0, True),
        (1.3, True),
        (1.5, True),  # exactly stale_after_s old: still fresh
        (1.5001, False),
        (4.0, False),
    ],
)
def test_the_participant_is_absent_once_the_newest_sample_is_stale(tick_t, present) -> None:
    rig = Rig(stale_after_s=0.5)
    rig.living.add_tracker_samples([TrackerSample(1.0, (0.0, 1.6, 1.2))])
    rig.frame(tick_t)
    assert rig.living.participant_present is present
    assert rig.probe.at(tick_t)[PARTICIPANT_PRESENT] == (1.0 if present else 0.0)
    # the position is held while stale
    assert rig.probe.at(tick_t)[PARTICIPANT_POSITION] == (0.0, 1.6, 1.2)


def test_no_tracker_sample_ever_means_absent() -> None:
    rig = Rig()
    for t in (0.0, 0.5, 5.0):
        rig.frame(t)
        assert rig.probe.at(t)[PARTICIPANT_PRESENT] == 0.0
    assert rig.living.participant_position is None


def test_an_older_sample_does_not_replace_the_newest() -> None:
    rig = Rig()
    rig.living.add_tracker_samples([TrackerSample(2.0, (1.0, 1.6, 1.0))])
    rig.living.add_tracker_samples([TrackerSample(1.0, (9.0, 1.6, 9.0))])
    rig.frame(2.1)
    assert rig.probe.at(2.1)[PARTICIPANT_POSITION] == (1.0, 1.6, 1.0)
    assert rig.living.participant_present


def test_the_character_root_and_heading_come_from_the_previous_pose() -> None:
    rig = Rig()
    pose = Pose.from_channels(
        root_position=(1.0, 0.0, 2.0), root_rotation=quat.from_euler((0.0, 90.0, 0.0))
    )
    rig.living.tick(0.0)
    rig.living.after_sample(0.0, pose)
    rig.frame(0.1)
    seen = rig.probe.at(0.1)
    assert seen[CHARACTER_ROOT] == pytest.approx((1.0, 0.0, 2.0))
    assert seen[CHARACTER_HEADING] == pytest.approx(heading_deg(pose))
    assert abs(seen[CHARACTER_HEADING]) == pytest.approx(90.0)


@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
def test_the_fast_heading_is_the_character_state_heading(q) -> None:
    if sum(x * x for x in q) < 1e-3:
        return
    pose = Pose.from_channels(root_rotation=np.asarray(q))
    difference = (root_heading_deg(pose) - heading_deg(pose) + 180.0) % 360.0 - 180.0
    assert abs(difference) < 1e-6


def test_only_the_inputs_the_file_reads_are_fed() -> None:
    xml = '<Behaviour version="1"><Loop name="main"><Zero duration="1"/></Loop></Behaviour>'
    behaviour = parse_behaviour(xml)
    living = LivingCharacter(behaviour, DecisionLog())
    living.add_tracker_samples([TrackerSample(0.0, (0.0, 1.6, 1.0))])
    living.tick(0.0)
    assert living.inputs == frozenset()
    assert living.behaviours == {}
    assert living.parameters() == []


# ------------------------------------------------------------------------------ the log


def test_decisions_are_logged_at_their_own_times_with_json_fields() -> None:
    rig = Rig(decide_at=[0.5, 0.52, 3.0])
    for k in range(0, 40):
        rig.frame(k * 0.1)
    blinks = rig.events("blink")
    assert [(e[2], e[3]) for e in blinks] == [
        (Source.AUTO, 0.5),
        (Source.AUTO, 0.52),
        (Source.AUTO, 3.0),
    ]
    # tuples become lists; the reserved names t/type/source are left out
    assert blinks[0][1] == {"double": False, "cause": "random", "where": [1.0, 2.0]}
    assert len(rig.decisions) == 0


def test_decisions_nobody_drained_are_reported_once() -> None:
    decisions = DecisionLog(capacity=2)
    log: list[Logged] = []
    probes: list[Probe] = []
    behaviour = parse_behaviour(
        XML, tags=fake_tags(decisions, probes=probes, decide_at=[0.1, 0.2, 0.3, 0.4])
    )
    living = LivingCharacter(behaviour, decisions, log=lambda *e: log.append(e))
    behaviour.main.sample(1.0)  # four decisions, nobody drains
    living.after_sample(1.0, Pose.neutral())
    living.after_sample(1.1, Pose.neutral())
    kinds = [e[0] for e in log]
    assert kinds == ["blink", "blink", "warning"]
    assert "2 behaviour decisions were not logged" in log[2][1]["message"]


def test_participant_speaking_is_logged_on_changes_only() -> None:
    rig = Rig()
    readings = [
        MicReading(0.00, -60.0, False, False, -60.0),
        MicReading(0.02, -20.0, True, True, -60.0),
        MicReading(0.04, -21.0, True, True, -60.0),
        MicReading(0.06, -60.0, False, False, -60.0),
    ]
    rig.living.add_mic_readings(readings)
    rig.living.set_participant_speaking(0.07, False)
    rig.living.set_participant_speaking(0.5, True)
    assert [(e[1], e[2], e[3]) for e in rig.events("participant_speaking")] == [
        ({"speaking": True}, Source.INPUT, 0.02),
        ({"speaking": False}, Source.INPUT, 0.06),
        ({"speaking": True}, Source.INPUT, 0.5),
    ]


class EveryThird:
    """A posture-shift detector that fires on every third sample."""

    def __init__(self) -> None:
        self.n = 0

    def update(self, sample: TrackerSample) -> bool:
        self.n += 1
        return self.n % 3 == 0


def test_detected_posture_shifts_are_counted_logged_and_fed() -> None:
    rig = Rig(detector=EveryThird())
    rig.living.add_tracker_samples(TrackerSample(0.1 * k, (0.0, 1.6, 1.0)) for k in range(1, 8))
    assert [(e[1], e[2], e[3]) for e in rig.events("participant_posture_shift")] == [
        ({"count": 1}, Source.INPUT, pytest.approx(0.3)),
        ({"count": 2}, Source.INPUT, pytest.approx(0.6)),
    ]
    rig.frame(0.7)
    assert rig.probe.at(0.7)[PARTICIPANT_POSTURE_SHIFT] == 2.0


def test_the_character_speaks_while_any_utterance_is_heard() -> None:
    living = Rig().living
    steps = [
        ("utterance_trigger", False),
        ("utterance_start", True),
        ("utterance_start", True),  # the next one starts before the first one's fade ended
        ("utterance_end", True),
        ("expression", True),
        ("utterance_end", False),
        ("utterance_end", False),  # an unmatched end never goes below silent
        ("utterance_start", True),
    ]
    for k, (kind, speaking) in enumerate(steps):
        living.note_utterance_event(kind, float(k))
        assert living.character_speaking is speaking, (k, kind)


# ------------------------------------------------------------------------------ parameters


def test_parameters_are_listed_per_behaviour_enabled_first() -> None:
    rig = Rig()
    params = rig.living.parameters()
    assert [(p.name, p.behaviour, p.value) for p in params] == [
        ("probe.enabled", "probe", 1.0),
        ("probe.gain", "probe", 1.0),
        ("proxemics.enabled", "proxemics", 1.0),
        ("proxemics.target_distance", "proxemics", 1.2),
    ]
    assert params[3].spec.units == "m"
    assert list(rig.living.behaviours) == ["probe", "proxemics"]


def test_set_parameter_applies_and_logs_at_the_given_or_last_tick_time() -> None:
    rig = Rig()
    rig.frame(2.0)
    rig.living.set_parameter("proxemics.target_distance", 2.0, t=2.5)
    rig.living.set_parameter("probe.gain", 1, Source.AUTO)
    assert rig.living.behaviours["proxemics"].parameter("target_distance") == 2.0
    assert rig.probe.parameter("gain") == 1.0
    assert [(e[1], e[2], e[3]) for e in rig.events("parameter")] == [
        ({"name": "proxemics.target_distance", "value": 2.0}, Source.OPERATOR, 2.5),
        ({"name": "probe.gain", "value": 1.0}, Source.AUTO, 2.0),
    ]
    rig.living.set_parameter("probe.enabled", 0)
    assert not rig.probe.enabled


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        (
            "proxemics.target",
            1.0,
            "unknown parameter 'proxemics.target'; known parameters: probe.enabled, probe.gain, "
            "proxemics.enabled, proxemics.target_distance",
        ),
        ("gaze.enabled", 1.0, "unknown parameter 'gaze.enabled'; known parameters: probe.enabled"),
        ("target_distance", 1.0, "unknown parameter 'target_distance'"),
        ("probe.", 1.0, "unknown parameter 'probe.'"),
        (
            "proxemics.target_distance",
            9.0,
            "proxemics.target_distance must be between 0.3 and 5 m, got 9.0",
        ),
        ("probe.gain", -0.1, "probe.gain must be between 0 and 2, got -0.1"),
        ("probe.gain", math.nan, "probe.gain must be between 0 and 2"),
        ("probe.gain", "1", "probe.gain must be a number, got '1'"),
        ("probe.gain", True, "probe.gain must be a number, got True"),
    ],
)
def test_bad_parameters_raise_and_change_nothing(name, value, message) -> None:
    rig = Rig()
    with pytest.raises(ParameterError) as info:
        rig.living.set_parameter(name, value)
    assert str(info.value).startswith(message)
    assert rig.events("parameter") == []
    assert rig.probe.parameter("gain") == 1.0


def test_a_parameter_reaches_every_behaviour_of_that_name() -> None:
    xml = XML.replace("<Probe/>", '<Probe/><Probe gain="0.5"/>')
    rig = Rig(xml=xml)
    probes = [b for b in rig.living.motion.walk() if isinstance(b, Probe)]
    assert len(probes) == 2
    rig.living.set_parameter("probe.gain", 1.5)
    assert [p.parameter("gain") for p in probes] == [1.5, 1.5]
    assert [p.name for p in rig.living.parameters()].count("probe.gain") == 1


# ------------------------------------------------------------------------------ events


def test_the_events_of_choices_fsms_and_random_choices_are_listed() -> None:
    rig = Rig()
    assert rig.living.events == ("lean_in", "pick_a", "pick_b", "sit_back", "still", "wave")


def _clips(*names: str) -> list[Keyframes]:
    q0, q1 = quat.from_euler((0, 0, 0)), quat.from_euler((0, 30, 0))
    return [
        Keyframes.from_keys(rotations={"head": [(0.0, q0), (1.0, q1)]}, name=name) for name in names
    ]


def test_motion_graph_clip_names_are_events() -> None:
    graph = MotionGraph(_clips("walk", "turn"), transitions=[])
    assert listened_events(graph) == ("turn", "walk")
    inner = MotionGraph([*_clips("sway"), Zero(1.0)], transitions=[])
    tree = Choice([Zero(name="rest"), MotionGraph(_clips("a"), transitions=[], name="g")])
    assert listened_events(inner) == ("sway",)  # an unnamed clip is no event
    assert listened_events(tree) == ("a", "g", "rest")


def test_send_reaches_the_tree_and_is_logged() -> None:
    rig = Rig()
    rig.frame(0.0)
    choice = next(n for n in rig.living.motion.walk() if isinstance(n, Choice))
    rig.living.send("wave", t=0.05)
    rig.living.send("lean_in", source=Source.AUTO)
    rig.frame(0.1)
    assert choice.current == "wave"
    assert [(e[1], e[2], e[3]) for e in rig.events("event")] == [
        ({"name": "wave"}, Source.OPERATOR, 0.05),
        ({"name": "lean_in"}, Source.AUTO, 0.0),
    ]
    with pytest.raises(
        DeskInputError, match=r"does not listen for 'nope' \(events: lean_in, pick_a"
    ):
        rig.living.send("nope")
    assert len(rig.events("event")) == 2


# ------------------------------------------------------------------------------ streams


def test_streams_are_written_in_session_time_and_flushed_by_tick(tmp_path: Path) -> None:
    rig = Rig()
    living = rig.living
    living.add_tracker_samples([TrackerSample(5.0, (9.0, 9.0, 9.0))])  # before: not recorded
    living.start_recording(tmp_path, desk_time_at_start=10.0)
    assert living.recording
    living.add_tracker_samples(
        [
            TrackerSample(10.25, (0.0, 1.6, 1.5)),
            TrackerSample(10.5, (0.1, 1.6, 1.4), (0.0, 0.0, 0.0, 1.0)),
        ]
    )
    living.add_mic_readings([MicReading(10.5, -30.5, True, False, -58.0)])
    living.tick(10.5)  # the first tick flushes
    tracker = (tmp_path / "tracker.tsv").read_text().splitlines()
    assert tracker == [
        "t\tx\ty\tz\tqx\tqy\tqz\tqw",
        "0.25\t0.0\t1.6\t1.5\t\t\t\t",
        "0.5\t0.1\t1.6\t1.4\t0.0\t0.0\t0.0\t1.0",
    ]
    assert (tmp_path / "mic.tsv").read_text().splitlines() == [
        "t\tlevel_db\tvoice\tspeaking\tnoise_floor_db",
        "0.5\t-30.5\t1\t0\t-58.0",
    ]
    living.add_tracker_samples([TrackerSample(10.75, (0.2, 1.6, 1.3))])
    living.tick(10.9)  # 0.4 s after the last flush: not yet
    assert len((tmp_path / "tracker.tsv").read_text().splitlines()) == 3
    living.tick(11.0)
    assert len((tmp_path / "tracker.tsv").read_text().splitlines()) == 4
    living.add_tracker_samples([TrackerSample(11.1, (0.3, 1.6, 1.2))])
    living.stop_recording()
    assert not living.recording
    living.add_tracker_samples([TrackerSample(12.0, (0.4, 1.6, 1.1))])  # after: not recorded
    lines = (tmp_path / "tracker.tsv").read_text().splitlines()
    assert [line.split("\t")[0] for line in lines[1:]] == [
        "0.25",
        "0.5",
        "0.75",
        "1.0999999999999996",
    ]
    assert living.stream_failures == []


def test_recording_refuses_to_overwrite_a_session_stream(tmp_path: Path) -> None:
    (tmp_path / "mic.tsv").write_text("precious\n")
    living = Rig().living
    with pytest.raises(SessionFileError, match=r"mic\.tsv"):
        living.start_recording(tmp_path, 0.0)
    assert not living.recording
    assert (tmp_path / "mic.tsv").read_text() == "precious\n"


def test_it_needs_a_behaviour_or_a_motion_and_a_positive_stale_time() -> None:
    with pytest.raises(ValueError, match="a behaviour or a motion"):
        LivingCharacter(None, DecisionLog())
    with pytest.raises(ValueError, match="stale_after_s"):
        LivingCharacter(None, DecisionLog(), motion=Zero(), stale_after_s=0.0)
    living = LivingCharacter(None, DecisionLog(), motion=Zero())
    living.tick(0.0)  # no behaviour: nothing to feed
    assert living.events == ()
