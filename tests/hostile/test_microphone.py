"""Hostile sound files fed to the file microphone: bounded, and one clear line each.

Each case loads a file with ``FileMicrophone.from_file`` in a child process under a memory
cap (tests/hostile/bounded.py), with the limits of ``WOZ_APP_LIMITS`` in force, and checks
the error a user would see.  The cases share one bounded child
(:func:`tests.hostile.bounded.run_batch`, built by the ``batch`` fixture), except the FIFO,
which runs alone.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from tests.hostile.bounded import Outcome, assert_clean_error, python_case, run_batch, run_bounded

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


HOSTILE = {
    "huge-sparse": (
        lambda p: os.truncate(_header_only(p), 600 * 2**20),
        {},
        ("max_audio_mb=512", "WOZ_APP_LIMITS"),
    ),
    "too-long": (
        lambda p: _wav(p, 32_000),
        {"WOZ_APP_LIMITS": "max_duration_s=1"},
        ("max_duration_s",),
    ),
    "decodes-too-big": (
        lambda p: _wav(p, 48_000, 48_000, channels=2),
        {"WOZ_APP_LIMITS": "max_array_mb=0.1"},
        ("max_array_mb",),
    ),
    "dev-zero": (lambda p: p.symlink_to("/dev/zero"), {}, ("not a regular file",)),
    "fifo": (lambda p: os.mkfifo(p), {}, ("not a regular file",)),
}


def _loader_case(path: Path, env: dict[str, str]):
    code = f"import sys\nsys.argv = ['-c', {str(path)!r}]\n" + LOADER
    return python_case(code, env=env)


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Outcome, Path]]:
    """Every case but the FIFO, and the truncated WAV, in one bounded child."""
    cases, paths = {}, {}
    for name, (make, env, _) in HOSTILE.items():
        if name != "fifo":
            paths[name] = path = tmp_path_factory.mktemp(name) / "input.wav"
            make(path)
            cases[name] = _loader_case(path, env)
    full = _wav(tmp_path_factory.mktemp("full") / "full.wav", 16_000)
    paths["cut"] = cut = full.parent / "cut.wav"
    cut.write_bytes(full.read_bytes()[:10_044])  # the header claims 1 s, 5000 frames remain
    cases["cut"] = _loader_case(cut, {})
    malformed = tmp_path_factory.mktemp("malformed")
    for name, (make, _) in MALFORMED.items():  # each a file that fails in the header or samples
        make(malformed / f"{name}.wav")
    listed = [str(malformed / f"{name}.wav") for name in MALFORMED]
    cases["malformed"] = python_case(f"import sys\nsys.argv = ['-c', *{listed!r}]\n" + BATCH)
    paths["malformed"] = malformed
    outcomes = run_batch(cases, timeout_s=240.0)
    return {name: (outcomes[name], paths[name]) for name in cases}


@pytest.mark.parametrize("name", list(HOSTILE))
def test_hostile_microphone_files(tmp_path: Path, batch, name: str) -> None:
    make, env, needles = HOSTILE[name]
    if name == "fifo":  # alone: a regression here would hang
        path = tmp_path / "input.wav"
        make(path)
        outcome = _load(path, **env)
    else:
        outcome, path = batch[name]
    line = assert_clean_error(outcome, "woz-app microphone: ", str(path), *needles)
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


def test_malformed_microphone_files(batch) -> None:
    outcome, folder = batch["malformed"]
    paths = [str(folder / f"{name}.wav") for name in MALFORMED]
    assert outcome.returncode == 0 and "Traceback" not in outcome.stderr, outcome.stderr
    lines = outcome.stdout.splitlines()
    assert len(lines) == len(MALFORMED)
    for line, path, (_, needles) in zip(lines, paths, MALFORMED.values(), strict=True):
        assert line.startswith(("InputFileError: ", "InputLimitError: ")), line
        assert path in line and len(line) < 400
        for needle in needles:
            assert needle in line, (needle, line)


def test_a_truncated_wav_plays_what_it_holds(batch) -> None:
    outcome, _ = batch["cut"]
    assert outcome.returncode == 0, outcome.stderr
    assert outcome.stdout.split() == ["16000", "5000"]
