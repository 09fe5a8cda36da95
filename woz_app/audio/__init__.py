"""Audio playback with its own clock (DESIGN §5, §9): threads, no Qt.

An :class:`AudioEngine` mixes prepared :class:`AudioClip` buffers in the audio callback of a
backend — a PortAudio stream (:class:`SoundDeviceBackend`, through python-sounddevice) or the
silent :class:`NullBackend` for machines without a device — and reports, per clip, the session
time its first sample is heard (for ``utterance_start``) and when it ended.  The stream's sample
position, mapped to session time by a :class:`PlaybackClock`, is the master clock for the viseme
and gesture tracks: :meth:`AudioEngine.clip_time`.

A test (or the headless simulation) can drive the engine by hand, choosing every callback's
time:

>>> import numpy as np
>>> from woz_app.audio import AudioClip, AudioEngine, NullBackend, ClipStarted, ClipEnded
>>> now = [0.0]
>>> backend = NullBackend(48_000, 2, blocksize=480, latency_s=0.005, threaded=False)
>>> engine = AudioEngine(backend, now=lambda: now[0]).start()
>>> beep = AudioClip.from_array(np.full(2400, 0.25), 48_000)  # 50 ms, mono
>>> handle = engine.play(beep)
>>> for _ in range(8):  # eight 10 ms callbacks
...     backend.step()
...     now[0] += 0.010
>>> started, ended = engine.poll()
>>> isinstance(started, ClipStarted), round(started.t, 6)  # heard 5 ms after its callback
(True, 0.005)
>>> isinstance(ended, ClipEnded), ended.reason.name, ended.played_s
(True, 'FINISHED', 0.05)
>>> round(engine.clip_time(handle, t=0.025), 6)  # 20 ms of it heard at t = 25 ms
0.02
>>> engine.close()

Live, :func:`open_engine` opens the default device (or falls back to the null backend with a
warning) and the desk's frame tick calls :meth:`AudioEngine.poll`.
"""

from __future__ import annotations

from woz_app.audio.backend import AudioBackend
from woz_app.audio.clip import ACCEPTED_FORMATS, AudioClip, load_clip, prepare_samples
from woz_app.audio.clock import PlaybackClock
from woz_app.audio.engine import DEFAULT_FADE_S, AudioEngine
from woz_app.audio.errors import AudioDeviceError, AudioError, AudioFileError, VoicesBusyError
from woz_app.audio.events import (
    AudioEvent,
    AudioState,
    AudioStats,
    AudioWarning,
    ClipEnded,
    ClipStarted,
    EndReason,
)
from woz_app.audio.mixer import Mixer
from woz_app.audio.null_backend import NullBackend
from woz_app.audio.opening import open_engine
from woz_app.audio.sounddevice_backend import SoundDeviceBackend, find_output_device

__all__ = [
    "ACCEPTED_FORMATS",
    "DEFAULT_FADE_S",
    "AudioBackend",
    "AudioClip",
    "AudioDeviceError",
    "AudioEngine",
    "AudioError",
    "AudioEvent",
    "AudioFileError",
    "AudioState",
    "AudioStats",
    "AudioWarning",
    "ClipEnded",
    "ClipStarted",
    "EndReason",
    "Mixer",
    "NullBackend",
    "PlaybackClock",
    "SoundDeviceBackend",
    "VoicesBusyError",
    "find_output_device",
    "load_clip",
    "open_engine",
    "prepare_samples",
]
