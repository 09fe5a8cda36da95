"""``woz-app lipsync AUDIO [--text "…"] -o track.json`` (DESIGN §5, Contract).

Writes a viseme track ``{"version": 1, "audio", "duration", "words", "phones", "visemes"}``
for a speech recording.  With ``--text`` (or ``--text-file``) the transcript is force-aligned
and every word that could not truly be aligned is listed on stderr as a warning (its entry in
the track has ``"aligned": false``); without, phones are recognized.  ``--rhubarb FILE``
converts a Rhubarb Lip Sync track (TSV, JSON or XML) for AUDIO instead of analysing it.

The audio is any file libsndfile reads (WAV, FLAC, Ogg…); channels are mixed.  The track's
``audio`` is AUDIO relative to the track's folder.  Bad input exits 1 with one line
``woz-app lipsync: <file>: <problem>``.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    parser.add_argument("audio", metavar="AUDIO", help="speech recording (WAV, FLAC, Ogg …)")
    text = parser.add_mutually_exclusive_group()
    text.add_argument("--text", metavar="TEXT", help="what is said (the transcript)")
    text.add_argument("--text-file", metavar="FILE", help="read the transcript from a file")
    text.add_argument(
        "--rhubarb",
        metavar="FILE",
        help="convert this Rhubarb track (TSV/JSON/XML) instead of analysing",
    )
    parser.add_argument(
        "-o",
        "--out",
        metavar="TRACK",
        required=True,
        help="the viseme track to write (JSON; '-' for stdout)",
    )
    parser.add_argument(
        "--fps",
        type=float,
        default=30.0,
        help="video frame rate: no viseme is shorter than one frame (default 30)",
    )


def _read_audio(path: Path) -> tuple[Any, int]:
    import numpy as np
    import soundfile

    from woz_app.errors import InputFileError, InputLimitError
    from woz_app.limits import Limits, current_limits
    from woz_app.safe_files import read_bytes

    data = read_bytes(path, "max_audio_mb", what="audio file")
    try:
        info = soundfile.info(io.BytesIO(data))
    except (RuntimeError, ValueError, TypeError, soundfile.LibsndfileError):
        raise InputFileError(f"{path}: not an audio file that libsndfile can read") from None
    limit = current_limits().max_duration_s
    if info.samplerate <= 0 or info.frames / info.samplerate > limit:
        raise InputLimitError(
            f"{path}: the audio is longer than the limit max_duration_s={limit}; "
            + Limits.how_to_raise("max_duration_s")
        )
    try:
        samples, rate = soundfile.read(io.BytesIO(data), dtype="float32", always_2d=True)
    except (RuntimeError, ValueError, TypeError, soundfile.LibsndfileError):
        raise InputFileError(f"{path}: the audio data cannot be decoded") from None
    return np.asarray(samples), int(rate)


def _audio_name(audio: Path, out: str) -> str:
    if out == "-":
        return str(audio)
    try:
        return Path(os.path.relpath(audio.resolve(), Path(out).resolve().parent)).as_posix()
    except ValueError:  # another drive (Windows)
        return str(audio)


def _write(out: str, text: str) -> None:
    if out == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    target = Path(out)
    temporary = target.with_name(f".{target.name}.partial")
    try:
        temporary.write_text(text, encoding="utf-8")
        os.replace(temporary, target)
    except OSError as exc:
        temporary.unlink(missing_ok=True)
        raise OSError(f"{target}: cannot write the track ({exc.strerror or exc})") from None


def _make(args: argparse.Namespace) -> tuple[Any, list[str]]:
    from woz_app.lipsync import (
        Coarticulation,
        Lipsyncer,
        LipsyncError,
        load_rhubarb,
        rhubarb_to_track,
    )
    from woz_app.safe_files import read_text

    audio = Path(args.audio)
    name = _audio_name(audio, args.out)
    if args.rhubarb:
        return rhubarb_to_track(load_rhubarb(args.rhubarb), name), []
    fps = float(args.fps)
    if not 1.0 <= fps <= 1000.0:  # also rejects NaN
        raise LipsyncError(f"--fps must be 1–1000, not {args.fps}")
    text = args.text
    if args.text_file:
        text = read_text(args.text_file, what="transcript")
    samples, rate = _read_audio(audio)
    lipsyncer = Lipsyncer(Coarticulation(min_cue_s=1.0 / fps))
    result = lipsyncer.make_track(samples, rate, text=text, audio_name=name)
    return result.track, [f"warning: {note}" for note in result.notes]


def run(args: argparse.Namespace) -> int:
    """Run the command; return the exit status."""
    from woz_app.errors import WozError

    try:
        track, warnings = _make(args)
        from woz_app.lipsync import write_track_text

        _write(args.out, write_track_text(track))
    except (WozError, OSError) as exc:
        print(f"woz-app lipsync: {exc}", file=sys.stderr)
        return 1
    for line in warnings:
        print(f"woz-app lipsync: {line}", file=sys.stderr)
    if args.out != "-":
        estimated = len(track.estimated_words)
        print(
            f"{args.out}: {len(track.words)} words ({estimated} estimated), "
            f"{len(track.phones)} phones, {len(track.visemes)} visemes, "
            f"{track.duration:.2f} s ({track.source})"
        )
    return 0
