r"""Phones → viseme cues with coarticulation: dominance curves, closures, pauses, no flicker.

Each phone becomes one target viseme (two for a diphthong, split 60/40; ``HH`` takes the
next vowel's) with a *dominance*: how strongly the lips must show it (Cohen & Massaro's
model).  A segment dominates fully over its interval and, ``lead_s`` earlier, already before
it; outside, its dominance decays exponentially, more slowly before the segment (anticipation,
``anticipation_s``) than after it (carry-over, ``carryover_s``).  At every instant the viseme
of greatest dominance is shown; on a tie the later segment wins (the mouth moves ahead)::

    dominance
      1.0 |            ____PP____
          |   aa      /          \      ih
      0.7 |_______   /            \   ______
          |       \_/              \_/
          +--------|-------|-------|--------> t
                  aa      PP      ih     (acoustic boundaries)

Tongue consonants (``DD``, ``nn``, ``kk``) are weak, so between vowels the lips mostly keep the
vowels' shapes; ``PP`` and ``FF`` are strong, so the lips close for p/b/m even when short.  A
closure has no carry-over (the lips open at its release), and a pause neither is anticipated
(the mouth does not go to rest before the sound ends) nor carries over (it leaves the rest
``lead_s`` before the next sound).  Then three hard rules:

1. every p/b/m shows ``PP`` for at least ``min_cue_s`` (the lips close fully);
2. no cue is shorter than ``min_cue_s`` (one video frame): a short cue goes to the stronger
   neighbour, a short ``PP`` grows instead;
3. a silence of at least ``pause_s`` between phones is a pause, shown as ``sil`` (at rest);
   shorter gaps (stop closures) are bridged by their neighbours.

Cues are contiguous from 0 to the duration, on a 5 ms grid.

>>> from woz_app.lipsync.track import TrackPhone
>>> cues = phones_to_visemes([TrackPhone("M", 0.2, 0.3), TrackPhone("AA", 0.3, 0.5)], 0.8)
>>> [(c.viseme.value, round(c.start, 3), round(c.end, 3)) for c in cues]
[('sil', 0.0, 0.165), ('PP', 0.165, 0.3), ('aa', 0.3, 0.5), ('sil', 0.5, 0.8)]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import numpy.typing as npt

from woz_app.lipsync.errors import LipsyncError
from woz_app.lipsync.phonemes import phone_visemes
from woz_app.lipsync.track import TrackPhone, VisemeCue
from woz_app.lipsync.visemes import Viseme

__all__ = ["DOMINANCE", "Coarticulation", "phones_to_visemes"]

_V = Viseme

DOMINANCE: Mapping[Viseme, float] = MappingProxyType(
    {
        _V.PP: 1.0,
        _V.FF: 0.9,
        _V.OU: 0.75,
        _V.OH: 0.75,
        _V.AA: 0.7,
        _V.E: 0.7,
        _V.IH: 0.7,
        _V.CH: 0.6,
        _V.SS: 0.5,
        _V.TH: 0.5,
        _V.RR: 0.45,
        _V.DD: 0.35,
        _V.NN: 0.35,
        _V.KK: 0.3,
        _V.SIL: 0.01,
    }
)
"""How strongly each viseme must show (0–1): lips (PP, FF) most, tongue consonants least."""

_PAUSE_DOMINANCE = 0.95
_GRID_S = 0.005
_REACH_S = 0.4


@dataclass(frozen=True, slots=True)
class Coarticulation:
    """Settings of :func:`phones_to_visemes` (seconds).

    Attributes
    ----------
    min_cue_s
        The shortest cue (one video frame; default 1/30 s).  Must be ≥ 5 ms.
    pause_s
        A silence at least this long is a pause (``sil``); shorter ones are bridged.
    lead_s
        How much earlier than its sound a segment takes full dominance.
    anticipation_s, carryover_s
        Decay constants of the dominance before and after a segment.
    """

    min_cue_s: float = 1.0 / 30.0
    pause_s: float = 0.12
    lead_s: float = 0.03
    anticipation_s: float = 0.06
    carryover_s: float = 0.03

    def __post_init__(self) -> None:
        for name in ("min_cue_s", "pause_s", "lead_s", "anticipation_s", "carryover_s"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0 or value > 5.0:
                raise LipsyncError(f"coarticulation: {name} must be 0–5 s, not {value}")
        if self.min_cue_s < _GRID_S:
            raise LipsyncError(f"coarticulation: min_cue_s must be ≥ {_GRID_S} s")


@dataclass(frozen=True, slots=True)
class _Segment:
    viseme: Viseme
    start: float
    end: float
    weight: float
    lead: float
    anticipation: float
    carryover: float
    closure: bool


def _segments(phones: Sequence[TrackPhone], duration: float, s: Coarticulation) -> list[_Segment]:
    """Targets of the phones and of the silences between them, in time order."""
    speech: list[tuple[tuple[Viseme, ...], float, float, bool]] = []
    ordered = sorted(phones, key=lambda p: (p.start, p.end))
    for k, phone in enumerate(ordered):
        start, end = max(0.0, phone.start), min(duration, phone.end)
        if end <= start:
            continue
        visemes = phone_visemes(phone.phone)
        if visemes == (Viseme.SIL,):
            continue
        if not visemes:  # HH: the shape of the next vowel (or the previous sound's)
            nxt = next(
                (
                    phone_visemes(p.phone)
                    for p in ordered[k + 1 : k + 2]
                    if p.start - end < 0.05 and phone_visemes(p.phone)
                ),
                (),
            )
            visemes = nxt[:1] if nxt and nxt != (Viseme.SIL,) else ()
            if not visemes:
                continue
        speech.append((visemes, start, end, phone.phone.upper().rstrip("012") in {"P", "B", "M"}))
    out: list[_Segment] = []
    t = 0.0
    for visemes, start, end, closure in speech:
        start = max(start, t)
        if end <= start:
            continue
        if start > t:
            out.append(_silence(t, start, s, first=not out))
        if len(visemes) == 2:
            mid = start + 0.6 * (end - start)
            out.append(_speech(visemes[0], start, mid, s, closure))
            out.append(_speech(visemes[1], mid, end, s, closure))
        else:
            out.append(_speech(visemes[0], start, end, s, closure))
        t = end
    if t < duration:
        out.append(_silence(t, duration, s, last=True))
    return out


def _speech(viseme: Viseme, start: float, end: float, s: Coarticulation, closure: bool) -> _Segment:
    # A closure releases crisply: the lips open at the end of p/b/m, not after it.
    carryover = 0.0 if viseme is Viseme.PP else s.carryover_s
    return _Segment(
        viseme, start, end, DOMINANCE[viseme], s.lead_s, s.anticipation_s, carryover, closure
    )


def _silence(
    start: float, end: float, s: Coarticulation, *, first: bool = False, last: bool = False
) -> _Segment:
    # Before the first and after the last sound the mouth is at rest as soon as it can show.
    pause = end - start >= (s.min_cue_s if first or last else s.pause_s)
    if not pause:
        return _Segment(
            Viseme.SIL, start, end, DOMINANCE[Viseme.SIL], 0.0, 0.0, s.carryover_s, False
        )
    # A pause holds the rest fully, without anticipation or carry-over: the mouth does not
    # close before the sound ends, and leaves the rest lead_s before the next sound starts.
    if not last:
        end = max(start, end - s.lead_s)
    return _Segment(Viseme.SIL, start, end, _PAUSE_DOMINANCE, 0.0, 0.0, 0.0, False)


def _winners(
    segments: Sequence[_Segment], times: npt.NDArray[np.float64], s: Coarticulation
) -> npt.NDArray[np.int64]:
    best = np.full(len(times), -1.0)
    who = np.zeros(len(times), dtype=np.int64)
    for i, seg in enumerate(segments):
        lo = int(np.searchsorted(times, seg.start - seg.lead - _REACH_S))
        hi = int(np.searchsorted(times, seg.end + _REACH_S))
        t = times[lo:hi]
        onset = seg.start - seg.lead
        dom = np.full(len(t), seg.weight)
        before = t < onset
        after = t >= seg.end
        if seg.anticipation > 0:
            dom[before] = seg.weight * np.exp(-(onset - t[before]) / seg.anticipation)
        else:
            dom[before] = 0.0
        if seg.carryover > 0:
            dom[after] = seg.weight * np.exp(-(t[after] - seg.end) / seg.carryover)
        else:
            dom[after] = 0.0
        take = dom >= best[lo:hi]
        best[lo:hi][take] = dom[take]
        who[lo:hi][take] = i
    return who


@dataclass(slots=True)
class _Run:
    viseme: Viseme
    start: float
    end: float

    @property
    def length(self) -> float:
        return self.end - self.start


def _runs(labels: Sequence[Viseme], times: npt.NDArray[np.float64], duration: float) -> list[_Run]:
    runs: list[_Run] = []
    for k, label in enumerate(labels):
        if runs and runs[-1].viseme is label:
            continue
        if runs:
            runs[-1].end = float(times[k])
        runs.append(_Run(label, float(times[k]), duration))
    if runs:
        runs[0].start = 0.0
    return runs


def phones_to_visemes(
    phones: Sequence[TrackPhone], duration: float, settings: Coarticulation | None = None
) -> tuple[VisemeCue, ...]:
    """Return contiguous viseme cues over ``[0, duration]`` for ``phones`` (ARPAbet).

    Phones may be unsorted, overlap or reach past ``duration`` (they are clipped); silence
    phones and unknown names count as silence.  ``duration`` 0 gives no cues.

    Raises
    ------
    LipsyncError
        ``duration`` is negative or not finite.
    """
    s = settings or Coarticulation()
    if not math.isfinite(duration) or duration < 0:
        raise LipsyncError(f"duration must be a finite number ≥ 0, not {duration}")
    if duration == 0:
        return ()
    segments = _segments(phones, duration, s)
    steps = max(1, round(duration / _GRID_S))
    times = np.minimum(np.arange(steps) * _GRID_S, duration)
    centres = times + _GRID_S / 2
    who = _winners(segments, centres, s)
    labels = [segments[int(i)].viseme for i in who]
    for seg in segments:
        if seg.closure:
            _force_closure(labels, seg, s)
    runs = _runs(labels, times, duration)
    runs = _no_flicker(runs, s.min_cue_s)
    return tuple(VisemeCue(r.viseme, r.start, r.end) for r in runs)


def _force_closure(labels: list[Viseme], seg: _Segment, s: Coarticulation) -> None:
    """Make sure ``PP`` shows for ``min_cue_s`` inside (or centred on) a p/b/m segment."""
    a = math.floor(seg.start / _GRID_S)
    b = max(math.ceil(seg.end / _GRID_S), a + 1)
    shown = sum(1 for k in range(a, min(b, len(labels))) if labels[k] is Viseme.PP)
    need = math.ceil(s.min_cue_s / _GRID_S - 1e-9)
    if shown >= min(need, b - a) and shown > 0:
        return
    centre = (a + b) // 2
    lo = max(0, centre - need // 2)
    hi = min(len(labels), lo + need)
    for k in range(lo, hi):
        labels[k] = Viseme.PP


def _no_flicker(runs: list[_Run], min_s: float) -> list[_Run]:
    """Remove cues shorter than ``min_s``: a short PP grows, others join a neighbour."""
    eps = 1e-9
    for _ in range(4 * len(runs) + 4):
        short = [k for k, r in enumerate(runs) if r.length < min_s - eps]
        if not short or len(runs) == 1:
            break
        k = min(short, key=lambda j: runs[j].length)
        if not (runs[k].viseme is Viseme.PP and _grow(runs, k, min_s)):
            _absorb(runs, k)
        runs = _merge(runs)
    return runs


def _grow(runs: list[_Run], k: int, min_s: float) -> bool:
    """Widen run ``k`` to ``min_s``, taking time from both neighbours; False if impossible."""
    run = runs[k]
    lack = min_s - run.length
    left = runs[k - 1] if k > 0 else None
    right = runs[k + 1] if k + 1 < len(runs) else None
    left_room = left.length if left is not None else 0.0
    right_room = right.length if right is not None else 0.0
    if left_room + right_room < lack:
        return False
    take_left = min(left_room, max(lack / 2, lack - right_room))
    take_right = lack - take_left
    run.start -= take_left
    run.end += take_right
    if left is not None:
        left.end = run.start
    if right is not None:
        right.start = run.end
    runs[:] = [r for r in runs if r.length > 1e-9]
    return True


def _absorb(runs: list[_Run], k: int) -> None:
    """Give run ``k``'s time to the neighbour of greater dominance (PP first)."""
    left = runs[k - 1] if k > 0 else None
    right = runs[k + 1] if k + 1 < len(runs) else None
    if right is None or (left is not None and DOMINANCE[left.viseme] >= DOMINANCE[right.viseme]):
        assert left is not None
        left.end = runs[k].end
    else:
        right.start = runs[k].start
    del runs[k]


def _merge(runs: list[_Run]) -> list[_Run]:
    out: list[_Run] = []
    for run in runs:
        if out and out[-1].viseme is run.viseme:
            out[-1].end = run.end
        else:
            out.append(run)
    return out
