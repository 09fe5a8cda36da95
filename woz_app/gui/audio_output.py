"""The audio engine as the utterance controller's :class:`~woz_app.control.AudioPort` (no Qt).

The controller is pure and sits below the audio package, so it cannot name the engine's event
classes; :class:`EngineOutput` hands it the same news as plain values: a
:class:`~woz_app.audio.ClipStarted` becomes :class:`~woz_app.control.AudioStarted` (its ``t``,
the time the first sample is heard), a :class:`~woz_app.audio.ClipEnded` becomes
:class:`~woz_app.control.AudioEnded`, an :class:`~woz_app.audio.AudioWarning` an
:class:`~woz_app.control.AudioProblem`.
"""

from __future__ import annotations

from woz_app.audio import AudioClip, AudioEngine, AudioWarning, ClipEnded, ClipStarted
from woz_app.control import (
    AudioEnded,
    AudioEvent,
    AudioProblem,
    AudioStarted,
    EndKind,
    SoundLike,
)
from woz_app.control.errors import DeskInputError

__all__ = ["EngineOutput"]

_REASONS = {
    "FINISHED": EndKind.FINISHED,
    "INTERRUPTED": EndKind.INTERRUPTED,
    "PANIC": EndKind.PANIC,
    "DROPPED": EndKind.DROPPED,
}


class EngineOutput:
    """Adapt ``engine`` (started, owned by the caller) to the controller's audio port."""

    def __init__(self, engine: AudioEngine) -> None:
        self.engine = engine

    def play(self, sound: SoundLike) -> int:
        """Play an :class:`~woz_app.audio.AudioClip` (raises ``AudioError``)."""
        if not isinstance(sound, AudioClip):
            raise DeskInputError(f"not a prepared audio clip: {type(sound).__name__}")
        return self.engine.play(sound)

    def interrupt(self, handle: int) -> bool:
        """Fade clip ``handle`` out (the engine's fade, 50 ms)."""
        return self.engine.interrupt(handle)

    def panic(self) -> None:
        """Silence everything at the next buffer."""
        self.engine.panic()

    def clip_time(self, handle: int, t: float) -> float | None:
        """Seconds of clip ``handle`` heard by ``t`` (the engine's master clock)."""
        return self.engine.clip_time(handle, t)

    def poll(self) -> list[AudioEvent]:
        """Return the engine's news since the last poll, as the controller's values."""
        out: list[AudioEvent] = []
        for event in self.engine.poll():
            if isinstance(event, ClipStarted):
                out.append(AudioStarted(event.handle, event.t))
            elif isinstance(event, ClipEnded):
                reason = _REASONS.get(event.reason.name, EndKind.DROPPED)
                out.append(AudioEnded(event.handle, event.t, reason, event.played_s))
            elif isinstance(event, AudioWarning):
                out.append(AudioProblem(event.t, event.message))
        return out
