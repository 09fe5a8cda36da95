"""Phones → viseme cues: closures, anticipation, no flicker, rest in pauses (issue 10)."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from woz_app.lipsync import (
    PHONE_VISEMES,
    Coarticulation,
    LipsyncError,
    TrackPhone,
    Viseme,
    VisemeCue,
    phones_to_visemes,
)

FRAME = 1.0 / 30.0


def seq(*items: tuple[str, float]) -> list[TrackPhone]:
    """Phones back to back from 0.2 s; the name "_" is a gap (silence) of that length."""
    out: list[TrackPhone] = []
    t = 0.2
    for name, length in items:
        if name != "_":
            out.append(TrackPhone(name, t, t + length))
        t += length
    return out


def shown(cues: tuple[VisemeCue, ...], viseme: Viseme, a: float, b: float) -> float:
    return sum(max(0.0, min(b, c.end) - max(a, c.start)) for c in cues if c.viseme is viseme)


def at(cues: tuple[VisemeCue, ...], t: float) -> Viseme:
    return next(c.viseme for c in cues if c.start <= t < c.end)


def assert_contiguous(cues: tuple[VisemeCue, ...], duration: float) -> None:
    assert cues[0].start == 0.0
    assert cues[-1].end == pytest.approx(duration)
    for a, b in itertools.pairwise(cues):
        assert a.end == b.start
        assert a.viseme is not b.viseme  # equal neighbours are merged


def test_a_short_m_between_vowels_closes_the_lips_for_a_frame() -> None:
    phones = seq(("AA", 0.15), ("M", 0.02), ("AA", 0.15))
    cues = phones_to_visemes(phones, 0.8)
    pp = [c for c in cues if c.viseme is Viseme.PP]
    assert len(pp) == 1
    assert pp[0].duration >= FRAME - 1e-9
    assert shown(cues, Viseme.PP, phones[1].start, phones[1].end) > 0


@pytest.mark.parametrize("closure", ["P", "B", "M"])
def test_every_bilabial_shows_pp(closure: str) -> None:
    phones = seq(("S", 0.08), ("IY", 0.1), (closure, 0.05), ("IY", 0.1), ("T", 0.03))
    cues = phones_to_visemes(phones, 1.0)
    assert shown(cues, Viseme.PP, phones[2].start, phones[2].end) >= 0.03


def test_the_lips_open_when_the_closure_ends() -> None:
    phones = seq(("M", 0.1), ("AA", 0.2))
    cues = phones_to_visemes(phones, 1.0)
    assert at(cues, phones[1].start + 0.001) is Viseme.AA


def test_the_mouth_anticipates_the_next_shape() -> None:
    # The rounded vowel after "s t" starts showing before its sound: lead + dominance.
    phones = seq(("S", 0.08), ("T", 0.06), ("UW", 0.2))
    cues = phones_to_visemes(phones, 1.0)
    ou = next(c for c in cues if c.viseme is Viseme.OU)
    assert ou.start < phones[2].start - 0.02
    # and a vowel after a vowel of equal dominance still leads by lead_s
    phones = seq(("AA", 0.2), ("IY", 0.2))
    cues = phones_to_visemes(phones, 1.0)
    ih = next(c for c in cues if c.viseme is Viseme.IH)
    assert ih.start == pytest.approx(phones[1].start - Coarticulation().lead_s, abs=0.006)


def test_weak_tongue_consonants_between_vowels_take_the_vowels_shape() -> None:
    phones = seq(("AA", 0.15), ("D", 0.03), ("AA", 0.15))
    cues = phones_to_visemes(phones, 0.8)
    assert Viseme.DD not in {c.viseme for c in cues}


@pytest.mark.parametrize("fps", [24.0, 30.0, 60.0])
def test_no_cue_is_shorter_than_a_frame(fps: float) -> None:
    phones = seq(("K", 0.012), ("AA", 0.04), ("T", 0.01), ("S", 0.015), ("M", 0.008),
                 ("IY", 0.03), ("_", 0.02), ("F", 0.01), ("AO", 0.06))  # fmt: skip
    settings_ = Coarticulation(min_cue_s=1.0 / fps)
    cues = phones_to_visemes(phones, 0.7, settings_)
    assert min(c.duration for c in cues) >= 1.0 / fps - 1e-9
    assert Viseme.PP in {c.viseme for c in cues}


@pytest.mark.parametrize(("gap", "rests"), [(0.3, True), (0.12, True), (0.06, False)])
def test_the_mouth_rests_in_pauses_but_not_in_closures(gap: float, rests: bool) -> None:
    phones = seq(("AA", 0.15), ("_", gap), ("AA", 0.15))
    cues = phones_to_visemes(phones, 1.0)
    middle = phones[0].end + gap / 2
    assert (at(cues, middle) is Viseme.SIL) is rests


def test_rest_before_the_first_and_after_the_last_sound() -> None:
    phones = seq(("HH", 0.05), ("EH", 0.1), ("L", 0.05), ("OW", 0.2))
    cues = phones_to_visemes(phones, 1.0)
    assert cues[0].viseme is Viseme.SIL and cues[-1].viseme is Viseme.SIL
    assert cues[-1].start == pytest.approx(phones[-1].end, abs=0.006)


def test_hh_takes_the_shape_of_the_next_vowel() -> None:
    phones = seq(("HH", 0.06), ("UW", 0.2))
    cues = phones_to_visemes(phones, 1.0)
    assert [c.viseme for c in cues] == [Viseme.SIL, Viseme.OU, Viseme.SIL]
    assert cues[1].start <= phones[0].start


def test_diphthongs_move_from_the_first_shape_to_the_second() -> None:
    phones = seq(("AY", 0.3))
    cues = phones_to_visemes(phones, 1.0)
    assert [c.viseme for c in cues] == [Viseme.SIL, Viseme.AA, Viseme.IH, Viseme.SIL]
    split = phones[0].start + 0.6 * 0.3
    assert cues[2].start == pytest.approx(split - Coarticulation().lead_s, abs=0.006)


def test_silence_phones_and_unknown_names_are_silence() -> None:
    phones = [TrackPhone("SIL", 0.0, 0.5), TrackPhone("+NSN+", 0.5, 1.0)]
    assert [c.viseme for c in phones_to_visemes(phones, 1.0)] == [Viseme.SIL]


@pytest.mark.parametrize(
    ("phones", "duration", "expected"),
    [
        ([], 1.0, [Viseme.SIL]),
        ([], 0.0, []),
        ([TrackPhone("AA", 0.5, 2.0)], 1.0, [Viseme.SIL, Viseme.AA]),  # clipped at the end
        ([TrackPhone("AA", 0.3, 0.3)], 1.0, [Viseme.SIL]),  # empty phone
    ],
)
def test_edge_cases(phones: list[TrackPhone], duration: float, expected: list[Viseme]) -> None:
    assert [c.viseme for c in phones_to_visemes(phones, duration)] == expected


@pytest.mark.parametrize("duration", [-1.0, math.nan, math.inf])
def test_bad_durations_are_refused(duration: float) -> None:
    with pytest.raises(LipsyncError):
        phones_to_visemes([], duration)


@pytest.mark.parametrize("field", ["min_cue_s", "pause_s", "lead_s"])
@pytest.mark.parametrize("value", [-0.1, math.nan, 10.0])
def test_bad_settings_are_refused(field: str, value: float) -> None:
    with pytest.raises(LipsyncError, match=field):
        Coarticulation(**{field: value})


SPEECH_PHONES = sorted(p for p in PHONE_VISEMES if p != "SIL")


@st.composite
def phone_sequences(draw: st.DrawFn) -> tuple[list[TrackPhone], list[tuple[float, float]], float]:
    phones: list[TrackPhone] = []
    gaps: list[tuple[float, float]] = []
    t = draw(st.floats(0.0, 0.3))
    for _ in range(draw(st.integers(0, 25))):
        gap = draw(st.sampled_from([0.0, 0.0, 0.0, 0.02, 0.05, 0.2, 0.4]))
        if gap:
            gaps.append((t, t + gap))
        t += gap
        length = draw(st.floats(0.005, 0.3))
        phones.append(TrackPhone(draw(st.sampled_from(SPEECH_PHONES)), t, t + length))
        t += length
    duration = t + draw(st.floats(0.0, 0.5))
    return phones, gaps, max(duration, 0.01)


@settings(max_examples=150, deadline=None)
@given(phone_sequences(), st.sampled_from([1 / 24, 1 / 30, 1 / 60]))
def test_properties_of_every_track(
    case: tuple[list[TrackPhone], list[tuple[float, float]], float], min_cue: float
) -> None:
    phones, gaps, duration = case
    settings_ = Coarticulation(min_cue_s=min_cue)
    cues = phones_to_visemes(phones, duration, settings_)
    assert_contiguous(cues, duration)
    if len(cues) > 1:
        assert min(c.duration for c in cues) >= min_cue - 1e-9
    for phone in phones:
        if phone.phone in {"P", "B", "M"}:
            # the lips close at (or, for a closure shorter than a frame, right around) it
            assert shown(cues, Viseme.PP, phone.start - min_cue, phone.end + min_cue) > 0
    for a, b in gaps:
        if b - a >= settings_.pause_s and duration > b:
            assert at(cues, (a + b) / 2) is Viseme.SIL
    assert phones_to_visemes(phones, duration, settings_) == cues  # deterministic
