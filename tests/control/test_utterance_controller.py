"""The utterance controller: queue and interrupt modes, stop, panic, free text, and the log."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from tests.control.utterance_fakes import FakePort, FakeSound, FakeSpeech, make_track
from woz_app.behaviour import PANIC_FADE_S, Expression, Gesture, UtteranceLayer, VisemeMap, WordMark
from woz_app.control import (
    PROBLEM_REPEAT_S,
    DeskInputError,
    DeskStateError,
    HeardClock,
    PlayMode,
    UtteranceController,
    UtteranceCue,
    idle_motion,
)
from woz_app.errors import WozError
from woz_app.motion import Keyframes
from woz_app.motion.quat import from_euler

FPS = 90.0
FRAME = 1.0 / FPS


def _wave():
    q0, q1 = from_euler((0, 0, 0)), from_euler((0, 0, 70))
    return Keyframes.from_keys(
        rotations={"rightUpperArm": [(0.0, q0), (0.4, q1), (0.8, q0)]}, name="wave"
    ).clip


HELLO = UtteranceCue(
    "hello",
    "Hello there",
    "Greeting",
    "F1",
    FakeSound(1.0, "hello"),
    make_track(1.0, [("Hello", 0.1, 0.4), ("there", 0.5, 0.9)]),
    gestures=(Gesture("wave", WordMark(word="there")), Gesture("wave", 0.0)),
    expression=Expression("happy", 0.6, 0.2, 0.3),
)
BYE = UtteranceCue(
    "bye", "Bye", "Closing", "F2", FakeSound(0.6), make_track(0.6, [("Bye", 0.1, 0.5)])
)
OKAY = UtteranceCue("okay", "Okay", "Backchannel", None, FakeSound(0.4), make_track(0.4))
BROKEN = UtteranceCue("broken", "No audio", problems=("audio: audio/broken.wav does not exist",))
ODD = UtteranceCue(
    "odd", "Odd", sound=FakeSound(0.3), track=make_track(0.3), gestures=(Gesture("nope", 0.1),)
)


@dataclass
class Rig:
    port: FakePort
    speech: FakeSpeech
    layer: UtteranceLayer
    ctl: UtteranceController
    log: list[tuple[str, dict, float | None]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    panics: list[bool] = field(default_factory=list)
    t: float = 0.0

    def run(self, seconds: float) -> None:
        """Frames at 90 Hz: the audio moves on, the controller ticks, the motion is sampled."""
        for _ in range(round(seconds * FPS)):
            self.t += FRAME
            self.port.advance(self.t)
            self.ctl.tick(self.t)
            self.layer.sample(self.t)

    def events(self, kind: str | None = None) -> list[tuple[str, dict, float | None]]:
        return [e for e in self.log if kind is None or e[0] == kind]

    def kinds(self) -> list[str]:
        return [e[0] for e in self.log]


@pytest.fixture
def rig() -> Rig:
    port, speech = FakePort(), FakeSpeech()
    layer = UtteranceLayer(
        idle_motion(),
        VisemeMap.for_morphs(["aa", "ih", "ou", "ee", "oh"]),
        morphs=["happy"],
        clips=[_wave()],
    )
    r = Rig(port, speech, layer, None)  # type: ignore[arg-type]
    r.ctl = UtteranceController(
        port,
        layer,
        lambda kind, fields, t: r.log.append((kind, fields, t)),
        clips={"wave": _wave()},
        speech=speech,
        warn=r.warnings.append,
        on_panic=lambda: r.panics.append(True),
        max_queue=3,
    )
    r.ctl.set_cues([HELLO, BYE, OKAY, BROKEN, ODD])
    return r


def test_a_press_plays_the_utterance_and_logs_every_step_at_its_time(rig):
    rig.run(0.1)
    t_press = rig.t
    rig.ctl.trigger("hello", t=t_press)
    assert rig.kinds() == ["utterance_trigger"]
    _, fields, t = rig.log[0]
    assert t == t_press
    assert fields == {
        "id": "hello",
        "text": "Hello there",
        "category": "Greeting",
        "mode": "interrupt",
        "queued": False,
    }
    rig.run(1.5)
    onset = t_press + rig.port.latency_s
    start = rig.events("utterance_start")[0]
    assert start[2] == pytest.approx(onset)  # the first sample heard, not the frame
    assert start[1]["latency_ms"] == pytest.approx(20.0)
    assert start[1]["audio_s"] == 1.0
    expression = rig.events("expression")[0]
    assert expression[1] == {
        "name": "happy",
        "weight": 0.6,
        "attack": 0.2,
        "release": 0.3,
        "utterance": "hello",
    }
    assert expression[2] == pytest.approx(onset)
    gestures = rig.events("gesture")
    assert [(g[1]["clip"], g[1]["utterance"]) for g in gestures] == [("wave", "hello")] * 2
    assert sorted(g[2] for g in gestures) == pytest.approx([onset, onset + 0.5])  # word:there
    end = rig.events("utterance_end")[0]
    assert end[1] == {"id": "hello", "reason": "finished", "played_s": 1.0}
    assert end[2] == pytest.approx(onset + 1.0)
    assert rig.kinds().index("utterance_end") > rig.kinds().index("utterance_start")
    assert rig.ctl.now_playing is None and rig.layer.playing is None  # released by now


def test_the_lips_are_sampled_at_the_audio_clock(rig):
    rig.ctl.trigger("hello", t=0.0)
    rig.run(0.3)  # onset 0.02: audio time 0.28, inside "Hello" (aa)
    pose = rig.layer.sample(rig.t)
    assert pose.weight("aa") == pytest.approx(1.0)
    playing = rig.ctl.now_playing
    assert playing is not None and playing.id == "hello"
    assert playing.heard_s == pytest.approx(rig.t - 0.02)
    assert 0.2 < playing.progress < 0.3


def test_interrupt_mode_a_new_press_fades_the_playing_one_out(rig):
    rig.ctl.trigger("hello", t=0.0)
    rig.run(0.4)
    rig.ctl.trigger("bye", t=rig.t)
    interrupt = rig.events("utterance_interrupt")[0]
    assert interrupt[1]["id"] == "hello" and interrupt[1]["by"] == "bye"
    assert interrupt[1]["played_s"] == pytest.approx(rig.t - 0.02, abs=1e-3)
    assert rig.ctl.now_playing.id == "bye"
    rig.run(1.0)
    ends = {e[1]["id"]: e[1] for e in rig.events("utterance_end")}
    assert ends["hello"]["reason"] == "interrupted"
    assert ends["bye"]["reason"] == "finished"
    # the word-mark gesture of "hello" (at 0.52 s) never started, so it is not logged
    assert [g[1]["utterance"] for g in rig.events("gesture")] == ["hello"]


def test_queue_mode_plays_one_after_the_other(rig):
    rig.ctl.set_mode(PlayMode.QUEUE)
    rig.ctl.trigger("bye", t=0.0)
    rig.ctl.trigger("okay", t=0.0)
    rig.ctl.trigger("hello", t=0.0)
    assert [q.id for q in rig.ctl.queue] == ["okay", "hello"]
    assert [e[1]["queued"] for e in rig.events("utterance_trigger")] == [False, True, True]
    rig.run(3.0)
    starts = [(e[1]["id"], e[2]) for e in rig.events("utterance_start")]
    ends = {e[1]["id"]: e[2] for e in rig.events("utterance_end")}
    assert [s[0] for s in starts] == ["bye", "okay", "hello"]
    assert starts[1][1] >= ends["bye"]  # no overlap: the next starts after the end is heard
    assert starts[1][1] - ends["bye"] < 2 * FRAME + rig.port.latency_s
    assert not rig.events("utterance_interrupt") and rig.ctl.queue == ()


def test_a_full_queue_disables_the_buttons_and_says_why(rig):
    rig.ctl.set_mode("queue")
    for _ in range(4):
        rig.ctl.trigger("okay")
    assert len(rig.ctl.queue) == 3
    assert rig.ctl.unavailable("bye") == "the queue is full (3 waiting)"
    with pytest.raises(DeskStateError, match="queue is full"):
        rig.ctl.trigger("bye")
    rig.ctl.set_mode(PlayMode.INTERRUPT)
    assert rig.ctl.unavailable("bye") == ""


def test_stop_fades_the_playing_one_and_drops_the_queue(rig):
    rig.ctl.set_mode(PlayMode.QUEUE)
    rig.ctl.trigger("hello", t=0.0)
    rig.ctl.trigger("bye", t=0.0)
    rig.run(0.3)
    rig.ctl.stop(t=rig.t)
    by = {e[1]["id"]: e[1] for e in rig.events("utterance_interrupt")}
    assert by["hello"]["by"] == "stop" and not by["hello"]["queued"]
    assert by["bye"] == {"id": "bye", "by": "stop", "played_s": 0.0, "queued": True}
    rig.run(0.5)
    assert rig.events("utterance_end")[0][1]["reason"] == "interrupted"
    assert rig.events("utterance_end")[0][2] == pytest.approx(0.3 + rig.port.fade_s, abs=FRAME)
    assert [e[1]["id"] for e in rig.events("utterance_start")] == ["hello"]
    assert rig.layer.playing is None and rig.ctl.queue == ()


def test_panic_silences_everything_at_once(rig):
    rig.ctl.set_mode(PlayMode.QUEUE)
    rig.ctl.trigger("hello", t=0.0)
    rig.ctl.say("and then some", t=0.0)
    rig.run(0.3)
    rig.ctl.panic(t=rig.t)
    assert rig.port.panics == 1 and rig.panics == [True]
    assert rig.speech.cancelled == [1]
    assert rig.layer.fading or rig.layer.playing is None
    rig.run(PANIC_FADE_S + 2 * FRAME)
    end = rig.events("utterance_end")[0]
    assert end[1]["reason"] == "panic" and end[2] == pytest.approx(0.3, abs=FRAME)
    assert {e[1]["by"] for e in rig.events("utterance_interrupt")} == {"panic"}
    assert not rig.layer.fading and rig.layer.playing is None


@pytest.mark.parametrize(
    ("cue", "reason"),
    [
        ("broken", "audio: audio/broken.wav does not exist"),
        ("missing", "there is no utterance 'missing'"),
    ],
)
def test_a_disabled_button_says_why_and_refuses(rig, cue, reason):
    assert rig.ctl.unavailable(cue) == reason
    with pytest.raises(DeskInputError, match="cannot play"):
        rig.ctl.trigger(cue)
    assert rig.log == []


def test_a_gesture_the_character_lacks_is_left_out_with_a_warning(rig):
    assert any("no clip 'nope'" in w for w in rig.warnings)
    rig.ctl.trigger("odd", t=0.0)
    rig.run(0.5)
    assert rig.events("gesture") == [] and rig.events("utterance_end")


def test_free_text_is_synthesized_then_spoken_with_its_own_lips(rig):
    said = rig.ctl.say("  Nice   to meet you ", t=0.0)
    assert said == "say-1"
    assert rig.speech.requests == {1: "Nice to meet you"}
    trigger = rig.events("utterance_trigger")[0]
    assert trigger[1]["text"] == "Nice to meet you" and trigger[1]["free_text"] is True
    rig.run(0.2)
    assert rig.events("utterance_start") == [] and [q.ready for q in rig.ctl.queue] == [False]
    rig.speech.finish(1, duration_s=0.8)
    rig.run(0.1)  # started at the next frame: audio time ≈ 0.07, inside "Nice" (aa)
    assert rig.ctl.now_playing.id == "say-1" and rig.ctl.now_playing.free_text
    assert 0.0 < rig.ctl.now_playing.heard_s < 0.16
    assert rig.layer.sample(rig.t).weight("aa") == pytest.approx(1.0)
    rig.run(1.0)
    start = rig.events("utterance_start")[0]
    assert start[1]["free_text"] and start[1]["text"] == "Nice to meet you"
    assert start[1]["latency_ms"] > 200  # press → heard includes the synthesis
    assert rig.events("utterance_end")[0][1]["reason"] == "finished"


def test_a_press_supersedes_a_sentence_still_being_synthesized(rig):
    rig.ctl.say("wait for me", t=0.0)
    rig.run(0.05)
    rig.ctl.trigger("bye", t=rig.t)
    assert rig.speech.cancelled == [1]
    interrupt = rig.events("utterance_interrupt")[0][1]
    assert interrupt == {"id": "say-1", "by": "bye", "played_s": 0.0, "queued": True}
    rig.speech.finish(1)
    rig.run(1.0)
    assert [e[1]["id"] for e in rig.events("utterance_start")] == ["bye"]


def test_in_interrupt_mode_the_sentence_cuts_in_when_it_is_ready(rig):
    rig.ctl.trigger("hello", t=0.0)
    rig.run(0.2)
    rig.ctl.say("sorry to interrupt", t=rig.t)
    rig.run(0.2)
    assert rig.ctl.now_playing.id == "hello"  # it keeps talking while the voice is made
    rig.speech.finish(1)
    rig.run(0.05)
    assert rig.ctl.now_playing.id == "say-1"
    assert rig.events("utterance_interrupt")[0][1]["by"] == "say-1"


def test_failed_synthesis_and_missing_voices_are_reported(rig):
    rig.ctl.say("hello", t=0.0)
    rig.speech.finish(1, error="festival: no answer in time")
    rig.run(0.1)
    assert any("could not be synthesized: festival: no answer" in w for w in rig.warnings)
    assert rig.events("utterance_interrupt")[0][1]["by"] == "synthesis_failed"
    with pytest.raises(DeskInputError, match="Type something"):
        rig.ctl.say("   ")
    rig.speech.unavailable = "the voice is starting"
    assert rig.ctl.say_unavailable() == "the voice is starting"
    with pytest.raises(DeskStateError, match="the voice is starting"):
        rig.ctl.say("hello")
    no_voice = UtteranceController(rig.port, rig.layer, lambda *a: None)
    assert no_voice.say_unavailable() == "no speech synthesizer is available"


def test_a_sound_that_cannot_start_is_reported_not_raised(rig):
    rig.port.fail_next = WozError("all 16 audio voices are playing")
    rig.ctl.trigger("bye", t=0.0)
    assert any("could not play: all 16" in w for w in rig.warnings)
    assert rig.ctl.now_playing is None
    rig.port.problem("underflow: 3 buffers")
    rig.run(FRAME)
    assert "Audio: underflow: 3 buffers" in rig.warnings
    rig.port.problem("underflow: 4 buffers")  # the same kind, a second later: not again
    rig.run(1.0)
    rig.port.problem("the device was lost")
    rig.run(FRAME)
    rig.run(PROBLEM_REPEAT_S)
    rig.port.problem("underflow: 9 buffers")
    rig.run(FRAME)
    audio = [w for w in rig.warnings if w.startswith("Audio:")]
    assert audio == [
        "Audio: underflow: 3 buffers",
        "Audio: the device was lost",
        "Audio: underflow: 9 buffers",
    ]


def test_the_heard_clock_goes_on_after_the_sound_ends():
    port = FakePort(latency_s=0.0)
    handle = port.play(FakeSound(0.5))
    port.advance(0.0)
    clock = HeardClock(port, handle, 0.5)
    assert clock(0.0) == 0.0
    assert clock(0.25) == pytest.approx(0.25)
    assert clock(0.6) == pytest.approx(0.5)  # the engine holds a finished clip at its length
    assert clock(0.9) == pytest.approx(0.8)  # ... the utterance's time goes on
    late = HeardClock(port, 99, 1.0)
    assert late(0.3) is None


def test_many_missing_gestures_are_told_once_and_kept_per_button(rig):
    many = [
        UtteranceCue(f"u{k}", "x", sound=FakeSound(0.3), gestures=(Gesture("nope", 0.0),))
        for k in range(6)
    ]
    rig.warnings.clear()
    rig.ctl.set_cues(many)
    assert len(rig.warnings) == 1 and rig.warnings[0].startswith("6 utterances play without")
    assert rig.ctl.notes("u3") == (
        "utterance 'u3': the character has no clip 'nope'; the gesture is left out",
    )
    assert rig.ctl.notes("missing") == ()
