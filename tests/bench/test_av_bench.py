"""``woz-app bench av``: output shape (no timing assertions)."""

from __future__ import annotations

import json

import pytest

from woz_app.cli import main

pytestmark = [pytest.mark.audio, pytest.mark.slow]

KEYS = (
    "trigger_to_audio_ms_p99",
    "av_offset_ms_p99",
    "lipsync_realtime_factor",
    "tts_to_audio_ms_p99",
)
QUICK = ["--triggers", "10", "--rounds", "1", "--lipsync-files", "1"]


def test_json_last_line_has_the_four_figures(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "av", "--json", *QUICK]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    result = json.loads(out[-1])
    for key in KEYS:
        assert key in result
    # the simulated frames and the demo library are always there
    assert result["av_changes"] > 100
    assert 0.0 <= result["av_offset_ms_p99"] < 1e3 / result["av_fps"] + 5.0
    assert result["trigger_to_audio_ms_p99"] > 0.0
    for key in ("lipsync_realtime_factor", "tts_to_audio_ms_p99"):  # None only with a reason
        part = key.split("_")[0]
        assert result[key] is not None or result[f"{part}_error"]


def test_table_then_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "av", *QUICK, "--fps", "90"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("audio_backend")
    assert any(line.startswith("av_offset_ms_p99") for line in lines)
    assert json.loads(lines[-1])["av_fps"] == 90.0


def test_a_missing_library_is_one_line_and_exit_1(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "av", "--json", "--library", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("woz-app bench av: ") and str(tmp_path) in err[0]
