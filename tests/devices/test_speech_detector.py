"""The speaking detector: its state machine, noise floor and level, and real speech in noise.

The real-speech tests synthesize sentences (espeak-ng, festival), lay them out with silences
of known lengths and mix in white or pink noise at 20 and 10 dB SNR (tests/devices/
speech_corpus.py).  Tolerances, with the default settings (hangover 0.5 s):

* onset (the change's ``t``, when the voice started) from 0.1 s before to 0.4 s after the
  true start: the true start includes faint aspiration that noise buries, and the onset of
  a sentence whose first syllable is shorter than ``min_speech_s`` moves to the next one
  (festival's "Please sit down": measured 0.37 s);
* offset (``t``, when the voice stopped) within 0.2 s of the true end; the confirmed offset
  no later than end + hangover + 0.2 s;
* no onset in the noise-only stretches (3 s lead-in, 5 s in the middle, others ≥ 0.9 s);
* pauses of 0.25 s and 0.3 s between sentences (shorter than the hangover) do not split them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.devices.speech_corpus import (
    HANGOVER_S,
    LAYOUT,
    SPEECH_LEVEL_DB,
    check_against,
    longest_internal_pause_s,
    mix,
    pink_noise,
    programme,
    run,
    sentence,
)
from woz_app.devices.speech_detector import (
    SILENCE_DB,
    DetectorSettings,
    NoiseFloor,
    SpeakingChange,
    SpeakingHysteresis,
    SpeechDetector,
    level_db,
)

# ---------------------------------------------------------------- the state machine
FRAME = 0.01


def hysteresis() -> SpeakingHysteresis:
    # 5 frames of voice to start, gaps of up to 2 frames inside an onset, 5 frames to end
    return SpeakingHysteresis(FRAME, min_speech_s=0.05, max_onset_gap_s=0.02, hangover_s=0.05)


def frames(pattern: str, machine: SpeakingHysteresis | None = None) -> list[tuple]:
    """Run ``pattern`` ('1' voiced, '0' not, spaces ignored); changes in frame units."""
    m = machine or hysteresis()
    out = []
    for k, ch in enumerate(pattern.replace(" ", "")):
        change = m.step(ch == "1", (k + 1) * FRAME)
        if change is not None:
            out.append(
                (change.speaking, round(change.t / FRAME), round(change.confirmed_t / FRAME))
            )
    return out


@pytest.mark.parametrize(
    ("pattern", "expected"),
    [
        ("", []),
        ("0000000000", []),
        ("1111", []),  # shorter than min_speech
        ("11110000", []),
        ("11111", [(True, 0, 5)]),  # onset at the first voiced frame, confirmed at the 5th
        ("00 11111", [(True, 2, 7)]),
        ("11 00 111", [(True, 0, 7)]),  # a 2-frame gap inside the onset is bridged
        ("1 0 1 0 1 0 1 0 1", [(True, 0, 9)]),
        ("11 000 11111", [(True, 5, 10)]),  # a 3-frame gap discards the onset
        ("11111 00000", [(True, 0, 5), (False, 5, 10)]),  # offset at the last voice's end
        ("11111 0000", [(True, 0, 5)]),  # 4 frames of silence: still speaking
        ("11111 0000 1 00000", [(True, 0, 5), (False, 10, 15)]),  # a pause does not split
        ("11111 0000 1 0000 1 00000", [(True, 0, 5), (False, 15, 20)]),
        (
            "11111 00000 11111 00000",
            [(True, 0, 5), (False, 5, 10), (True, 10, 15), (False, 15, 20)],
        ),
        ("11111 00000 1111 00000", [(True, 0, 5), (False, 5, 10)]),  # the second is too short
        ("111111111111111 00000", [(True, 0, 5), (False, 15, 20)]),
    ],
)
def test_hysteresis_table(pattern: str, expected: list[tuple]) -> None:
    assert frames(pattern) == expected


@pytest.mark.parametrize(
    ("min_speech_s", "gap_s", "hangover_s", "pattern", "expected"),
    [
        (0.0, 0.0, 0.01, "1 0 1", [(True, 0, 1), (False, 1, 2), (True, 2, 3)]),
        (0.01, 0.0, 0.02, "1 0 1 00", [(True, 0, 1), (False, 3, 5)]),
        (0.03, 0.0, 0.01, "11 0 111 0", [(True, 3, 6), (False, 6, 7)]),  # no gap allowed
        (0.2, 0.1, 0.5, "1" * 19, []),  # the defaults: 20 frames to start
        (0.2, 0.1, 0.5, "1" * 20 + "0" * 49, [(True, 0, 20)]),
        (0.2, 0.1, 0.5, "1" * 20 + "0" * 50, [(True, 0, 20), (False, 20, 70)]),
        (0.2, 0.1, 0.5, "1" * 10 + "0" * 10 + "1" * 10, [(True, 0, 30)]),
        (0.2, 0.1, 0.5, "1" * 10 + "0" * 11 + "1" * 10, []),
    ],
)
def test_hysteresis_settings(min_speech_s, gap_s, hangover_s, pattern, expected) -> None:
    machine = SpeakingHysteresis(
        FRAME, min_speech_s=min_speech_s, max_onset_gap_s=gap_s, hangover_s=hangover_s
    )
    assert frames(pattern, machine) == expected


@pytest.mark.parametrize(
    ("pattern", "expected"),
    [
        ("11111 00 1 00 1 00", [(True, 0, 5), (False, 5, 10)]),  # blips do not hold it open
        ("11111 00 11 00000", [(True, 0, 5), (False, 9, 14)]),  # two frames of voice do
        ("11111 000 11 00000", [(True, 0, 5), (False, 10, 15)]),
        # a run's first frame still counts as silence: at the hangover's end it is too late
        ("11111 0000 11 00000", [(True, 0, 5), (False, 5, 10)]),
    ],
)
def test_short_blips_in_a_pause_do_not_extend_an_utterance(pattern, expected) -> None:
    machine = SpeakingHysteresis(
        FRAME, min_speech_s=0.05, max_onset_gap_s=0.02, hangover_s=0.05, min_resume_s=0.02
    )
    assert frames(pattern, machine) == expected


def test_finish_ends_an_utterance_at_the_last_voice() -> None:
    m = hysteresis()
    frames("1111111 00", m)
    assert m.speaking
    assert m.finish(0.2) == SpeakingChange(False, 0.07, 0.2)
    assert not m.speaking
    assert m.finish(0.3) is None
    frames("111", m)
    assert m.finish(0.4) is None  # a pending onset is not an utterance


def longest_run(voiced: list[bool]) -> int:
    longest = run = 0
    for v in voiced:
        run = run + 1 if v else 0
        longest = max(longest, run)
    return longest


@given(
    st.lists(st.booleans(), max_size=400),
    st.integers(1, 30),
    st.integers(0, 10),
    st.integers(1, 3),
)
def test_hysteresis_properties(
    voiced: list[bool], min_frames: int, gap_frames: int, resume_frames: int
) -> None:
    m = SpeakingHysteresis(
        FRAME,
        min_speech_s=min_frames * FRAME,
        max_onset_gap_s=gap_frames * FRAME,
        hangover_s=0.3,
        min_resume_s=resume_frames * FRAME,
    )
    changes = []
    for k, v in enumerate(voiced):
        c = m.step(v, (k + 1) * FRAME)
        if c is not None:
            changes.append(c)
        # the state is the last change's
        assert m.speaking == (bool(changes) and changes[-1].speaking)
    assert [c.speaking for c in changes] == [i % 2 == 0 for i in range(len(changes))]
    for c in changes:
        k_t, k_c = round(c.t / FRAME), round(c.confirmed_t / FRAME)
        if c.speaking:  # the onset's frames hold at least min_frames voiced ones
            assert voiced[k_t] and sum(voiced[k_t:k_c]) >= min_frames
        else:  # the offset: the last voice that counted, then the hangover without any
            assert voiced[k_t - 1] and k_c - k_t == 30
            assert longest_run(voiced[k_t:k_c]) < resume_frames


# ---------------------------------------------------------------- level and noise floor
@pytest.mark.parametrize(
    ("samples", "expected_db"),
    [
        (np.zeros(480, np.int16), SILENCE_DB),
        (np.zeros(0, np.int16), SILENCE_DB),
        (np.full(480, -32768, np.int16), 0.0),
        (np.tile(np.array([32767, -32768], np.int16), 240), 0.0),
        (np.full(480, 328, np.int16), -40.0),
        (np.rint(32767 * np.sin(np.arange(4800) * 2 * np.pi / 48)).astype(np.int16), -3.01),
        (np.array([1] + [0] * 10**6, np.int16), SILENCE_DB),  # below −120 dB
    ],
    ids=["silence", "empty", "dc-full", "square-full", "dc-1pc", "sine-full", "tiny"],
)
def test_level_db(samples: np.ndarray, expected_db: float) -> None:
    assert level_db(samples) == pytest.approx(expected_db, abs=0.02)


def test_noise_floor_rises_slowly_and_falls_fast() -> None:
    floor = NoiseFloor(percentile=10, rise_db_per_s=6.0, frame_s=0.01)
    assert floor.update(-60.0) == -60.0  # starts at the first frame
    for _ in range(100):  # 1 s of frames 20 dB louder: up by 6 dB
        value = floor.update(-40.0)
    assert value == pytest.approx(-54.0)
    for _ in range(2):  # falls 9 times as fast: 0.54 dB a frame
        value = floor.update(-70.0)
    assert value == pytest.approx(-55.08)
    for _ in range(100):
        value = floor.update(-70.0)
    assert value == -70.0  # reaches a quieter level and stays


@given(st.floats(-90, -20), st.floats(0.5, 6.0), st.integers(0, 2**32 - 1))
def test_noise_floor_settles_at_its_percentile(mean_db: float, spread_db: float, seed: int):
    rng = np.random.default_rng(seed)
    levels = rng.normal(mean_db, spread_db, 6000)
    floor = NoiseFloor(percentile=10, rise_db_per_s=6.0, frame_s=0.01)
    values = [floor.update(v) for v in levels]
    settled = np.array(values[3000:])
    quantile = float(np.mean(levels[3000:] < settled.mean()))
    assert 0.03 < quantile < 0.2  # about the 10th percentile


# ---------------------------------------------------------------- settings and rates
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("aggressiveness", 4),
        ("frame_ms", 15),
        ("min_speech_s", -0.1),
        ("hangover_s", 0.0),
        ("margin_db", math.nan),
        ("floor_percentile", 80.0),
        ("floor_rise_db_per_s", math.inf),
    ],
)
def test_bad_settings_are_refused(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        DetectorSettings(**{field: value})


@pytest.mark.parametrize(
    ("rate", "frame_ms", "vad_rate"),
    [
        (8_000, 10, 8_000),
        (16_000, 10, 16_000),
        (22_050, 20, 16_000),  # 220.5 samples in 10 ms: the next frame length that divides
        (32_000, 10, 32_000),
        (44_100, 10, 16_000),
        (48_000, 10, 48_000),
        (96_000, 10, 16_000),
    ],
)
def test_rates_and_frames(rate: int, frame_ms: int, vad_rate: int) -> None:
    detector = SpeechDetector(rate)
    assert (detector.frame_ms, detector.vad_rate_hz) == (frame_ms, vad_rate)


@pytest.mark.parametrize("rate", [7_999, 11_025, 0, 44_100.5])
def test_rates_the_detector_cannot_take(rate) -> None:
    with pytest.raises(ValueError, match="Hz"):
        SpeechDetector(rate)


@pytest.mark.parametrize(
    "block",
    [np.zeros(0, np.int16), np.zeros(480, np.float32), np.zeros((480, 2), np.int16)],
    ids=["empty", "float", "stereo"],
)
def test_blocks_must_be_mono_int16(block: np.ndarray) -> None:
    with pytest.raises(ValueError, match="mono int16"):
        SpeechDetector(48_000).process(block, 0.01)


def test_a_reading_per_block_with_the_blocks_time() -> None:
    detector = SpeechDetector(48_000)
    step = detector.process(np.zeros((256, 1), np.int16), 12.5)  # (n, 1) is mono too
    assert step.reading.t == 12.5
    assert step.reading.level_db == SILENCE_DB
    assert step.reading.noise_floor_db == SILENCE_DB  # no whole frame yet
    assert (step.reading.voice, step.reading.speaking, step.changes) == (False, False, ())


def test_digital_silence_and_dc_offset_read_as_silence() -> None:
    detector = SpeechDetector(48_000)
    for k in range(200):  # 2 s of a DC offset: no sound
        detector.process(np.full(480, 3000, np.int16), (k + 1) * 0.01)
    assert detector.level_db < -90.0  # the high-pass removes it
    assert detector.noise_floor_db < -90.0
    assert not detector.speaking


# ---------------------------------------------------------------- block sizes do not matter
@settings(deadline=None, max_examples=25)
@given(st.lists(st.integers(1, 2000), min_size=1, max_size=60), st.integers(0, 3))
def test_the_block_partition_does_not_change_the_decisions(sizes: list[int], seed: int):
    rate = 16_000
    signal = mix(programme([0.3, 3, 0.8], rate, merge_below_s=HANGOVER_S), "white", 10, seed)
    reference = run(SpeechDetector(rate), signal, 160)
    detector = SpeechDetector(rate)
    changes: list[SpeakingChange] = []
    i, k = 0, 0
    while i < signal.size:
        n = sizes[k % len(sizes)] * (1 if k % 7 else 50)  # some small blocks, mostly not
        k += 1
        block = signal[i : i + n]
        i += block.size
        changes += detector.process(block, i / rate).changes
    assert len(changes) == len(reference) == 2
    for got, want in zip(changes, reference, strict=True):
        assert got.speaking == want.speaking
        assert got.t == pytest.approx(want.t, abs=1e-9)
        assert got.confirmed_t == pytest.approx(want.confirmed_t, abs=1e-9)


# ---------------------------------------------------------------- real speech in noise
def test_the_corpus_sentences_have_no_pause_as_long_as_the_hangover() -> None:
    for i in range(7):
        assert longest_internal_pause_s(sentence(i, 16_000), 16_000) < HANGOVER_S - 0.2


@pytest.mark.parametrize(
    ("rate", "noise", "snr_db"),
    [
        (48_000, "white", None),
        (48_000, "white", 20),
        (48_000, "white", 10),
        (48_000, "pink", 20),
        (48_000, "pink", 10),
        (44_100, "pink", 10),  # resampled for the VAD
        (16_000, "white", 10),
        (22_050, "pink", 20),  # resampled, 20 ms frames
    ],
)
@pytest.mark.parametrize("seed", [1, 2])
def test_speech_intervals_in_noise(rate: int, noise: str, snr_db: float | None, seed: int):
    prog = programme(LAYOUT, rate, merge_below_s=HANGOVER_S)
    assert len(prog.utterances) == 5
    changes = run(SpeechDetector(rate), mix(prog, noise, snr_db, seed), round(rate * 0.01))
    check_against(prog, changes)


@pytest.mark.parametrize("block_ms", [5.333, 20.0, 64.0])
def test_speech_intervals_with_other_block_sizes(block_ms: float) -> None:
    rate = 48_000
    prog = programme(LAYOUT, rate, merge_below_s=HANGOVER_S)
    block = round(rate * block_ms / 1000)
    check_against(prog, run(SpeechDetector(rate), mix(prog, "pink", 10, 3), block))


def test_speech_from_the_first_sample() -> None:
    rate = 48_000
    prog = programme([1, 1.0], rate, merge_below_s=HANGOVER_S)
    check_against(prog, run(SpeechDetector(rate), mix(prog, "white", 20, 1), 480))


def test_pauses_shorter_than_the_hangover_keep_one_utterance() -> None:
    rate = 16_000
    prog = programme([1.0, 0, 0.2, 2, 0.35, 5, 0.4, 6, 1.0], rate, merge_below_s=HANGOVER_S)
    assert len(prog.utterances) == 1
    check_against(prog, run(SpeechDetector(rate), mix(prog, "pink", 10, 4), 160))


def _noise(kind: str, seconds: float, rate: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = round(seconds * rate)
    return rng.standard_normal(n) if kind == "white" else pink_noise(n, rate, rng)


def _int16(x: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(x * 32768), -32768, 32767).astype(np.int16)


@pytest.mark.parametrize("kind", ["white", "pink"])
@pytest.mark.parametrize("level_db_", [SPEECH_LEVEL_DB - 10, -20.0, -60.0])
def test_no_onset_in_noise_alone(kind: str, level_db_: float) -> None:
    rate = 48_000
    x = _noise(kind, 20.0, rate, seed=5) * 10 ** (level_db_ / 20)
    detector = SpeechDetector(rate)
    assert run(detector, _int16(x), 480) == []
    assert detector.noise_floor_db == pytest.approx(level_db_, abs=4.0)


def test_no_onset_in_slowly_modulated_noise() -> None:
    rate = 48_000
    t = np.arange(30 * rate) / rate
    gain = 10 ** ((SPEECH_LEVEL_DB - 10 + 3 * np.sin(2 * np.pi * 0.5 * t)) / 20)  # ±3 dB
    assert run(SpeechDetector(rate), _int16(_noise("pink", 30.0, rate, 6) * gain), 480) == []


def test_a_sudden_louder_noise_opens_the_detector_only_briefly() -> None:
    # Known behaviour: noise 10 dB louder from one moment to the next passes the level gate
    # until the floor has risen (6 dB/s), and the VAD calls some of it voice.
    rate = 48_000
    t = np.arange(20 * rate) / rate
    gain = 10 ** ((SPEECH_LEVEL_DB - 10 + np.where(t >= 10.0, 10.0, 0.0)) / 20)
    changes = run(SpeechDetector(rate), _int16(_noise("pink", 20.0, rate, 7) * gain), 480)
    assert len(changes) <= 2
    if changes:
        onset, offset = changes
        assert 10.0 <= onset.t < 10.5
        assert offset.confirmed_t < 13.0
