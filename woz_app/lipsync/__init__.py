"""Lip sync (DESIGN §5): speech audio (+ transcript) → Oculus viseme tracks.

Pure: numpy/scipy and the speech libraries (pocketsphinx, espeak-ng through ctypes), no Qt,
GL, audio devices or clocks; the caller reads audio files and passes samples.

* :class:`Lipsyncer` runs the whole pipeline: forced alignment of a transcript with
  pocketsphinx and its fallbacks (:mod:`~woz_app.lipsync.align`), or phone recognition without
  one; phones → visemes with coarticulation (:mod:`~woz_app.lipsync.coarticulation`).
* :mod:`~woz_app.lipsync.track` reads and writes viseme track files (the Contract format).
* :mod:`~woz_app.lipsync.rhubarb` imports Rhubarb Lip Sync tracks (TSV, JSON, XML).
* :mod:`~woz_app.lipsync.espeak` speaks text with exact phone timings (ground truth, TTS).

>>> from woz_app.lipsync import TrackPhone, phones_to_visemes
>>> cues = phones_to_visemes([TrackPhone("B", 0.1, 0.16), TrackPhone("AY", 0.16, 0.4)], 0.6)
>>> [c.viseme.value for c in cues]
['sil', 'PP', 'aa', 'ih', 'sil']
"""

from __future__ import annotations

from woz_app.lipsync.coarticulation import DOMINANCE, Coarticulation, phones_to_visemes
from woz_app.lipsync.errors import (
    AlignerUnavailableError,
    EspeakUnavailableError,
    LipsyncError,
    TrackFileError,
)
from woz_app.lipsync.phonemes import PHONE_VISEMES, ipa_to_arpabet, phone_visemes
from woz_app.lipsync.pipeline import Lipsyncer, LipsyncResult
from woz_app.lipsync.rhubarb import (
    RHUBARB_VISEMES,
    RhubarbShape,
    RhubarbTrack,
    load_rhubarb,
    parse_rhubarb,
    rhubarb_to_track,
)
from woz_app.lipsync.track import (
    TRACK_VERSION,
    LipsyncTrack,
    TrackPhone,
    TrackWord,
    VisemeCue,
    load_track,
    track_from_json,
    track_to_json,
    write_track_text,
)
from woz_app.lipsync.visemes import VISEME_NAMES, Viseme, parse_viseme

__all__ = [
    "DOMINANCE",
    "PHONE_VISEMES",
    "RHUBARB_VISEMES",
    "TRACK_VERSION",
    "VISEME_NAMES",
    "AlignerUnavailableError",
    "Coarticulation",
    "EspeakUnavailableError",
    "LipsyncError",
    "LipsyncResult",
    "LipsyncTrack",
    "Lipsyncer",
    "RhubarbShape",
    "RhubarbTrack",
    "TrackFileError",
    "TrackPhone",
    "TrackWord",
    "Viseme",
    "VisemeCue",
    "ipa_to_arpabet",
    "load_rhubarb",
    "load_track",
    "parse_rhubarb",
    "parse_viseme",
    "phone_visemes",
    "phones_to_visemes",
    "rhubarb_to_track",
    "track_from_json",
    "track_to_json",
    "write_track_text",
]
