"""What the utterance controller needs from the audio engine, and what it hears back.

The controller (pure, below the audio package) talks to playback through :class:`AudioPort`,
a small protocol: the desk adapts :class:`woz_app.audio.AudioEngine` to it
(:class:`woz_app.gui.audio_output.EngineOutput`), tests give a fake.  Events come back as the
plain values below, with times on the engine's clock — the frame loop's animation clock.

Sounds are opaque to the controller: anything with a ``duration_s`` (an
:class:`~woz_app.audio.AudioClip` in the desk).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

__all__ = [
    "AudioEnded",
    "AudioEvent",
    "AudioPort",
    "AudioProblem",
    "AudioStarted",
    "EndKind",
    "SoundLike",
]


class SoundLike(Protocol):
    """A prepared sound the port can play."""

    @property
    def duration_s(self) -> float:
        """Its length in seconds."""
        ...


class EndKind(StrEnum):
    """Why a sound stopped (the ``reason`` of an ``utterance_end`` event)."""

    FINISHED = "finished"
    """It played to its end."""
    INTERRUPTED = "interrupted"
    """It was faded out (about 50 ms)."""
    PANIC = "panic"
    """It was cut at once."""
    DROPPED = "dropped"
    """It never started."""


@dataclass(frozen=True, slots=True)
class AudioStarted:
    """Sound ``handle``'s first sample is heard at ``t`` (s, engine clock)."""

    handle: int
    t: float


@dataclass(frozen=True, slots=True)
class AudioEnded:
    """Sound ``handle`` stopped sounding at ``t`` (s) after ``played_s`` seconds of it."""

    handle: int
    t: float
    reason: EndKind
    played_s: float


@dataclass(frozen=True, slots=True)
class AudioProblem:
    """The audio output had a problem it survived (one line for the operator)."""

    t: float
    message: str


AudioEvent = AudioStarted | AudioEnded | AudioProblem
"""Anything :meth:`AudioPort.poll` returns."""


class AudioPort(Protocol):
    """Playback as the controller uses it (all calls from the owner's thread)."""

    def play(self, sound: SoundLike) -> int:
        """Start ``sound`` at the next buffer; return its handle (raises ``WozError``)."""
        ...

    def interrupt(self, handle: int) -> bool:
        """Fade sound ``handle`` out (about 50 ms); whether it was still playing."""
        ...

    def panic(self) -> None:
        """Silence every sound at the next buffer, without a fade."""
        ...

    def poll(self) -> Sequence[AudioEvent]:
        """Return the starts, ends and problems since the last poll, in order."""
        ...

    def clip_time(self, handle: int, t: float) -> float | None:
        """Seconds of sound ``handle`` heard by time ``t``; ``None`` before its first sample."""
        ...
