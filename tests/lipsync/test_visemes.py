"""Viseme names and the phone → viseme tables (formats.md §4.2 and §4.4)."""

from __future__ import annotations

import pytest

from woz_app.lipsync import (
    PHONE_VISEMES,
    VISEME_NAMES,
    LipsyncError,
    Viseme,
    ipa_to_arpabet,
    parse_viseme,
    phone_visemes,
)


def test_the_fifteen_oculus_visemes_in_their_fixed_order() -> None:
    assert VISEME_NAMES == (
        "sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou",
    )  # fmt: skip
    assert [v.index for v in Viseme] == list(range(15))


@pytest.mark.parametrize(
    ("name", "viseme"),
    [
        ("sil", Viseme.SIL),
        ("PP", Viseme.PP),
        ("kk", Viseme.KK),
        ("KK", Viseme.KK),
        ("viseme_PP", Viseme.PP),
        ("viseme_I", Viseme.IH),  # Ready Player Me spelling
        ("O", Viseme.OH),
        ("U", Viseme.OU),
        ("ih", Viseme.IH),
        (" aa ", Viseme.AA),
    ],
)
def test_parse_viseme_accepts_oculus_and_ready_player_me_names(name: str, viseme: Viseme) -> None:
    assert parse_viseme(name) is viseme


@pytest.mark.parametrize("name", ["", "A", "viseme_", "xx", "PPP"])
def test_parse_viseme_rejects_other_names(name: str) -> None:
    with pytest.raises(LipsyncError, match="unknown viseme"):
        parse_viseme(name)


# The Oculus column of formats.md §4.4, row by row.
ARPABET_TABLE = {
    "AA": "aa", "AE": "aa", "AH": "aa", "AO": "oh", "AW": "aa ou", "AY": "aa ih", "EH": "E",
    "ER": "RR", "EY": "E ih", "IH": "ih", "IY": "ih", "OW": "oh ou", "OY": "oh ih", "UH": "ou",
    "UW": "ou", "P": "PP", "B": "PP", "M": "PP", "F": "FF", "V": "FF", "TH": "TH", "DH": "TH",
    "T": "DD", "D": "DD", "N": "nn", "L": "nn", "K": "kk", "G": "kk", "NG": "kk", "CH": "CH",
    "JH": "CH", "SH": "CH", "ZH": "CH", "S": "SS", "Z": "SS", "R": "RR", "W": "ou", "Y": "ih",
    "HH": "", "SIL": "sil",
}  # fmt: skip


@pytest.mark.parametrize(("phone", "visemes"), sorted(ARPABET_TABLE.items()))
def test_arpabet_to_viseme_table(phone: str, visemes: str) -> None:
    assert " ".join(v.value for v in PHONE_VISEMES[phone]) == visemes


def test_the_table_covers_every_cmudict_phone() -> None:
    assert set(PHONE_VISEMES) == set(ARPABET_TABLE)


@pytest.mark.parametrize(
    ("phone", "visemes"),
    [
        ("AH0", (Viseme.AA,)),  # stress digits are ignored
        ("ay1", (Viseme.AA, Viseme.IH)),
        ("SIL", (Viseme.SIL,)),
        ("+NSN+", (Viseme.SIL,)),  # the aligner's noise models
        ("+SPN+", (Viseme.SIL,)),
        ("XX", (Viseme.SIL,)),  # unknown
    ],
)
def test_phone_visemes_normalises_names(phone: str, visemes: tuple[Viseme, ...]) -> None:
    assert phone_visemes(phone) == visemes


@pytest.mark.parametrize(
    ("ipa", "arpabet"),
    [
        # espeak-ng en-us output (TextToPhonemes, IPA with "_" between phonemes)
        ("h_ə_l_ˈoʊ", "HH AH L OW"),
        ("w_ˈɜː_l_d", "W ER L D"),
        ("z_ˈoːɹ_b_l_æ_k_s", "Z AO R B L AE K S"),
        ("dʒ_ˈʌ_dʒ", "JH AH JH"),
        ("m_ˈɛ_ʒ_ɚ", "M EH ZH ER"),
        ("θ_ˈɔː_t", "TH AO T"),
        ("b_ˈʌ_ʔ_n̩", "B AH T N"),  # glottal stop and syllabic n
        ("b_ˈʌ_ɾ_ɚ", "B AH T ER"),  # flap
        ("f_ˈaɪɚ", "F AY ER"),
        ("k_ˈɑːɹ", "K AA R"),
        ("ɐ_b_ˌaʊ_t", "AH B AW T"),
        ("s_ˈɪ_ŋ_ɪ_ŋ", "S IH NG IH NG"),
        ("b_ˈɔɪ", "B OY"),
        ("ð_ɪ_s", "DH IH S"),
        ("jˈuː", "Y UW"),  # no separators
        ("", ""),
        ("ʘǃ", ""),  # clicks have no English counterpart
    ],
)
def test_ipa_to_arpabet(ipa: str, arpabet: str) -> None:
    assert " ".join(ipa_to_arpabet(ipa)) == arpabet
