"""Loading clips: any rate and channel count in WAV/FLAC/Ogg, resampled once; bad files refused.

The files are written here with libsndfile (through soundfile) in the formats researchers' own
recordings come in, then loaded at the engine's 48 kHz.  A 440 Hz tone must stay a 440 Hz tone
of the same loudness and length after resampling.
"""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from woz_app.audio import AudioClip, AudioFileError, load_clip
from woz_app.errors import InputFileError, InputLimitError, OutsideFolderError
from woz_app.limits import Limits

RATE = 48_000


def tone(rate: int, channels: int, seconds: float = 0.5, hz: float = 440.0) -> np.ndarray:
    t = np.arange(round(rate * seconds)) / rate
    mono = 0.5 * np.sin(2 * np.pi * hz * t)
    return np.repeat(mono[:, None], channels, axis=1)


def dominant_hz(samples: np.ndarray, rate: int) -> float:
    spectrum = np.abs(np.fft.rfft(samples[:, 0] * np.hanning(samples.shape[0])))
    return float(np.argmax(spectrum) * rate / samples.shape[0])


# (file format, subtype, file rate, file channels, channels expected at a stereo engine)
FORMATS = [
    ("WAV", "PCM_16", 44_100, 1, 1),
    ("WAV", "PCM_24", 96_000, 2, 2),
    ("WAV", "FLOAT", 8_000, 1, 1),
    ("WAV", "PCM_16", 16_000, 6, 1),  # surround: mixed down to mono
    ("WAVEX", "PCM_16", 22_050, 2, 2),
    ("FLAC", "PCM_16", 48_000, 2, 2),  # already at the engine rate
    ("FLAC", "PCM_24", 22_050, 1, 1),
    ("OGG", "VORBIS", 44_100, 2, 2),
    ("OGG", "VORBIS", 32_000, 1, 1),
]


@pytest.mark.parametrize(("fmt", "subtype", "rate", "channels", "expected_channels"), FORMATS)
def test_loads_any_rate_and_format_at_the_engine_rate(
    tmp_path: Path, fmt: str, subtype: str, rate: int, channels: int, expected_channels: int
) -> None:
    path = tmp_path / f"tone.{fmt.lower()}"
    sf.write(path, tone(rate, channels), rate, format=fmt, subtype=subtype)
    clip = load_clip(path, RATE)
    frames_in = sf.info(str(path)).frames
    assert clip.sample_rate_hz == RATE
    assert clip.channels == expected_channels
    assert clip.frames == math.ceil(frames_in * RATE / rate)
    assert clip.samples.dtype == np.float32
    assert not clip.samples.flags.writeable
    assert clip.source == path
    assert abs(dominant_hz(clip.samples, RATE) - 440.0) <= RATE / clip.frames  # one FFT bin
    middle = clip.samples[clip.frames // 4 : 3 * clip.frames // 4]
    assert np.max(np.abs(middle)) == pytest.approx(0.5, abs=0.03)


def test_stereo_file_on_a_mono_engine_is_averaged(tmp_path: Path) -> None:
    left_right = np.stack([np.full(4_800, 0.2), np.full(4_800, 0.6)], axis=1)
    sf.write(tmp_path / "lr.wav", left_right, RATE, subtype="FLOAT")
    clip = load_clip(tmp_path / "lr.wav", RATE, channels=1)
    assert clip.channels == 1
    np.testing.assert_allclose(clip.samples[:, 0], 0.4, atol=1e-6)


def test_from_array_resamples_and_keeps_a_flat_signal_flat() -> None:
    clip = AudioClip.from_array(np.full(44_100, 0.25), 44_100, rate_hz=RATE)
    assert (clip.frames, clip.sample_rate_hz, clip.channels) == (48_000, RATE, 1)
    assert clip.duration_s == pytest.approx(1.0)
    # away from the filter's edge transients, DC passes unchanged
    np.testing.assert_allclose(clip.samples[1_000:-1_000, 0], 0.25, atol=1e-3)


def _wav_header_patched(tmp_path: Path, offset: int, fmt: str, value: int) -> Path:
    path = tmp_path / "patched.wav"
    sf.write(path, np.zeros(8_000), 8_000, subtype="PCM_16")
    raw = bytearray(path.read_bytes())
    raw[offset : offset + struct.calcsize(fmt)] = struct.pack(fmt, value)
    path.write_bytes(bytes(raw))
    return path


def _write(tmp_path: Path, name: str, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


def _nan_wav(tmp_path: Path) -> Path:
    samples = np.zeros(1_000, dtype=np.float32)
    samples[500] = np.nan
    sf.write(tmp_path / "nan.wav", samples, RATE, subtype="FLOAT")
    return tmp_path / "nan.wav"


def _inf_flac_like(tmp_path: Path) -> Path:
    samples = np.zeros((1_000, 2), dtype=np.float64)
    samples[10, 1] = np.inf
    sf.write(tmp_path / "inf.wav", samples, RATE, subtype="DOUBLE")
    return tmp_path / "inf.wav"


def _aiff(tmp_path: Path) -> Path:
    sf.write(tmp_path / "x.aiff", np.zeros(1_000), RATE, format="AIFF")
    return tmp_path / "x.aiff"


def _empty_wav(tmp_path: Path) -> Path:
    sf.write(tmp_path / "empty.wav", np.zeros((0, 1)), RATE)
    return tmp_path / "empty.wav"


BAD_FILES = [
    ("empty file", lambda p: _write(p, "e.wav", b""), AudioFileError, "not a readable"),
    (
        "text pretending",
        lambda p: _write(p, "t.wav", b"SECRET-CONTENT " * 100),
        AudioFileError,
        "not a readable",
    ),
    ("random bytes", lambda p: _write(p, "r.ogg", os.urandom(4096)), AudioFileError, "readable"),
    ("AIFF container", _aiff, AudioFileError, "only WAV, FLAC and Ogg"),
    ("NaN sample", _nan_wav, AudioFileError, "NaN or infinite"),
    ("infinite sample", _inf_flac_like, AudioFileError, "NaN or infinite"),
    ("no frames", _empty_wav, AudioFileError, "no audio frames"),
    ("rate 500 Hz", lambda p: _wav_header_patched(p, 24, "<I", 500), AudioFileError, "500 Hz"),
    (
        "rate 4 GHz",
        lambda p: _wav_header_patched(p, 24, "<I", 4_000_000_000),
        AudioFileError,
        "not a readable",  # libsndfile itself refuses this header
    ),
    ("200 channels", lambda p: _wav_header_patched(p, 22, "<H", 200), AudioFileError, "200"),
]


@pytest.mark.parametrize(
    ("make", "error", "needle"), [c[1:] for c in BAD_FILES], ids=[c[0] for c in BAD_FILES]
)
def test_bad_files_are_refused_with_one_line_naming_the_file(
    tmp_path: Path, make, error: type[Exception], needle: str
) -> None:
    path = make(tmp_path)
    with pytest.raises(error) as info:
        load_clip(path, RATE)
    message = str(info.value)
    assert message.startswith(str(path))
    assert needle in message
    assert "\n" not in message
    assert "SECRET" not in message  # never quotes the content


def _limits(text: str) -> Limits:
    return Limits.from_text(text)


def test_file_over_max_audio_mb_is_refused_before_reading(tmp_path: Path) -> None:
    path = tmp_path / "big.wav"
    sf.write(path, np.zeros(300_000), RATE, subtype="PCM_16")  # about 600 kB
    with pytest.raises(InputLimitError, match="max_audio_mb"):
        load_clip(path, RATE, limits=_limits("max_audio_mb=0.5"))
    assert load_clip(path, RATE, limits=_limits("max_audio_mb=1")).frames == 300_000


def test_decoded_size_over_max_array_mb_is_refused_before_decoding(tmp_path: Path) -> None:
    # 10 s of FLAC silence is a few kB on disk and 3.7 MB decoded at 48 kHz stereo float32
    path = tmp_path / "silence.flac"
    sf.write(path, np.zeros((480_000, 2)), RATE, format="FLAC")
    assert path.stat().st_size < 100_000
    with pytest.raises(InputLimitError, match="max_array_mb"):
        load_clip(path, RATE, limits=_limits("max_array_mb=1"))


def test_upsampling_counts_against_max_array_mb(tmp_path: Path) -> None:
    path = tmp_path / "low.wav"
    sf.write(path, np.zeros(100_000), 8_000, subtype="PCM_16")  # 0.4 MB decoded at 8 kHz
    with pytest.raises(InputLimitError, match="max_array_mb"):
        load_clip(path, RATE, limits=_limits("max_array_mb=1"))  # 2.4 MB at 48 kHz


def test_duration_over_max_duration_s_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "long.flac"
    sf.write(path, np.zeros(8_000 * 20), 8_000, format="FLAC")
    with pytest.raises(InputLimitError, match="max_duration_s"):
        load_clip(path, RATE, limits=_limits("max_duration_s=10"))


def test_not_a_regular_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputFileError):
        load_clip(tmp_path, RATE)
    with pytest.raises(InputFileError, match="no such"):
        load_clip(tmp_path / "missing.wav", RATE)


def test_a_file_outside_its_library_folder_is_refused(tmp_path: Path) -> None:
    library = tmp_path / "library"
    library.mkdir()
    sf.write(tmp_path / "outside.wav", tone(RATE, 1), RATE)
    with pytest.raises(OutsideFolderError):
        load_clip(library / ".." / "outside.wav", RATE, folder=library)


@pytest.mark.parametrize(
    ("samples", "needle"),
    [
        (np.zeros((0,)), "no audio frames"),
        (np.zeros((10, 0)), "no audio frames"),
        (np.zeros((2, 2, 2)), "no audio frames"),
        (np.array([0.0, np.nan]), "NaN"),
    ],
)
def test_from_array_refuses_what_cannot_play(samples: np.ndarray, needle: str) -> None:
    with pytest.raises(AudioFileError, match=needle):
        AudioClip.from_array(samples, RATE)


def test_a_clip_made_directly_must_be_float32_frames_by_one_or_two() -> None:
    with pytest.raises(AudioFileError, match="float32"):
        AudioClip(np.zeros((10, 3), dtype=np.float32), RATE)
    with pytest.raises(AudioFileError, match="float32"):
        AudioClip(np.zeros((10, 1), dtype=np.float64), RATE)  # type: ignore[arg-type]


def _flac_claiming(tmp_path: Path, total_samples: int) -> Path:
    """A small real FLAC file whose STREAMINFO claims ``total_samples`` frames."""
    path = tmp_path / "claims.flac"
    sf.write(path, np.zeros(RATE), RATE, format="FLAC")
    raw = bytearray(path.read_bytes())
    # STREAMINFO: bytes 18..25 hold rate (20 bits), channels (3), bits (5), total samples (36)
    packed = int.from_bytes(raw[18:26], "big")
    packed = (packed & ~((1 << 36) - 1)) | total_samples
    raw[18:26] = packed.to_bytes(8, "big")
    path.write_bytes(bytes(raw))
    return path


def test_a_small_file_claiming_days_of_audio_fails_before_decoding(tmp_path: Path) -> None:
    path = _flac_claiming(tmp_path, (1 << 36) - 1)  # 16 days at 48 kHz, in a 1 kB file
    assert path.stat().st_size < 10_000
    with pytest.raises(InputLimitError, match="max_duration_s"):
        load_clip(path, RATE)
    with pytest.raises(InputLimitError, match="max_array_mb"):
        load_clip(path, RATE, limits=_limits("max_duration_s=10000000"))


def test_a_flac_file_shorter_than_it_claims_is_refused_cleanly(tmp_path: Path) -> None:
    path = _flac_claiming(tmp_path, 2 * RATE)  # claims 2 s, holds 1 s: libsndfile gives up
    with pytest.raises(AudioFileError, match="not a readable") as info:
        load_clip(path, RATE)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_a_truncated_wav_file_loads_the_frames_it_holds(tmp_path: Path) -> None:
    path = tmp_path / "cut.wav"
    sf.write(path, np.full(8_000, 0.25), 8_000, subtype="PCM_16")
    path.write_bytes(path.read_bytes()[: 44 + 2 * 500])  # header + 500 of its 8000 frames
    clip = load_clip(path, RATE)
    assert clip.frames == 500 * 6
