"""What the utterance controller needs from speech synthesis: requests and replies.

Free text is synthesized off the main thread (DESIGN §9): the controller sends a request and
picks the reply up on a later frame.  The desk's :class:`woz_app.gui.speech_worker.SpeechWorker`
implements :class:`SpeechPort` with a thread; tests give a fake.  A reply carries the prepared
sound (at the engine's rate) and the lip-sync track made from the synthesizer's own phone
timings.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from woz_app.control.audio_port import SoundLike
from woz_app.lipsync import LipsyncTrack

__all__ = ["SpeechPort", "SpeechReply"]


@dataclass(frozen=True, slots=True)
class SpeechReply:
    """The answer to one request.

    Attributes
    ----------
    request
        The id :meth:`SpeechPort.request` returned.
    sound, track
        The speech, ready to play, and its viseme track; ``None`` when it failed.
    error
        Why it failed (one line), else ``""``.
    synth_s
        Seconds from the request to the reply being ready (synthesis and preparation).
    """

    request: int
    sound: SoundLike | None
    track: LipsyncTrack | None
    error: str = ""
    synth_s: float = 0.0


class SpeechPort(Protocol):
    """A speech synthesizer behind a request/response queue."""

    @property
    def unavailable(self) -> str:
        """Why text cannot be spoken now (``""`` when it can: the voice is ready)."""
        ...

    def request(self, text: str) -> int:
        """Queue ``text`` for synthesis; return the request id (raises ``WozError``)."""
        ...

    def cancel(self, request: int) -> None:
        """Forget request ``request``: its reply, if it comes, is not returned."""
        ...

    def poll(self) -> Sequence[SpeechReply]:
        """Return the replies that are ready, in the order they were finished."""
        ...
