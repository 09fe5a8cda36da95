"""Audio test setup: a hand-stepped engine, the JACK dummy device, and a thread-leak check.

Two kinds of tests live here.  Most drive the engine through the null backend stepped by hand
(``rig``): every "callback" happens when the test says, at the session time the test sets, so
they need no device, no sleeps and no luck.  Tests marked ``audio`` play through a real
PortAudio device: the JACK dummy server that ``.ci/run`` starts (``jackd --no-realtime -d dummy
-r 48000 -p 256``).  Under CI a missing JACK device fails them; elsewhere they skip.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import threading
from dataclasses import dataclass, field

import numpy as np
import pytest

from woz_app.audio import AudioEngine, NullBackend

JACK_REASON = "needs the JACK dummy server"


@pytest.fixture(autouse=True)
def _no_dangling_audio_threads():
    """Fail a test that leaves an ``audio:*`` thread running (house style rule 26)."""
    before = {t.ident for t in threading.enumerate()}
    yield
    leaked = [
        t.name
        for t in threading.enumerate()
        if t.ident not in before and t.name.startswith("audio:") and t.is_alive()
    ]
    assert not leaked, f"audio threads left running: {leaked}"


class FakeClock:
    """A session clock the test sets; the engine reads it in each 'callback'."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


@dataclass
class Rig:
    """An engine on a hand-stepped null backend, with everything it 'played' recorded."""

    engine: AudioEngine
    backend: NullBackend
    clock: FakeClock
    blocks: list[np.ndarray] = field(default_factory=list)

    @property
    def period_s(self) -> float:
        return self.backend.blocksize / self.backend.sample_rate_hz

    def step(self, n: int = 1) -> None:
        """Run ``n`` callbacks, one per block period of session time, recording the output."""
        for _ in range(n):
            self.backend.step()
            self.blocks.append(self.backend.buffer.copy())
            self.clock.t += self.period_s

    @property
    def output(self) -> np.ndarray:
        """Everything rendered so far, ``(frames, channels)``."""
        if not self.blocks:
            return np.zeros((0, self.backend.channels), dtype=np.float32)
        return np.concatenate(self.blocks)


@pytest.fixture
def make_rig():
    """Build hand-stepped engines (closed after the test)."""
    engines: list[AudioEngine] = []

    def make(
        rate: int = 48_000,
        channels: int = 2,
        blocksize: int = 480,
        latency_s: float = 0.0,
        **options,
    ) -> Rig:
        clock = FakeClock()
        backend = NullBackend(rate, channels, blocksize, latency_s=latency_s, threaded=False)
        engine = AudioEngine(backend, now=clock, **options).start()
        engines.append(engine)
        return Rig(engine, backend, clock)

    yield make
    for engine in engines:
        engine.close()


def _jack_server_running() -> bool:
    if shutil.which("jack_lsp") is None:
        return False
    env = {**os.environ, "JACK_NO_START_SERVER": "1"}
    try:
        done = subprocess.run(["jack_lsp"], capture_output=True, timeout=10, env=env)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


@pytest.fixture
def jack_device() -> int:
    """The index of the JACK dummy server's output device ("system").

    PortAudio lists devices once, when sounddevice is imported; if the server came up later,
    PortAudio is re-initialised once to see it.
    """
    from woz_app.audio import find_output_device

    index = find_output_device("jack")
    if index is None and _jack_server_running():
        import sounddevice as sd

        sd._terminate()
        sd._initialize()
        index = find_output_device("jack")
    if index is None:
        message = f"{JACK_REASON}: PortAudio lists no JACK output device (is jackd running?)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return index
