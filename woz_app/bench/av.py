"""``woz-app bench av``: audio/visual sync of utterances (DESIGN §10).

Four figures, and the numbers behind them (the last line of output is one JSON object):

``trigger_to_audio_ms_p99``
    Press to first sample at the device: :func:`woz_app.audio.probe.measure_trigger_latency`
    on the output device (``--device``; the default device, else the silent null backend):
    ``engine.play`` at a random phase of the callback cycle → the time its first sample is
    heard (callback time plus the device's output latency).  ``trigger_to_audio_desk_ms_p99``
    is the same through the desk's own path (:class:`~woz_app.control.UtteranceController`
    ``trigger`` of a demo utterance → its ``utterance_start``), polled at 90 Hz as the frame
    tick does (the start itself is timed by the engine, not by the poll).
``av_offset_ms_p99``
    Mouth shape shown vs. audio heard, over every viseme change of the demo library.  A
    simulated stream (``--fps`` frames per second, 48 kHz, 256-frame buffers, 10.7 ms output
    latency, callbacks up to 1.5 ms late at random) plays each utterance; every frame samples
    the utterance motion at the audio master clock (:class:`~woz_app.control.HeardClock`) as
    the desk does.  For each change of viseme the offset is the time of the first frame whose
    mouth is nearer the new shape than the old one, minus the time the new viseme's sound is
    heard (known exactly in the simulation).  Frames are discrete, so it lies between 0 and
    one frame period plus the clock's error (``av_clock_error_ms_p99``: audio time sampled
    vs. audio time heard).  The display's own latency (render, swap) is not included.
``lipsync_realtime_factor``
    Seconds of speech per second of :class:`woz_app.lipsync.Lipsyncer` work (forced
    alignment with the transcript, then visemes) over ``--lipsync-files`` demo utterances;
    above 1 is faster than real time.  The decoders' one-off load is not counted.
``tts_to_audio_ms_p99``
    Enter to first sound for free text, over the ten 10-word sentences of
    :data:`woz_app.speech.latency.TEN_WORD_SENTENCES` (``--rounds`` times): the desk's
    :class:`~woz_app.gui.speech_worker.SpeechWorker` synthesizes (festival slt, else
    espeak-ng), trims and prepares the sound on its thread; a 90 Hz poll hands it to the
    engine, and the engine's start time ends the measurement.

A part whose tool is not installed (pocketsphinx, festival and espeak-ng) reports ``None`` and
``<part>_error`` with the reason.  Also ``utterance_layer_us_p50/p99`` and
``utterance_tick_us_p50/p99``: the added per-frame cost of the utterance layer (sampling Ada's
behaviour through it while a demo utterance with gestures plays, minus sampling the behaviour
alone) and of the controller's frame tick.
These are measurements, not tests.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "add_arguments",
    "measure",
    "measure_av_offset",
    "measure_layer_cost",
    "measure_lipsync",
    "measure_trigger",
    "measure_tts",
    "run",
]

REPO_ROOT = Path(__file__).resolve().parents[2]
_FRAME_S = 1.0 / 90.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the A/V benchmark's arguments."""
    parser.add_argument("--device", default=None, help="audio output device (default device)")
    parser.add_argument("--triggers", type=int, default=200, help="triggers to time (200)")
    parser.add_argument("--fps", type=float, default=60.0, help="frame rate simulated (60)")
    parser.add_argument("--lipsync-files", type=int, default=3, help="demo files aligned (3)")
    parser.add_argument("--rounds", type=int, default=2, help="rounds of the 10 sentences (2)")
    parser.add_argument("--tts", default=None, help="festival or espeak (default: the first)")
    parser.add_argument("--library", type=Path, default=None, help="utterance library (demo)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated jitter")


# ---------------------------------------------------------------------------------- helpers


def _percentiles(values: list[float], prefix: str) -> dict[str, float | None]:
    if not values:
        return {f"{prefix}_p50": None, f"{prefix}_p99": None}
    a = np.asarray(values)
    return {
        f"{prefix}_p50": float(np.percentile(a, 50)),
        f"{prefix}_p99": float(np.percentile(a, 99)),
    }


def _library(folder: Path | None) -> Path:
    path = folder or REPO_ROOT / "utterances" / "demo"
    if not (path / "utterances.toml").is_file():
        raise FileNotFoundError(f"{path}: no utterances.toml (give --library DIR)")
    return path


def _ada() -> Any:
    from woz_app.character.character_file import load_character

    return load_character(REPO_ROOT / "characters" / "ada")


def _layer_for(character: Any, base: Any = None) -> tuple[Any, dict[str, Any]]:
    from woz_app.behaviour import UtteranceLayer, VisemeMap
    from woz_app.character.clip_files import character_clips_all
    from woz_app.control import idle_motion

    clips, _ = character_clips_all(character)
    visemes = VisemeMap.for_character(character.settings.get("visemes"), character.morph_names)
    layer = UtteranceLayer(
        base if base is not None else idle_motion(),
        visemes,
        morphs=character.morph_names,
        clips=clips.values(),
    )
    return layer, clips


def _wait_started(engine: Any, handle: int, timeout_s: float = 5.0) -> Any:
    from woz_app.audio import ClipEnded, ClipStarted
    from woz_app.errors import WozError

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for event in engine.poll():
            if isinstance(event, ClipStarted) and event.handle == handle:
                return event
            if isinstance(event, ClipEnded) and event.handle == handle:
                raise WozError(f"audio {engine.backend_name}: the clip ended before it started")
        time.sleep(0.0002)
    raise WozError(f"audio {engine.backend_name}: a clip did not start within {timeout_s} s")


def _silence(engine: Any, handle: int, timeout_s: float = 5.0) -> None:
    """Panic and wait for clip ``handle``'s end."""
    from woz_app.audio import ClipEnded

    engine.panic()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if any(isinstance(e, ClipEnded) and e.handle == handle for e in engine.poll()):
            return
        time.sleep(0.0005)


# ---------------------------------------------------------------------------------- trigger


def measure_trigger(engine: Any, triggers: int, library: Path, seed: int) -> dict[str, Any]:
    """Trigger latency of the engine (probe) and through the desk's controller."""
    import random

    from woz_app.audio.probe import measure_trigger_latency
    from woz_app.control import UtteranceController
    from woz_app.gui.audio_output import EngineOutput
    from woz_app.gui.utterance_media import load_desk_cues

    report = measure_trigger_latency(engine, triggers=triggers, seed=seed)
    out: dict[str, Any] = {
        "audio_backend": report.backend,
        "trigger_to_audio_ms_p50": report.trigger_to_heard_ms_p50,
        "trigger_to_audio_ms_p99": report.trigger_to_heard_ms_p99,
        "trigger_to_callback_ms_p99": report.trigger_to_callback_ms_p99,
        "output_latency_ms": report.output_latency_ms,
        "audio_underflows": report.underflows,
    }
    layer, clips = _layer_for(_ada())
    latencies: list[float] = []
    ends: list[str] = []

    def log(kind: str, fields: dict[str, Any], _t: float | None) -> None:
        if kind == "utterance_start" and "latency_ms" in fields:
            latencies.append(float(fields["latency_ms"]))
        elif kind == "utterance_end":
            ends.append(str(fields["id"]))

    controller = UtteranceController(EngineOutput(engine), layer, log, clips=clips)
    _, cues = load_desk_cues(library, engine.sample_rate_hz, engine.channels)
    controller.set_cues(cues)
    ids = [c.id for c in cues if c.enabled]
    rng = random.Random(seed)
    period = (engine.backend.blocksize or 256) / engine.sample_rate_hz
    n = max(10, triggers // 4)
    for k in range(n):
        time.sleep(rng.uniform(0.0, 2.0 * period))
        before = len(latencies)
        controller.trigger(ids[k % len(ids)], time.perf_counter())
        deadline = time.monotonic() + 5.0
        while len(latencies) == before and time.monotonic() < deadline:
            time.sleep(_FRAME_S)
            controller.tick(time.perf_counter())
        controller.panic(time.perf_counter())
        deadline = time.monotonic() + 5.0
        while len(ends) <= k and time.monotonic() < deadline:
            time.sleep(0.001)
            controller.tick(time.perf_counter())
    desk = _percentiles(latencies, "trigger_to_audio_desk_ms")
    out.update(desk)
    return out


# ---------------------------------------------------------------------------------- A/V offset


def _utterances(library: Path) -> list[tuple[str, Any, float]]:
    """``(id, track, audio duration)`` of every playable utterance of the library."""
    from woz_app.gui.utterance_media import load_desk_cues

    _, cues = load_desk_cues(library, 48_000, 1)
    return [(c.id, c.track, c.sound.duration_s) for c in cues if c.enabled and c.sound is not None]


def measure_av_offset(
    library: Path, fps: float, seed: int, *, latency_s: float = 256 / 48_000 * 2
) -> dict[str, Any]:
    """Simulate frames at ``fps`` showing each utterance of ``library`` on a jittery stream."""
    from woz_app.audio import AudioClip, AudioEngine, ClipStarted, NullBackend
    from woz_app.behaviour import MouthCue, UtteranceMotion, VisemeMap
    from woz_app.character.character_file import read_character_file
    from woz_app.control import HeardClock
    from woz_app.gui.audio_output import EngineOutput

    rate, block = 48_000, 256
    period = block / rate
    table = read_character_file(REPO_ROOT / "characters" / "ada" / "character.toml")["visemes"]
    visemes = VisemeMap.from_table(table)
    rng = np.random.default_rng(seed)
    now = [0.0]
    backend = NullBackend(rate, 1, block, latency_s=latency_s, threaded=False)
    engine = AudioEngine(backend, now=lambda: now[0]).start()
    port = EngineOutput(engine)
    offsets: list[float] = []
    clock_errors: list[float] = []
    callbacks = 0
    late = 0.0
    frame_phase = float(rng.uniform(0.0, 1.0 / fps))
    next_frame = frame_phase
    try:
        for _, track, duration in _utterances(library):
            cues = [MouthCue(c.viseme.value, c.start, c.end) for c in track.visemes]
            motion = UtteranceMotion(cues, duration, visemes)
            clip = AudioClip(np.zeros((max(1, round(duration * rate)), 1), np.float32), rate)
            handle = port.play(clip)
            heard = HeardClock(port, handle, duration)
            onset_true: float | None = None
            frames: list[tuple[float, float, np.ndarray]] = []  # (t, u_true, shape)
            end_t = math.inf
            while now[0] < end_t:
                t_cb = callbacks * period + late  # callbacks run late, at random
                if t_cb <= next_frame:
                    now[0] = t_cb
                    backend.step()
                    callbacks += 1
                    late = min(float(rng.exponential(0.0003)), 0.0015)
                    for event in engine.poll():
                        if isinstance(event, ClipStarted) and event.handle == handle:
                            onset_true = event.position / rate + latency_s
                            end_t = onset_true + duration + 0.1
                    continue
                now[0] = next_frame
                next_frame += 1.0 / fps
                u = heard(now[0])
                if onset_true is None or u is None:
                    continue
                u_true = now[0] - onset_true
                if 0.0 < u_true < duration:
                    clock_errors.append(abs(u - u_true))
                frames.append((now[0], u_true, motion.mouth(u) * motion.mouth_weight(u)))
            offsets.extend(_switch_offsets(track.visemes, visemes, frames))
    finally:
        engine.close()
    result: dict[str, Any] = {
        "av_fps": fps,
        "av_changes": len(offsets),
        "av_offset_ms_p50": float(np.percentile(np.abs(offsets), 50) * 1e3) if offsets else None,
        "av_offset_ms_p99": float(np.percentile(np.abs(offsets), 99) * 1e3) if offsets else None,
        "av_offset_ms_mean": float(np.mean(offsets) * 1e3) if offsets else None,
        "av_clock_error_ms_p99": float(np.percentile(clock_errors, 99) * 1e3)
        if clock_errors
        else None,
    }
    return result


def _switch_offsets(cues: Any, visemes: Any, frames: list[tuple[float, float, Any]]) -> list[float]:
    """Time from each viseme change being heard to the first frame showing the new shape."""
    out: list[float] = []
    if not frames:
        return out
    u_true = np.array([f[1] for f in frames])
    shapes = np.array([f[2] for f in frames])
    for prev, cue in itertools.pairwise(cues):
        a, b = visemes.row(prev.viseme.value), visemes.row(cue.viseme.value)
        if np.allclose(a, b):
            continue
        nearer_b = np.linalg.norm(shapes - b, axis=1) < np.linalg.norm(shapes - a, axis=1)
        since = max(0.5 * (prev.start + prev.end), cue.start - 0.05)  # A is showing by then
        window = (u_true >= since) & (u_true < cue.end)
        hits = np.flatnonzero(window & nearer_b)
        if len(hits):
            out.append(float(u_true[hits[0]] - cue.start))
    return out


# ---------------------------------------------------------------------------------- lip sync


def measure_lipsync(library: Path, files: int) -> dict[str, Any]:
    """Lipsyncer speed on the first ``files`` utterances of the library (with transcripts)."""
    import soundfile

    from woz_app.behaviour import load_library
    from woz_app.lipsync import Lipsyncer

    utterances = [u for u in load_library(library).utterances if u.audio.is_file()][:files]
    syncer = Lipsyncer()
    audio_s = work_s = 0.0
    for utterance in utterances:
        samples, rate = soundfile.read(str(utterance.audio), dtype="float32")
        start = time.perf_counter()
        syncer.make_track(samples, rate, text=utterance.text)
        work_s += time.perf_counter() - start
        audio_s += len(samples) / rate
    return {
        "lipsync_files": len(utterances),
        "lipsync_audio_s": audio_s,
        "lipsync_realtime_factor": audio_s / work_s if work_s > 0 else None,
    }


# ---------------------------------------------------------------------------------- TTS


def measure_tts(engine: Any, kind: str | None, rounds: int) -> dict[str, Any]:
    """Enter → first sound of free text through the desk's speech worker and the engine."""
    from woz_app.errors import WozError
    from woz_app.gui.speech_worker import SpeechWorker
    from woz_app.speech import open_synthesizer
    from woz_app.speech.latency import TEN_WORD_SENTENCES

    worker = SpeechWorker(lambda: open_synthesizer(kind), engine.sample_rate_hz, engine.channels)
    worker.start()
    try:
        if not worker.wait_ready(60.0):
            raise WozError(f"speech: {worker.unavailable}")
        totals: list[float] = []
        synth: list[float] = []
        texts = [TEN_WORD_SENTENCES[0], *(list(TEN_WORD_SENTENCES) * max(1, rounds))]
        for k, text in enumerate(texts):
            asked = time.perf_counter()
            request = worker.request(text)
            reply = None
            while reply is None:
                time.sleep(_FRAME_S)  # the frame tick polls the worker
                replies = [r for r in worker.poll() if r.request == request]
                reply = replies[0] if replies else None
            if reply.sound is None:
                raise WozError(f"speech: {reply.error}")
            handle = engine.play(reply.sound)
            started = _wait_started(engine, handle)
            _silence(engine, handle)
            if k == 0:
                continue  # warm-up
            totals.append((started.t - asked) * 1e3)
            synth.append(reply.synth_s * 1e3)
        out: dict[str, Any] = {"tts_synthesizer": worker.name, "tts_sentences": len(totals)}
        out.update(_percentiles(totals, "tts_to_audio_ms"))
        out.update(_percentiles(synth, "tts_synth_ms"))
        return out
    finally:
        worker.close()


# ---------------------------------------------------------------------------------- frame cost


def measure_layer_cost(library: Path, frames: int = 900) -> dict[str, Any]:
    """Per-frame cost (µs) of the utterance layer and of the controller's tick."""
    from woz_app.audio import AudioEngine, NullBackend
    from woz_app.control import UtteranceController, load_character_motion
    from woz_app.gui.audio_output import EngineOutput
    from woz_app.gui.utterance_media import load_desk_cues

    character = _ada()
    folder = REPO_ROOT / "characters" / "ada"
    base = load_character_motion(folder / "behaviour.xml", character, lambda _m: None)
    reference = load_character_motion(folder / "behaviour.xml", character, lambda _m: None)
    layer, clips = _layer_for(character, base)
    reference.set_layout(layer.layout)
    now = [0.0]
    backend = NullBackend(48_000, 2, 480, threaded=False)
    engine = AudioEngine(backend, now=lambda: now[0]).start()
    try:
        controller = UtteranceController(EngineOutput(engine), layer, lambda *_a: None, clips=clips)
        _, cues = load_desk_cues(library, 48_000, 2)
        controller.set_cues(cues)
        playing = [c.id for c in cues if c.enabled and c.gestures and c.expression]
        added: list[float] = []
        ticks: list[float] = []
        callbacks = 0
        for k in range(frames):
            t = k * _FRAME_S
            while callbacks * 0.01 <= t:  # 10 ms audio buffers, on time
                now[0] = callbacks * 0.01
                backend.step()
                callbacks += 1
            now[0] = t
            if k % 270 == 0:
                controller.trigger(playing[(k // 270) % len(playing)], t)
            t0 = time.perf_counter()
            controller.tick(t)
            t1 = time.perf_counter()
            layer.sample(t)
            t2 = time.perf_counter()
            reference.sample(t)
            t3 = time.perf_counter()
            ticks.append((t1 - t0) * 1e6)
            added.append(((t2 - t1) - (t3 - t2)) * 1e6)
    finally:
        engine.close()
    out: dict[str, Any] = {}
    out.update(_percentiles(added, "utterance_layer_us"))
    out.update(_percentiles(ticks, "utterance_tick_us"))
    return out


# ---------------------------------------------------------------------------------- command


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """Run every part; return the result (keys as in the module docstring)."""
    from woz_app.audio import open_engine

    library = _library(getattr(args, "library", None))
    seed = int(getattr(args, "seed", 0))
    result: dict[str, Any] = {}
    engine = open_engine(getattr(args, "device", None))
    try:
        result.update(measure_trigger(engine, int(args.triggers), library, seed))
        result.update(measure_av_offset(library, float(args.fps), seed))
        result.update(
            _optional(
                "lipsync",
                ("lipsync_realtime_factor",),
                lambda: measure_lipsync(library, int(args.lipsync_files)),
            )
        )
        result.update(
            _optional(
                "tts",
                ("tts_to_audio_ms_p50", "tts_to_audio_ms_p99"),
                lambda: measure_tts(engine, getattr(args, "tts", None), int(args.rounds)),
            )
        )
        result.update(measure_layer_cost(library))
    finally:
        engine.close()
    return result


def _optional(
    part: str, keys: tuple[str, ...], work: Callable[[], dict[str, Any]]
) -> dict[str, Any]:
    """Run one part; when its tool is not installed, its keys are ``None`` with the reason."""
    from woz_app.errors import WozError

    try:
        return work()
    except WozError as exc:
        out: dict[str, Any] = dict.fromkeys(keys)
        out[f"{part}_error"] = str(exc)
        return out


def run(args: argparse.Namespace) -> int:
    """Run ``woz-app bench av``; print a table (unless ``--json``) and the JSON line."""
    from woz_app.errors import WozError

    try:
        result = measure(args)
    except (WozError, OSError, ValueError) as exc:
        print(f"woz-app bench av: {exc}", file=sys.stderr)
        return 1
    if not getattr(args, "json", False):
        for key, value in result.items():
            text = f"{value:.3f}" if isinstance(value, float) else str(value)
            print(f"{key:<32} {text}")
    print(json.dumps(result))
    return 0
