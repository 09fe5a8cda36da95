"""The null backend in real time, and the fallback to it when there is no device."""

from __future__ import annotations

import threading
import time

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
    open_engine,
)

RATE = 48_000


def clip(seconds: float) -> AudioClip:
    return AudioClip(np.full((round(seconds * RATE), 1), 0.1, dtype=np.float32), RATE)


def poll_until_ended(engine: AudioEngine, timeout_s: float = 10.0) -> list:
    """Poll like a frame tick until a clip ends; return every event, checking the clock."""
    events: list = []
    last = -np.inf
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        events += engine.poll()
        position = engine.heard_position()
        if position is not None:
            assert position >= last
            last = position
        if any(isinstance(e, ClipEnded) for e in events):
            return events
        time.sleep(0.005)
    pytest.fail(f"no clip ended within {timeout_s} s: {events}")


@pytest.mark.audio
def test_the_null_backend_plays_in_real_time_on_its_own_thread() -> None:
    with AudioEngine(NullBackend(RATE, 2, 256)) as engine:
        assert any(t.name == "audio:null" for t in threading.enumerate())
        handle = engine.play(clip(0.1))
        events = poll_until_ended(engine)
        started = [e for e in events if isinstance(e, ClipStarted)]
        ended = [e for e in events if isinstance(e, ClipEnded)]
        assert [e.handle for e in started] == [e.handle for e in ended] == [handle]
        assert started[0].trigger_t <= started[0].callback_t <= started[0].t
        assert ended[0].reason is EndReason.FINISHED
        assert ended[0].t - started[0].t == pytest.approx(0.1, abs=0.01)
        assert engine.stats().callbacks > 0
    assert not any(t.name == "audio:null" for t in threading.enumerate())


@pytest.mark.audio
def test_a_missing_device_falls_back_to_the_null_backend_with_a_warning() -> None:
    with open_engine("no device has this name", sample_rate_hz=44_100) as engine:
        assert engine.state is AudioState.NO_DEVICE
        assert engine.backend_name == "null"
        assert engine.sample_rate_hz == 44_100
        first = engine.poll()
        warnings = [e for e in first if isinstance(e, AudioWarning)]
        assert len(warnings) == 1
        assert "no device has this name" in warnings[0].message
        assert "null backend" in warnings[0].message
        engine.play(AudioClip(np.zeros((441, 1), dtype=np.float32), 44_100))
        ended = [e for e in poll_until_ended(engine) if isinstance(e, ClipEnded)]
        assert ended[0].reason is EndReason.FINISHED


def test_without_fallback_a_missing_device_raises() -> None:
    from woz_app.audio import AudioDeviceError

    with pytest.raises(AudioDeviceError, match="no device has this name"):
        open_engine("no device has this name", fallback=False)


def test_stepping_is_only_for_a_started_backend_without_a_thread() -> None:
    manual = NullBackend(threaded=False)
    with pytest.raises(AudioError, match="step"):
        manual.step()
    manual.start(lambda out, frames, latency, underflow: None)
    with pytest.raises(ValueError, match="frames"):
        manual.step(frames=257)
    with pytest.raises(AudioError, match="already started"):
        manual.start(lambda out, frames, latency, underflow: None)
    manual.stop()
    threaded = NullBackend()
    threaded.start(lambda out, frames, latency, underflow: None)
    try:
        with pytest.raises(AudioError, match="step"):
            threaded.step()
    finally:
        threaded.stop()
    threaded.stop()  # idempotent
