"""Hostile sound files fed to the file microphone: bounded, and one clear line each.

Each case loads a file with ``FileMicrophone.from_file`` in a child process under a memory
cap (tests/hostile/bounded.py), with the limits of ``WOZ_APP_LIMITS`` in force, and checks
the error a user would see.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from tests.hostile.bounded import assert_clean_error, run_bounded

LOADER = """
import sys
from woz_app.devices.file_microphone import FileMicrophone
from woz_app.errors import WozError
from woz_app.limits import Limits, use_limits
try:
    import os
    with use_limits(Limits.from_environ(os.environ)):
        mic = FileMicrophone.from_file(sys.argv[1], now=lambda: 0.0)
except WozError as exc:
    print(f"woz-app microphone: {exc}", file=sys.stderr)
    sys.exit(1)
print(mic.sample_rate_hz, mic.samples.size)
"""


def _load(path: Path, **env: str):
    return run_bounded([sys.executable, "-c", LOADER, str(path)], env=env, timeout_s=60.0)


def _wav(path: Path, frames: int, rate: int = 16_000, channels: int = 1, **kw) -> Path:
    sf.write(path, np.zeros((frames, channels)), rate, **kw)
    return path


def _header_only(path: Path) -> Path:
    path.write_bytes(b"RIFF\x00\x00\x00\x00WAVE")
    return path


@pytest.mark.parametrize(
    ("make", "env", "needles"),
    [
        (
            lambda p: os.truncate(_header_only(p), 600 * 2**20),
            {},
            ("max_audio_mb=512", "WOZ_APP_LIMITS"),
        ),
        (lambda p: _wav(p, 32_000), {"WOZ_APP_LIMITS": "max_duration_s=1"}, ("max_duration_s",)),
        (
            lambda p: _wav(p, 48_000, 48_000, channels=2),
            {"WOZ_APP_LIMITS": "max_array_mb=0.1"},
            ("max_array_mb",),
        ),
        (lambda p: p.symlink_to("/dev/zero"), {}, ("not a regular file",)),
        (lambda p: os.mkfifo(p), {}, ("not a regular file",)),
    ],
    ids=["huge-sparse", "too-long", "decodes-too-big", "dev-zero", "fifo"],
)
def test_hostile_microphone_files(tmp_path: Path, make, env, needles) -> None:
    path = tmp_path / "input.wav"
    make(path)
    line = assert_clean_error(_load(path, **env), "woz-app microphone: ", str(path), *needles)
    assert len(line) < 400


MALFORMED = {
    "random-bytes": (lambda p: p.write_bytes(os.urandom(4096)), ("not a readable WAV",)),
    "header-only": (_header_only, ("not a readable WAV",)),
    "aiff": (lambda p: _wav(p, 1000, format="AIFF"), ("AIFF file", "only WAV, FLAC and Ogg")),
    "11025-hz": (lambda p: _wav(p, 1000, 11_025), ("11025 Hz", "10, 20 or 30 ms")),
    "4000-hz": (lambda p: _wav(p, 1000, 4_000), ("4000 Hz",)),
    "70-channels": (lambda p: _wav(p, 100, 8_000, channels=70), ("70 channels",)),
    "nan-samples": (
        lambda p: sf.write(p, np.array([0.0, np.nan, 0.0], np.float32), 16_000, "FLOAT"),
        ("NaN",),
    ),
}

BATCH = """
import sys
from woz_app.devices.file_microphone import FileMicrophone
from woz_app.errors import WozError
for name in sys.argv[1:]:
    try:
        FileMicrophone.from_file(name, now=lambda: 0.0)
        print("loaded", name)
    except WozError as exc:
        print(f"{type(exc).__name__}: {exc}")
"""


def test_malformed_microphone_files(tmp_path: Path) -> None:
    # One child for the lot: each is a file that fails in the header or the samples.
    paths = []
    for name, (make, _) in MALFORMED.items():
        path = tmp_path / f"{name}.wav"
        make(path)
        paths.append(str(path))
    outcome = run_bounded([sys.executable, "-c", BATCH, *paths], timeout_s=60.0)
    assert outcome.returncode == 0 and "Traceback" not in outcome.stderr, outcome.stderr
    lines = outcome.stdout.splitlines()
    assert len(lines) == len(MALFORMED)
    for line, path, (_, needles) in zip(lines, paths, MALFORMED.values(), strict=True):
        assert line.startswith(("InputFileError: ", "InputLimitError: ")), line
        assert path in line and len(line) < 400
        for needle in needles:
            assert needle in line, (needle, line)


def test_a_truncated_wav_plays_what_it_holds(tmp_path: Path) -> None:
    full = _wav(tmp_path / "full.wav", 16_000)
    cut = tmp_path / "cut.wav"
    cut.write_bytes(full.read_bytes()[:10_044])  # the header claims 1 s, 5000 frames remain
    outcome = _load(cut)
    assert outcome.returncode == 0, outcome.stderr
    assert outcome.stdout.split() == ["16000", "5000"]
