"""Festival text-to-speech with its own phone timings (Debian: ``festival festvox-us-slt-hts``).

:class:`Festival` keeps one ``festival --pipe`` process running with the voice loaded (loading
the HTS voice takes about a second; a 10-word sentence then synthesizes in about 0.2 s), and
for each text sends a small Scheme program that synthesizes it, saves the wave to a private
temporary file and prints every item of the utterance's ``Segment`` relation (phone and end
time) and ``Word`` relation (word, start, end).  The printed lines go to festival's standard
error, which is unbuffered; each request ends with a numbered sentinel, and a ``SIOD ERROR``
line before it fails the request.

Festival's phones are its US "radio" phone set; :data:`FESTIVAL_PHONES` maps the names that
differ from ARPAbet (``ax`` → ``AH``, ``pau`` → silence …).  Festival is not streaming: the
time to first sound of free text is the whole synthesis time (:attr:`Speech.synth_s`).
"""

from __future__ import annotations

import dataclasses
import os
import selectors
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType, TracebackType

import numpy as np

from woz_app.lipsync.track import TrackPhone, TrackWord
from woz_app.speech.errors import SpeechError, SynthesizerUnavailableError
from woz_app.speech.speech import Speech, read_wav
from woz_app.speech.text import clean_text

__all__ = ["DEFAULT_VOICE", "FESTIVAL_PHONES", "INTERJECTIONS", "Festival", "festival_available"]

DEFAULT_VOICE = "cmu_us_slt_arctic_hts"
"""The US English female HTS voice of Debian's ``festvox-us-slt-hts``."""

FESTIVAL_PHONES: Mapping[str, str] = MappingProxyType(
    {
        "ax": "AH",
        "axr": "ER",
        "dx": "D",
        "el": "L",
        "em": "M",
        "en": "N",
        "nx": "N",
        "hv": "HH",
    }
)
"""Festival (radio phone set) names that are not ARPAbet → ARPAbet."""

INTERJECTIONS: Mapping[str, str] = MappingProxyType(
    {
        "mm": "((ah m) 0)",
        "hm": "((hh ah m) 1)",
        "hmm": "((hh ah m) 1)",
        "mhm": "((ah m) 0) ((hh ah m) 1)",
        "mmhmm": "((ah m) 0) ((hh ah m) 1)",
        "um": "((ah m) 1)",
        "uh": "((ah) 1)",
    }
)
"""Backchannel sounds festival would otherwise spell out letter by letter ("Mm-hm" → "M M H
M"): word → syllables in its lexicon syntax.  Each has a vowel: the HTS voice clips on a
syllable of a bare nasal."""

_SILENCE = frozenset({"pau", "h#", "brth", "#", "sil"})
_TAG = "@woz"
_START_TIMEOUT_S = 60.0


def festival_available(executable: str = "festival") -> bool:
    """Whether the ``festival`` program is on the path (the voice is checked on start)."""
    return shutil.which(executable) is not None


def _arpabet(name: str) -> str:
    return FESTIVAL_PHONES.get(name, name.upper())


class Festival:
    """A running festival process with one voice; :meth:`synthesize` is thread-safe.

    Parameters
    ----------
    voice
        A festival voice name (``voice_<name>`` is the Scheme function that selects it).
    sample_rate_hz
        Resample the output to this rate (``None``: the voice's own, 32 kHz for slt HTS,
        16 kHz for the diphone voices), with :meth:`Speech.resampled` (festival's own
        resampler is slow: about 0.1 s for a sentence).
    executable
        The festival program.
    timeout_s
        Longest wait for one synthesis (plus 0.05 s per character of text).

    Raises
    ------
    SynthesizerUnavailableError
        festival is not installed, or the voice is not (the message says which package).
    """

    def __init__(
        self,
        voice: str = DEFAULT_VOICE,
        *,
        sample_rate_hz: int | None = None,
        executable: str = "festival",
        timeout_s: float = 30.0,
    ) -> None:
        if not voice.replace("_", "").isalnum():
            raise SynthesizerUnavailableError(f"festival: {voice!r} is not a voice name")
        if sample_rate_hz is not None and not 8000 <= sample_rate_hz <= 96000:
            raise SpeechError(f"festival: sample rate {sample_rate_hz} Hz is not 8000–96000")
        self.voice = voice
        self.sample_rate_hz = sample_rate_hz
        self.executable = executable
        self.timeout_s = timeout_s
        self._lock = threading.Lock()
        self._tmp = tempfile.TemporaryDirectory(prefix="woz-festival-")
        self._process: subprocess.Popen[bytes] | None = None
        self._buffer = b""
        self._serial = 0
        with self._lock:
            try:
                self._start()
            except BaseException:
                self._tmp.cleanup()
                raise

    @property
    def name(self) -> str:
        """``"festival:<voice>"``."""
        return f"festival:{self.voice}"

    # ---------------------------------------------------------------- process

    def _start(self) -> None:
        path = shutil.which(self.executable)
        if path is None:
            raise SynthesizerUnavailableError(
                "festival: the program is not installed (apt-get install festival "
                "festvox-us-slt-hts)"
            )
        try:
            self._process = subprocess.Popen(
                [path, "--pipe"],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                cwd=self._tmp.name,
            )
        except OSError as exc:
            raise SynthesizerUnavailableError(f"festival: cannot start {path}: {exc}") from None
        self._buffer = b""
        try:
            self._request(f"(voice_{self.voice})", _START_TIMEOUT_S)
            self._request(
                "".join(
                    f'(lex.add.entry \'("{word}" n ({syllables})))'
                    for word, syllables in INTERJECTIONS.items()
                ),
                _START_TIMEOUT_S,
            )
        except SpeechError as exc:
            self._stop()
            raise SynthesizerUnavailableError(
                f"festival: voice '{self.voice}' is not available ({exc}); install it, e.g. "
                "apt-get install festvox-us-slt-hts"
            ) from None

    def _stop(self) -> None:
        process, self._process = self._process, None
        if process is None:
            return
        try:
            if process.stdin is not None:
                process.stdin.close()
            process.wait(timeout=2.0)
        except (OSError, subprocess.TimeoutExpired):
            process.kill()
            process.wait()
        finally:
            if process.stderr is not None:
                process.stderr.close()

    def close(self) -> None:
        """Stop the festival process and remove the temporary folder."""
        with self._lock:
            self._stop()
            self._tmp.cleanup()

    def __enter__(self) -> Festival:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        process = getattr(self, "_process", None)
        if process is not None and process.poll() is None:
            process.kill()
            process.wait()

    def _request(self, program: str, timeout_s: float) -> list[str]:
        """Send ``program``; return the ``@woz`` lines it printed (without the tag)."""
        process = self._process
        if process is None or process.stdin is None or process.stderr is None:
            raise SpeechError("festival: the process is not running")
        self._serial += 1
        done = f"{_TAG}-done {self._serial}"
        try:
            process.stdin.write(f'{program}\n(format stderr "{done}\\n")\n'.encode())
            process.stdin.flush()
        except OSError as exc:
            raise SpeechError(f"festival: the process stopped ({exc.strerror})") from None
        lines: list[str] = []
        errors: list[str] = []
        deadline = time.monotonic() + timeout_s
        while True:
            line = self._read_line(process, deadline)
            if line == done:
                break
            if line.startswith(_TAG + " "):
                lines.append(line[len(_TAG) + 1 :])
            elif "SIOD ERROR" in line:
                errors.append(line.strip()[:200])
        if errors:
            raise SpeechError("festival: " + errors[0])
        return lines

    def _read_line(self, process: subprocess.Popen[bytes], deadline: float) -> str:
        assert process.stderr is not None
        fd = process.stderr.fileno()
        with selectors.DefaultSelector() as selector:
            selector.register(fd, selectors.EVENT_READ)
            while b"\n" not in self._buffer:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    self._stop()
                    raise SpeechError("festival: no answer in time (the process was stopped)")
                if not selector.select(remaining):
                    continue
                chunk = os.read(fd, 65536)
                if not chunk:
                    self._stop()
                    raise SpeechError("festival: the process stopped unexpectedly")
                self._buffer += chunk
        line, _, self._buffer = self._buffer.partition(b"\n")
        return line.decode("utf-8", "replace")

    # ---------------------------------------------------------------- synthesis

    def synthesize(self, text: str) -> Speech:
        """Speak ``text``; return the samples and festival's word and phone timings.

        The process is restarted once when it has stopped.

        Raises
        ------
        SpeechError
            Empty or too long text, festival failed or did not answer within the timeout.
        """
        spoken = clean_text(text)
        started = time.perf_counter()
        with self._lock:
            if self._process is None or self._process.poll() is not None:
                self._stop()
                self._start()
            wav = Path(self._tmp.name) / "speech.wav"
            wav.unlink(missing_ok=True)
            program = (
                f'(set! utt (utt.synth (Utterance Text "{spoken}")))'
                f'(utt.save.wave utt "{wav.as_posix()}" \'riff)'
                "(mapcar (lambda (s) (format stderr "
                f'"{_TAG} seg %s %f\\n" (item.name s) (item.feat s "end")))'
                " (utt.relation.items utt 'Segment))"
                "(mapcar (lambda (w) (format stderr "
                f'"{_TAG} word %s %f %f\\n" (item.name w) (item.feat w "word_start")'
                ' (item.feat w "word_end"))) (utt.relation.items utt \'Word))'
            )
            lines = self._request(program, self.timeout_s + 0.05 * len(spoken))
            try:
                samples, rate = read_wav(wav)
            except (OSError, ValueError) as exc:
                raise SpeechError(f"festival: no usable wave was written ({exc})") from None
        phones, words = _timings(lines)
        speech = Speech(
            samples=samples.astype(np.int16),
            sample_rate_hz=rate,
            text=text,
            words=words,
            phones=phones,
            synthesizer=self.name,
            synth_s=0.0,
        )
        if self.sample_rate_hz is not None:
            speech = speech.resampled(self.sample_rate_hz)
        return dataclasses.replace(speech, synth_s=time.perf_counter() - started)


def _timings(lines: list[str]) -> tuple[tuple[TrackPhone, ...], tuple[TrackWord, ...]]:
    """Parse the ``seg NAME END`` and ``word NAME START END`` lines."""
    phones: list[TrackPhone] = []
    words: list[TrackWord] = []
    previous = 0.0
    for line in lines:
        parts = line.split()
        try:
            if parts[0] == "seg" and len(parts) == 3:
                end = float(parts[2])
                if parts[1] not in _SILENCE and end > previous:
                    phones.append(TrackPhone(_arpabet(parts[1]), previous, end))
                previous = max(previous, end)
            elif parts[0] == "word" and len(parts) == 4:
                start, end = float(parts[2]), float(parts[3])
                if end >= start >= 0:
                    words.append(TrackWord(parts[1], start, end))
        except (IndexError, ValueError):
            continue
    return tuple(phones), tuple(words)
