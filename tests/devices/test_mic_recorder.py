"""Recording the microphone to mic.wav: the file, its timeline, a full queue, failures."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from tests.hostile.bounded import REPO_ROOT
from woz_app.devices.file_microphone import FileMicrophone
from woz_app.devices.mic_recorder import MIC_WAV, MicRecorder
from woz_app.session.errors import SessionFileError


@pytest.fixture(autouse=True)
def _no_dangling_recorder_threads():
    before = {t.ident for t in threading.enumerate()}
    yield
    leaked = [
        t.name
        for t in threading.enumerate()
        if t.ident not in before and t.name.startswith("microphone") and t.is_alive()
    ]
    assert not leaked, f"microphone threads left running: {leaked}"


def blocks(n: int, size: int = 480, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(-32768, 32767, size, dtype=np.int16) for _ in range(n)]


def test_blocks_become_a_16_bit_wav_at_the_microphones_rate(tmp_path: Path) -> None:
    recorder = MicRecorder.create(tmp_path / MIC_WAV, 48_000)
    data = blocks(250)  # 2.5 s
    for k, block in enumerate(data):
        recorder.write(block, t_end=10.0 + (k + 1) * 0.01)
    recorder.close()
    recorder.close()  # idempotent
    info = sf.info(tmp_path / MIC_WAV)
    assert (info.samplerate, info.channels, info.subtype, info.format) == (
        48_000,
        1,
        "PCM_16",
        "WAV",
    )
    assert info.frames == 250 * 480 == recorder.frames_written
    recorded, _ = sf.read(tmp_path / MIC_WAV, dtype="int16")
    np.testing.assert_array_equal(recorded, np.concatenate(data))
    assert recorder.first_t == pytest.approx(10.0)  # the first sample's capture time
    assert (recorder.frames_lost, recorder.failure) == (0, None)
    recorder.write(data[0])  # after close: ignored
    assert recorder.frames_written == 250 * 480


def test_dropped_input_is_written_as_silence_to_keep_the_timeline(tmp_path: Path) -> None:
    recorder = MicRecorder.create(tmp_path / MIC_WAV, 16_000)
    a, b = blocks(2, 160)
    recorder.write(a, 0.01)
    recorder.write_silence(320)
    recorder.write(b, 0.04)
    recorder.write_silence(0)
    recorder.close()
    recorded, _ = sf.read(tmp_path / MIC_WAV, dtype="int16")
    np.testing.assert_array_equal(recorded, np.concatenate([a, np.zeros(320, np.int16), b]))


def test_a_microphone_records_its_input_and_when_it_began(tmp_path: Path) -> None:
    rate = 8_000
    samples = np.random.default_rng(1).integers(-20000, 20000, 4_000, dtype=np.int16)
    mic = FileMicrophone(samples, rate, now=lambda: 7.0, speed=math.inf)
    recorder = mic.start_recording(tmp_path)
    assert mic.recorder is recorder
    mic.start()
    assert mic.wait(30.0)
    mic.stop()  # ends the recording too
    assert mic.recorder is None and recorder.closed
    recorded, file_rate = sf.read(tmp_path / MIC_WAV, dtype="int16")
    assert file_rate == rate
    np.testing.assert_array_equal(recorded, samples)
    assert recorder.first_t == pytest.approx(7.0)
    with pytest.raises(SessionFileError, match=r"mic\.wav"):  # never overwritten
        mic.start_recording(tmp_path)


def test_recording_can_start_and_stop_while_the_microphone_runs(tmp_path: Path) -> None:
    rate = 8_000
    samples = np.zeros(8_000 * 2, np.int16)
    mic = FileMicrophone(samples, rate, now=time.monotonic, speed=10.0)
    mic.start()
    time.sleep(0.05)
    recorder = mic.start_recording(tmp_path)
    time.sleep(0.05)
    assert mic.stop_recording() is recorder
    assert mic.stop_recording() is None
    mic.stop()
    info = sf.info(tmp_path / MIC_WAV)
    assert 0 < info.frames < samples.size and info.frames % 80 == 0  # whole blocks
    assert info.frames == recorder.frames_written


def _touch(path: Path) -> Path:
    path.write_bytes(b"x")
    return path


@pytest.mark.parametrize(
    "make",
    [
        lambda d: d / "missing" / MIC_WAV,
        lambda d: _touch(d / MIC_WAV),
        lambda d: _touch(d / "file") / MIC_WAV,
    ],
    ids=["missing-folder", "exists", "folder-is-a-file"],
)
def test_a_folder_that_cannot_take_the_recording_is_reported(tmp_path: Path, make) -> None:
    path = make(tmp_path)
    with pytest.raises(SessionFileError, match="cannot create the recording") as caught:
        MicRecorder.create(path, 48_000)
    assert str(caught.value).startswith(str(path)) and caught.value.path == path


@pytest.mark.parametrize(
    ("rate", "queued_s"), [(0, 1.0), (44_100.5, 1.0), (48_000, 0.0), (48_000, math.nan)]
)
def test_bad_recorder_arguments(tmp_path: Path, rate, queued_s) -> None:
    with pytest.raises(ValueError, match=r"mic\.wav"):
        MicRecorder.create(tmp_path / MIC_WAV, rate, max_queued_s=queued_s)
    assert not (tmp_path / MIC_WAV).exists()


class StalledFile:
    """A sound file whose writes wait until the test lets them go."""

    def __init__(self) -> None:
        self.release = threading.Event()
        self.entered = threading.Event()
        self.written: list[np.ndarray] = []

    def write(self, block: np.ndarray) -> None:
        self.entered.set()
        assert self.release.wait(30.0)
        self.written.append(block)

    def flush(self) -> None:
        pass

    def close(self) -> None:
        pass


def test_a_slow_disk_drops_blocks_instead_of_blocking_the_microphone(tmp_path: Path) -> None:
    handle = StalledFile()
    recorder = MicRecorder(tmp_path / MIC_WAV, 8_000, handle, max_queued_s=0.1)  # 800 frames
    data = blocks(21, 80)
    recorder.write(data[0], 0.01)
    assert handle.entered.wait(10.0)  # the writer holds block 0 and waits on the "disk"
    start = time.monotonic()
    for block in data[1:]:
        recorder.write(block)  # never waits
    assert time.monotonic() - start < 5.0
    assert recorder.queued_frames == 800
    assert recorder.frames_lost == 10 * 80
    handle.release.set()
    recorder.close()
    assert [b.tolist() for b in handle.written] == [b.tolist() for b in data[:11]]
    assert recorder.frames_written == 11 * 80 and recorder.failure is None


def test_a_write_that_fails_stops_the_recording_and_is_reported(tmp_path: Path) -> None:
    # A real failure: the child process may write only 100 kB (RLIMIT_FSIZE), about 1 s.
    code = textwrap.dedent(
        f"""
        import resource, signal, sys
        import numpy as np
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, 100_000))
        from woz_app.devices.mic_recorder import MicRecorder
        rec = MicRecorder.create({str(tmp_path / MIC_WAV)!r}, 48_000)
        for k in range(300):  # 3 s
            rec.write(np.full(480, 1000, np.int16), (k + 1) * 0.01)
        rec.close()
        print(rec.frames_written, rec.frames_lost, sep="\\t")
        print(rec.failure)
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO_ROOT,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    counts, failure = done.stdout.strip().splitlines()
    written, lost = (int(v) for v in counts.split("\t"))
    assert written + lost == 300 * 480
    assert 0 < written < 100_000 // 2 and lost > 0
    assert failure.startswith(str(tmp_path / MIC_WAV)) and "writing failed" in failure
    info = sf.info(tmp_path / MIC_WAV)  # what reached the disk is still a WAV file
    assert info.samplerate == 48_000
    assert written <= info.frames < written + 480  # part of the failing block may be there
