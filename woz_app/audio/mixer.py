"""The mixer: sums the playing clips into the output buffer, on the audio thread.

:meth:`Mixer.render` is what the audio callback runs.  It is array work over buffers that were
allocated when the mixer was built: no allocation of sample memory, no lock, no logging, no
I/O.  (Python itself makes small transient objects, such as floats and array views, for any
statement; none of them is sample memory and none blocks.)

Commands reach it through a :class:`collections.deque`: the owner's thread calls ``append`` and
the callback calls ``popleft``.  Both are atomic in CPython (the deque's documentation: "Deques
support thread-safe, memory efficient appends and pops from either side"), so neither side ever
waits for the other.  Events go back through a :class:`~woz_app.audio.ring.RecordRing`.

A clip's samples are never freed on the audio thread: the owner keeps a reference to every clip
it has sent until it has read the clip's end event (see :class:`~woz_app.audio.engine.AudioEngine`),
so the callback only ever drops the last-but-one reference.

::

    voice:  idle ──PLAY──▶ playing ──INTERRUPT──▶ fading (cosine ramp, fade_frames) ──▶ idle
                              │                         │
                              └─ clip ends ─▶ idle      └─ clip ends first ─▶ idle
    PANIC: every voice ▶ idle at the start of the next buffer (no ramp)
"""

from __future__ import annotations

import collections
import enum
from typing import Final

import numpy as np
import numpy.typing as npt

from woz_app.audio.ring import RecordRing

__all__ = ["Command", "EndReason", "EventKind", "Mixer"]

_MAX_COMMANDS_PER_BUFFER: Final = 64


class EndReason(enum.IntEnum):
    """Why a clip stopped sounding."""

    FINISHED = 0
    """Its last sample was played."""
    INTERRUPTED = 1
    """It was interrupted and faded out."""
    PANIC = 2
    """A panic stop silenced it at once."""
    DROPPED = 3
    """It never started: every voice was busy."""


class EventKind(enum.IntEnum):
    """The kinds of records the mixer writes to its event ring."""

    STARTED = 0
    ENDED = 1


class Command(enum.IntEnum):
    """Operations queued from the owner to the mixer."""

    PLAY = 0
    INTERRUPT = 1
    INTERRUPT_ALL = 2
    PANIC = 3


# A command is (Command, handle, samples or None, gain): made on the owner's thread.
CommandTuple = tuple[Command, int, "npt.NDArray[np.float32] | None", float]


class _Voice:
    """One playing clip; a fixed set of these is made with the mixer."""

    __slots__ = ("fade_at", "fading", "gain", "handle", "pos", "samples", "started")

    def __init__(self) -> None:
        self.samples: npt.NDArray[np.float32] | None = None
        self.handle = -1
        self.pos = 0
        self.gain = 1.0
        self.started = False
        self.fading = False
        self.fade_at = 0

    def clear(self) -> None:
        self.samples = None
        self.handle = -1
        self.fading = False


class Mixer:
    """A fixed-voice mixer of prepared clips into float32 buffers.

    Parameters
    ----------
    channels
        Output channels (1 or 2).  Mono clips play on every channel; on a mono output a stereo
        clip plays its first channel (the engine never sends one: clips are prepared for the
        stream's channels).
    max_frames
        The largest buffer :meth:`render` will be asked for (scratch memory is this big).
    max_voices
        Clips that can sound at once (default 16).
    fade_frames
        Length of the interrupt fade-out in frames (at least 1).
    events
        The ring to write event records ``(kind, handle, position, reason, callback_t)`` to
        (width at least 5); see :class:`EventKind` and :class:`EndReason`.

    Notes
    -----
    Only the audio thread may call :meth:`render`; the owner only calls :meth:`send`.
    """

    def __init__(
        self,
        channels: int,
        max_frames: int,
        *,
        max_voices: int = 16,
        fade_frames: int,
        events: RecordRing,
    ) -> None:
        if channels not in (1, 2) or max_frames < 1 or max_voices < 1 or fade_frames < 1:
            raise ValueError("channels 1|2, and positive max_frames, max_voices, fade_frames")
        self.channels = channels
        self.max_frames = max_frames
        self.max_voices = max_voices
        self.fade_frames = fade_frames
        self._voices = [_Voice() for _ in range(max_voices)]
        self._scratch = np.zeros(max_frames, dtype=np.float32)
        # Cosine ramp from just below 1 to exactly 0: no click, reaches silence on the last frame.
        i = np.arange(1, fade_frames + 1, dtype=np.float64)
        ramp = 0.5 * (1.0 + np.cos(np.pi * i / fade_frames))
        self._ramp = ramp.astype(np.float32)
        self._commands: collections.deque[CommandTuple] = collections.deque()
        self._events = events
        self._now_t = 0.0

    # ---------------------------------------------------------------- owner side
    def send(self, command: CommandTuple) -> None:
        """Queue a command for the next buffer (any thread; never blocks)."""
        self._commands.append(command)

    # ---------------------------------------------------------------- audio side
    @property
    def active_voices(self) -> int:
        """Voices sounding now (read on the audio thread, or when it is stopped)."""
        return sum(1 for v in self._voices if v.samples is not None)

    def render(
        self, out: npt.NDArray[np.float32], frames: int, position: int, callback_t: float
    ) -> None:
        """Fill ``out[:frames]`` with the mix of the playing clips.

        Parameters
        ----------
        out
            ``(>= frames, channels)`` float32, written in place (zeros where nothing plays,
            every sample clipped to [-1, 1]).
        frames
            Frames to render, at most ``max_frames``.
        position
            Stream position of ``out[0]``; event records carry positions on this scale.
        callback_t
            Session time of this callback, copied into the event records.
        """
        self._now_t = callback_t
        self._apply_commands(position)
        block = out[:frames]
        block.fill(0.0)
        channels = self.channels
        for v in self._voices:
            samples = v.samples
            if samples is None:
                continue
            n = min(frames, samples.shape[0] - v.pos)
            if v.fading:
                n = min(n, self.fade_frames - v.fade_at)
            # One channel at a time through a 1-D scratch: broadcasting a mono clip over two
            # output channels would make numpy allocate a buffer on every call.
            tmp = self._scratch[:n]
            stereo_clip = samples.shape[1] == 2 and channels == 2
            for c in range(channels):
                if c == 0 or stereo_clip:
                    np.multiply(
                        samples[v.pos : v.pos + n, c if stereo_clip else 0], v.gain, out=tmp
                    )
                    if v.fading:
                        np.multiply(tmp, self._ramp[v.fade_at : v.fade_at + n], out=tmp)
                column = block[:n, c]
                np.add(column, tmp, out=column)
            if v.fading:
                v.fade_at += n
            if not v.started:
                v.started = True
                self._events.push5(EventKind.STARTED, v.handle, position, 0, callback_t)
            v.pos += n
            if v.fading and v.fade_at >= self.fade_frames:
                self._end(v, position + n, EndReason.INTERRUPTED)
            elif v.pos >= samples.shape[0]:
                reason = EndReason.INTERRUPTED if v.fading else EndReason.FINISHED
                self._end(v, position + n, reason)
        np.minimum(block, 1.0, out=block)
        np.maximum(block, -1.0, out=block)

    def _end(self, v: _Voice, position: int, reason: EndReason) -> None:
        self._events.push5(EventKind.ENDED, v.handle, position, reason, self._now_t)
        v.clear()

    def _apply_commands(self, position: int) -> None:
        commands = self._commands
        for _ in range(_MAX_COMMANDS_PER_BUFFER):
            if not commands:
                return
            op, handle, samples, gain = commands.popleft()
            if op == Command.PLAY:
                self._start(handle, samples, gain, position)
            elif op == Command.INTERRUPT:
                for v in self._voices:
                    if v.handle == handle and v.samples is not None:
                        self._fade(v, position)
            elif op == Command.INTERRUPT_ALL:
                for v in self._voices:
                    if v.samples is not None:
                        self._fade(v, position)
            elif op == Command.PANIC:
                for v in self._voices:
                    if v.samples is not None:
                        self._end(v, position, EndReason.PANIC)

    def _start(
        self, handle: int, samples: npt.NDArray[np.float32] | None, gain: float, position: int
    ) -> None:
        if samples is None:
            self._events.push5(EventKind.ENDED, handle, position, EndReason.DROPPED, self._now_t)
            return
        for v in self._voices:
            if v.samples is None:
                v.samples = samples
                v.handle = handle
                v.pos = 0
                v.gain = gain
                v.started = False
                v.fading = False
                v.fade_at = 0
                return
        self._events.push5(EventKind.ENDED, handle, position, EndReason.DROPPED, self._now_t)

    def _fade(self, v: _Voice, position: int) -> None:
        if not v.fading:
            v.fading = True
            v.fade_at = 0
            if not v.started:  # interrupted before a sample sounded: nothing to fade
                self._end(v, position, EndReason.INTERRUPTED)
