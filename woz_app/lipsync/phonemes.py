"""Phone sets: ARPAbet (pocketsphinx's en-us model) → Oculus visemes, and IPA → ARPAbet.

The viseme table is the Oculus column of formats.md §4.4.  Diphthongs map to two visemes (the
mouth moves from the first to the second; :mod:`~woz_app.lipsync.coarticulation` splits the
phone 60/40 as Rhubarb does).  ``HH`` has no shape of its own: it takes the next vowel's.
Silence and the aligner's noise models (``SIL``, ``NSN``, ``SPN``) are ``sil``.

>>> [v.value for v in PHONE_VISEMES["AY"]]
['aa', 'ih']
>>> ipa_to_arpabet("z_ˈoːɹ_b_l_æ_k_s")
['Z', 'AO', 'R', 'B', 'L', 'AE', 'K', 'S']
"""

from __future__ import annotations

import unicodedata
from collections.abc import Mapping
from types import MappingProxyType

from woz_app.lipsync.visemes import Viseme

__all__ = [
    "ARPABET",
    "PHONE_VISEMES",
    "SILENCE_PHONES",
    "ipa_to_arpabet",
    "phone_visemes",
]

_V = Viseme

PHONE_VISEMES: Mapping[str, tuple[Viseme, ...]] = MappingProxyType(
    {
        "AA": (_V.AA,),
        "AE": (_V.AA,),
        "AH": (_V.AA,),
        "AO": (_V.OH,),
        "AW": (_V.AA, _V.OU),
        "AY": (_V.AA, _V.IH),
        "EH": (_V.E,),
        "ER": (_V.RR,),
        "EY": (_V.E, _V.IH),
        "IH": (_V.IH,),
        "IY": (_V.IH,),
        "OW": (_V.OH, _V.OU),
        "OY": (_V.OH, _V.IH),
        "UH": (_V.OU,),
        "UW": (_V.OU,),
        "P": (_V.PP,),
        "B": (_V.PP,),
        "M": (_V.PP,),
        "F": (_V.FF,),
        "V": (_V.FF,),
        "TH": (_V.TH,),
        "DH": (_V.TH,),
        "T": (_V.DD,),
        "D": (_V.DD,),
        "N": (_V.NN,),
        "L": (_V.NN,),
        "K": (_V.KK,),
        "G": (_V.KK,),
        "NG": (_V.KK,),
        "CH": (_V.CH,),
        "JH": (_V.CH,),
        "SH": (_V.CH,),
        "ZH": (_V.CH,),
        "S": (_V.SS,),
        "Z": (_V.SS,),
        "R": (_V.RR,),
        "W": (_V.OU,),
        "Y": (_V.IH,),
        "HH": (),
        "SIL": (_V.SIL,),
    }
)
"""ARPAbet phone → its visemes (one, two for a diphthong, none for ``HH``)."""

ARPABET: frozenset[str] = frozenset(p for p in PHONE_VISEMES if p != "SIL")
"""The 39 ARPAbet phones of CMUdict (no stress digits)."""

SILENCE_PHONES: frozenset[str] = frozenset({"SIL", "NSN", "SPN", "+NSN+", "+SPN+", "<sil>"})
"""Names the aligner gives silence and noise; all are ``sil``."""


def phone_visemes(phone: str) -> tuple[Viseme, ...]:
    """Return the visemes of an ARPAbet ``phone`` (stress digits ignored; unknown → ``sil``)."""
    name = phone.strip().upper().rstrip("012")
    if name in SILENCE_PHONES or phone in SILENCE_PHONES:
        return (Viseme.SIL,)
    return PHONE_VISEMES.get(name, (Viseme.SIL,))


# Longest match first; stress, length, syllabicity and tie marks are removed before lookup.
_IPA: dict[str, tuple[str, ...]] = {
    "aɪɚ": ("AY", "ER"),
    "aʊɚ": ("AW", "ER"),
    "ɚɹ": ("ER",),
    "ɜɹ": ("ER",),
    "oɹ": ("AO", "R"),
    "ɔɹ": ("AO", "R"),
    "ɑɹ": ("AA", "R"),
    "ʊɹ": ("UH", "R"),
    "ɪɹ": ("IH", "R"),
    "ɛɹ": ("EH", "R"),
    "eɹ": ("EH", "R"),
    "əl": ("AH", "L"),
    "aɪ": ("AY",),
    "aʊ": ("AW",),
    "eɪ": ("EY",),
    "oʊ": ("OW",),
    "əʊ": ("OW",),
    "ɔɪ": ("OY",),
    "tʃ": ("CH",),
    "dʒ": ("JH",),
    "ɑ": ("AA",),
    "ɒ": ("AA",),
    "a": ("AA",),
    "æ": ("AE",),
    "ʌ": ("AH",),
    "ə": ("AH",),
    "ɐ": ("AH",),
    "ɔ": ("AO",),
    "ɛ": ("EH",),
    "ɜ": ("ER",),
    "ɝ": ("ER",),
    "ɚ": ("ER",),
    "e": ("EY",),
    "ɪ": ("IH",),
    "ᵻ": ("IH",),
    "i": ("IY",),
    "o": ("OW",),
    "ʊ": ("UH",),
    "u": ("UW",),
    "y": ("UW",),
    "ø": ("ER",),
    "œ": ("ER",),
    "p": ("P",),
    "b": ("B",),
    "t": ("T",),
    "d": ("D",),
    "k": ("K",),
    "g": ("G",),
    "ɡ": ("G",),
    "f": ("F",),
    "v": ("V",),
    "θ": ("TH",),
    "ð": ("DH",),
    "s": ("S",),
    "z": ("Z",),
    "ʃ": ("SH",),
    "ʒ": ("ZH",),
    "h": ("HH",),
    "ç": ("HH",),
    "m": ("M",),
    "n": ("N",),
    "ɲ": ("N",),
    "ŋ": ("NG",),
    "l": ("L",),
    "ɫ": ("L",),
    "ɬ": ("L",),
    "ʎ": ("L",),
    "ɹ": ("R",),
    "r": ("R",),
    "ʁ": ("R",),
    "ʀ": ("R",),
    "ɾ": ("T",),
    "ʔ": ("T",),
    "w": ("W",),
    "ʍ": ("W",),
    "j": ("Y",),
    "x": ("K",),
    "β": ("V",),
    "ɣ": ("G",),
}
_LONGEST = max(len(k) for k in _IPA)
_DROP = frozenset("ˈˌːˑ_-.|‿͡ \t")


def ipa_to_arpabet(ipa: str) -> list[str]:
    """Return the ARPAbet phones of an IPA string (espeak-ng's output, formats.md §4.4).

    Stress (ˈ ˌ), length (ː), combining marks (syllabic ̩, ties) and separators are ignored;
    symbols without an English counterpart are skipped.  ``ɾ`` (flap) and ``ʔ`` become ``T``.
    """
    text = "".join(
        ch
        for ch in unicodedata.normalize("NFC", ipa)
        if ch not in _DROP and not unicodedata.combining(ch)
    )
    out: list[str] = []
    i = 0
    while i < len(text):
        for size in range(min(_LONGEST, len(text) - i), 0, -1):
            found = _IPA.get(text[i : i + size])
            if found is not None:
                out.extend(found)
                i += size
                break
        else:
            i += 1
    return out
