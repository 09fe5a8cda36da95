"""Microphone sources end to end: the file/array-fed one, and the live one on JACK.

The live tests (marked ``audio``) use the JACK dummy server that ``.ci/run`` starts
(``jackd --no-realtime -d dummy -r 48000 -p 256``).  Its capture ports give digital
silence; the loopback test connects an output stream of its own to the microphone's input
port (``jack_connect``) and plays a synthesized sentence through the graph.  Under CI a
missing JACK server fails these tests; elsewhere they skip.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import shutil
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from tests.devices.speech_corpus import (
    HANGOVER_S,
    LAYOUT,
    ONSET_EARLY_S,
    ONSET_LATE_S,
    check_against,
    mix,
    programme,
    sentence,
)
from tests.paths import REPO_ROOT
from woz_app.control.input_samples import MicReading
from woz_app.devices.errors import DeviceError, DeviceOpenError
from woz_app.devices.file_microphone import FileMicrophone
from woz_app.devices.microphone import Microphone, input_devices
from woz_app.devices.speech_detector import SILENCE_DB
from woz_app.errors import InputFileError

JACK_REASON = "needs the JACK dummy server"


@pytest.fixture(autouse=True)
def _no_dangling_microphone_threads():
    """Fail a test that leaves a microphone worker or recorder thread running."""
    before = {t.ident for t in threading.enumerate()}
    yield
    leaked = [
        t.name
        for t in threading.enumerate()
        if t.ident not in before and t.name.startswith("microphone") and t.is_alive()
    ]
    assert not leaked, f"microphone threads left running: {leaked}"


class FakeClock:
    def __init__(self, t: float = 0.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def collect(source: FileMicrophone, timeout_s: float = 60.0) -> list[MicReading]:
    """Drain ``source`` like a frame loop until it is done; stop it."""
    readings: list[MicReading] = []
    deadline = time.monotonic() + timeout_s
    while not source.done:
        assert time.monotonic() < deadline, "the file microphone did not finish"
        readings += source.drain()
        source.wait(0.01)
    source.stop()
    return readings + source.drain()


# ---------------------------------------------------------------- file / array fed
def test_file_microphone_finds_the_speech_and_reads_every_block() -> None:
    rate = 16_000
    prog = programme(LAYOUT, rate, merge_below_s=HANGOVER_S)
    samples = mix(prog, "pink", 10, seed=1)
    mic = FileMicrophone(samples, rate, now=FakeClock(0.0), speed=math.inf)
    mic.start()
    readings = collect(mic)
    blocks = samples.size // 160
    assert len(readings) == blocks
    np.testing.assert_allclose([r.t for r in readings], np.arange(1, blocks + 1) * 0.01)
    changes = mic.drain_changes()
    check_against(prog, changes)
    # a reading says speaking from an onset's confirmation to its offset's
    for r in readings[::7]:
        confirmed = [c for c in changes if c.confirmed_t <= r.t + 1e-9]
        assert r.speaking == (bool(confirmed) and confirmed[-1].speaking), r
    health = mic.health()
    assert (health.kind, health.accepted, health.dropped, health.running) == (
        "microphone",
        blocks,
        {},
        False,
    )
    assert health.last_t == pytest.approx(blocks * 0.01)
    assert mic.frames_processed == blocks * 160


def test_levels_of_a_sine_and_of_silence() -> None:
    rate = 48_000
    t = np.arange(rate) / rate
    sine = 0.1 * math.sqrt(2) * np.sin(2 * np.pi * 1000 * t)  # −20 dBFS RMS
    signal = np.concatenate([sine, np.zeros(rate // 2)])
    mic = FileMicrophone(signal, rate, now=FakeClock(), speed=math.inf, block_s=0.02)
    mic.start()
    readings = collect(mic)
    levels = np.array([r.level_db for r in readings])
    np.testing.assert_allclose(levels[5:45], -20.0, atol=0.05)
    assert (levels[-5:] < -100).all()  # the high-pass filter's tail dies away
    assert mic.level_db == readings[-1].level_db
    assert not any(r.speaking for r in readings)  # a steady tone is no voice


def test_a_slow_consumer_holds_an_unpaced_file_back() -> None:
    samples = np.zeros(200 * 80, np.int16)
    mic = FileMicrophone(samples, 8_000, now=FakeClock(), speed=math.inf, capacity=16)
    mic.start()
    readings = []
    while not mic.done:
        time.sleep(0.002)
        batch = mic.drain()
        assert len(batch) <= 16
        readings += batch
    mic.stop()
    readings += mic.drain()
    assert len(readings) == 200
    assert mic.health().dropped == {}


def test_a_paced_source_drops_the_oldest_readings_when_nobody_drains() -> None:
    samples = np.zeros(100 * 80, np.int16)
    mic = FileMicrophone(samples, 8_000, now=time.monotonic, speed=200.0, capacity=10)
    mic.start()
    assert mic.wait(30.0)
    mic.stop()
    readings = mic.drain()
    assert len(readings) == 10
    assert mic.health().dropped == {"overflow": 90}
    assert mic.health().accepted == 100
    gaps = np.diff([r.t for r in readings])
    np.testing.assert_allclose(gaps, 0.01)  # the newest ten, in order


def test_pacing_follows_the_desk_clock() -> None:
    samples = np.zeros(8_000, np.int16)  # 1 s
    start = time.monotonic()
    mic = FileMicrophone(samples, 8_000, now=time.monotonic, speed=4.0)
    mic.start()
    assert mic.wait(30.0)
    elapsed = time.monotonic() - start
    mic.stop()
    assert elapsed >= 0.25 - 0.02  # never faster than 4 × real time
    readings = mic.drain()
    assert len(readings) == 100
    # stamped on the file's timeline from the start
    first = readings[0].t
    np.testing.assert_allclose(np.array([r.t for r in readings]) - first, np.arange(100) * 0.01)


def test_a_looping_file_continues_its_timeline(tmp_path: Path) -> None:
    samples = np.arange(1_000, dtype=np.int16)  # 12.5 blocks of 80 at 8 kHz
    mic = FileMicrophone(samples, 8_000, now=FakeClock(3.0), speed=math.inf, loop=True, capacity=8)
    mic.start_recording(tmp_path)
    mic.start()
    readings: list[MicReading] = []
    while len(readings) < 40:
        readings += mic.drain()
        time.sleep(0.001)
    mic.stop()
    readings += mic.drain()
    assert not mic.done
    ts = np.array([r.t for r in readings])
    np.testing.assert_allclose(ts, 3.0 + np.arange(1, ts.size + 1) * 0.01)
    recorded, _ = sf.read(tmp_path / "mic.wav", dtype="int16")
    expected = np.tile(samples, recorded.size // samples.size + 1)[: recorded.size]
    np.testing.assert_array_equal(recorded, expected)  # wrapped blocks join up
    assert recorded.size == mic.frames_processed


def test_the_end_of_the_input_ends_an_utterance() -> None:
    rate = 16_000
    speech = sentence(1, rate)[:rate]  # one second, cut mid-sentence
    samples = np.concatenate([np.zeros(rate // 2), speech])
    mic = FileMicrophone(samples * 32768, rate, now=FakeClock(10.0), speed=math.inf)
    mic.start()
    readings = collect(mic)
    assert readings[-1].speaking
    changes = mic.drain_changes()
    assert [c.speaking for c in changes] == [True, False]
    assert changes[-1].confirmed_t == pytest.approx(11.5)  # the end of the file
    assert 11.3 < changes[-1].t <= 11.5
    assert not mic.speaking  # the state after the end


def test_start_stop_are_idempotent_and_a_source_restarts() -> None:
    clock = FakeClock(1.0)
    mic = FileMicrophone(np.zeros(800, np.int16), 8_000, now=clock, speed=math.inf)
    mic.stop()  # never started
    assert not mic.health().running
    with mic:  # starts it; the unpaced file may end at once, so no second start() here
        assert mic.wait(10.0)
    mic.stop()  # stopped already by the with: nothing happens
    first = mic.drain()
    assert len(first) == 10 and first[0].t == pytest.approx(1.01)
    clock.t = 5.0
    mic.start()
    assert mic.wait(10.0)
    mic.stop()
    again = mic.drain()
    assert len(again) == 10 and again[0].t == pytest.approx(5.01)


def test_health_turns_stale_when_no_block_arrives() -> None:
    clock = FakeClock(0.0)
    mic = FileMicrophone(np.zeros(800, np.int16), 8_000, now=clock, speed=math.inf)
    assert mic.health().stale and mic.health().last_t is None  # before any block
    mic.start()
    assert mic.wait(10.0)
    mic.stop()
    clock.t = 0.1 + mic.stale_after_s - 0.01
    assert not mic.health().stale
    clock.t = 0.1 + mic.stale_after_s + 0.01
    assert mic.health().stale


def test_from_file_mixes_down_and_takes_the_files_rate(tmp_path: Path) -> None:
    rate = 22_050
    speech = sentence(0, rate)
    stereo = np.stack([speech, 0.5 * speech], axis=1)
    path = tmp_path / "take.wav"
    sf.write(path, stereo, rate, subtype="FLOAT")
    mic = FileMicrophone.from_file(path, now=FakeClock(), speed=math.inf)
    assert mic.sample_rate_hz == rate and mic.detector.frame_ms == 20
    assert mic.name == "file take.wav"
    np.testing.assert_allclose(mic.samples / 32768, 0.75 * speech, atol=1.5 / 32768)
    mic.start()
    collect(mic)
    assert [c.speaking for c in mic.drain_changes()] == [True, False]


@pytest.mark.parametrize(
    ("write", "needle"),
    [
        (lambda p: sf.write(p, np.zeros(1000), 11_025), "10, 20 or 30 ms"),
        (lambda p: sf.write(p, np.zeros(1000), 4_000), "outside 8000..768000"),
        (lambda p: p.write_bytes(b"not a sound file at all"), "not a readable WAV"),
        (lambda p: None, "no such microphone file"),
    ],
    ids=["11025-hz", "4000-hz", "not-audio", "missing"],
)
def test_files_the_microphone_cannot_play(tmp_path: Path, write, needle: str) -> None:
    path = tmp_path / "in.wav"
    write(path)
    with pytest.raises(InputFileError, match=re.escape(needle)) as caught:
        FileMicrophone.from_file(path, now=FakeClock())
    assert str(path) in str(caught.value)


@pytest.mark.parametrize(
    ("samples", "options", "needle"),
    [
        (np.zeros(0, np.int16), {}, "no audio frames"),
        (np.zeros(100, np.int32), {}, "int16 or floats"),
        (np.array([0.0, math.nan]), {}, "NaN"),
        (np.zeros(100, np.int16), {"block_s": 0.0}, "block_s"),
        (np.zeros(100, np.int16), {"speed": 0.0}, "speed"),
        (np.zeros(100, np.int16), {"speed": math.nan}, "speed"),
    ],
)
def test_bad_arrays_and_options(samples, options, needle: str) -> None:
    with pytest.raises(ValueError, match=needle):
        FileMicrophone(samples, 8_000, now=FakeClock(), **options)


# ---------------------------------------------------------------- the live microphone
def test_a_missing_device_is_a_clear_error() -> None:
    with pytest.raises(DeviceOpenError, match="microphone 'no such microphone 42'"):
        Microphone("no such microphone 42", now=time.monotonic)
    with pytest.raises(DeviceError, match="microphone 9999"):
        Microphone(9999, now=time.monotonic)


def _jack_server_running() -> bool:
    if shutil.which("jack_lsp") is None:
        return False
    env = {**os.environ, "JACK_NO_START_SERVER": "1"}
    try:
        done = subprocess.run(["jack_lsp"], capture_output=True, timeout=10, env=env)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


def _find_jack_input() -> int | None:
    for device in input_devices():
        if "jack" in device.host_api.lower():
            return device.index
    return None


@pytest.fixture
def jack_input() -> int:
    """The index of the JACK dummy server's capture device ("system")."""
    index = _find_jack_input()
    if index is None and _jack_server_running():
        import sounddevice as sd

        sd._terminate()  # PortAudio lists devices once; the server came up later
        sd._initialize()
        index = _find_jack_input()
    if index is None:
        message = f"{JACK_REASON}: PortAudio lists no JACK input device (is jackd running?)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return index


def _jack_ports() -> list[str]:
    env = {**os.environ, "JACK_NO_START_SERVER": "1"}
    done = subprocess.run(["jack_lsp"], capture_output=True, text=True, timeout=10, env=env)
    return done.stdout.split()


@pytest.mark.audio
def test_the_jack_microphone_hears_digital_silence_at_the_servers_rate(jack_input: int) -> None:
    mic = Microphone(jack_input, now=time.monotonic)
    assert mic.name.startswith("JACK") and mic.sample_rate_hz == 48_000
    with mic:
        deadline = time.monotonic() + 10.0
        readings: list[MicReading] = []
        while time.monotonic() < deadline and (not readings or readings[-1].t - readings[0].t < 2):
            time.sleep(0.02)
            readings += mic.drain()
        health = mic.health()
        frames = mic.frames_processed
    readings += mic.drain()
    assert health.running and not health.stale and health.error is None
    assert len(readings) == health.accepted or len(readings) >= health.accepted
    # the stamps advance as fast as the samples arrive: 48 000 frames per second
    span = readings[-1].t - readings[0].t
    per_block = frames / len(readings)
    assert (len(readings) - 1) * per_block / span == pytest.approx(48_000, rel=0.1)
    assert all(b.t > a.t for a, b in itertools.pairwise(readings))
    assert {r.level_db for r in readings} == {SILENCE_DB}
    assert not any(r.speaking or r.voice for r in readings)
    assert not mic.health().running


@pytest.mark.audio
def test_the_jack_microphone_detects_speech_played_into_it(jack_input: int, tmp_path: Path) -> None:
    import sounddevice as sd

    rate = 48_000
    speech = sentence(0, rate).astype(np.float32)
    signal = np.concatenate([np.zeros(rate // 2, np.float32), speech, np.zeros(rate // 2)])
    position = [signal.size]  # nothing plays until the graph is connected
    start_heard: list[float] = []

    def play(outdata, frames, time_info, status) -> None:
        if position[0] == 0:  # when the first sample of the signal reaches the "DAC"
            start_heard.append(
                time.monotonic() + time_info.outputBufferDacTime - time_info.currentTime
            )
        n = max(0, min(frames, signal.size - position[0]))
        outdata[:n, 0] = signal[position[0] : position[0] + n]
        outdata[n:] = 0
        position[0] += n

    mic = Microphone(jack_input, now=time.monotonic)
    recorder = mic.start_recording(tmp_path)
    # Other programs may use the server too: our ports are the ones that appear as we open.
    before = set(_jack_ports())
    with mic:
        with_mic = set(_jack_ports())
        with sd.OutputStream(
            device=jack_input, channels=1, samplerate=rate, dtype="float32", callback=play
        ):
            with_both = set(_jack_ports())
            ins = [p for p in with_mic - before if re.search(r":in_\d+$", p)]
            outs = [p for p in with_both - with_mic if re.search(r":out_\d+$", p)]
            assert len(outs) == 1 and len(ins) == 1, f"JACK ports: {sorted(with_both)}"
            subprocess.run(["jack_connect", outs[0], ins[0]], check=True, timeout=10)
            time.sleep(0.1)
            position[0] = 0
            time.sleep(signal.size / rate + HANGOVER_S + 0.3)
    changes = mic.drain_changes()
    assert recorder.failure is None and recorder.frames_lost == 0
    speech_start = start_heard[0] + 0.5
    speech_end = speech_start + speech.size / rate
    assert [c.speaking for c in changes] == [True, False], changes
    onset, offset = changes
    assert -ONSET_EARLY_S <= onset.t - speech_start <= ONSET_LATE_S
    assert abs(offset.t - speech_end) <= 0.2
    # mic.wav holds what was played, on the desk clock's timeline (first_t)
    recorded, file_rate = sf.read(tmp_path / "mic.wav", dtype="float32")
    assert file_rate == rate
    first = int(np.flatnonzero(np.abs(recorded) > 1e-3)[0])
    assert recorder.first_t + first / rate == pytest.approx(speech_start, abs=0.03)
    heard = recorded[first : first + speech.size]
    lead = int(np.flatnonzero(np.abs(speech) > 1e-3)[0])
    # PortAudio scales floats to int16 by 32767, not 32768: a few LSB near full level
    np.testing.assert_allclose(heard[: speech.size - lead], speech[lead:], atol=4 / 32768)


_LOSS_CHILD = textwrap.dedent(
    """
    import json, os, signal, sys, time
    from woz_app.devices.microphone import Microphone

    mic = Microphone(None, now=time.monotonic)
    mic.start()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and mic.health().accepted < 50:
        time.sleep(0.01)
    before = mic.health().accepted
    os.kill(int(os.environ["WOZ_TEST_JACKD_PID"]), signal.SIGTERM)
    while time.monotonic() < deadline and not mic.lost:
        time.sleep(0.01)
    health = mic.health()
    mic.stop()  # must return: the lost stream is abandoned, not closed
    print(json.dumps({
        "before": before, "lost": mic.lost, "error": health.error,
        "running_after": mic.health().running,
    }))
    sys.stdout.flush()
    """
)


@pytest.mark.audio
def test_losing_the_jack_server_is_reported_and_survived(tmp_path: Path) -> None:
    # A private JACK server (fixed name, see tests/audio/test_jack.py) that the child kills.
    if shutil.which("jackd") is None:
        message = f"{JACK_REASON}: jackd is not installed"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    name = "woz-mic-loss"
    env = {**os.environ, "JACK_DEFAULT_SERVER": name, "JACK_NO_START_SERVER": "1"}
    server = subprocess.Popen(
        ["jackd", "--no-realtime", "-n", name, "-d", "dummy", "-r", "48000", "-p", "256"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    try:
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            probe = subprocess.run(["jack_lsp"], capture_output=True, env=env, timeout=10)
            if probe.returncode == 0:
                break
            time.sleep(0.1)
        else:
            pytest.fail(f"{JACK_REASON}: a private jackd did not come up")
        child = subprocess.run(
            [sys.executable, "-c", _LOSS_CHILD],
            capture_output=True,
            text=True,
            timeout=60,  # the child must also exit: PortAudio's clean-up would hang it
            cwd=REPO_ROOT,
            env={**env, "WOZ_TEST_JACKD_PID": str(server.pid)},
        )
    finally:
        server.terminate()
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait(timeout=10)
    assert child.returncode == 0, child.stderr
    result = json.loads(child.stdout.strip().splitlines()[-1])
    assert result["before"] >= 50
    assert result["lost"] and not result["running_after"]
    assert "input stream stopped" in result["error"]
