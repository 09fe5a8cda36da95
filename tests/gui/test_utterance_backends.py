"""The desk's utterance plumbing without Qt: the engine adapter, the speech thread, loading."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from tests.behaviour.library_files import write_library, write_track, write_wav
from woz_app.audio import AudioClip, AudioEngine, NullBackend
from woz_app.control import AudioEnded, AudioProblem, AudioStarted, DeskInputError, EndKind
from woz_app.control.errors import DeskStateError
from woz_app.gui.audio_output import EngineOutput
from woz_app.gui.speech_worker import SpeechWorker
from woz_app.gui.utterance_media import default_library, load_desk_cues
from woz_app.lipsync import TrackPhone, TrackWord
from woz_app.speech import Speech, SpeechError, SynthesizerUnavailableError

pytestmark = pytest.mark.audio


# ------------------------------------------------------------------------------ engine adapter


def test_the_engine_adapter_hands_on_starts_ends_and_warnings():
    now = [0.0]
    backend = NullBackend(48_000, 2, 480, latency_s=0.004, threaded=False)
    engine = AudioEngine(backend, now=lambda: now[0]).start()
    port = EngineOutput(engine)
    try:
        clip = AudioClip.from_array(np.full(4800, 0.1), 48_000)  # 0.1 s
        a = port.play(clip)
        for _ in range(3):
            backend.step()
            now[0] += 0.01
        assert port.clip_time(a, now[0]) == pytest.approx(0.03 - 0.004, abs=1e-4)
        b = port.play(clip)
        backend.step()
        now[0] += 0.01
        assert port.interrupt(b)
        for _ in range(15):
            backend.step()
            now[0] += 0.01
        c = port.play(clip)
        backend.step()
        port.panic()
        backend.step()
        events = port.poll()
        starts = {e.handle: e for e in events if isinstance(e, AudioStarted)}
        ends = {e.handle: e for e in events if isinstance(e, AudioEnded)}
        assert set(starts) == {a, b, c}
        assert starts[a].t == pytest.approx(0.004)
        assert ends[a].reason is EndKind.FINISHED and ends[a].played_s == pytest.approx(0.1)
        assert ends[b].reason is EndKind.INTERRUPTED and ends[b].played_s < 0.1
        assert ends[c].reason is EndKind.PANIC
        with pytest.raises(DeskInputError, match="not a prepared audio clip"):
            port.play(object())
    finally:
        engine.close()
    warned = AudioEngine(
        NullBackend(48_000, 2, 480, threaded=False), warnings=("no device: playing silently",)
    ).start()
    try:
        problems = [e for e in EngineOutput(warned).poll() if isinstance(e, AudioProblem)]
        assert [p.message for p in problems] == ["no device: playing silently"]
    finally:
        warned.close()


# ------------------------------------------------------------------------------ speech worker


class SlowVoice:
    """Says anything as 0.2 s of buzz per word, after ``delay_s``; 'fail' fails."""

    name = "slow:voice"

    def __init__(self, delay_s: float = 0.0) -> None:
        self.delay_s = delay_s
        self.closed = False
        self.threads: set[str] = set()
        self.release = threading.Event()
        self.release.set()

    def synthesize(self, text: str) -> Speech:
        self.threads.add(threading.current_thread().name)
        self.release.wait(5.0)
        time.sleep(self.delay_s)
        if text == "fail":
            raise SpeechError("festival: no answer in time")
        n = len(text.split())
        samples = np.full(3200 * n, 3000, dtype=np.int16)
        return Speech(
            samples=samples,
            sample_rate_hz=16_000,
            text=text,
            words=tuple(TrackWord(w, 0.2 * k, 0.2 * k + 0.18) for k, w in enumerate(text.split())),
            phones=tuple(TrackPhone("AA", 0.2 * k + 0.01, 0.2 * k + 0.17) for k in range(n)),
            synthesizer=self.name,
            synth_s=0.0,
        )

    def close(self) -> None:
        self.closed = True


def _replies(worker: SpeechWorker, n: int, timeout_s: float = 10.0):
    out = []
    deadline = time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        out.extend(worker.poll())
        time.sleep(0.005)
    return out


def test_the_speech_worker_synthesizes_off_the_calling_thread():
    voice = SlowVoice()
    worker = SpeechWorker(lambda: voice, 48_000, 2)
    assert worker.unavailable == "the voice is not started yet"
    with pytest.raises(DeskStateError, match="not started"):
        worker.request("too early")
    worker.start()
    assert worker.wait_ready(5.0) and worker.unavailable == "" and worker.name == "slow:voice"
    first = worker.request("hello there")
    failing = worker.request("fail")
    replies = _replies(worker, 2)
    by = {r.request: r for r in replies}
    ok = by[first]
    assert isinstance(ok.sound, AudioClip) and ok.sound.sample_rate_hz == 48_000
    assert ok.sound.channels == 1 and ok.sound.duration_s == pytest.approx(0.4 - 0.0, abs=0.1)
    assert ok.track is not None and [w.word for w in ok.track.words] == ["hello", "there"]
    assert ok.track.source == "tts:slow:voice" and ok.error == ""
    assert by[failing].sound is None and "no answer" in by[failing].error
    assert voice.threads == {"speech:synth"}
    worker.close()
    assert voice.closed and worker.unavailable == "the voice is closed"


def test_a_cancelled_request_never_replies_and_pending_requests_are_bounded():
    voice = SlowVoice()
    voice.release.clear()  # hold the thread inside the first synthesis
    worker = SpeechWorker(lambda: voice, 48_000, 2, max_pending=2).start()
    try:
        assert worker.wait_ready(5.0)
        a = worker.request("one")
        b = worker.request("two")
        with pytest.raises(DeskStateError, match="still being synthesized"):
            worker.request("three")
        worker.cancel(a)  # already being synthesized: its reply is dropped
        worker.cancel(b)  # not started: skipped
        voice.release.set()
        time.sleep(0.2)
        assert worker.poll() == []
        c = worker.request("four")
        assert [r.request for r in _replies(worker, 1)] == [c]
    finally:
        worker.close()


def test_a_voice_that_cannot_start_says_why():
    def unavailable():
        raise SynthesizerUnavailableError("festival: the program is not installed")

    worker = SpeechWorker(unavailable, 48_000).start()
    try:
        assert not worker.wait_ready(5.0)
        assert worker.unavailable == "festival: the program is not installed"
    finally:
        worker.close()


# ------------------------------------------------------------------------------ loading


def test_the_demo_library_loads_every_sound_ready_to_play():
    folder = default_library()
    assert folder is not None
    library, cues = load_desk_cues(folder, 44_100, 2)
    assert len(cues) == len(library) == 32
    assert all(c.enabled for c in cues)
    hello = cues[0]
    assert hello.id == "greet_hello" and hello.hotkey == "F1"
    assert hello.sound.sample_rate_hz == 44_100
    assert hello.track.duration == pytest.approx(hello.sound.duration_s, abs=0.05)


def test_utterances_that_cannot_play_carry_the_reason(tmp_path):
    write_wav(tmp_path / "audio" / "good.wav", seconds=0.5)
    write_track(tmp_path / "visemes" / "good.json", duration=0.5)
    write_wav(tmp_path / "audio" / "stale.wav", seconds=0.5)
    write_track(tmp_path / "visemes" / "stale.json", duration=1.5)
    (tmp_path / "audio" / "cut.wav").write_bytes(b"RIFF\x24\x00\x00\x00WAVEfmt ")
    write_track(tmp_path / "visemes" / "cut.json", duration=0.5)
    write_library(
        tmp_path,
        "".join(
            f'[[utterance]]\nid = "{name}"\ntext = "{name}"\n'
            for name in ("good", "stale", "cut", "gone")
        ),
    )
    _, cues = load_desk_cues(tmp_path, 48_000)
    reasons = {c.id: c.reason for c in cues}
    assert reasons["good"] == ""
    assert "the track lasts 1.50 s but the audio 0.50 s" in reasons["stale"]
    assert reasons["cut"].startswith("audio:")
    assert "audio" in reasons["gone"] and "gone.wav" in reasons["gone"]
