"""Fakes of the audio output and the synthesizer for the utterance controller's tests.

:class:`FakePort` models an audio engine whose clock the test sets: a sound played at ``t`` is
heard from ``t + latency_s``; it ends at its length, or ``fade_s`` after an interrupt, or at
once on a panic.  :class:`FakeSpeech` answers requests when the test says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from woz_app.control import AudioEnded, AudioProblem, AudioStarted, EndKind, SpeechReply
from woz_app.lipsync import LipsyncTrack, TrackWord, VisemeCue, parse_viseme

__all__ = ["FakePort", "FakeSound", "FakeSpeech", "make_track"]


@dataclass(frozen=True)
class FakeSound:
    """A sound of ``duration_s`` seconds (the controller only reads its length)."""

    duration_s: float
    name: str = ""


def make_track(duration: float, words: list[tuple[str, float, float]] = ()) -> LipsyncTrack:
    """A track that shows ``aa`` during each word and ``sil`` between."""
    cues: list[VisemeCue] = []
    t = 0.0
    for _, start, end in words:
        if start > t:
            cues.append(VisemeCue(parse_viseme("sil"), t, start))
        cues.append(VisemeCue(parse_viseme("aa"), start, end))
        t = end
    if t < duration:
        cues.append(VisemeCue(parse_viseme("sil"), t, duration))
    return LipsyncTrack(
        "x.wav", duration, tuple(TrackWord(w, s, e) for w, s, e in words), (), tuple(cues)
    )


@dataclass
class _Sound:
    sound: FakeSound
    play_t: float
    start_t: float
    started: bool = False
    end_t: float | None = None  # when it ends (set at the end or at an interrupt)
    reason: EndKind | None = None
    ended: bool = False


@dataclass
class FakePort:
    """An audio output on a clock the test moves with :meth:`advance`."""

    latency_s: float = 0.02
    fade_s: float = 0.05
    t: float = 0.0
    sounds: dict[int, _Sound] = field(default_factory=dict)
    events: list[object] = field(default_factory=list)
    panics: int = 0
    fail_next: Exception | None = None

    def play(self, sound: FakeSound) -> int:
        if self.fail_next is not None:
            exc, self.fail_next = self.fail_next, None
            raise exc
        handle = len(self.sounds) + 1
        self.sounds[handle] = _Sound(sound, self.t, self.t + self.latency_s)
        return handle

    def interrupt(self, handle: int) -> bool:
        s = self.sounds.get(handle)
        if s is None or s.ended or s.reason is not None:
            return False
        s.end_t = max(self.t, s.start_t) + self.fade_s
        s.reason = EndKind.INTERRUPTED
        return True

    def panic(self) -> None:
        self.panics += 1
        for s in self.sounds.values():
            if not s.ended and s.reason is None:
                s.end_t = self.t
                s.reason = EndKind.PANIC

    def problem(self, message: str) -> None:
        self.events.append(AudioProblem(self.t, message))

    def advance(self, t: float) -> None:
        """Move the clock to ``t``, producing the starts and ends due by then."""
        self.t = t
        for handle, s in self.sounds.items():
            if s.ended:
                continue
            if not s.started and t >= s.start_t and (s.end_t is None or s.end_t > s.start_t):
                s.started = True
                self.events.append(AudioStarted(handle, s.start_t))
            natural = s.start_t + s.sound.duration_s
            end = s.end_t if s.end_t is not None else natural
            if t >= end:
                s.ended = True
                reason = s.reason or EndKind.FINISHED
                if not s.started:
                    reason = EndKind.DROPPED
                played = max(0.0, min(end, natural) - s.start_t) if s.started else 0.0
                s.end_t = end
                self.events.append(AudioEnded(handle, end, reason, played))

    def poll(self) -> list[object]:
        out, self.events = self.events, []
        return out

    def clip_time(self, handle: int, t: float) -> float | None:
        s = self.sounds.get(handle)
        if s is None or t < s.start_t or not s.started:
            return None
        natural = s.start_t + s.sound.duration_s
        end = min(natural, s.end_t) if s.end_t is not None else natural
        return min(t, end) - s.start_t


@dataclass
class FakeSpeech:
    """A synthesizer the test answers by hand."""

    unavailable: str = ""
    requests: dict[int, str] = field(default_factory=dict)
    cancelled: list[int] = field(default_factory=list)
    replies: list[SpeechReply] = field(default_factory=list)

    def request(self, text: str) -> int:
        request = len(self.requests) + 1
        self.requests[request] = text
        return request

    def cancel(self, request: int) -> None:
        self.cancelled.append(request)

    def finish(self, request: int, duration_s: float = 1.0, error: str = "") -> None:
        """Make the reply to ``request`` ready (a failure with ``error``)."""
        if request in self.cancelled:
            return
        if error:
            self.replies.append(SpeechReply(request, None, None, error))
            return
        words = self.requests[request].split()
        step = duration_s / max(len(words), 1)
        track = make_track(
            duration_s, [(w, k * step, (k + 0.8) * step) for k, w in enumerate(words)]
        )
        self.replies.append(SpeechReply(request, FakeSound(duration_s, "say"), track))

    def poll(self) -> list[SpeechReply]:
        out, self.replies = self.replies, []
        return out
