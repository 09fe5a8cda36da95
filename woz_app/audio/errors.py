"""Errors of the audio package."""

from __future__ import annotations

from woz_app.errors import WozError

__all__ = ["AudioDeviceError", "AudioError", "AudioFileError", "VoicesBusyError"]


class AudioError(WozError, RuntimeError):
    """Base class of the audio package's errors about playback and devices."""


class AudioDeviceError(AudioError):
    """An output device cannot be opened or started (and no fallback was allowed)."""


class VoicesBusyError(AudioError):
    """Every voice of the mixer is playing: a new clip cannot start until one ends."""


class AudioFileError(WozError, ValueError):
    """An audio file is not a sane WAV, FLAC or Ogg file.

    The message is one line naming the file and the problem; it never quotes the content.
    """
