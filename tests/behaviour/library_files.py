"""Helpers that write small utterance libraries into a temporary folder."""

from __future__ import annotations

import json
import wave
from pathlib import Path

import numpy as np

__all__ = ["ADA_CLIPS", "ADA_EXPRESSIONS", "write_library", "write_track", "write_wav"]

ADA_CLIPS = frozenset(
    {
        "wave",
        "nod_small",
        "nod_big",
        "head_shake",
        "shrug",
        "point",
        "beat_right",
        "beat_left",
        "beat_both",
        "beat_open",
        "thinking",
    }
)
ADA_EXPRESSIONS = frozenset({"happy", "sad", "angry", "surprised", "relaxed", "browsUp"})


def write_wav(path: Path, seconds: float = 0.5, rate: int = 16000, channels: int = 1) -> Path:
    """A tone as 16-bit PCM WAV."""
    path.parent.mkdir(parents=True, exist_ok=True)
    n = int(seconds * rate)
    tone = (np.sin(np.arange(n) * 2 * np.pi * 220 / rate) * 8000).astype("<i2")
    frames = np.repeat(tone[:, None], channels, axis=1)
    with wave.open(str(path), "wb") as out:
        out.setnchannels(channels)
        out.setsampwidth(2)
        out.setframerate(rate)
        out.writeframes(frames.tobytes())
    return path


def write_track(path: Path, duration: float = 0.5, audio: str = "") -> Path:
    """A minimal valid viseme track (one ``sil`` cue)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        json.dumps(
            {
                "version": 1,
                "audio": audio,
                "duration": duration,
                "words": [],
                "phones": [],
                "visemes": [{"viseme": "sil", "start": 0.0, "end": duration}],
            }
        )
    )
    return path


def write_library(folder: Path, toml: str, *, files: bool = True) -> Path:
    """Write ``utterances.toml``; with ``files``, audio and tracks for ids a, b, c."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "utterances.toml").write_text(toml, encoding="utf-8")
    if files:
        for uid in ("a", "b", "c"):
            write_wav(folder / "audio" / f"{uid}.wav")
            write_track(folder / "visemes" / f"{uid}.json", audio=f"../audio/{uid}.wav")
    return folder
