"""``woz-app utterances build LIBRARY [--tts festival|espeak] [--force]`` (DESIGN §11).

Makes the files an utterance library names but does not have yet:

* a missing **audio** file is synthesized from the utterance's text with ``--tts`` (festival's
  US English slt voice, or espeak-ng), trimmed to 20 ms of silence before the first phone and
  written as 16-bit mono WAV at ``--rate`` Hz; its viseme track comes from the synthesizer's
  own phone timings (no alignment);
* a missing **viseme track** of an existing audio file is made by the lip-sync pipeline
  (:class:`woz_app.lipsync.Lipsyncer`: the text force-aligned to the audio).

``--force`` remakes the tracks that exist too, and with ``--tts`` also the audio (replacing
recordings: it is for libraries whose audio is synthesized, like ``utterances/demo``).
Utterances whose entry is broken elsewhere (no id, no text, a bad ``audio`` name) are
skipped.  On a terminal a progress bar goes to stderr; otherwise one line per file made goes
to stdout.  Exit status 0 when everything needed was made, 1 when something could not be
(each reason on stderr as ``woz-app utterances: <file>: <problem>``).
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

__all__ = ["BuildReport", "ProgressBar", "add_arguments", "build_library", "run"]

DEFAULT_RATE_HZ = 22050
"""Sample rate of synthesized audio files."""

_TOOL = "woz-app utterances"
_CLIP = 32767


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    build = sub.add_parser(
        "build",
        help="make missing viseme tracks (and, with --tts, missing audio from the text)",
        description="Make missing viseme tracks and, with --tts, missing audio from the text.",
    )
    build.add_argument("library", metavar="LIBRARY", type=Path, help="utterance library folder")
    build.add_argument(
        "--tts",
        choices=("festival", "espeak"),
        default=None,
        help="synthesize missing audio with this synthesizer",
    )
    build.add_argument(
        "--force",
        action="store_true",
        help="remake existing tracks too (with --tts: existing audio as well)",
    )
    build.add_argument(
        "--rate",
        type=int,
        default=DEFAULT_RATE_HZ,
        help=f"sample rate of synthesized audio in Hz (default {DEFAULT_RATE_HZ})",
    )


class ProgressBar:
    """A one-line text progress bar on a terminal stream; silent elsewhere.

    Parameters
    ----------
    total
        Number of steps.
    stream
        Where to draw (default stderr); nothing is drawn unless it is a terminal.
    """

    def __init__(self, total: int, stream: TextIO | None = None, *, width: int = 30) -> None:
        self.total = max(total, 0)
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.done = 0
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(isatty and isatty())

    def line(self, label: str = "") -> str:
        """Return the bar's text for the current step."""
        filled = self.width * self.done // self.total if self.total else self.width
        bar = "#" * filled + "-" * (self.width - filled)
        return f"[{bar}] {self.done}/{self.total} {label[:40]}"

    def step(self, label: str = "") -> None:
        """Count one step and redraw."""
        self.done = min(self.done + 1, self.total)
        self.show(label)

    def show(self, label: str = "") -> None:
        """Redraw without counting."""
        if self.enabled:
            self.stream.write("\r\033[K" + self.line(label))
            self.stream.flush()

    def finish(self) -> None:
        """End the bar's line."""
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


@dataclass
class BuildReport:
    """What a build did, one line per item.

    ``made``: files written; ``failed``: what could not be made; ``notes``: utterances skipped
    because their entry is broken, words the aligner only estimated, clipped synthesis.
    """

    made: list[str]
    failed: list[str]
    notes: list[str]


def _relative(target: Path, start: Path) -> str:
    try:
        return Path(os.path.relpath(target, start)).as_posix()
    except ValueError:
        return str(target)


def _write_atomic(target: Path, write: Callable[[Path], object]) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = target.with_name(f".{target.name}.partial")
    try:
        write(temporary)
        os.replace(temporary, target)
    except OSError as exc:
        temporary.unlink(missing_ok=True)
        raise OSError(f"{target}: cannot write it ({exc.strerror or exc})") from None


def _write_track(target: Path, track: Any) -> None:
    from woz_app.lipsync import write_track_text

    text = write_track_text(track)
    _write_atomic(target, lambda p: p.write_text(text, encoding="utf-8"))


def build_library(
    folder: Path,
    *,
    tts: str | None = None,
    force: bool = False,
    rate_hz: int = DEFAULT_RATE_HZ,
    progress: ProgressBar | None = None,
    say: Callable[[str], None] | None = None,
) -> BuildReport:
    """Make the missing audio and viseme tracks of the library in ``folder``.

    Parameters
    ----------
    tts
        ``"festival"`` or ``"espeak"`` to synthesize missing audio; ``None`` to only make
        tracks for existing audio.
    force
        Remake existing tracks (and, with ``tts``, existing audio).
    rate_hz
        Sample rate of synthesized audio (8000–96000).
    progress
        A bar to advance once per utterance (its total is set here).
    say
        Called with one line per file made.

    Raises
    ------
    WozError
        The library file cannot be loaded, or the synthesizer cannot start.
    """
    from woz_app.behaviour import load_library
    from woz_app.speech import SpeechError, open_synthesizer

    if not 8000 <= rate_hz <= 96000:
        raise ValueError(f"--rate must be 8000–96000 Hz, not {rate_hz}")
    library = load_library(folder)
    report = BuildReport([], [], [])

    def made(line: str) -> None:
        report.made.append(line)
        if say is not None:
            say(line)

    synth = None
    lipsyncer = None
    if progress is not None:
        progress.total = len(library.utterances)
    try:
        for utterance in library.utterances:
            if progress is not None:
                progress.show(utterance.id)
            blocking = [
                p
                for p in utterance.problems
                if p.key in ("id", "text", "audio", "visemes") and not p.missing
            ]
            if blocking:
                report.notes.append(f"utterance '{utterance.id}': {blocking[0]}")
                if progress is not None:
                    progress.step(utterance.id)
                continue
            audio_exists = utterance.audio.is_file()
            track_exists = utterance.visemes.is_file()
            audio_name = _relative(utterance.audio, utterance.visemes.parent)
            try:
                if tts is not None and (not audio_exists or force):
                    if synth is None:
                        synth = open_synthesizer(tts)
                    speech = synth.synthesize(utterance.text).trimmed().resampled(rate_hz)
                    clipped = int((abs(speech.samples.astype("int32")) >= _CLIP).sum())
                    if clipped > 4:
                        report.notes.append(
                            f"utterance '{utterance.id}': the synthesized audio clips in "
                            f"{clipped} samples; rewording the text usually avoids it"
                        )
                    _write_atomic(
                        utterance.audio,
                        functools.partial(
                            _wav_writer, samples=speech.samples, rate=speech.sample_rate_hz
                        ),
                    )
                    _write_track(utterance.visemes, speech.track(audio_name))
                    files = f"{utterance.audio_name}, {utterance.visemes_name}"
                    made(f"{files} ({synth.name}, {speech.duration_s:.2f} s)")
                elif not audio_exists:
                    report.failed.append(
                        f"{utterance.audio}: no such audio file; record it, or give --tts "
                        "festival|espeak to make it from the text"
                    )
                elif not track_exists or force:
                    if lipsyncer is None:
                        from woz_app.lipsync import Lipsyncer

                        lipsyncer = Lipsyncer()
                    samples, rate = _read_audio(utterance.audio)
                    result = lipsyncer.make_track(
                        samples, rate, text=utterance.text, audio_name=audio_name
                    )
                    _write_track(utterance.visemes, result.track)
                    made(f"{utterance.visemes_name} ({result.method})")
                    report.notes.extend(
                        f"utterance '{utterance.id}': {note}" for note in result.notes
                    )
            except (SpeechError, ValueError, OSError) as exc:
                report.failed.append(f"{utterance.audio}: {exc}")
            if progress is not None:
                progress.step(utterance.id)
    finally:
        if synth is not None:
            synth.close()
    return report


def _wav_writer(path: Path, *, samples: Any, rate: int) -> None:
    from woz_app.speech import write_wav

    write_wav(path, samples, rate)


def _read_audio(path: Path) -> tuple[Any, int]:
    import io

    import numpy as np
    import soundfile

    from woz_app.errors import InputFileError
    from woz_app.safe_files import read_bytes

    data = read_bytes(path, "max_audio_mb", what="audio file")
    try:
        samples, rate = soundfile.read(io.BytesIO(data), dtype="float32", always_2d=True)
    except (RuntimeError, ValueError, TypeError, soundfile.LibsndfileError):
        raise InputFileError(f"{path}: the audio data cannot be decoded") from None
    return np.asarray(samples), int(rate)


def run(args: argparse.Namespace) -> int:
    """Run the command; return the exit status."""
    from woz_app.errors import WozError

    progress = ProgressBar(0)
    try:
        report = build_library(
            Path(args.library),
            tts=args.tts,
            force=args.force,
            rate_hz=args.rate,
            progress=progress,
        )
    except (WozError, OSError, ValueError) as exc:
        progress.finish()
        print(f"{_TOOL}: {exc}", file=sys.stderr)
        return 1
    progress.finish()
    for line in report.made:
        print(f"made {line}")
    for line in report.notes:
        print(f"{_TOOL}: note: {line}", file=sys.stderr)
    for line in report.failed:
        print(f"{_TOOL}: {line}", file=sys.stderr)
    print(
        f"{args.library}: {len(report.made)} made, {len(report.failed)} failed"
        + ("" if report.failed else "; check it with 'woz-app check'")
    )
    return 1 if report.failed else 0
