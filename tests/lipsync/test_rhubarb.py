"""Rhubarb Lip Sync import: its documented examples, and malformed files."""

from __future__ import annotations

from pathlib import Path

import pytest

from woz_app.errors import InputLimitError
from woz_app.limits import Limits
from woz_app.lipsync import (
    RHUBARB_VISEMES,
    RhubarbShape,
    TrackFileError,
    Viseme,
    load_rhubarb,
    parse_rhubarb,
    rhubarb_to_track,
)

# Rhubarb's documentation (website/docs/output-formats, "Hello there!"), verbatim; the JSON
# example there has a trailing comma after the last cue.
HELLO_THERE_TSV = (
    "0.00\tX\n0.14\tC\n0.19\tE\n0.38\tF\n0.45\tB\n0.52\tC\n0.59\tB\n0.73\tX\n0.77\tX\n"
)
HELLO_THERE_JSON = """{
  "metadata": {
    "soundFile": "C:\\\\Documents\\\\hello-there.wav",
    "duration": 0.77
  },
  "mouthCues": [
    { "start": 0.00, "end": 0.14, "value": "X" },
    { "start": 0.14, "end": 0.19, "value": "C" },
    { "start": 0.19, "end": 0.38, "value": "E" },
    { "start": 0.38, "end": 0.45, "value": "F" },
    { "start": 0.45, "end": 0.52, "value": "B" },
    { "start": 0.52, "end": 0.59, "value": "C" },
    { "start": 0.59, "end": 0.73, "value": "B" },
    { "start": 0.73, "end": 0.77, "value": "X" },
  ]
}
"""
HELLO_THERE_XML = """<?xml version="1.0" encoding="utf-8"?>
<rhubarbResult>
  <metadata>
    <soundFile>C:\\Documents\\hello-there.wav</soundFile>
    <duration>0.77</duration>
  </metadata>
  <mouthCues>
    <mouthCue start="0.00" end="0.14">X</mouthCue>
    <mouthCue start="0.14" end="0.19">C</mouthCue>
    <mouthCue start="0.19" end="0.38">E</mouthCue>
    <mouthCue start="0.38" end="0.45">F</mouthCue>
    <mouthCue start="0.45" end="0.52">B</mouthCue>
    <mouthCue start="0.52" end="0.59">C</mouthCue>
    <mouthCue start="0.59" end="0.73">B</mouthCue>
    <mouthCue start="0.73" end="0.77">X</mouthCue>
  </mouthCues>
</rhubarbResult>
"""
HELLO_THERE = [
    ("X", 0.00, 0.14), ("C", 0.14, 0.19), ("E", 0.19, 0.38), ("F", 0.38, 0.45),
    ("B", 0.45, 0.52), ("C", 0.52, 0.59), ("B", 0.59, 0.73), ("X", 0.73, 0.77),
]  # fmt: skip
# formats.md §4.1: the TSV for "Hi".
HI_TSV = "0.00\tX\n0.05\tD\n0.27\tC\n0.31\tB\n0.43\tX\n0.47\tX\n"


@pytest.mark.parametrize("text", [HELLO_THERE_TSV, HELLO_THERE_JSON, HELLO_THERE_XML],
                         ids=["tsv", "json", "xml"])  # fmt: skip
def test_the_documented_hello_there_example_in_each_format(text: str) -> None:
    track = parse_rhubarb(text, "hello-there")
    assert [(c.shape.value, c.start, c.end) for c in track.cues] == HELLO_THERE
    assert track.duration == 0.77


def test_json_and_xml_keep_the_sound_file() -> None:
    assert parse_rhubarb(HELLO_THERE_JSON, "x.json").sound_file == "C:\\Documents\\hello-there.wav"
    assert parse_rhubarb(HELLO_THERE_XML, "x.xml").sound_file == "C:\\Documents\\hello-there.wav"


def test_the_hi_example_becomes_oculus_visemes() -> None:
    track = rhubarb_to_track(parse_rhubarb(HI_TSV, "hi.tsv"), "hi.wav")
    assert [(c.viseme.value, c.start, c.end) for c in track.visemes] == [
        ("sil", 0.0, 0.05), ("aa", 0.05, 0.27), ("E", 0.27, 0.31), ("SS", 0.31, 0.43),
        ("sil", 0.43, 0.47),
    ]  # fmt: skip
    assert (track.audio, track.duration, track.words, track.phones) == ("hi.wav", 0.47, (), ())
    assert track.source == "rhubarb"


def test_shape_table_follows_rhubarbs_readme() -> None:
    assert {s.value: v.value for s, v in RHUBARB_VISEMES.items()} == {
        "A": "PP", "B": "SS", "C": "E", "D": "aa", "E": "oh", "F": "ou", "G": "FF", "H": "nn",
        "X": "sil",
    }  # fmt: skip
    assert set(RHUBARB_VISEMES) == set(RhubarbShape)


def test_equal_neighbours_merge_and_extended_shapes_map() -> None:
    text = "0.00\tA\n0.10\tA\n0.20\tG\n0.30\tH\n0.40\tX\n"
    track = rhubarb_to_track(parse_rhubarb(text, "t.tsv"))
    assert [(c.viseme, c.start, c.end) for c in track.visemes] == [
        (Viseme.PP, 0.0, 0.2), (Viseme.FF, 0.2, 0.3), (Viseme.NN, 0.3, 0.4),
    ]  # fmt: skip


def test_tsv_variants_are_accepted() -> None:
    # spaces instead of a tab, blank lines, lower case, a first time above 0, repeated times
    track = parse_rhubarb("\n0.10 d\n\n0.20\tX\n0.20\tB\n0.30 X\n", "t.tsv")
    assert [(c.shape.value, c.start, c.end) for c in track.cues] == [
        ("X", 0.0, 0.1), ("D", 0.1, 0.2), ("B", 0.2, 0.3),
    ]  # fmt: skip


def test_load_rhubarb_reads_a_file(tmp_path: Path) -> None:
    path = tmp_path / "hello.json"
    path.write_text(HELLO_THERE_JSON, encoding="utf-8")
    assert len(load_rhubarb(path).cues) == 8


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("0.00\tX\n", "at least two lines"),
        ("", "at least two lines"),
        ("0.00\tX\n0.10\tQ\n", "line 2: the shape is not one of"),
        ("0.00\tX\n0.10\n", "line 2: expected"),
        ("0.00\tX\n0.10\tA\tB\n", "line 2: expected"),
        ("0.00\tX\nnan\tA\n", "line 2: a time must be finite"),
        ("0.00\tX\ninf\tA\n", "line 2: a time must be finite"),
        ("0.00\tX\n-1\tA\n", "line 2: a time must be finite"),
        ("0.00\tX\nzero\tA\n", "line 2: expected a time"),
        ("0.50\tX\n0.20\tA\n", "line 2: time goes backwards"),
        ('{"mouthCues": {}}', "'mouthCues' must be a list"),
        ('{"mouthCues": [1]}', r"mouthCues\[0\] must be an object"),
        ('{"mouthCues": [{"start": 0, "end": 1, "value": "Z"}]}', "shape is not one of"),
        ('{"mouthCues": [{"start": 0, "end": "a", "value": "X"}]}', "expected a time"),
        ('{"mouthCues": [{"start": 0.5, "end": 1, "value": "X"}]}', "contiguous"),
        ('{"mouthCues": [{"start": 0, "end": 1, "value": "X"}, '
         '{"start": 0.5, "end": 2, "value": "A"}]}', "contiguous"),
        ('{"metadata": {"duration": 0.5}, "mouthCues": [{"start": 0, "end": 1, "value": "X"}]}',
         "after the duration"),
        ('{"metadata": {"duration": 2}, "mouthCues": [{"start": 0, "end": 1, "value": "X"}]}',
         "before the duration"),
        ('{"mouthCues": [{"start": 0, "end": NaN, "value": "X"}]}', "not valid JSON"),
        ("{ not json", "not valid JSON"),
        ('["a"]', "is an object"),
        ("<rhubarbResult><mouthCues><mouthCue start='0' end='x'>X</mouthCue></mouthCues>"
         "</rhubarbResult>", "expected a time"),
        ("<other/>", "root element"),
        ("<rhubarbResult>", "not valid XML"),
        ('<!DOCTYPE r [<!ENTITY a "aaaa">]><rhubarbResult>&a;</rhubarbResult>', "not valid XML"),
    ],
)  # fmt: skip
def test_malformed_tracks_are_refused_with_the_place(text: str, needle: str) -> None:
    with pytest.raises(TrackFileError, match=needle) as info:
        parse_rhubarb(text, "bad.txt")
    assert str(info.value).startswith("bad.txt: ")


def test_a_json_error_does_not_quote_the_file() -> None:
    secret = "0.00\tX\n0.10\tSECRET-CONTENT\n"
    with pytest.raises(TrackFileError) as info:
        parse_rhubarb(secret, "bad.tsv")
    assert "SECRET" not in str(info.value)


def test_limits_on_cue_count_and_times() -> None:
    few = Limits(max_track_cues=3)
    with pytest.raises(InputLimitError, match="max_track_cues"):
        parse_rhubarb(HELLO_THERE_TSV, "many.tsv", limits=few)
    with pytest.raises(InputLimitError, match="max_track_cues"):
        parse_rhubarb(HELLO_THERE_JSON, "many.json", limits=few)
    with pytest.raises(InputLimitError, match="max_track_cues"):
        parse_rhubarb(HELLO_THERE_XML, "many.xml", limits=few)
    with pytest.raises(InputLimitError, match="max_duration_s"):
        parse_rhubarb("0\tX\n1e9\tX\n", "long.tsv")
