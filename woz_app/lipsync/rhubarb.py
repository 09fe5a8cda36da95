r"""Import Rhubarb Lip Sync tracks (TSV, JSON, XML) as Oculus viseme tracks.

Rhubarb (formats.md §4.1) writes mouth shapes A–H and X:

=====  ============================================  ========
shape  mouth                                         viseme
=====  ============================================  ========
A      closed, lips pressed (P B M)                  ``PP``
B      slightly open, teeth clenched (K S T, EE)     ``SS``
C      open (EH AE)                                  ``E``
D      wide open (AA)                                ``aa``
E      slightly rounded (AO ER)                      ``oh``
F      puckered (UW OW W)                            ``ou``
G      upper teeth on lower lip (F V)                ``FF``
H      tongue raised, long L                         ``nn``
X      idle, at rest                                 ``sil``
=====  ============================================  ========

Formats: **TSV** ``time<TAB>shape`` per line, each shape holding until the next line, the
last line marking the end; **JSON** ``{"metadata": {"soundFile", "duration"}, "mouthCues":
[{"start", "end", "value"}]}``; **XML** ``<rhubarbResult><metadata>…<mouthCues><mouthCue
start end>X</mouthCue>…``.  The JSON example in Rhubarb's own documentation has a trailing
comma after the last cue; it is accepted.

>>> hi = "0.00\tX\n0.05\tD\n0.27\tC\n0.31\tB\n0.43\tX\n0.47\tX\n"  # formats.md §4.1
>>> track = parse_rhubarb_tsv(hi, "hi.tsv")
>>> [(c.shape.value, c.start, c.end) for c in track.cues][:2], track.duration
([('X', 0.0, 0.05), ('D', 0.05, 0.27)], 0.47)
>>> [c.viseme.value for c in rhubarb_to_track(track, "hi.wav").visemes]
['sil', 'aa', 'E', 'SS', 'sil']
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from types import MappingProxyType
from typing import Any

from woz_app.errors import InputLimitError
from woz_app.limits import Limits, current_limits
from woz_app.lipsync.errors import TrackFileError
from woz_app.lipsync.track import LipsyncTrack, VisemeCue
from woz_app.lipsync.visemes import Viseme
from woz_app.safe_files import decode_text, parse_json, read_bytes

__all__ = [
    "RHUBARB_VISEMES",
    "RhubarbCue",
    "RhubarbShape",
    "RhubarbTrack",
    "load_rhubarb",
    "parse_rhubarb",
    "parse_rhubarb_json",
    "parse_rhubarb_tsv",
    "parse_rhubarb_xml",
    "rhubarb_to_track",
]


class RhubarbShape(Enum):
    """Rhubarb's mouth shapes: basic A–F, extended G, H and X."""

    A = "A"
    B = "B"
    C = "C"
    D = "D"
    E = "E"
    F = "F"
    G = "G"
    H = "H"
    X = "X"


RHUBARB_VISEMES: Mapping[RhubarbShape, Viseme] = MappingProxyType(
    {
        RhubarbShape.A: Viseme.PP,
        RhubarbShape.B: Viseme.SS,
        RhubarbShape.C: Viseme.E,
        RhubarbShape.D: Viseme.AA,
        RhubarbShape.E: Viseme.OH,
        RhubarbShape.F: Viseme.OU,
        RhubarbShape.G: Viseme.FF,
        RhubarbShape.H: Viseme.NN,
        RhubarbShape.X: Viseme.SIL,
    }
)
"""The Oculus viseme shown for each Rhubarb shape (the table above)."""

_SHAPES = {s.value: s for s in RhubarbShape}
_GAP_TOLERANCE_S = 0.011  # Rhubarb writes 2 decimals


@dataclass(frozen=True, slots=True)
class RhubarbCue:
    """A Rhubarb mouth shape held from ``start`` to ``end`` seconds."""

    shape: RhubarbShape
    start: float
    end: float


@dataclass(frozen=True, slots=True)
class RhubarbTrack:
    """A Rhubarb result: contiguous cues from 0 to ``duration`` seconds."""

    sound_file: str
    duration: float
    cues: tuple[RhubarbCue, ...]


def rhubarb_to_track(track: RhubarbTrack, audio: str | None = None) -> LipsyncTrack:
    """Return ``track`` as a viseme track (no words or phones; equal neighbours merged)."""
    cues: list[VisemeCue] = []
    for cue in track.cues:
        viseme = RHUBARB_VISEMES[cue.shape]
        if cue.end <= cue.start:
            continue
        if cues and cues[-1].viseme is viseme:
            cues[-1] = VisemeCue(viseme, cues[-1].start, cue.end)
        else:
            cues.append(VisemeCue(viseme, cue.start, cue.end))
    if not cues and track.duration > 0:
        cues.append(VisemeCue(Viseme.SIL, 0.0, track.duration))
    name = audio if audio is not None else track.sound_file
    return LipsyncTrack(name, track.duration, (), (), tuple(cues), "rhubarb")


def load_rhubarb(path: Path | str, *, limits: Limits | None = None) -> RhubarbTrack:
    """Read a Rhubarb TSV, JSON or XML file (told apart by its first character).

    Raises
    ------
    InputFileError, InputLimitError
        Unreadable, too large (``max_text_mb``), too many cues (``max_track_cues``).
    TrackFileError
        Not a valid Rhubarb track; the message names the file and the line or cue.
    """
    data = read_bytes(path, "max_text_mb", what="Rhubarb track", limits=limits)
    return parse_rhubarb(decode_text(data, path, what="Rhubarb track"), path, limits=limits)


def parse_rhubarb(text: str, path: Path | str, *, limits: Limits | None = None) -> RhubarbTrack:
    """Parse a Rhubarb track of any of the three formats from ``text``."""
    head = text.lstrip()[:1]
    if head in ("{", "["):
        return parse_rhubarb_json(text, path, limits=limits)
    if head == "<":
        return parse_rhubarb_xml(text, path, limits=limits)
    return parse_rhubarb_tsv(text, path, limits=limits)


def parse_rhubarb_tsv(text: str, path: Path | str, *, limits: Limits | None = None) -> RhubarbTrack:
    """Parse Rhubarb's TSV: ``time<TAB>shape`` lines, the last one the end of the recording.

    Blank lines are ignored; a tab or spaces separate the fields.  A first time above 0 gets
    an ``X`` cue from 0.
    """
    lim = limits if limits is not None else current_limits()
    rows: list[tuple[float, RhubarbShape]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        if len(rows) >= lim.max_track_cues:
            raise _too_many(path, lim)
        fields = line.split()
        if len(fields) != 2:
            raise TrackFileError(f"{path}: line {number}: expected 'time<TAB>shape'")
        t = _seconds(fields[0], path, f"line {number}", lim)
        shape = _SHAPES.get(fields[1].upper())
        if shape is None:
            raise TrackFileError(f"{path}: line {number}: the shape is not one of A–H or X")
        if rows and t < rows[-1][0]:
            raise TrackFileError(f"{path}: line {number}: time goes backwards")
        rows.append((t, shape))
    if len(rows) < 2:
        raise TrackFileError(f"{path}: a Rhubarb TSV needs at least two lines (start and end)")
    cues: list[RhubarbCue] = []
    if rows[0][0] > 0:
        cues.append(RhubarbCue(RhubarbShape.X, 0.0, rows[0][0]))
    for (t, shape), (t_next, _) in itertools.pairwise(rows):
        if t_next > t:
            cues.append(RhubarbCue(shape, t, t_next))
    return RhubarbTrack("", rows[-1][0], tuple(cues))


_STRING_OR_TRAILING_COMMA = re.compile(r'("(?:[^"\\]|\\.)*")|,(\s*[\]}])')


def parse_rhubarb_json(
    text: str, path: Path | str, *, limits: Limits | None = None
) -> RhubarbTrack:
    """Parse Rhubarb's JSON (a trailing comma after the last cue, as documented, is allowed)."""
    lim = limits if limits is not None else current_limits()
    try:
        value = parse_json(text, path, what="Rhubarb track", limits=lim)
    except InputLimitError:
        raise
    except ValueError:
        relaxed = _STRING_OR_TRAILING_COMMA.sub(lambda m: m.group(1) or m.group(2), text)
        try:
            value = parse_json(relaxed, path, what="Rhubarb track", limits=lim)
        except InputLimitError:
            raise
        except ValueError as exc:
            raise TrackFileError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(value, Mapping):
        raise TrackFileError(f"{path}: a Rhubarb JSON track is an object")
    meta = value.get("metadata", {})
    if not isinstance(meta, Mapping):
        raise TrackFileError(f"{path}: 'metadata' must be an object")
    sound = meta.get("soundFile", "")
    if not isinstance(sound, str):
        raise TrackFileError(f"{path}: metadata.soundFile must be a string")
    entries = value.get("mouthCues")
    if not isinstance(entries, list):
        raise TrackFileError(f"{path}: 'mouthCues' must be a list")
    if len(entries) > lim.max_track_cues:
        raise _too_many(path, lim)
    raw: list[tuple[float, float, str, str]] = []
    for i, entry in enumerate(entries):
        where = f"mouthCues[{i}]"
        if not isinstance(entry, Mapping):
            raise TrackFileError(f"{path}: {where} must be an object")
        shape = entry.get("value")
        if not isinstance(shape, str):
            raise TrackFileError(f"{path}: {where}: 'value' must be a shape letter")
        raw.append(
            (
                _seconds(entry.get("start"), path, f"{where}.start", lim),
                _seconds(entry.get("end"), path, f"{where}.end", lim),
                shape,
                where,
            )
        )
    duration = meta.get("duration")
    total = (
        _seconds(duration, path, "metadata.duration", lim)
        if duration is not None
        else (raw[-1][1] if raw else 0.0)
    )
    return RhubarbTrack(sound[:4096], total, _cues(raw, total, path))


def parse_rhubarb_xml(text: str, path: Path | str, *, limits: Limits | None = None) -> RhubarbTrack:
    """Parse Rhubarb's XML (``<rhubarbResult>``), through defusedxml."""
    import xml.etree.ElementTree as ET

    from defusedxml import DefusedXmlException
    from defusedxml.ElementTree import fromstring

    lim = limits if limits is not None else current_limits()
    try:
        root: Any = fromstring(text.encode("utf-8"))
    except (ET.ParseError, DefusedXmlException, ValueError) as exc:
        raise TrackFileError(f"{path}: not valid XML ({type(exc).__name__})") from None
    if root.tag != "rhubarbResult":
        raise TrackFileError(f"{path}: the root element must be <rhubarbResult>")
    sound = root.findtext("metadata/soundFile") or ""
    duration_text = root.findtext("metadata/duration")
    cue_elements = root.findall("mouthCues/mouthCue")
    if len(cue_elements) > lim.max_track_cues:
        raise _too_many(path, lim)
    raw = [
        (
            _seconds(e.get("start"), path, f"mouthCue {i + 1} start", lim),
            _seconds(e.get("end"), path, f"mouthCue {i + 1} end", lim),
            (e.text or "").strip(),
            f"mouthCue {i + 1}",
        )
        for i, e in enumerate(cue_elements)
    ]
    total = (
        _seconds(duration_text, path, "metadata duration", lim)
        if duration_text is not None
        else (raw[-1][1] if raw else 0.0)
    )
    return RhubarbTrack(sound[:4096], total, _cues(raw, total, path))


def _cues(
    raw: list[tuple[float, float, str, str]], duration: float, path: Path | str
) -> tuple[RhubarbCue, ...]:
    """Validate start/end/shape cues: ordered, contiguous (within 0.01 s), inside the duration."""
    cues: list[RhubarbCue] = []
    t = 0.0
    for start, end, name, where in raw:
        shape = _SHAPES.get(name.upper())
        if shape is None:
            raise TrackFileError(f"{path}: {where}: the shape is not one of A–H or X")
        if end < start:
            raise TrackFileError(f"{path}: {where} ends before it starts")
        if abs(start - t) > _GAP_TOLERANCE_S:
            raise TrackFileError(
                f"{path}: {where} starts at {start} s, not where the cue before ends ({t} s); "
                "Rhubarb cues are contiguous"
            )
        if end > duration + _GAP_TOLERANCE_S:
            raise TrackFileError(f"{path}: {where} ends after the duration ({duration} s)")
        end = min(end, duration)
        if end > t:
            cues.append(RhubarbCue(shape, t, end))
            t = end
    if cues and duration - t > _GAP_TOLERANCE_S:
        raise TrackFileError(f"{path}: the cues end at {t} s, before the duration ({duration} s)")
    if cues and t < duration:
        last = cues[-1]
        cues[-1] = RhubarbCue(last.shape, last.start, duration)
    return tuple(cues)


def _seconds(value: Any, path: Path | str, where: str, lim: Limits) -> float:
    if isinstance(value, bool) or value is None:
        raise TrackFileError(f"{path}: {where}: expected a time in seconds")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise TrackFileError(f"{path}: {where}: expected a time in seconds") from None
    if not math.isfinite(number) or number < 0:
        raise TrackFileError(f"{path}: {where}: a time must be finite and ≥ 0")
    if number > lim.max_duration_s:
        raise InputLimitError(
            f"{path}: {where}: {number} s is more than the limit max_duration_s="
            f"{lim.max_duration_s}; {Limits.how_to_raise('max_duration_s')}"
        )
    return number


def _too_many(path: Path | str, lim: Limits) -> InputLimitError:
    return InputLimitError(
        f"{path}: more Rhubarb cues than the limit max_track_cues={lim.max_track_cues}; "
        + Limits.how_to_raise("max_track_cues")
    )
