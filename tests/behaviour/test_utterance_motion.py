"""The utterance as a motion of its audio time: viseme weights, gestures, expression envelope."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.paths import REPO_ROOT
from woz_app.behaviour import (
    VRM_VOWEL_TABLE,
    Expression,
    Gesture,
    MouthCue,
    TimedGesture,
    UtteranceError,
    UtteranceMotion,
    VisemeMap,
    gesture_time,
    parse_gesture_time,
    utterance_motion,
    viseme_map,
)
from woz_app.character.character_file import read_character_file
from woz_app.motion import Keyframes, Pose
from woz_app.motion.names import VISEMES
from woz_app.motion.ops import smoothstep
from woz_app.motion.quat import from_euler

ADA_VISEMES = read_character_file(REPO_ROOT / "characters" / "ada" / "character.toml")["visemes"]
ADA = VisemeMap.from_table(ADA_VISEMES)

# "Papa", roughly: sil, PP, aa, PP, aa, sil
CUES = (
    MouthCue("sil", 0.0, 0.10),
    MouthCue("PP", 0.10, 0.18),
    MouthCue("aa", 0.18, 0.34),
    MouthCue("PP", 0.34, 0.42),
    MouthCue("aa", 0.42, 0.60),
    MouthCue("sil", 0.60, 0.80),
)


def _arm_swing(length: float = 1.0, name: str = "swing") -> Keyframes:
    """rightUpperArm 0° → 60° → 0° about Z, and browsUp 0 → 1 → 0."""
    q0, q1 = from_euler((0.0, 0.0, 0.0)), from_euler((0.0, 0.0, 60.0))
    return Keyframes.from_keys(
        rotations={"rightUpperArm": [(0.0, q0), (length / 2, q1), (length, q0)]},
        weights={"browsUp": [(0.0, 0.0), (length / 2, 1.0), (length, 0.0)]},
        duration=length,
        interpolation="linear",
        name=name,
    )


def test_doctests():
    for module in (utterance_motion, viseme_map):
        assert doctest.testmod(module).failed == 0


# ------------------------------------------------------------------------------ viseme map


def test_the_ada_table_becomes_one_row_per_viseme_over_the_mouth_morphs():
    assert set(ADA.morphs) == {
        "lipsClosed",
        "lipBite",
        "aa",
        "ih",
        "tongueOut",
        "tongueUp",
        "ou",
        "ee",
        "oh",
    }
    assert ADA.table.shape == (15, len(ADA.morphs))
    for viseme in VISEMES:
        expected = {m: ADA_VISEMES.get(viseme, {}).get(m, 0.0) for m in ADA.morphs}
        assert ADA.weights(viseme) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("morphs", "viseme", "expected"),
    [
        # a Ready Player Me / Oculus rig: one morph per viseme
        (
            [f"viseme_{n}" for n in ("sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn")]
            + ["viseme_RR", "viseme_aa", "viseme_E", "viseme_I", "viseme_O", "viseme_U"],
            "oh",
            {"viseme_O": 1.0},
        ),
        # a VRM model: the five vowels
        (["aa", "ih", "ou", "ee", "oh", "blink"], "E", {"ee": 0.8, "aa": 0.3}),
        (["aa", "ih", "ou", "ee", "oh"], "PP", {}),
        # a model with only some vowels keeps those
        (["aa", "oh"], "RR", {"oh": 0.2}),
        # nothing to move
        (["blink"], "aa", {}),
    ],
)
def test_a_model_without_a_table_gets_one_from_its_morph_names(morphs, viseme, expected):
    m = VisemeMap.for_morphs(morphs)
    got = {k: v for k, v in m.weights(viseme).items() if v}
    assert got == pytest.approx(expected)
    assert set(m.morphs) <= set(morphs)


def test_the_characters_own_table_wins_and_unknown_morphs_are_dropped():
    m = VisemeMap.for_character({"aa": {"jawOpen": 1.0, "missing": 1.0}}, ["jawOpen", "aa"])
    assert m.morphs == ("jawOpen",)
    assert VisemeMap.for_character({}, ["aa", "oh"]).morphs == ("aa", "oh")
    assert set(VRM_VOWEL_TABLE) == set(VISEMES)


# ------------------------------------------------------------------------------ the mouth


@pytest.mark.parametrize(
    ("u", "viseme"),
    [(0.05, "sil"), (0.14, "PP"), (0.26, "aa"), (0.38, "PP"), (0.51, "aa"), (0.70, "sil")],
)
def test_mouth_weights_at_cue_times_are_the_table_rows(u, viseme):
    m = UtteranceMotion(CUES, 0.8, ADA)
    pose = m.sample(u)
    for morph in ADA.morphs:
        assert pose.weight(morph) == pytest.approx(ADA.weights(viseme)[morph], abs=1e-12)


def test_adjacent_cues_cross_fade_over_a_frame_centred_on_their_boundary():
    m = UtteranceMotion(CUES, 0.8, ADA, crossfade_s=0.02)
    b = 0.18  # PP → aa
    pp, aa = ADA.row("PP"), ADA.row("aa")
    np.testing.assert_allclose(m.mouth(b), 0.5 * (pp + aa), atol=1e-12)
    np.testing.assert_allclose(m.mouth(b - 0.01), pp, atol=1e-12)
    np.testing.assert_allclose(m.mouth(b + 0.01), aa, atol=1e-12)
    quarter = smoothstep(0.25)
    np.testing.assert_allclose(m.mouth(b - 0.005), pp + quarter * (aa - pp), atol=1e-12)


def test_no_cues_keep_the_mouth_at_rest_and_bad_cues_are_refused():
    quiet = UtteranceMotion((), 0.5, ADA)
    assert all(quiet.sample(0.25).weight(m) == 0.0 for m in ADA.morphs)
    with pytest.raises(UtteranceError, match="unknown viseme"):
        UtteranceMotion([MouthCue("XX", 0.0, 0.5)], 0.5, ADA)
    with pytest.raises(UtteranceError, match="ordered"):
        UtteranceMotion([MouthCue("aa", 0.2, 0.5), MouthCue("oh", 0.0, 0.2)], 0.5, ADA)
    with pytest.raises(UtteranceError, match="audio_duration_s"):
        UtteranceMotion(CUES, -1.0, ADA)


@st.composite
def cue_lists(draw):
    n = draw(st.integers(1, 12))
    lengths = draw(st.lists(st.floats(0.01, 0.3), min_size=n, max_size=n))
    names = draw(st.lists(st.sampled_from(VISEMES), min_size=n, max_size=n))
    cues, t = [], 0.0
    for name, length in zip(names, lengths, strict=True):
        cues.append(MouthCue(name, t, t + length))
        t += length
    return cues, t


@given(cue_lists())
def test_the_mouth_never_pops(data):
    """Over any track the mouth weights are continuous: no jump between nearby times."""
    cues, duration = data
    m = UtteranceMotion(cues, duration, ADA)
    times = np.linspace(-0.05, duration + 0.2, 600)
    for u in times:
        a = m.sample(float(u)).weights
        b = m.sample(float(u) + 1e-5).weights
        assert np.max(np.abs(a - b)) < 0.01, u


# ------------------------------------------------------------------------------ gestures


def test_a_gesture_starts_at_its_word_mark_and_blends_in_and_out():
    words = [_Word("Hello", 0.05), _Word("there", 0.42), _Word("friend", 0.80)]
    at = gesture_time(
        Gesture("swing", parse_gesture_time("word:there")), "Hello there friend", words, 1.2
    )
    assert at == pytest.approx(0.42)
    clip = _arm_swing(1.0).clip
    m = UtteranceMotion(CUES, 1.2, ADA, gestures=[TimedGesture(clip, at)], gesture_blend_s=0.2)
    assert m.gesture_starts == (("swing", 0.42),)
    rest = from_euler((0.0, 0.0, 0.0))
    assert m.gesture_weight(0, 0.41) == 0.0
    assert np.allclose(m.sample(0.41).rotation("rightUpperArm"), rest)
    assert 0.0 < m.gesture_weight(0, 0.45) < 0.1  # just started: blending in
    assert m.gesture_weight(0, 0.92) == 1.0  # mid-clip: fully the clip
    peak = m.sample(0.92).rotation("rightUpperArm")  # clip time 0.5: 60°
    np.testing.assert_allclose(peak, from_euler((0.0, 0.0, 60.0)), atol=1e-9)
    assert m.sample(0.92).weight("browsUp") == pytest.approx(1.0)
    assert m.gesture_weight(0, 1.42) == 0.0
    assert m.duration == pytest.approx(1.42)  # the gesture outlasts the audio and its release


def test_root_channels_of_a_gesture_are_ignored():
    step = Keyframes.from_keys(
        rotations={"spine": [(0.0, [0, 0, 0, 1]), (1.0, [0, 0, 0, 1])]},
        root_position=[(0.0, [0, 0, 0]), (1.0, [0, 0, 0.5])],
        name="step",
    ).clip
    m = UtteranceMotion((), 1.0, ADA, gestures=[TimedGesture(step, 0.0)])
    assert not m.apply(Pose.empty(m.layout), 0.5).has_root


# ------------------------------------------------------------------------------ expression

HAPPY = Expression("happy", weight=0.6, attack=0.3, release=0.5)


@pytest.mark.parametrize(
    ("u", "expected"),
    [
        (-0.1, 0.0),
        (0.0, 0.0),
        (0.15, 0.6 * smoothstep(0.5)),
        (0.3, 0.6),
        (0.95, 0.6),
        (1.0, 0.6),  # the audio ends at 1.0 s
        (1.25, 0.6 * (1 - smoothstep(0.5))),
        (1.5, 0.0),
        (3.0, 0.0),
    ],
)
def test_the_expression_envelope_rises_holds_and_releases(u, expected):
    m = UtteranceMotion((), 1.0, ADA, expression=HAPPY)
    assert m.expression_weight(u) == pytest.approx(expected, abs=1e-12)
    assert m.sample(u).weight("happy") == pytest.approx(expected, abs=1e-12)


def test_the_expression_raises_what_the_base_shows_without_doubling_it():
    m = UtteranceMotion((), 1.0, ADA, expression=HAPPY)
    base = Pose.from_channels(weights={"happy": 0.5, "blink": 0.7}, layout=m.layout)
    out = m.apply(base, 0.5)
    assert out.weight("happy") == pytest.approx(0.5 + 0.6 * 0.5)
    assert out.weight("blink") == 0.7  # the base's own channels go on


def test_zero_attack_and_release_are_taken_as_one_cross_fade():
    m = UtteranceMotion((), 1.0, ADA, expression=Expression("happy", 1.0, 0.0, 0.0))
    assert m.expression_weight(0.001) < 0.1
    assert m.expression_weight(0.05) == 1.0
    assert m.expression_weight(1.0 + 0.5 / 60) == pytest.approx(0.5)


# ------------------------------------------------------------------------------ layering


def test_before_the_onset_and_after_the_end_the_base_is_returned_as_it_is():
    m = UtteranceMotion(
        CUES, 0.8, ADA, gestures=[TimedGesture(_arm_swing(0.5).clip, 0.1)], expression=HAPPY
    )
    base = Pose.from_channels(
        weights={"aa": 0.2, "blink": 1.0},
        rotations={"rightUpperArm": from_euler((10, 0, 0))},
        layout=m.layout,
    )
    assert m.apply(base, 0.0) is base
    assert m.apply(base, m.duration) is base
    assert m.apply(base, m.duration + 5.0) is base
    during = m.apply(base, 0.3)
    assert during is not base and during.weight("blink") == 1.0
    assert base.weight("aa") == 0.2  # the base pose was not changed in place


def test_the_mouth_hands_back_to_the_base_after_the_audio():
    m = UtteranceMotion([MouthCue("aa", 0.0, 1.0)], 1.0, ADA, mouth_release_s=0.1)
    base = Pose.from_channels(weights={"aa": 0.25}, layout=m.layout)
    assert m.apply(base, 0.5).weight("aa") == pytest.approx(1.0)
    assert m.apply(base, 1.05).weight("aa") == pytest.approx(1.0 - 0.75 * 0.5)
    assert m.apply(base, 1.1).weight("aa") == pytest.approx(0.25)
    assert m.duration == pytest.approx(1.1)


class _Word:
    def __init__(self, word: str, start: float) -> None:
        self.word = word
        self.start = start


def test_owned_channels_are_the_mouth_the_expression_and_the_gesture_channels():
    m = UtteranceMotion(
        CUES, 0.8, ADA, gestures=[TimedGesture(_arm_swing().clip, 0.0)], expression=HAPPY
    )
    lay = m.layout
    owned_m = {lay.morphs[i] for i in np.flatnonzero(m.owned_morphs)}
    owned_j = {lay.joints[i] for i in np.flatnonzero(m.owned_joints)}
    assert owned_m == set(ADA.morphs) | {"happy", "browsUp"}
    assert owned_j == {"rightUpperArm"}
    assert math.isfinite(m.duration) and m.random_access
