"""``woz-app bench engine``: the reference full-character behaviour at 90 Hz (DESIGN §10).

The reference graph is a behaviour file, ``reference_behaviour.xml`` next to this module, so
the benchmark exercises the XML path too.  Its clips are generated (deterministically) by
:func:`generate_clips` into a temporary folder: an idle loop over all 55 humanoid joints (10
keys/s), four posture clips (6 s), four proxemic clips (a 4 s stand, 1.2 s steps), a nod, six
arm-and-finger gestures (30 keys/s) and three utterances whose lip sync keys 15 viseme morphs
at 100 keys/s.  The layout has the 55 VRM bones and 33 morphs (18 presets + 15 ``viseme_*``).

The run samples ``main`` at 90 Hz for ``--seconds`` simulated seconds (default 60).  Each
frame feeds the gaze inputs (a simulated head tracker: the participant's head position for the
``LookAt`` layer, plus small eye offsets), and a fixed script sends utterance, posture and
proxemic events and toggles the participant-speaking input; every frame's work (feeds +
events + sampling) is timed with :func:`time.perf_counter`.  The last line of output is one
JSON object: ``frame_ms_p50``, ``frame_ms_p99``, ``frame_ms_mean``, ``frame_ms_max``,
``nodes``, ``joints``, ``morphs``, ``frames``, ``load_ms`` and
``characters_per_core_at_90hz`` = 11.11 ms / ``frame_ms_mean`` (a throughput figure; the
p99-based ``characters_per_core_at_90hz_p99`` = 11.11 / ``frame_ms_p99`` is the conservative
one).  With ``--characters N`` (default 8) N independent instances are then sampled together
for up to 10 s: ``multi_frame_ms_mean/p99`` and ``characters_per_core_measured`` =
N · 11.11 ms / ``multi_frame_ms_mean``.

``frame_cpu_ms_p50/p99`` time the same work with :func:`time.thread_time` (CPU time of this
thread), which leaves out time the OS gave to other processes: on a shared, loaded machine
the wall-clock p99 mostly measures the neighbours.  The graph is sampled through its compiled
plans (``plan_islands`` of them, :mod:`woz_app.motion.plan`); ``interpreted_frame_cpu_ms_p50/
p99`` are the same work with every plan dropped (up to 20 s).

``--crowd N`` (default 100) adds the same-work crowd of :mod:`woz_app.bench.crowd`, three
looping clips blended plus an additive one, the work of ``shared/bench``'s three.js mixer:
``samework_interpreted_us_p50/p99``, ``samework_compiled_us_p50/p99`` (one character),
``samework_batched_N_us_p50/p99`` (N characters through ``sample_all``), all CPU µs per
character-frame, and ``characters_per_core_at_90hz_interpreted/compiled/batched``.
``--profile`` prints a pyinstrument profile of the single-character loop to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from woz_app.bench.crowd import crowd_figures
from woz_app.motion import Motion
from woz_app.motion.plan import clear_plans

__all__ = ["REFERENCE", "add_arguments", "generate_clips", "load_reference", "measure", "run"]

REFERENCE = Path(__file__).with_name("reference_behaviour.xml")
RATE_HZ = 90.0
VISEMES = ("sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou")
ARMS = tuple(
    f"{s}{p}" for s in ("left", "right") for p in ("Shoulder", "UpperArm", "LowerArm", "Hand")
)
POSTURE = (
    "hips",
    "spine",
    "chest",
    "upperChest",
    "leftUpperLeg",
    "rightUpperLeg",
    "leftLowerLeg",
    "rightLowerLeg",
)


def _euler_track(times: np.ndarray[Any, Any], angles: np.ndarray[Any, Any]) -> dict[str, Any]:
    return {"times": times.tolist(), "euler": angles.tolist()}


def _sway(
    rng: np.random.Generator, joints: tuple[str, ...], seconds: float, rate: float, amplitude: float
) -> dict[str, Any]:
    n = round(seconds * rate) + 1
    times = np.linspace(0.0, seconds, n)
    out: dict[str, Any] = {}
    for joint in joints:
        freq = rng.uniform(0.5, 1.5, 3) * 2 * math.pi / seconds
        phase = rng.uniform(0, 2 * math.pi, 3)
        amp = rng.uniform(0.3, 1.0, 3) * amplitude
        angles = amp * np.sin(np.outer(times, freq) + phase)
        angles[-1] = angles[0]  # loopable
        out[joint] = _euler_track(times, angles)
    return out


def _clip(path: Path, **doc: Any) -> None:
    body = {"format": "woz-clip", "version": 1, "interpolation": "cubic", **doc}
    path.write_text(json.dumps(body), encoding="utf-8")


def generate_clips(folder: Path, seed: int = 0) -> None:
    """Write the reference behaviour's clip files into ``folder/clips``."""
    from woz_app.motion.names import HUMANOID_BONES

    rng = np.random.default_rng(seed)
    clips = folder / "clips"
    clips.mkdir(parents=True, exist_ok=True)
    _clip(clips / "idle.clip.json", joints=_sway(rng, HUMANOID_BONES, 4.0, 10.0, 2.0))
    for name in ("upright", "lean_forward", "lean_back", "shift_weight"):
        _clip(clips / f"posture_{name}.clip.json", joints=_sway(rng, POSTURE, 6.0, 1.0, 6.0))
    legs = ("leftUpperLeg", "rightUpperLeg", "leftLowerLeg", "rightLowerLeg")
    steps = {"stay": (0.0, 0.0), "forward": (0.3, 0.0), "back": (-0.3, 0.0), "turn": (0.0, 30.0)}
    for name, (dz, yaw) in steps.items():
        length = 4.0 if name == "stay" else 1.2
        times = [0.0, length]
        _clip(
            clips / f"prox_{name}.clip.json",
            joints=_sway(rng, legs, length, 4.0, 10.0 if name != "stay" else 0.5),
            root={
                "position": {"times": times, "values": [[0, 0, 0], [0, 0, dz]]},
                "rotation": {"times": times, "euler": [[0, 0, 0], [0, yaw, 0]]},
            },
        )
    _clip(
        clips / "nod.clip.json",
        joints={"head": {"times": [0, 0.25, 0.6], "euler": [[0, 0, 0], [10, 0, 0], [0, 0, 0]]}},
    )
    fingers = tuple(
        f"right{f}{s}"
        for f, segs in (
            ("Thumb", ("Metacarpal", "Proximal", "Distal")),
            ("Index", ("Proximal", "Intermediate", "Distal")),
            ("Middle", ("Proximal", "Intermediate", "Distal")),
            ("Ring", ("Proximal", "Intermediate", "Distal")),
            ("Little", ("Proximal", "Intermediate", "Distal")),
        )
        for s in segs
    )
    for name in ("wave", "open", "point", "shrug", "beat", "rest"):
        _clip(
            clips / f"gesture_{name}.clip.json", joints=_sway(rng, ARMS + fingers, 1.5, 30.0, 25.0)
        )
    for name in ("greeting", "question", "answer"):
        seconds = 3.0
        key_times = np.linspace(0.0, seconds, int(seconds * 100) + 1)
        morphs = {}
        for v in VISEMES:
            values = np.clip(rng.normal(0.0, 0.4, key_times.size), 0.0, 1.0)
            values[0] = values[-1] = 0.0
            morphs[f"viseme_{v}"] = {
                "times": key_times.tolist(),
                "values": values.round(3).tolist(),
                "interpolation": "linear",
            }
        _clip(clips / f"utt_{name}.clip.json", morphs=morphs)


def load_reference(folder: Path, seed: int | None = None) -> Any:
    """Generate the clips into ``folder`` and load the reference behaviour from there."""
    from woz_app.motion import parse_behaviour

    generate_clips(folder)
    return parse_behaviour(REFERENCE.read_bytes(), folder, seed, file=str(REFERENCE))


def _script(seconds: float) -> dict[int, list[tuple[str, str, float]]]:
    """Frame index → actions: ("event", name, 0) or ("input", name, value)."""
    actions: dict[int, list[tuple[str, str, float]]] = {}

    def at(t: float, kind: str, name: str, value: float = 0.0) -> None:
        if t < seconds:
            actions.setdefault(round(t * RATE_HZ), []).append((kind, name, value))

    utterances = ("greeting", "question", "answer")
    postures = (
        "posture_lean_forward",
        "posture_shift_weight",
        "posture_lean_back",
        "posture_upright",
    )
    proxemics = ("step_forward", "turn_to_participant", "step_back")
    for k in range(int(seconds // 6) + 1):
        at(1.0 + 6 * k, "event", utterances[k % 3])
    for k in range(int(seconds // 10) + 1):
        at(3.0 + 10 * k, "event", postures[k % 4])
    for k in range(int(seconds // 15) + 1):
        at(5.0 + 15 * k, "event", proxemics[k % 3])
        at(6.5 + 15 * k, "event", "hold_distance")
    for k in range(int(seconds // 8) + 1):
        at(2.0 + 8 * k, "input", "participant_speaking", 1.0)
        at(6.0 + 8 * k, "input", "participant_speaking", 0.0)
    return actions


def _frames(
    behaviour: Any, mains: list[Any], seconds: float, profile: bool = False
) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any], float]:
    """Time ``frames`` of feeding, events and sampling every motion of ``mains``.

    Returns per-frame wall and thread-CPU seconds and a checksum of the output.
    """
    frames = round(seconds * RATE_HZ)
    script = _script(seconds)
    times = np.empty(frames)
    cpu = np.empty(frames)
    profiler: Any = None
    if profile:
        from pyinstrument import Profiler

        profiler = Profiler(interval=0.0005)
        profiler.start()
    checksum = 0.0
    for i in range(frames):
        t = i / RATE_HZ
        c0 = time.thread_time()
        t0 = time.perf_counter()
        head = (0.4 * math.sin(0.3 * t), 1.6 + 0.05 * math.sin(0.5 * t), 1.2)
        behaviour.feed("participant_head", t, head)
        behaviour.feed("eye_yaw", t, 3.0 * math.sin(1.1 * t))
        behaviour.feed("eye_pitch", t, 1.0 * math.sin(0.9 * t))
        actions = script.get(i, ())
        for kind, name, value in actions:
            if kind == "input":
                behaviour.feed(name, t, value)
        for main in mains:
            for kind, name, _ in actions:
                if kind == "event":
                    main.send(name, t)
            pose = main.sample(t)
        times[i] = time.perf_counter() - t0
        cpu[i] = time.thread_time() - c0
        checksum += float(pose.weights[0])
    if profiler is not None:
        profiler.stop()
        print(profiler.output_text(unicode=False, color=False), file=sys.stderr)
    return times * 1e3, cpu * 1e3, checksum


def measure(
    seconds: float = 60.0,
    seed: int | None = None,
    profile: bool = False,
    characters: int = 8,
    crowd: int = 100,
) -> dict[str, Any]:
    """Run the benchmark (see the module docstring) and return its figures."""
    with tempfile.TemporaryDirectory(prefix="woz-bench-") as tmp:
        start = time.perf_counter()
        behaviour = load_reference(Path(tmp), seed)
        load_ms = (time.perf_counter() - start) * 1e3
    main = behaviour.main
    ms, cpu, checksum = _frames(behaviour, [main], seconds, profile)
    mean = float(ms.mean())
    p99 = float(np.percentile(ms, 99))
    budget = 1000.0 / RATE_HZ
    result: dict[str, Any] = {
        "frame_ms_p50": round(float(np.percentile(ms, 50)), 4),
        "frame_ms_p99": round(p99, 4),
        "frame_ms_mean": round(mean, 4),
        "frame_ms_max": round(float(ms.max()), 4),
        "frame_cpu_ms_p50": round(float(np.percentile(cpu, 50)), 4),
        "frame_cpu_ms_p99": round(float(np.percentile(cpu, 99)), 4),
        "nodes": main.count_nodes(),
        "joints": behaviour.layout.n_joints,
        "morphs": behaviour.layout.n_morphs,
        "frames": len(ms),
        "seconds": seconds,
        "rate_hz": RATE_HZ,
        "load_ms": round(load_ms, 1),
        "characters_per_core_at_90hz": round(budget / mean, 1),
        "characters_per_core_at_90hz_p99": round(budget / p99, 1),
        "characters_per_core_basis": "11.11 ms / frame_ms_mean (p99 variant: / frame_ms_p99)",
        "checksum": round(checksum, 6),
        "plan_islands": sum(1 for n in main.walk() if isinstance(n, Motion) and n._plan),
    }
    # the same graph with every plan dropped: what the interpreter alone costs
    interpreted = behaviour["main"]
    clear_plans(interpreted)
    _, interp_cpu, _ = _frames(behaviour, [interpreted], min(seconds, 20.0))
    result["interpreted_frame_cpu_ms_p50"] = round(float(np.percentile(interp_cpu, 50)), 4)
    result["interpreted_frame_cpu_ms_p99"] = round(float(np.percentile(interp_cpu, 99)), 4)
    if crowd > 0:
        result.update(crowd_figures(crowd, min(seconds, 3.0)))
    if characters > 1:
        # measured: that many independent instances sampled together every frame
        mains = [behaviour["main"] for _ in range(characters)]
        multi, multi_cpu, _ = _frames(behaviour, mains, min(seconds, 10.0))
        multi_mean = float(multi.mean())
        result.update(
            {
                "multi_characters": characters,
                "multi_frame_ms_mean": round(multi_mean, 4),
                "multi_frame_ms_p99": round(float(np.percentile(multi, 99)), 4),
                "multi_frame_cpu_ms_p99": round(float(np.percentile(multi_cpu, 99)), 4),
                "characters_per_core_measured": round(characters * budget / multi_mean, 1),
            }
        )
    return result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the engine benchmark's arguments."""
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated seconds (60)")
    parser.add_argument("--seed", type=int, default=None, help="behaviour seed (file's: 1)")
    parser.add_argument("--profile", action="store_true", help="pyinstrument profile to stderr")
    parser.add_argument(
        "--characters",
        type=int,
        default=8,
        help="also sample this many characters together (up to 10 s) for a measured "
        "characters-per-core figure (default 8; 1 skips it)",
    )
    parser.add_argument(
        "--crowd",
        type=int,
        default=100,
        help="characters of the same-work crowd sampled batched (up to 3 s; default 100; "
        "0 skips it)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``woz-app bench engine``; print a table (unless ``--json``) and the JSON line."""
    from woz_app.errors import WozError

    try:
        result = measure(
            float(args.seconds),
            args.seed,
            bool(getattr(args, "profile", False)),
            int(getattr(args, "characters", 8)),
            int(getattr(args, "crowd", 100)),
        )
    except (WozError, OSError, ValueError) as exc:
        print(f"woz-app bench engine: {exc}", file=sys.stderr)
        return 1
    if not getattr(args, "json", False):
        for key, value in result.items():
            print(f"{key:<34} {value}")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    # python -m woz_app.bench.engine DIR: write the reference behaviour and its clips to DIR
    import shutil

    target = Path(sys.argv[1] if len(sys.argv) > 1 else "reference-behaviour")
    generate_clips(target)
    shutil.copy(REFERENCE, target / "behaviour.xml")
    print(target / "behaviour.xml")
