"""Measuring the engine on a live backend: trigger-to-sound latency and callback cost.

This is a measurement, not a test (DESIGN §10): ``woz-app bench av`` and the audio tests' report
use it; nothing here passes or fails.  Each trigger waits a random fraction of two buffer
periods first, so triggers fall at every phase of the callback cycle, then plays a short clip
and takes the times the engine reports for its first sample: when the callback mixed it
(``trigger → callback``) and when it is heard (``trigger → heard``, which adds the device's
output latency).  A panic then clears the voice before the next trigger.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from woz_app.audio.clip import AudioClip
from woz_app.audio.engine import AudioEngine
from woz_app.audio.errors import AudioError
from woz_app.audio.events import ClipEnded, ClipStarted

__all__ = ["LatencyReport", "measure_trigger_latency"]


@dataclass(frozen=True, slots=True)
class LatencyReport:
    """Trigger latencies (milliseconds) and the callback's cost (microseconds)."""

    backend: str
    triggers: int
    trigger_to_callback_ms_p50: float
    trigger_to_callback_ms_p99: float
    trigger_to_heard_ms_p50: float
    trigger_to_heard_ms_p99: float
    output_latency_ms: float
    callback_us_p50: float
    callback_us_p99: float
    underflows: int

    def as_dict(self) -> dict[str, object]:
        """Return the report as a JSON-ready dict."""
        return asdict(self)


def measure_trigger_latency(
    engine: AudioEngine,
    *,
    triggers: int = 200,
    seed: int = 0,
    timeout_s: float = 5.0,
    sleep: Callable[[float], None] = time.sleep,
) -> LatencyReport:
    """Trigger a short clip ``triggers`` times on a running ``engine`` and report latencies.

    Raises
    ------
    AudioError
        A clip did not start or end within ``timeout_s`` (the stream is not running).
    """
    rate = engine.sample_rate_hz
    clip = AudioClip(np.full((rate // 100, 1), 0.05, dtype=np.float32), rate)  # 10 ms
    blocksize = engine.backend.blocksize or 256
    period_s = blocksize / rate
    rng = random.Random(seed)
    to_callback: list[float] = []
    to_heard: list[float] = []
    engine.poll()
    for _ in range(triggers):
        sleep(rng.uniform(0.0, 2.0 * period_s))
        handle = engine.play(clip)
        started = _play_through(engine, handle, timeout_s, sleep)
        to_callback.append(started.callback_t - started.trigger_t)
        to_heard.append(started.t - started.trigger_t)
    stats = engine.stats()
    cb = np.array(to_callback) * 1e3
    heard = np.array(to_heard) * 1e3
    return LatencyReport(
        backend=stats.backend,
        triggers=triggers,
        trigger_to_callback_ms_p50=float(np.percentile(cb, 50)),
        trigger_to_callback_ms_p99=float(np.percentile(cb, 99)),
        trigger_to_heard_ms_p50=float(np.percentile(heard, 50)),
        trigger_to_heard_ms_p99=float(np.percentile(heard, 99)),
        output_latency_ms=stats.output_latency_s * 1e3,
        callback_us_p50=stats.callback_us_p50,
        callback_us_p99=stats.callback_us_p99,
        underflows=stats.underflows,
    )


def _play_through(
    engine: AudioEngine, handle: int, timeout_s: float, sleep: Callable[[float], None]
) -> ClipStarted:
    """Wait for the clip's start, panic, wait for its end; return the start."""
    started: ClipStarted | None = None
    panicked = False
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for event in engine.poll():
            if isinstance(event, ClipStarted) and event.handle == handle:
                started = event
            elif isinstance(event, ClipEnded) and event.handle == handle:
                if started is None:
                    raise AudioError(f"audio {engine.backend_name}: the clip never started")
                return started
        if started is not None and not panicked:
            engine.panic()
            panicked = True
        sleep(0.0002)
    raise AudioError(f"audio {engine.backend_name}: a clip did not play within {timeout_s} s")
