"""The participant's speaking detector: a voice-activity detector, a noise floor, hysteresis.

Fed 16-bit mono PCM blocks at the microphone's rate together with the desk-clock time of each
block's end, a :class:`SpeechDetector` cuts the stream into VAD frames of 10, 20 or 30 ms and
decides, frame by frame, whether the participant speaks:

::

    block ──▶ high-pass 60 Hz ──▶ level (block RMS, dBFS)             ──▶ MicReading.level_db
                   └──▶ frames of frame_s ──▶ frame level ──▶ noise floor (percentile tracker)
                              │                    └─────────────┐
                              └──▶ webrtcvad.is_speech ──▶ voiced = VAD and level ≥ floor + margin
                                                                 │       ──▶ MicReading.voice
                                                                 ▼
                                   hysteresis: onset after min_speech_s of voice,
                                   offset after hangover_s without it ──▶ MicReading.speaking
                                                                      ──▶ SpeakingChange

- **High-pass**: a 2nd-order Butterworth at 60 Hz removes DC offset and rumble first, so the
  levels (and the floor) measure sound, not a converter's offset.
- **VAD** (webrtcvad, aggressiveness 0–3, default 3): every frame goes to it, at the
  microphone's rate when that is one of 8, 16, 32 or 48 kHz; any other rate is low-passed (a
  48-tap FIR, carried across frames) and linearly interpolated to 16 kHz (8 kHz below 16 kHz).
- **Noise floor**: a percentile tracker of the frames' RMS levels in dB.  Each frame moves the
  floor up by ``floor_rise_db_per_s · frame_s`` when the frame is louder and down by
  ``(1 − q)/q`` times that when it is quieter, which settles at the ``q``-th quantile of the
  recent levels (``q = floor_percentile / 100``; defaults 10 %, up 6 dB/s, down 54 dB/s): slow
  to rise under speech, fast to fall when the room gets quieter.  It starts at the first
  frame's level.
- **Level gate**: a frame counts as voiced only if the VAD says so *and* it is at least
  ``margin_db`` (3 dB) above the floor and above ``min_level_db``, so that steady noise the VAD
  mistakes for voice (fans, hum, pink noise) does not open the detector.
- **Hysteresis** (:class:`SpeakingHysteresis`): speaking starts when voiced frames add up to
  ``min_speech_s`` with no unvoiced gap longer than ``max_onset_gap_s`` between them, and ends
  after ``hangover_s`` without voice, where voice while speaking must last ``min_resume_s``
  (20 ms) to count; pauses shorter than the hangover do not split an utterance.  The defaults
  follow peers.md §7(c) ("VAD hangover" and the backchannel timing): a hangover of 500 ms, as
  the energy VAD of minutes-core (Vivox's 2000 ms default is too slow for backchannels), and
  an onset of 200 ms of voice — a backchannel cue is a ≥ 110 ms low-pitch region late in an
  utterance with about 700 ms of speech before it (Ward & Tsukahara 2000) and turn gaps are
  about 200 ms (Stivers et al. 2009), so a listener (the nodding character) needs to know
  within a fraction of a second that speech started and, 500 ms after it stopped, that the
  turn may be over; clicks and coughs shorter than 200 ms never start an utterance.

Measured on synthesized sentences (espeak-ng, festival) in white and pink noise at 20 and
10 dB SNR (tests/devices/test_speech_detector.py): onsets 0–0.4 s after the true start
(0.4 s where a sentence's first syllable is shorter than ``min_speech_s``), offsets within
0.1 s of the true end, no onset in noise alone.  A sudden step up of the noise level (10 dB)
opens the detector for up to about two seconds while the floor rises.

Times: each frame's end time is the block's end time minus the samples of the block after the
frame; durations inside the hysteresis are counted in frames, so jitter in the block times
moves the reported times but never the decisions, and the way a stream is cut into blocks
does not matter.  A change is reported with ``t``, when the voice started (the start of the
first voiced frame) or stopped (the end of the last voice that counted), and ``confirmed_t``,
the end of the frame that decided it (onset: ``min_speech_s`` later at the earliest; offset:
exactly ``hangover_s`` later).

The detector reads no clock and starts no thread: the microphone's worker thread owns it.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import webrtcvad
from scipy.signal import butter, firwin, lfilter

from woz_app.control.input_samples import MicReading

__all__ = [
    "FRAME_MS",
    "SILENCE_DB",
    "VAD_RATES_HZ",
    "DetectorSettings",
    "DetectorStep",
    "NoiseFloor",
    "SpeakingChange",
    "SpeakingHysteresis",
    "SpeechDetector",
    "level_db",
]

Int16Samples = npt.NDArray[np.int16]
"""Mono 16-bit PCM samples, ``(frames,)``."""
FloatSamples = npt.NDArray[np.float64]
"""Mono samples on the int16 scale (±32768 full scale) as float64, ``(frames,)``."""

VAD_RATES_HZ = (8_000, 16_000, 32_000, 48_000)
"""The sample rates webrtcvad takes frames at (Hz)."""
FRAME_MS = (10, 20, 30)
"""The frame lengths webrtcvad takes (ms)."""
SILENCE_DB = -120.0
"""The level reported for digital silence, and the lowest level reported (dBFS)."""
MIN_SAMPLE_RATE_HZ = 8_000
"""The lowest microphone rate the detector takes (Hz)."""
HIGH_PASS_HZ = 60.0
"""The corner of the high-pass (2nd-order Butterworth) that removes DC and rumble first (Hz)."""
_FULL_SCALE = 32768.0
_SILENCE_POWER = 10.0 ** (SILENCE_DB / 10.0)
_FIR_TAPS = 48


def level_db(samples: npt.NDArray[np.int16] | npt.NDArray[np.float64]) -> float:
    """Return the RMS level of samples on the int16 scale in dBFS (±32768 = 0 dB).

    Digital silence and empty input give :data:`SILENCE_DB`; nothing is reported lower.
    A full-scale sine reads −3 dB.
    """
    x = np.asarray(samples, dtype=np.float64).ravel()
    if x.size == 0:
        return SILENCE_DB
    power = float(np.dot(x, x)) / (x.size * _FULL_SCALE * _FULL_SCALE)
    if not power > _SILENCE_POWER:  # also NaN
        return SILENCE_DB
    return 10.0 * math.log10(power)


@dataclass(frozen=True, slots=True)
class DetectorSettings:
    """How the speaking detector decides (every field can be changed per microphone).

    Attributes
    ----------
    aggressiveness
        webrtcvad's mode, 0 (least aggressive about calling a frame non-speech) to 3 (most).
    frame_ms
        The VAD frame, 10, 20 or 30 ms; a rate that does not divide into it (22 050 Hz and
        10 ms) takes the next of 10, 20, 30 ms that it does.
    min_speech_s
        Voiced time needed before speaking starts (s, ≥ 0; 0 and anything up to one frame
        start on the first voiced frame).
    max_onset_gap_s
        The longest unvoiced gap (s) allowed between the voiced frames of an onset; a longer
        one discards the onset.
    hangover_s
        Time without voice after which speaking ends (s, > 0); shorter pauses are bridged.
    min_resume_s
        While speaking, voice must last this long (s, ≥ 0; consecutive frames) to count:
        shorter blips in a pause (noise the VAD and the gate let through) do not hold the
        utterance open.
    margin_db
        How far above the noise floor a frame must be to count as voiced (dB, ≥ 0).
    min_level_db
        The quietest frame that can count as voiced (dBFS): guards against the VAD's view of
        near-silence.
    floor_percentile
        The quantile (in percent, 1–50) of recent frame levels the noise floor tracks.
    floor_rise_db_per_s
        How fast the floor rises under louder frames (dB/s, > 0); it falls ``(100 − p)/p``
        times faster.
    """

    aggressiveness: int = 3
    frame_ms: int = 10
    min_speech_s: float = 0.2
    max_onset_gap_s: float = 0.1
    hangover_s: float = 0.5
    min_resume_s: float = 0.02
    margin_db: float = 3.0
    min_level_db: float = -70.0
    floor_percentile: float = 10.0
    floor_rise_db_per_s: float = 6.0

    def __post_init__(self) -> None:
        problems = []
        if self.aggressiveness not in (0, 1, 2, 3):
            problems.append(f"aggressiveness {self.aggressiveness} (0..3)")
        if self.frame_ms not in FRAME_MS:
            problems.append(f"frame_ms {self.frame_ms} (10, 20 or 30)")
        checks = (
            ("min_speech_s", self.min_speech_s, 0.0, 10.0),
            ("max_onset_gap_s", self.max_onset_gap_s, 0.0, 10.0),
            ("hangover_s", self.hangover_s, 1e-3, 60.0),
            ("min_resume_s", self.min_resume_s, 0.0, 10.0),
            ("margin_db", self.margin_db, 0.0, 60.0),
            ("min_level_db", self.min_level_db, SILENCE_DB, 0.0),
            ("floor_percentile", self.floor_percentile, 1.0, 50.0),
            ("floor_rise_db_per_s", self.floor_rise_db_per_s, 1e-3, 1000.0),
        )
        for name, value, low, high in checks:
            if not (math.isfinite(value) and low <= value <= high):
                problems.append(f"{name} {value!r} ({low:g}..{high:g})")
        if problems:
            raise ValueError("speech detector settings: " + "; ".join(problems))


@dataclass(frozen=True, slots=True)
class SpeakingChange:
    """The participant started or stopped speaking.

    Attributes
    ----------
    speaking
        The new state.
    t
        When the voice started (the start of the onset's first voiced frame) or stopped (the
        end of the last voiced frame), desk clock (s).
    confirmed_t
        The end of the frame that confirmed the change (s, ≥ ``t``): when a live system knew.
    """

    speaking: bool
    t: float
    confirmed_t: float


@dataclass(frozen=True, slots=True)
class DetectorStep:
    """What one block gave: its reading and the changes confirmed during it (oldest first)."""

    reading: MicReading
    changes: tuple[SpeakingChange, ...] = ()


class _State(enum.Enum):
    SILENT = "silent"
    ONSET = "onset"
    SPEAKING = "speaking"


class SpeakingHysteresis:
    """The speaking state from a sequence of voiced/unvoiced frames (see the module docs).

    Parameters
    ----------
    frame_s
        Each frame's duration (s).
    min_speech_s, max_onset_gap_s, hangover_s, min_resume_s
        As in :class:`DetectorSettings`, rounded to whole frames (``min_speech_s``,
        ``hangover_s`` and ``min_resume_s`` up, at least one frame; ``max_onset_gap_s``
        down).
    """

    def __init__(
        self,
        frame_s: float,
        *,
        min_speech_s: float,
        max_onset_gap_s: float,
        hangover_s: float,
        min_resume_s: float = 0.0,
    ) -> None:
        if not (math.isfinite(frame_s) and frame_s > 0):
            raise ValueError(f"frame duration {frame_s!r} s")
        self.frame_s = frame_s
        self.min_speech_frames = max(1, math.ceil(min_speech_s / frame_s - 1e-9))
        self.max_gap_frames = max(0, math.floor(max_onset_gap_s / frame_s + 1e-9))
        self.hangover_frames = max(1, math.ceil(hangover_s / frame_s - 1e-9))
        self.resume_frames = max(1, math.ceil(min_resume_s / frame_s - 1e-9))
        self.reset()

    def reset(self) -> None:
        """Forget everything: not speaking, no onset pending."""
        self._state = _State.SILENT
        self._voiced = 0  # voiced frames of the pending onset
        self._gap = 0  # frames since the last voice that counted
        self._run = 0  # consecutive voiced frames while speaking
        self._start_t = 0.0  # the pending onset's or the utterance's first voiced frame start
        self._last_voice_t = 0.0  # end of the last voiced frame while speaking

    @property
    def speaking(self) -> bool:
        """Whether the participant is speaking after the frames so far."""
        return self._state is _State.SPEAKING

    def step(self, voiced: bool, t_end: float) -> SpeakingChange | None:
        """Take one frame ending at ``t_end`` (s); return the change it confirms, if any."""
        if self._state is _State.SPEAKING:
            self._run = self._run + 1 if voiced else 0
            if self._run >= self.resume_frames:
                self._gap = 0
                self._last_voice_t = t_end
                return None
            self._gap += 1  # silence, or a blip of voice too short to count
            if self._gap >= self.hangover_frames:
                self._state = _State.SILENT
                self._gap = 0
                return SpeakingChange(False, self._last_voice_t, t_end)
            return None
        if voiced:
            if self._state is _State.SILENT:
                self._state = _State.ONSET
                self._voiced = 0
                self._start_t = t_end - self.frame_s
            self._voiced += 1
            self._gap = 0
            if self._voiced >= self.min_speech_frames:
                self._state = _State.SPEAKING
                self._run = self.resume_frames  # the onset's voice counts
                self._last_voice_t = t_end
                return SpeakingChange(True, self._start_t, t_end)
            return None
        if self._state is _State.ONSET:
            self._gap += 1
            if self._gap > self.max_gap_frames:
                self._state = _State.SILENT
                self._gap = 0
        return None

    def finish(self, t: float) -> SpeakingChange | None:
        """End an utterance at ``t`` (the input stopped); return the offset if speaking."""
        was_speaking = self.speaking
        last = self._last_voice_t
        self.reset()
        if not was_speaking:
            return None
        return SpeakingChange(False, min(last, t), t)


class NoiseFloor:
    """A percentile tracker of frame levels in dB (see the module docs).

    Parameters
    ----------
    percentile
        The quantile tracked, in percent (1–50).
    rise_db_per_s
        The rise rate under louder frames (dB/s); the fall rate is ``(100 − p)/p`` times it.
    frame_s
        The duration of one frame (s).
    """

    def __init__(self, percentile: float, rise_db_per_s: float, frame_s: float) -> None:
        q = percentile / 100.0
        self._up_db = rise_db_per_s * frame_s
        self._down_db = self._up_db * (1.0 - q) / q
        self.value_db: float | None = None
        """The floor (dBFS), ``None`` before the first frame."""

    def update(self, frame_db: float) -> float:
        """Take one frame's level (dBFS) and return the new floor."""
        floor = self.value_db
        if floor is None:
            floor = frame_db
        elif frame_db > floor:
            floor = min(frame_db, floor + self._up_db)
        elif frame_db < floor:
            floor = max(frame_db, floor - self._down_db)
        self.value_db = floor
        return floor


class _Framer:
    """Cuts high-passed blocks into frames of ``n`` native samples; makes VAD frames of them."""

    def __init__(self, rate_hz: int, frame_ms: int, vad_rate_hz: int) -> None:
        self.n = rate_hz * frame_ms // 1000
        self.vad_n = vad_rate_hz * frame_ms // 1000
        self._buffer = np.zeros(self.n, dtype=np.float64)
        self.filled = 0
        self._resample = rate_hz != vad_rate_hz
        if self._resample:
            self._taps = firwin(_FIR_TAPS, 0.45 * vad_rate_hz, fs=rate_hz)
            self._history = np.zeros(self.n + _FIR_TAPS - 1)  # the last taps − 1, then a frame
            # the VAD frame's samples sit at fixed fractional positions of the native frame
            pos = np.arange(self.vad_n) * (self.n / self.vad_n)
            self._index = np.floor(pos).astype(np.intp)
            self._frac = pos - self._index

    def reset(self) -> None:
        self.filled = 0
        if self._resample:
            self._history[:] = 0.0

    def push(self, block: FloatSamples) -> list[tuple[FloatSamples, int]]:
        """Return the frames completed by ``block`` and, per frame, the samples after it."""
        out: list[tuple[FloatSamples, int]] = []
        i = 0
        size = block.size
        while i < size:
            take = min(self.n - self.filled, size - i)
            self._buffer[self.filled : self.filled + take] = block[i : i + take]
            self.filled += take
            i += take
            if self.filled == self.n:
                out.append((self._buffer.copy(), size - i))
                self.filled = 0
        return out

    def to_vad(self, frame: FloatSamples) -> bytes:
        """Return ``frame`` as the bytes of an int16 VAD frame at the VAD's rate."""
        y = frame
        if self._resample:
            h = self._history
            h[: _FIR_TAPS - 1] = h[self.n :]  # carry the previous frame's tail
            h[_FIR_TAPS - 1 :] = frame
            filtered = np.convolve(h, self._taps, mode="valid")  # n outputs, FIR state kept
            nxt = np.append(filtered[1:], filtered[-1])
            y = filtered[self._index] * (1.0 - self._frac) + nxt[self._index] * self._frac
        return np.clip(np.rint(y), -32768, 32767).astype(np.int16).tobytes()


def _vad_rate(rate_hz: int) -> int:
    if rate_hz in VAD_RATES_HZ:
        return rate_hz
    return 16_000 if rate_hz > 16_000 else 8_000


def _frame_ms(rate_hz: int, wanted_ms: int) -> int:
    for ms in (wanted_ms, *sorted(FRAME_MS)):
        if ms >= wanted_ms and (rate_hz * ms) % 1000 == 0:
            return ms
    for ms in FRAME_MS:
        if (rate_hz * ms) % 1000 == 0:
            return ms
    raise ValueError(f"speech detector: {rate_hz} Hz does not divide into 10, 20 or 30 ms frames")


class SpeechDetector:
    """The speaking detector of one microphone (see the module docs).

    Parameters
    ----------
    sample_rate_hz
        The microphone's rate (Hz, ≥ 8000, dividing into 10, 20 or 30 ms frames: 8 k, 11.025 k
        excepted, 16 k, 22.05 k, 24 k, 32 k, 44.1 k, 48 k, 96 k… all do).
    settings
        How it decides.

    Raises
    ------
    ValueError
        A rate below 8000 Hz or one that no frame length divides.
    """

    def __init__(self, sample_rate_hz: int, settings: DetectorSettings | None = None) -> None:
        if int(sample_rate_hz) != sample_rate_hz or sample_rate_hz < MIN_SAMPLE_RATE_HZ:
            raise ValueError(
                f"speech detector: sample rate {sample_rate_hz!r} Hz "
                f"(at least {MIN_SAMPLE_RATE_HZ} Hz)"
            )
        self.sample_rate_hz = int(sample_rate_hz)
        self.settings = s = settings if settings is not None else DetectorSettings()
        self.frame_ms = _frame_ms(self.sample_rate_hz, s.frame_ms)
        self.vad_rate_hz = _vad_rate(self.sample_rate_hz)
        self.frame_s = self.frame_ms / 1000.0
        self._framer = _Framer(self.sample_rate_hz, self.frame_ms, self.vad_rate_hz)
        # (b, a) rather than second-order sections: one biquad is well conditioned in float64,
        # and lfilter costs a third of sosfilt per call
        self._hp_b, self._hp_a = butter(2, HIGH_PASS_HZ, btype="highpass", fs=self.sample_rate_hz)
        self._hp_zi = np.zeros(2)
        self._vad = webrtcvad.Vad(s.aggressiveness)
        self._floor = NoiseFloor(s.floor_percentile, s.floor_rise_db_per_s, self.frame_s)
        self._hysteresis = SpeakingHysteresis(
            self.frame_s,
            min_speech_s=s.min_speech_s,
            max_onset_gap_s=s.max_onset_gap_s,
            hangover_s=s.hangover_s,
            min_resume_s=s.min_resume_s,
        )
        self._voice = False
        self.level_db = SILENCE_DB
        """The last block's level (dBFS)."""

    @property
    def speaking(self) -> bool:
        """The speaking state after the blocks so far."""
        return self._hysteresis.speaking

    @property
    def noise_floor_db(self) -> float:
        """The noise floor (dBFS); :data:`SILENCE_DB` before the first frame."""
        floor = self._floor.value_db
        return SILENCE_DB if floor is None else floor

    def reset(self) -> None:
        """Start afresh (a new stream): no partial frame, no floor, not speaking."""
        self._framer.reset()
        self._hp_zi[:] = 0.0
        self._vad = webrtcvad.Vad(self.settings.aggressiveness)
        self._floor.value_db = None
        self._hysteresis.reset()
        self._voice = False
        self.level_db = SILENCE_DB

    def process(self, block: npt.ArrayLike, t_end: float) -> DetectorStep:
        """Take one block of int16 samples ending at desk time ``t_end`` (s).

        Parameters
        ----------
        block
            ``(frames,)`` or ``(frames, 1)`` int16 samples, at least one.
        t_end
            When the block's last sample was captured (desk clock, s).

        Returns
        -------
        DetectorStep
            The block's reading (``voice``: a frame completed in this block was voiced, or,
            when none completed, the last frame was) and the changes it confirmed.

        Raises
        ------
        ValueError
            Not int16, not mono, or empty.
        """
        x = np.asarray(block)
        if x.ndim == 2 and x.shape[1] == 1:
            x = x[:, 0]
        if x.dtype != np.int16 or x.ndim != 1 or x.size == 0:
            raise ValueError(f"speech detector: needs mono int16 samples, got {x.dtype} {x.shape}")
        filtered, self._hp_zi = lfilter(
            self._hp_b, self._hp_a, x.astype(np.float64), zi=self._hp_zi
        )
        self.level_db = level_db(filtered)
        changes: list[SpeakingChange] = []
        frames = self._framer.push(filtered)
        if frames:
            voice_in_block = False
            for frame, after in frames:
                frame_end = t_end - after / self.sample_rate_hz
                voiced = self._frame_voiced(frame)
                voice_in_block = voice_in_block or voiced
                change = self._hysteresis.step(voiced, frame_end)
                if change is not None:
                    changes.append(change)
            self._voice = voice_in_block
        reading = MicReading(
            t=t_end,
            level_db=self.level_db,
            voice=self._voice,
            speaking=self.speaking,
            noise_floor_db=self.noise_floor_db,
        )
        return DetectorStep(reading, tuple(changes))

    def finish(self, t: float) -> SpeakingChange | None:
        """End an utterance in progress (returned) because the input stopped at ``t``; reset."""
        change = self._hysteresis.finish(t)
        self.reset()
        return change

    def _frame_voiced(self, frame: FloatSamples) -> bool:
        s = self.settings
        frame_db = level_db(frame)
        floor = self._floor.value_db
        gate = max(s.min_level_db, (frame_db if floor is None else floor) + s.margin_db)
        self._floor.update(frame_db)
        # every frame goes to the VAD (its own noise model adapts on all of them)
        vad = bool(self._vad.is_speech(self._framer.to_vad(frame), self.vad_rate_hz))
        return vad and frame_db >= gate
