"""Speech synthesis for free text and for building utterance libraries (DESIGN §5, §11).

festival with the US English ``cmu_us_slt_arctic_hts`` voice when it is installed, else
espeak-ng; both report their own phone timings, which drive the lips directly
(:meth:`Speech.track`).  Synthesizers run as subprocesses or through ``ctypes``: no Qt, no
audio device.
"""

from __future__ import annotations

from woz_app.speech.errors import SpeechError, SynthesizerUnavailableError
from woz_app.speech.speech import Speech, read_wav, write_wav
from woz_app.speech.synthesizer import SYNTHESIZERS, Synthesizer, open_synthesizer

__all__ = [
    "SYNTHESIZERS",
    "Speech",
    "SpeechError",
    "Synthesizer",
    "SynthesizerUnavailableError",
    "open_synthesizer",
    "read_wav",
    "write_wav",
]
