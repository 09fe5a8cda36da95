"""The utterance controller: buttons, hotkeys and the Say field → sound, motion and log.

::

    trigger(id) / say(text) ──▶ queue ──▶ AudioPort.play ──▶ UtteranceLayer.begin(motion, clock)
                                  ▲              │ poll() each frame (tick)
    SpeechPort.poll (free text) ──┘              ▼
                         AudioStarted / AudioEnded ──▶ utterance_start / utterance_end, gesture …

Two modes decide what a new utterance does while another plays (:class:`PlayMode`):

* ``INTERRUPT``: the new one replaces everything queued and, as soon as its sound is ready
  (at once for a library utterance; when synthesis is done for free text), fades the playing
  one out (audio in about 50 ms, the motion over the layer's fade) and starts.  The last press
  wins: a sentence still being synthesized is dropped when a button is pressed.
* ``QUEUE``: the new one waits at the end of the queue (at most ``max_queue``); the next one
  starts when the playing sound ends.

:meth:`~UtteranceController.stop` fades the playing one out and empties the queue;
:meth:`~UtteranceController.panic` (Escape at the desk) silences every sound at the next audio
buffer, empties the queue, drops pending syntheses and returns the character to rest in
:data:`~woz_app.behaviour.PANIC_FADE_S`.

The utterance's motion is sampled at its audio clock (:class:`HeardClock`): seconds of its
sound heard, from the engine's stream position, then — after its last sample — the time since
it ended, so the expression's release and the last gestures play out.

Logged (DESIGN §7; every time on the engine's clock, which is the frame loop's animation
clock; ``log`` receives ``(type, fields, t)`` with ``t = None`` for "now")::

    utterance_trigger    at the press: id, text, category, mode, queued, free_text
    utterance_start      when its first sample is heard (AudioStarted.t): id, text, audio_s,
                         latency_ms (press → heard)
    utterance_end        when the silence after it is heard: id, reason, played_s
    utterance_interrupt  at the interrupt: id, by ("stop", "panic" or the id that replaced
                         it), played_s, queued (it never started)
    gesture              when each gesture starts (onset + its time): clip, utterance
    expression           at the onset: name, weight, attack, release, utterance

Pure: time comes in as parameters (``t``, the animation clock), never from a clock.  A
command's ``t`` is the press time for the log; what it does to the motion takes effect at the
layer's next sample (the next frame).
"""

from __future__ import annotations

import re
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum

from woz_app.behaviour import PANIC_FADE_S, UtteranceLayer, UtteranceMotion
from woz_app.control.audio_port import (
    AudioEnded,
    AudioPort,
    AudioProblem,
    AudioStarted,
    EndKind,
)
from woz_app.control.errors import DeskInputError, DeskStateError
from woz_app.control.speech_port import SpeechPort, SpeechReply
from woz_app.control.utterance_cue import UtteranceCue, cue_motion, speech_cue
from woz_app.errors import WozError
from woz_app.motion import ClipData
from woz_app.session import JsonValue

__all__ = [
    "PROBLEM_REPEAT_S",
    "HeardClock",
    "LogSink",
    "NowPlaying",
    "PlayMode",
    "QueuedItem",
    "UtteranceController",
]

LogSink = Callable[[str, dict[str, JsonValue], "float | None"], object]
"""``(event type, fields, t)``: log an event at engine time ``t`` (``None``: now)."""

MAX_QUEUE = 16
"""Utterances that may wait in the queue."""

PROBLEM_REPEAT_S = 30.0
"""An audio problem of the same kind (its message with the numbers left out) is told again
after this long at the earliest (s): a loaded machine's underflows are reported every
second by the engine."""

_NUMBER = re.compile(r"\d+(?:\.\d+)?")


class PlayMode(StrEnum):
    """What a new utterance does while another plays."""

    INTERRUPT = "interrupt"
    QUEUE = "queue"


class HeardClock:
    """An utterance's audio time: seconds of its sound heard, then time since it ended.

    Parameters
    ----------
    port
        The audio output.
    handle
        The sound's handle.
    duration_s
        The sound's length.

    Notes
    -----
    Before the first sample is heard it returns ``None``.  While the sound plays it is the
    engine's clip time (the stream position heard).  The first time that reaches the
    sound's length, at time ``t₁``, it goes on as ``duration_s + (t − t₁)``: the engine holds
    a finished clip's time, and the utterance's release must still run.  An interrupted sound
    is held where it stopped (the layer fades the motion out anyway).  Calls must come with
    non-decreasing ``t``.
    """

    def __init__(self, port: AudioPort, handle: int, duration_s: float) -> None:
        self._port = port
        self.handle = handle
        self.duration_s = float(duration_s)
        self._end_t: float | None = None
        self._last: float | None = None

    def __call__(self, t: float) -> float | None:
        """Return the audio time at ``t`` (see the class notes)."""
        if self._end_t is not None:
            return self.duration_s + max(0.0, t - self._end_t)
        u = self._port.clip_time(self.handle, t)
        if u is None:
            return self._last  # forgotten by the engine after it ended: hold
        if u >= self.duration_s - 1e-9:
            self._end_t = t
            return self.duration_s
        self._last = u
        return u


@dataclass(slots=True)
class _Entry:
    key: int
    cue: UtteranceCue
    interrupts: bool
    motion: UtteranceMotion | None = None
    request: int | None = None  # speech request while synthesizing
    trigger_t: float | None = None

    @property
    def ready(self) -> bool:
        return self.cue.sound is not None and self.motion is not None


@dataclass(slots=True)
class _Playing:
    entry: _Entry
    handle: int
    clock: HeardClock
    onset_t: float | None = None
    gestures: list[tuple[str, float]] = field(default_factory=list)  # not yet logged


@dataclass(frozen=True, slots=True)
class NowPlaying:
    """What the desk shows about the playing utterance."""

    id: str
    text: str
    heard_s: float | None
    """Seconds of it heard (``None`` before its first sample)."""
    duration_s: float
    free_text: bool

    @property
    def progress(self) -> float:
        """``heard_s / duration_s`` in [0, 1] (0 before the onset)."""
        if self.heard_s is None or self.duration_s <= 0.0:
            return 0.0
        return min(1.0, max(0.0, self.heard_s / self.duration_s))


@dataclass(frozen=True, slots=True)
class QueuedItem:
    """An utterance waiting in the queue."""

    id: str
    text: str
    ready: bool
    """False while its speech is being synthesized."""


Listener = Callable[[], None]


class UtteranceController:
    """Plays utterances through an :class:`AudioPort` and an :class:`UtteranceLayer`.

    Parameters
    ----------
    port
        The audio output.
    layer
        The utterance layer of the character's motion tree.
    log
        Where events go (see the module docstring); the desk logs them while a session runs.
    clips
        The character's clips, for the gestures.
    speech
        The synthesizer for free text, or ``None`` (the Say field is then disabled).
    warn
        Called with one line for the operator when something could not be done as asked
        (a gesture left out, a sound that failed, an audio problem).
    on_panic
        Called on :meth:`panic` (the desk stops the operator's clip too).
    max_queue
        Utterances that may wait (default 16).
    """

    def __init__(
        self,
        port: AudioPort,
        layer: UtteranceLayer,
        log: LogSink,
        *,
        clips: Mapping[str, ClipData] | None = None,
        speech: SpeechPort | None = None,
        warn: Callable[[str], object] | None = None,
        on_panic: Callable[[], object] | None = None,
        max_queue: int = MAX_QUEUE,
    ) -> None:
        self._port = port
        self.layer = layer
        self._log = log
        self._clips = dict(clips or {})
        self.speech = speech
        self._warn = warn or (lambda _text: None)
        self._on_panic = on_panic
        self.max_queue = max_queue
        self.mode = PlayMode.INTERRUPT
        self._cues: dict[str, UtteranceCue] = {}
        self._motions: dict[str, UtteranceMotion] = {}
        self._notes: dict[str, tuple[str, ...]] = {}
        self._queue: deque[_Entry] = deque()
        self._current: _Playing | None = None
        self._sounding: dict[int, _Playing] = {}  # handle → every sound not yet ended
        self._next_key = 1
        self._said = 0
        self._t: float | None = None
        self._problems: dict[str, float] = {}  # kind of audio problem → when last told
        self._listeners: list[Listener] = []

    # ------------------------------------------------------------------ the library
    def set_cues(self, cues: Iterable[UtteranceCue]) -> None:
        """Use these cues (the loaded library); their motions are built now.

        What a cue plays without (a gesture clip or an expression the character lacks) is
        kept in :meth:`notes` and told once, in one warning for the whole library.
        """
        self._cues = {}
        self._motions = {}
        self._notes = {}
        for cue in cues:
            if cue.id in self._cues:
                continue
            self._cues[cue.id] = cue
            if cue.enabled:
                motion, warnings = cue_motion(cue, self.layer, self._clips)
                self._motions[cue.id] = motion
                if warnings:
                    self._notes[cue.id] = warnings
        if len(self._notes) == 1:
            for text in next(iter(self._notes.values())):
                self._warn(text)
        elif self._notes:
            ids = list(self._notes)
            self._warn(
                f"{len(ids)} utterances play without gestures or expressions the character "
                f"lacks ({', '.join(ids[:4])}{' …' if len(ids) > 4 else ''}); their buttons' "
                "tooltips say which"
            )
        self._changed()

    def notes(self, cue_id: str) -> tuple[str, ...]:
        """Return what cue ``cue_id`` plays without (gestures the character lacks …)."""
        return self._notes.get(cue_id, ())

    @property
    def cues(self) -> tuple[UtteranceCue, ...]:
        """Every cue, in library order."""
        return tuple(self._cues.values())

    def cue(self, cue_id: str) -> UtteranceCue | None:
        """Return the cue with ``cue_id``, or ``None``."""
        return self._cues.get(cue_id)

    def unavailable(self, cue_id: str) -> str:
        """Why button ``cue_id`` cannot be pressed now (``""`` when it can)."""
        cue = self._cues.get(cue_id)
        if cue is None:
            return f"there is no utterance '{cue_id}'"
        if not cue.enabled:
            return cue.reason
        return self._queue_full()

    def say_unavailable(self) -> str:
        """Why the Say field cannot speak now (``""`` when it can)."""
        if self.speech is None:
            return "no speech synthesizer is available"
        reason = self.speech.unavailable
        return reason or self._queue_full()

    def _queue_full(self) -> str:
        if self.mode is PlayMode.QUEUE and len(self._queue) >= self.max_queue:
            return f"the queue is full ({self.max_queue} waiting)"
        return ""

    # ------------------------------------------------------------------ observation
    def add_listener(self, listener: Listener) -> None:
        """Call ``listener()`` after every change of what plays, the queue or the mode."""
        self._listeners.append(listener)

    def _changed(self) -> None:
        for listener in list(self._listeners):
            listener()

    @property
    def now_playing(self) -> NowPlaying | None:
        """The utterance playing (as of the last :meth:`tick`), or ``None``."""
        playing = self._current
        if playing is None:
            return None
        heard = playing.clock(self._t) if self._t is not None else None
        if heard is not None:
            heard = min(heard, playing.clock.duration_s)
        cue = playing.entry.cue
        return NowPlaying(cue.id, cue.text, heard, playing.clock.duration_s, cue.free_text)

    @property
    def queue(self) -> tuple[QueuedItem, ...]:
        """The utterances waiting, first first."""
        return tuple(QueuedItem(e.cue.id, e.cue.text, e.ready) for e in self._queue)

    # ------------------------------------------------------------------ commands
    def set_mode(self, mode: PlayMode | str) -> None:
        """Choose interrupt or queue mode for the next presses."""
        self.mode = PlayMode(mode)
        self._changed()

    def trigger(self, cue_id: str, t: float | None = None) -> None:
        """Play library utterance ``cue_id`` now or after the queue (see :class:`PlayMode`).

        ``t``: the press time on the engine's clock (``None``: now, the log's own time).

        Raises
        ------
        DeskInputError
            No such utterance, or it cannot play (the message says why).
        DeskStateError
            The queue is full.
        """
        cue = self._cues.get(cue_id)
        reason = self.unavailable(cue_id)
        if cue is None or reason:
            if cue is not None and cue.enabled:
                raise DeskStateError(f"'{cue_id}' cannot be queued: {reason}.")
            raise DeskInputError(f"'{cue_id}' cannot play: {reason}.")
        entry = self._entry(cue, t)
        entry.motion = self._motions[cue_id]
        self._enqueue(entry, t)

    def say(self, text: str, t: float | None = None) -> str:
        """Speak ``text`` with the synthesized voice; return its utterance id (``say-N``).

        Raises
        ------
        DeskInputError
            Nothing to say.
        DeskStateError
            No synthesizer (or it is not ready), or the queue is full.
        """
        words = " ".join(text.split())
        if not words:
            raise DeskInputError("Type something to say.")
        reason = self.say_unavailable()
        if reason or self.speech is None:
            raise DeskStateError(f"The character cannot speak typed text: {reason}.")
        request = self.speech.request(words)
        self._said += 1
        cue = UtteranceCue(f"say-{self._said}", words, "Say", free_text=True)
        entry = self._entry(cue, t)
        entry.request = request
        self._enqueue(entry, t)
        return cue.id

    def stop(self, t: float | None = None) -> None:
        """Fade the playing utterance out and empty the queue (nothing when idle)."""
        self._clear_queue("stop", t)
        self._interrupt_current(t, by="stop")
        self.layer.interrupt()
        self._changed()

    def panic(self, t: float | None = None) -> None:
        """Silence everything at once, empty the queue, return the character to rest."""
        self._port.panic()
        self._clear_queue("panic", t)
        self._interrupt_current(t, by="panic", audio=False)
        self.layer.interrupt(fade_s=PANIC_FADE_S)
        if self._on_panic is not None:
            self._on_panic()
        self._changed()

    # ------------------------------------------------------------------ the frame tick
    def tick(self, t: float) -> None:
        """Take the audio's and the synthesizer's news, log it, start what is due.

        Call it once per frame, before the motion is sampled at ``t``.
        """
        self._t = t
        changed = False
        for event in self._port.poll():
            if isinstance(event, AudioStarted):
                self._on_started(event)
            elif isinstance(event, AudioEnded):
                changed |= self._on_ended(event)
            elif isinstance(event, AudioProblem):
                self._on_problem(event, t)
        if self.speech is not None:
            for reply in self.speech.poll():
                changed |= self._on_reply(reply)
        for playing in list(self._sounding.values()):
            self._log_gestures(playing, t)
        changed |= self._advance(t)
        if changed:
            self._changed()

    # ------------------------------------------------------------------ internals
    def _entry(self, cue: UtteranceCue, t: float | None) -> _Entry:
        entry = _Entry(self._next_key, cue, self.mode is PlayMode.INTERRUPT, trigger_t=t)
        self._next_key += 1
        return entry

    def _enqueue(self, entry: _Entry, t: float | None) -> None:
        cue = entry.cue
        busy = self._current is not None or bool(self._queue)
        if entry.interrupts:
            self._clear_queue(cue.id, t)
        fields: dict[str, JsonValue] = {
            "id": cue.id,
            "text": cue.text,
            "category": cue.category,
            "mode": self.mode.value,
            "queued": busy and not entry.interrupts,
        }
        if cue.free_text:
            fields["free_text"] = True
        self._log("utterance_trigger", fields, t)
        self._queue.append(entry)
        self._advance(t)
        self._changed()

    def _advance(self, t: float | None) -> bool:
        changed = False
        while self._queue:
            head = self._queue[0]
            if not head.ready:
                break
            if self._current is not None:
                if not head.interrupts:
                    break
                self._interrupt_current(t, by=head.cue.id)
            self._queue.popleft()
            self._start(head, t)
            changed = True
        return changed

    def _start(self, entry: _Entry, t: float | None) -> None:
        sound = entry.cue.sound
        motion = entry.motion
        assert sound is not None and motion is not None
        try:
            handle = self._port.play(sound)
        except WozError as exc:
            self._warn(f"'{entry.cue.id}' could not play: {exc}")
            self.layer.interrupt()
            return
        clock = HeardClock(self._port, handle, sound.duration_s)
        playing = _Playing(entry, handle, clock, gestures=list(motion.gesture_starts))
        self._current = playing
        self._sounding[handle] = playing
        self.layer.begin(motion, clock)  # from the next frame on

    def _interrupt_current(self, t: float | None, *, by: str, audio: bool = True) -> None:
        playing = self._current
        if playing is None:
            return
        self._current = None
        if audio:
            self._port.interrupt(playing.handle)
        playing.gestures.clear()
        heard = playing.clock(t) if t is not None else playing.clock(self._t or 0.0)
        fields: dict[str, JsonValue] = {
            "id": playing.entry.cue.id,
            "by": by,
            "played_s": round(min(heard, playing.clock.duration_s), 4) if heard else 0.0,
            "queued": False,
        }
        self._log("utterance_interrupt", fields, t)

    def _clear_queue(self, by: str, t: float | None) -> None:
        while self._queue:
            entry = self._queue.popleft()
            if entry.request is not None and self.speech is not None:
                self.speech.cancel(entry.request)
            fields: dict[str, JsonValue] = {
                "id": entry.cue.id,
                "by": by,
                "played_s": 0.0,
                "queued": True,
            }
            self._log("utterance_interrupt", fields, t)

    def _on_started(self, event: AudioStarted) -> None:
        playing = self._sounding.get(event.handle)
        if playing is None:
            return
        playing.onset_t = event.t
        cue = playing.entry.cue
        fields: dict[str, JsonValue] = {
            "id": cue.id,
            "text": cue.text,
            "audio_s": round(playing.clock.duration_s, 4),
        }
        if playing.entry.trigger_t is not None:
            fields["latency_ms"] = round((event.t - playing.entry.trigger_t) * 1e3, 2)
        if cue.free_text:
            fields["free_text"] = True
        self._log("utterance_start", fields, event.t)
        motion = playing.entry.motion
        expression = motion.expression if motion is not None else None
        if expression is not None and playing is self._current:
            self._log(
                "expression",
                {
                    "name": expression.name,
                    "weight": expression.weight,
                    "attack": expression.attack,
                    "release": expression.release,
                    "utterance": cue.id,
                },
                event.t,
            )

    def _on_ended(self, event: AudioEnded) -> bool:
        playing = self._sounding.pop(event.handle, None)
        if playing is None:
            return False
        if event.reason is EndKind.FINISHED:
            self._log_gestures(playing, None)  # every gesture starts by the end
        self._log(
            "utterance_end",
            {
                "id": playing.entry.cue.id,
                "reason": event.reason.value,
                "played_s": round(event.played_s, 4),
            },
            event.t,
        )
        if playing is not self._current:
            return False
        self._current = None
        if event.reason is not EndKind.FINISHED:
            self.layer.interrupt()  # dropped or cut from outside: back to rest
        return True

    def _on_reply(self, reply: SpeechReply) -> bool:
        entry = next((e for e in self._queue if e.request == reply.request), None)
        if entry is None:
            return False
        entry.request = None
        if reply.sound is None or reply.track is None:
            self._queue.remove(entry)
            self._warn(f"'{entry.cue.text[:60]}' could not be synthesized: {reply.error}")
            self._log(
                "utterance_interrupt",
                {"id": entry.cue.id, "by": "synthesis_failed", "played_s": 0.0, "queued": True},
                None,
            )
            return True
        entry.cue = speech_cue(entry.cue.id, entry.cue.text, reply.sound, reply.track)
        entry.motion, warnings = cue_motion(entry.cue, self.layer, self._clips)
        for text in warnings:
            self._warn(text)
        return True

    def _on_problem(self, event: AudioProblem, t: float) -> None:
        kind = _NUMBER.sub("#", event.message)
        last = self._problems.get(kind)
        if last is not None and t - last < PROBLEM_REPEAT_S:
            return
        self._problems[kind] = t
        self._warn(f"Audio: {event.message}")

    def _log_gestures(self, playing: _Playing, t: float | None) -> None:
        onset = playing.onset_t
        if onset is None or not playing.gestures:
            return
        due = [g for g in playing.gestures if t is None or onset + g[1] <= t]
        for clip, start in due:
            self._log("gesture", {"clip": clip, "utterance": playing.entry.cue.id}, onset + start)
            playing.gestures.remove((clip, start))
