"""The 15 Oculus (Meta) visemes, in their fixed order, and the names other rigs give them.

The order and spelling are those of ``XrFaceTrackingVisemeMETA`` (formats.md §4.2); viseme
tracks (DESIGN §5) write these names.  Ready Player Me and TalkingHead spell the last three
``I``, ``O``, ``U`` and prefix morph names with ``viseme_``; :func:`parse_viseme` accepts all.

>>> Viseme.PP.value, Viseme.PP.index
('PP', 1)
>>> parse_viseme("viseme_O")
<Viseme.OH: 'oh'>
"""

from __future__ import annotations

from enum import Enum

from woz_app.lipsync.errors import LipsyncError

__all__ = ["VISEME_NAMES", "Viseme", "parse_viseme"]


class Viseme(Enum):
    """One of the 15 Oculus visemes; ``value`` is the name written in tracks."""

    SIL = "sil"
    PP = "PP"
    FF = "FF"
    TH = "TH"
    DD = "DD"
    KK = "kk"
    CH = "CH"
    SS = "SS"
    NN = "nn"
    RR = "RR"
    AA = "aa"
    E = "E"
    IH = "ih"
    OH = "oh"
    OU = "ou"

    @property
    def index(self) -> int:
        """The enum value 0–14 of ``XR_META_face_tracking_visemes``."""
        return _ORDER.index(self)


_ORDER: tuple[Viseme, ...] = tuple(Viseme)

VISEME_NAMES: tuple[str, ...] = tuple(v.value for v in Viseme)
"""The 15 names in Oculus order: ``sil, PP, FF, TH, DD, kk, CH, SS, nn, RR, aa, E, ih, oh, ou``."""

_ALIASES: dict[str, Viseme] = {
    **{v.value.lower(): v for v in Viseme},
    "i": Viseme.IH,
    "o": Viseme.OH,
    "u": Viseme.OU,
    "rest": Viseme.SIL,
    "silence": Viseme.SIL,
}


def parse_viseme(name: str) -> Viseme:
    """Return the viseme called ``name``: Oculus, Ready Player Me or ``viseme_``-prefixed.

    Matching ignores case and a ``viseme_`` prefix (``"viseme_PP"``, ``"pp"``, ``"I"``).

    Raises
    ------
    LipsyncError
        Not a viseme name.
    """
    key = name.strip()
    if key.lower().startswith("viseme_"):
        key = key[len("viseme_") :]
    found = _ALIASES.get(key.lower())
    if found is None:
        raise LipsyncError(f"unknown viseme '{name[:40]}' (one of {', '.join(VISEME_NAMES)})")
    return found
