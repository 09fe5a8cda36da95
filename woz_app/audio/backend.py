"""What the engine needs from whatever drives its callback (a device, or the null backend)."""

from __future__ import annotations

from typing import Protocol

from woz_app.audio.stream_core import ProcessFn

__all__ = ["AudioBackend"]


class AudioBackend(Protocol):
    """A driver that calls ``process(out, frames, latency_s, underflow)`` once per buffer.

    ``out`` is float32 ``(frames, channels)``; ``latency_s`` is the time from the call to when
    ``out[0]`` is heard; ``underflow`` says the host flagged an output underflow before it.
    """

    @property
    def name(self) -> str:
        """A readable name (``"JACK Audio Connection Kit: system"``, ``"null"``)."""
        ...

    @property
    def sample_rate_hz(self) -> int:
        """The stream's rate (Hz)."""
        ...

    @property
    def channels(self) -> int:
        """Output channels (1 or 2)."""
        ...

    @property
    def blocksize(self) -> int:
        """Frames per buffer the backend asks for (0: the host chooses, and may vary it)."""
        ...

    @property
    def nominal_latency_s(self) -> float:
        """The output latency the device reports (s); 0 for the null backend."""
        ...

    def start(self, process: ProcessFn) -> None:
        """Begin calling ``process``; raises ``AudioDeviceError`` if it cannot."""
        ...

    def stop(self) -> None:
        """Stop calling ``process``: when this returns, no call is running or will run."""
        ...

    def lost(self) -> bool:
        """Whether the device stopped by itself (gone, or its server died) after ``start``."""
        ...
