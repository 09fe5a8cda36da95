"""DeskLiving (no Qt): the devices' samples reach the runtime each tick, participant speech is
logged when the voice started (not when the detector knew), and sessions start the streams."""

from __future__ import annotations

from woz_app.behaviour import DecisionLog, parse_behaviour
from woz_app.control.input_samples import MicReading, SourceHealth, TrackerSample
from woz_app.control.living_character import LivingCharacter
from woz_app.devices.speech_detector import SpeakingChange
from woz_app.gui.desk_living import DeskLiving

BEHAVIOUR = (
    '<Behaviour version="1"><Add name="main"><Nod name="nod"/><Gaze name="gaze"/></Add></Behaviour>'
)


class FakeMic:
    def __init__(self) -> None:
        self.readings: list[MicReading] = []
        self.changes: list[SpeakingChange] = []
        self.speaking = False
        self.last_reading = None

    def drain(self) -> list[MicReading]:
        out, self.readings = self.readings, []
        return out

    def drain_changes(self) -> list[SpeakingChange]:
        out, self.changes = self.changes, []
        return out

    def health(self) -> SourceHealth:
        return SourceHealth("fake microphone", "microphone", running=True, stale=False)


class FakeTracker:
    def __init__(self) -> None:
        self.samples: list[TrackerSample] = []

    def drain(self) -> list[TrackerSample]:
        out, self.samples = self.samples, []
        return out

    def health(self) -> SourceHealth:
        return SourceHealth("fake tracker", "tracker", running=True, stale=False)


def _living():
    events: list[tuple[str, dict, float]] = []
    decisions = DecisionLog()
    behaviour = parse_behaviour(BEHAVIOUR, decisions=decisions)
    runtime = LivingCharacter(
        behaviour,
        decisions,
        log=lambda kind, fields, source, t: events.append((kind, dict(fields), t)),
    )
    mic, tracker = FakeMic(), FakeTracker()
    living = DeskLiving(runtime, tracker, mic, now=lambda: 0.0, character_speaking=lambda: False)  # type: ignore[arg-type]
    return living, mic, tracker, events


def test_speech_is_logged_at_the_voice_onset_with_the_detection_delay():
    living, mic, _, events = _living()
    living.tick(0.0)
    mic.readings = [
        MicReading(1.0, -20.0, True, False, -60.0),
        MicReading(1.25, -20.0, True, True, -60.0),
    ]
    mic.changes = [SpeakingChange(True, 1.05, 1.25)]
    living.tick(1.3)
    speaking = [e for e in events if e[0] == "participant_speaking"]
    assert speaking == [("participant_speaking", {"speaking": True, "delay_s": 0.2}, 1.05)]
    assert living.runtime.participant_speaking
    mic.changes = [SpeakingChange(False, 2.0, 2.5)]
    living.tick(2.6)
    assert [e[1]["speaking"] for e in events if e[0] == "participant_speaking"] == [True, False]
    assert events[-1][2] == 2.0


def test_the_simulated_switch_and_the_microphone_both_count():
    living, mic, _, events = _living()
    living.set_simulated_speaking(True)
    living.tick(0.5)
    assert living.runtime.participant_speaking
    mic.changes = [SpeakingChange(True, 0.6, 0.8)]  # the mic too: no second onset logged
    living.tick(0.9)
    living.set_simulated_speaking(False)
    living.tick(1.0)  # the mic still hears speech
    assert living.runtime.participant_speaking
    mic.changes = [SpeakingChange(False, 1.2, 1.7)]
    living.tick(1.8)
    assert not living.runtime.participant_speaking
    assert [e[1]["speaking"] for e in events if e[0] == "participant_speaking"] == [True, False]


def test_tracker_samples_reach_the_runtime_and_sources_report_health():
    living, _, tracker, _ = _living()
    tracker.samples = [TrackerSample(0.1, (0.0, 1.6, 1.2))]
    living.tick(0.2)
    assert living.runtime.participant_position == (0.0, 1.6, 1.2)
    assert living.runtime.participant_present
    assert [h.name for h in living.sources()] == ["fake tracker", "fake microphone"]
    living.tick(1.0)  # no sample for 0.8 s: stale
    assert not living.runtime.participant_present
