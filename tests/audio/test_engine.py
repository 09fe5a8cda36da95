"""The engine through a hand-stepped backend: when clips start and end, fades, panic, failures.

Timeline of most tests (blocksize 480 at 48 kHz = 10 ms a callback; ``L`` the output latency)::

    callback   0        1        2        3   …      session time = 10 ms × k
    mixes    [0,480) [480,960) …                     stream positions
    heard    L        L+10ms   …                     what ClipStarted.t / ClipEnded.t report
"""

from __future__ import annotations

import gc
import time
import weakref

import numpy as np
import pytest

from woz_app.audio import (
    AudioClip,
    AudioEngine,
    AudioError,
    AudioState,
    AudioWarning,
    ClipEnded,
    ClipStarted,
    EndReason,
    NullBackend,
    VoicesBusyError,
)
from woz_app.audio.stream_core import ProcessFn

RATE = 48_000
FADE = 2_400  # 50 ms at 48 kHz


def dc(seconds: float, value: float = 0.5, rate: int = RATE) -> AudioClip:
    return AudioClip(np.full((round(seconds * rate), 1), value, dtype=np.float32), rate)


def of_type(events, kind):
    return [e for e in events if isinstance(e, kind)]


def test_start_and_end_are_reported_at_the_times_they_are_heard(make_rig) -> None:
    rig = make_rig(latency_s=0.012)
    rig.clock.t = 0.003
    rig.step(1)  # t = 0.003 → a callback with nothing to play
    rig.clock.t = 0.0105
    handle = rig.engine.play(dc(0.1))
    rig.clock.t = 0.013
    rig.step(12)
    started, ended = rig.engine.poll()
    assert isinstance(started, ClipStarted) and isinstance(ended, ClipEnded)
    assert started.handle == ended.handle == handle
    assert started.trigger_t == 0.0105
    assert started.position == 480  # the buffer after the play call
    assert started.callback_t == pytest.approx(0.013)
    assert started.t == pytest.approx(0.013 + 0.012)
    assert (ended.position, ended.reason, ended.played_s) == (480 + 4_800, EndReason.FINISHED, 0.1)
    assert ended.t == pytest.approx(started.t + 0.1)
    assert rig.engine.poll() == []


def test_clip_time_follows_the_samples_heard(make_rig) -> None:
    rig = make_rig(latency_s=0.010)
    handle = rig.engine.play(dc(0.1))
    assert rig.engine.clip_time(handle) is None  # not picked up yet
    rig.step(3)  # callbacks at 0, 10, 20 ms; the first sample is heard at 10 ms
    assert rig.engine.clip_time(handle, t=0.005) is None  # picked up, not heard yet
    assert rig.engine.clip_time(handle, t=0.010) == pytest.approx(0.0)
    assert rig.engine.clip_time(handle, t=0.0175) == pytest.approx(0.0075)
    assert rig.engine.clip_time(handle, t=0.030) == pytest.approx(0.020)
    assert rig.engine.clip_time(handle, t=5.0) == pytest.approx(0.030)  # held: nothing more mixed
    rig.step(20)
    assert rig.engine.clip_time(handle, t=10.0) == pytest.approx(0.1)  # ended: its duration
    assert rig.engine.clip_time(9_999) is None


def test_interrupt_fades_out_over_50_ms_with_a_cosine_ramp(make_rig) -> None:
    rig = make_rig()
    handle = rig.engine.play(dc(1.0, 0.5))
    rig.step(10)
    assert rig.engine.interrupt(handle)
    rig.step(10)
    out = rig.output[:, 0]
    np.testing.assert_array_equal(out[:4_800], 0.5)
    fade = out[4_800 : 4_800 + FADE]
    i = np.arange(1, FADE + 1)
    np.testing.assert_allclose(fade, 0.5 * 0.5 * (1 + np.cos(np.pi * i / FADE)), atol=1e-6)
    assert np.all(np.diff(fade) <= 0)
    assert not out[4_800 + FADE :].any()
    ended = of_type(rig.engine.poll(), ClipEnded)
    assert [(e.reason, e.position, e.played_s) for e in ended] == [
        (EndReason.INTERRUPTED, 4_800 + FADE, pytest.approx(0.15))
    ]
    assert not rig.engine.interrupt(handle)  # already over


def test_interrupt_near_the_end_stops_at_the_end(make_rig) -> None:
    rig = make_rig()
    handle = rig.engine.play(dc(0.1))
    rig.step(9)  # 10 ms of the clip left, less than the fade
    rig.engine.interrupt(handle)
    rig.step(3)
    (ended,) = of_type(rig.engine.poll(), ClipEnded)
    assert (ended.reason, ended.position) == (EndReason.INTERRUPTED, 4_800)


def test_interrupt_before_the_first_sample_never_starts_it(make_rig) -> None:
    rig = make_rig()
    handle = rig.engine.play(dc(0.1))
    rig.engine.interrupt(handle)
    rig.step(2)
    events = rig.engine.poll()
    assert of_type(events, ClipStarted) == []
    assert [(e.reason, e.played_s) for e in of_type(events, ClipEnded)] == [
        (EndReason.INTERRUPTED, 0.0)
    ]
    assert not rig.output.any()


def test_stop_all_fades_every_clip(make_rig) -> None:
    rig = make_rig()
    for _ in range(3):
        rig.engine.play(dc(1.0, 0.2))
    rig.step(2)
    rig.engine.stop_all()
    rig.step(8)
    ended = of_type(rig.engine.poll(), ClipEnded)
    assert [(e.reason, e.position) for e in ended] == [(EndReason.INTERRUPTED, 960 + FADE)] * 3


def test_panic_silences_everything_at_the_next_buffer(make_rig) -> None:
    rig = make_rig()
    rig.engine.play(dc(1.0, 0.3))
    rig.engine.play(dc(1.0, 0.3))
    rig.step(3)
    late = rig.engine.play(dc(1.0, 0.3))
    rig.engine.panic()  # the clip queued just before the panic is silenced too
    rig.step(3)
    out = rig.output
    np.testing.assert_allclose(out[:1_440], 0.6)
    assert not out[1_440:].any()
    events = rig.engine.poll()
    ended = of_type(events, ClipEnded)
    assert [(e.reason, e.position) for e in ended] == [(EndReason.PANIC, 1_440)] * 3
    assert late not in [e.handle for e in of_type(events, ClipStarted)]
    assert [e.played_s for e in ended] == [0.03, 0.03, 0.0]


def test_all_voices_busy_refuses_until_one_ends(make_rig) -> None:
    rig = make_rig(max_voices=2)
    rig.engine.play(dc(0.02))
    rig.engine.play(dc(1.0))
    with pytest.raises(VoicesBusyError, match="2 audio voices"):
        rig.engine.play(dc(1.0))
    rig.step(3)  # the short one has ended (the engine reads that itself)
    rig.engine.play(dc(1.0))


@pytest.mark.parametrize(
    ("clip", "kwargs", "needle"),
    [
        (dc(0.1, rate=44_100), {}, "44100 Hz"),
        (AudioClip(np.zeros((10, 2), dtype=np.float32), RATE), {"mono": True}, "2 channels"),
        (dc(0.1), {"gain": -1.0}, "gain"),
        (dc(0.1), {"gain": float("nan")}, "gain"),
    ],
)
def test_play_refuses_what_the_stream_cannot_play(make_rig, clip, kwargs, needle) -> None:
    rig = make_rig(channels=1 if kwargs.pop("mono", False) else 2)
    with pytest.raises(AudioError, match=needle):
        rig.engine.play(clip, **kwargs)


def test_commands_need_a_running_engine(make_rig) -> None:
    engine = AudioEngine(NullBackend(threaded=False))
    with pytest.raises(AudioError, match="not running"):
        engine.play(dc(0.1))
    rig = make_rig()
    rig.engine.close()
    for command in (lambda: rig.engine.play(dc(0.1)), rig.engine.panic, rig.engine.stop_all):
        with pytest.raises(AudioError, match="not running"):
            command()
    rig.engine.close()  # idempotent


def test_a_clip_is_never_freed_by_the_audio_thread(make_rig) -> None:
    # The engine keeps each clip until a callback has finished after its end was read, so the
    # callback's own reference is never the last one.
    rig = make_rig()
    clip = dc(0.02)
    alive = weakref.ref(clip.samples)
    rig.engine.play(clip)
    del clip
    rig.step(3)
    assert of_type(rig.engine.poll(), ClipEnded)
    gc.collect()
    assert alive() is not None
    rig.step(1)
    rig.engine.poll()
    gc.collect()
    assert alive() is None


class ScriptedBackend:
    """A backend the test drives by hand, down to the underflow flag and device loss."""

    name = "scripted"
    sample_rate_hz = RATE
    channels = 2
    blocksize = 480
    nominal_latency_s = 0.004

    def __init__(self) -> None:
        self.process: ProcessFn | None = None
        self.gone = False
        self.buffer = np.zeros((480, 2), dtype=np.float32)

    def start(self, process: ProcessFn) -> None:
        self.process = process

    def stop(self) -> None:
        self.process = None

    def lost(self) -> bool:
        return self.gone

    def call(self, underflow: bool = False) -> None:
        assert self.process is not None
        self.process(self.buffer, 480, 0.004, underflow)


def warnings_of(engine: AudioEngine) -> list[str]:
    return [e.message for e in engine.poll() if isinstance(e, AudioWarning)]


def test_underflows_are_counted_and_reported_at_most_once_a_second() -> None:
    t = [0.0]
    backend = ScriptedBackend()
    with AudioEngine(backend, now=lambda: t[0]) as engine:
        backend.call(underflow=True)
        backend.call(underflow=True)
        assert warnings_of(engine) == ["audio scripted: 2 output underflow(s) (total 2)"]
        backend.call(underflow=True)
        t[0] = 0.5
        assert warnings_of(engine) == []
        t[0] = 1.01
        backend.call()
        assert warnings_of(engine) == ["audio scripted: 1 output underflow(s) (total 3)"]
        assert engine.stats().underflows == 3


def test_an_exception_in_the_callback_silences_that_buffer_and_is_reported() -> None:
    t = [0.0]
    failing = [False]

    def now() -> float:
        if failing[0]:
            failing[0] = False
            raise RuntimeError("clock broke")
        return t[0]

    backend = ScriptedBackend()
    with AudioEngine(backend, now=now) as engine:
        engine.play(dc(1.0))
        backend.call()
        failing[0] = True
        backend.buffer.fill(0.7)
        backend.call()
        assert not backend.buffer.any()
        backend.call()
        assert backend.buffer.any()  # the stream goes on
        (message,) = warnings_of(engine)
        assert "1 callback error(s)" in message and "RuntimeError: clock broke" in message
        assert engine.stats().callback_errors == 1


def test_a_stalled_stream_is_reported_once() -> None:
    t = [0.0]
    backend = ScriptedBackend()
    with AudioEngine(backend, now=lambda: t[0], stall_s=0.5) as engine:
        backend.call()
        t[0] = 0.4
        assert warnings_of(engine) == []
        t[0] = 0.6
        assert warnings_of(engine) == ["audio scripted: no buffer for 0.60 s"]
        t[0] = 2.0
        assert warnings_of(engine) == []
        backend.call()
        t[0] = 2.1
        assert warnings_of(engine) == []


def test_a_lost_device_is_replaced_by_the_null_backend_and_clips_still_end() -> None:
    backend = ScriptedBackend()
    with AudioEngine(backend, now=time.perf_counter) as engine:
        handle = engine.play(dc(0.2))
        for _ in range(3):
            backend.call()
        assert of_type(engine.poll(), ClipStarted)
        backend.gone = True
        (message,) = warnings_of(engine)
        assert message.startswith("audio device lost (scripted)")
        assert engine.state is AudioState.DEVICE_LOST
        assert engine.backend_name == "null"
        assert backend.process is None  # the old backend was stopped
        deadline = time.monotonic() + 10.0
        ended: list[ClipEnded] = []
        while not ended and time.monotonic() < deadline:
            ended = of_type(engine.poll(), ClipEnded)
            time.sleep(0.01)
        assert [(e.handle, e.reason) for e in ended] == [(handle, EndReason.FINISHED)]
        assert engine.clip_time(handle, t=time.perf_counter() + 1.0) == pytest.approx(0.2)


def test_stats_report_the_stream_and_the_callback_cost(make_rig) -> None:
    rig = make_rig(latency_s=0.007)
    stats = rig.engine.stats()
    assert np.isnan(stats.callback_us_p99) and stats.callbacks == 0
    rig.engine.play(dc(0.1))
    rig.step(5)
    stats = rig.engine.stats()
    assert (stats.backend, stats.state, stats.sample_rate_hz, stats.channels) == (
        "null",
        AudioState.OK,
        RATE,
        2,
    )
    assert stats.callbacks == 5 and stats.underflows == 0 and stats.lost_records == 0
    assert stats.output_latency_s == pytest.approx(0.007)
    assert 0 < stats.callback_us_p50 <= stats.callback_us_p99 <= stats.callback_us_max
    assert stats.clock_rate_hz == pytest.approx(RATE)


def test_records_read_too_late_are_counted_and_reported(make_rig) -> None:
    rig = make_rig(blocksize=16)
    rig.step(1_100)  # more callbacks than the rings hold, without a poll
    messages = warnings_of(rig.engine)
    assert rig.engine.stats().lost_records > 0
    assert any("read too late" in m for m in messages)
