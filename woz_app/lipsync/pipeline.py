"""Speech audio (+ transcript) → viseme track: the whole lip-sync pipeline in one call.

::

    samples, rate ──prepare_speech──> 16 kHz speech
        with text:    align_transcript ──> words + phones     (forced alignment, fallbacks)
        without text: recognize_phones ──> phones             (phone recognition)
    phones ──phones_to_visemes──> contiguous Oculus viseme cues (coarticulation)

A :class:`Lipsyncer` keeps its pocketsphinx decoders (about half a second to load) for many
files.  It reads no files and no clock: the caller reads the audio and passes its samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy.typing as npt

from woz_app.limits import Limits
from woz_app.lipsync.align import Alignment, Pronouncer, align_transcript, default_pronouncer
from woz_app.lipsync.coarticulation import Coarticulation, phones_to_visemes
from woz_app.lipsync.speech_audio import prepare_speech
from woz_app.lipsync.sphinx import Sphinx
from woz_app.lipsync.track import LipsyncTrack, TrackPhone
from woz_app.lipsync.transcript import transcript_words

__all__ = ["LipsyncResult", "Lipsyncer"]


@dataclass(frozen=True, slots=True)
class LipsyncResult:
    """A track and what the user should know about it.

    ``notes`` has one line per word that was estimated rather than aligned (empty when every
    word was aligned, or without a transcript); ``method`` is the alignment rung
    (``"strict"``, ``"relaxed"``, ``"spread"``) or ``"phone-recognition"``.
    """

    track: LipsyncTrack
    method: str
    notes: tuple[str, ...]


class Lipsyncer:
    """Makes viseme tracks; holds the aligner's decoders between calls.

    Parameters
    ----------
    coarticulation
        Settings of the viseme stage (minimum cue length, pause length, …).
    pronouncer
        Pronunciations for the aligner; default CMUdict + espeak-ng when available.
    """

    def __init__(
        self,
        coarticulation: Coarticulation | None = None,
        *,
        sphinx: Sphinx | None = None,
        pronouncer: Pronouncer | None = None,
    ) -> None:
        self.coarticulation = coarticulation or Coarticulation()
        self.sphinx = sphinx or Sphinx()
        self.pronouncer = pronouncer or default_pronouncer(self.sphinx)

    def make_track(
        self,
        samples: npt.ArrayLike,
        sample_rate_hz: float,
        *,
        text: str | None = None,
        audio_name: str = "",
        limits: Limits | None = None,
    ) -> LipsyncResult:
        """Return the viseme track of ``samples`` (see :func:`prepare_speech` for the format).

        With ``text`` (a transcript with at least one word) the words are force-aligned;
        without, phones are recognized and the track has no words.

        Raises
        ------
        LipsyncError
            Bad samples or rate, or a transcript too long.
        InputLimitError
            Audio longer than ``max_duration_s``.
        AlignerUnavailableError
            pocketsphinx cannot be loaded.
        """
        audio = prepare_speech(samples, sample_rate_hz, limits=limits)
        if text is not None and transcript_words(text):
            alignment: Alignment = align_transcript(audio, text, self.sphinx, self.pronouncer)
            words, phones = alignment.words, alignment.phones
            method, notes, source = alignment.method, alignment.notes, "alignment"
        else:
            recognized = self.sphinx.recognize_phones(audio)
            phones = tuple(TrackPhone(s.name, s.start, s.end) for s in recognized if not s.filler)
            words, method, notes, source = (), "phone-recognition", (), "phone-recognition"
        duration = audio.duration_s
        cues = phones_to_visemes(phones, duration, self.coarticulation)
        track = LipsyncTrack(audio_name, duration, words, phones, cues, source)
        return LipsyncResult(track, method, notes)
