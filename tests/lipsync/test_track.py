"""Viseme track files (DESIGN §5 Contract): writing, reading back, refusing bad ones."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from woz_app.errors import InputFileError, InputLimitError
from woz_app.limits import Limits
from woz_app.lipsync import (
    LipsyncTrack,
    TrackFileError,
    TrackPhone,
    TrackWord,
    Viseme,
    VisemeCue,
    load_track,
    track_from_json,
    track_to_json,
    write_track_text,
)

TRACK = LipsyncTrack(
    "audio/hi.wav",
    0.8,
    (TrackWord("Hi", 0.1, 0.4), TrackWord("Zed", 0.45, 0.7, aligned=False)),
    (TrackPhone("HH", 0.1, 0.2), TrackPhone("AY", 0.2, 0.4)),
    (VisemeCue(Viseme.SIL, 0.0, 0.1), VisemeCue(Viseme.AA, 0.1, 0.3),
     VisemeCue(Viseme.IH, 0.3, 0.4), VisemeCue(Viseme.SIL, 0.4, 0.8)),
    "alignment",
)  # fmt: skip


def good() -> dict[str, Any]:
    return json.loads(write_track_text(TRACK))


def test_the_contract_keys_and_entry_fields() -> None:
    data = good()
    assert list(data)[:4] == ["version", "audio", "duration", "source"]
    assert {"version", "audio", "duration", "words", "phones", "visemes"} <= set(data)
    assert data["version"] == 1
    assert data["words"][1] == {"word": "Zed", "start": 0.45, "end": 0.7, "aligned": False}
    assert data["phones"][0] == {"phone": "HH", "start": 0.1, "end": 0.2}
    assert data["visemes"][1] == {"viseme": "aa", "start": 0.1, "end": 0.3}
    assert data == track_to_json(TRACK)


def test_round_trip_through_a_file(tmp_path: Path) -> None:
    path = tmp_path / "hi.json"
    path.write_text(write_track_text(TRACK), encoding="utf-8")
    assert load_track(path) == TRACK
    assert load_track(path).estimated_words == (TRACK.words[1],)


def test_a_track_without_the_extensions_reads_as_aligned() -> None:
    data = good()
    del data["source"]
    for word in data["words"]:
        del word["aligned"]
    track = track_from_json(data, "t.json")
    assert all(w.aligned for w in track.words) and track.source == ""


def test_viseme_at() -> None:
    assert [TRACK.viseme_at(t) for t in (-1.0, 0.0, 0.15, 0.3, 0.79, 0.8, 2.0)] == [
        Viseme.SIL, Viseme.SIL, Viseme.AA, Viseme.IH, Viseme.SIL, Viseme.SIL, Viseme.SIL,
    ]  # fmt: skip


def test_ready_player_me_names_are_read() -> None:
    data = good()
    data["visemes"][2]["viseme"] = "viseme_I"
    assert track_from_json(data, "t.json").visemes[2].viseme is Viseme.IH


def broken(path: str, value: Any) -> dict[str, Any]:
    data = good()
    *parents, key = path.split(".")
    target: Any = data
    for part in parents:
        target = target[int(part)] if part.isdigit() else target[part]
    if value is KeyError:
        del target[int(key) if key.isdigit() else key]
    else:
        target[int(key) if key.isdigit() else key] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        ("version", 2, "'version' must be 1"),
        ("version", True, "'version' must be 1"),
        ("audio", 3, "'audio' must be a string"),
        ("duration", -1, "duration must be a finite time"),
        ("duration", "1", "duration must be a number"),
        ("words", {}, "'words' must be a list"),
        ("phones", KeyError, "'phones' must be a list"),
        ("words.0", "Hi", r"words\[0\] must be an object"),
        ("words.0.word", "", r"words\[0\]: 'word' must be a string"),
        ("words.0.aligned", "yes", r"words\[0\]: 'aligned' must be true or false"),
        ("words.0.start", 0.5, r"words\[0\] ends \(0.4\) before it starts"),
        ("words.1.start", 0.0, r"words\[1\] starts before words\[0\]"),
        ("phones.1.end", 5.0, r"phones\[1\] ends at 5.0, after the audio"),
        ("phones.0.start", None, r"phones\[0\].start must be a number"),
        ("visemes.1.viseme", "A", r"visemes\[1\]: unknown viseme"),
        ("visemes.2.start", 0.35, r"visemes\[2\] starts at 0.35 but the cue before ends at 0.3"),
        ("source", 1, "'source' must be a string"),
    ],
)
def test_bad_tracks_are_refused_with_the_place(path: str, value: Any, needle: str) -> None:
    with pytest.raises(TrackFileError, match=needle) as info:
        track_from_json(broken(path, value), "bad.json")
    assert str(info.value).startswith("bad.json: ")


def test_limits(tmp_path: Path) -> None:
    with pytest.raises(InputLimitError, match="max_track_cues"):
        track_from_json(good(), "t.json", limits=Limits(max_track_cues=3))
    with pytest.raises(InputLimitError, match="max_duration_s"):
        track_from_json(broken("duration", 1e12), "t.json")
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 10_000 + "]" * 10_000)
    with pytest.raises(InputLimitError, match="max_json_depth"):
        load_track(deep)


@pytest.mark.parametrize(
    ("content", "error", "needle"),
    [
        (b'{"version": 1, "duration": NaN}', TrackFileError, "not valid JSON"),
        (b"\x80\x81garbage", InputFileError, "not UTF"),
        (b"[1, 2]", TrackFileError, "is a JSON object, not a list"),
    ],
)
def test_bad_files(tmp_path: Path, content: bytes, error: type[Exception], needle: str) -> None:
    path = tmp_path / "t.json"
    path.write_bytes(content)
    with pytest.raises(error, match=needle):
        load_track(path)


def test_a_folder_or_device_is_not_read() -> None:
    with pytest.raises(InputFileError, match="not a regular file"):
        load_track("/dev/zero")
