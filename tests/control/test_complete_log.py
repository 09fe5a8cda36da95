"""A complete session log (issue 14): exact ``character_state`` ticks, clip events, the seed
used and every file read, without Qt or GL.

The live desk's side (the frame loop, a pytest-qt session) is tests/gui/test_complete_log_desk.py.
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import replace
from datetime import datetime
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from woz_app.character.character_file import load_character
from woz_app.commands.simulate import SimulateOptions, simulate
from woz_app.control import ClipLayer, ClipPlayer, DeskConfig, DeskController, SessionForm
from woz_app.control.character_state import StateTicks, character_state
from woz_app.control.session_files import character_files
from woz_app.limits import current_limits, use_limits
from woz_app.motion import Keyframes, Zero
from woz_app.motion.quat import from_euler
from woz_app.session import ManualClock, file_sha256, load_session
from woz_app.session.metadata import ReadFile, SessionMetadata, read_files

REPO = Path(__file__).resolve().parents[2]
ADA = REPO / "characters" / "ada"
LISTENING = REPO / "tests" / "data" / "scenarios" / "listening.json"
RIGGED = REPO / "tests" / "data" / "gltf" / "RiggedSimple.glb"
WHEN = datetime(2026, 12, 17, 12, 0, 0)


# ------------------------------------------------------------------ exact ticks


@pytest.mark.parametrize(
    ("origin", "frames", "expected"),
    [
        # frames at 7 Hz-ish, irregular: every tick k/10 in (last, t], sampled at origin + k/10
        (
            2.0,
            [2.0, 2.13, 2.48, 2.5, 2.61],
            [
                [(0.0, 2.0)],
                [(0.1, 2.1)],
                [(0.2, 2.2), (0.3, 2.3), (0.4, 2.4)],
                [(0.5, 2.5)],
                [(0.6, 2.6)],
            ],
        ),
        # a stall of 0.35 s: the missed ticks come in order, each at its own time
        (0.0, [0.05, 0.4], [[(0.0, 0.0)], [(0.1, 0.1), (0.2, 0.2), (0.3, 0.3), (0.4, 0.4)]]),
        # a frame before the next tick: nothing; a clock that went back: nothing
        (1.0, [1.0, 1.05, 1.02], [[(0.0, 1.0)], [], []]),
    ],
)
def test_state_ticks_are_exact_and_each_comes_once(origin, frames, expected):
    ticks = StateTicks()
    assert ticks.due(5.0) == []  # no session
    ticks.start(origin)
    got = [ticks.due(t) for t in frames]
    assert [[s for s, _ in due] for due in got] == [[s for s, _ in due] for due in expected]
    for due, want in zip(got, expected, strict=True):
        for (_, tau), (_, tau_want) in zip(due, want, strict=True):
            assert tau == pytest.approx(tau_want, abs=1e-12)
    ticks.stop()
    assert ticks.due(100.0) == [] and not ticks.running


@given(
    origin=st.floats(0.0, 1e4),
    steps=st.lists(st.floats(0.001, 0.5), min_size=1, max_size=60),
)
def test_ticks_of_any_frame_rate_are_k_over_10_and_lie_between_their_frames(origin, steps):
    ticks = StateTicks()
    ticks.start(origin)
    t, previous = origin, -math.inf
    seen: list[float] = []
    for dt in steps:
        for s, tau in ticks.due(t):
            assert previous < tau <= t  # sampled in (previous frame, this frame]
            assert tau == pytest.approx(origin + s, abs=1e-9)
            seen.append(s)
        previous = t
        t += dt
    assert seen == [k / 10 for k in range(len(seen))]  # exact, none skipped or repeated
    assert len(seen) >= math.floor((previous - origin) * 10 - 1e-6) + 1


# ------------------------------------------------------------------ clip events


def _wave(duration: float = 0.5) -> Keyframes:
    q = from_euler((0.0, 0.0, 60.0))
    return Keyframes.from_keys(
        rotations={"rightUpperArm": [(0.0, q), (duration, q)]}, duration=duration, name="wave"
    )


def test_clip_events_say_start_loop_stop_and_end_with_their_times():
    log: list[tuple[str, dict, float | None]] = []
    layer = ClipLayer(Zero(), blend=0.1)
    player = ClipPlayer(layer, {"wave": _wave().clip}, log=lambda k, f, t: log.append((k, f, t)))
    t = 0.0
    layer.sample(t)
    player.play("wave")
    player.set_loop(True)
    player.set_loop(True)  # not a change: not logged
    for _ in range(20):
        t += 0.1
        layer.sample(t)
    assert player.playing == "wave"  # looping: it never ends by itself
    player.stop()
    player.stop()  # nothing plays: nothing logged
    player.set_loop(False)
    layer.sample(t + 0.05)
    player.play("wave")
    ended_at = None
    for _ in range(10):
        t += 0.1
        layer.sample(t)
        if ended_at is None and player.playing is None:
            ended_at = t
    assert [(k, f) for k, f, _ in log] == [
        ("clip_start", {"clip": "wave", "loop": False}),
        ("clip_loop", {"loop": True, "clip": "wave"}),
        ("clip_stop", {"clip": "wave"}),
        ("clip_loop", {"loop": False, "clip": None}),
        ("clip_start", {"clip": "wave", "loop": False}),
        ("clip_end", {"clip": "wave"}),
    ]
    assert [t for k, _, t in log if k != "clip_end"] == [None] * 5  # operator actions: now
    assert log[-1][2] == ended_at  # the end at the layer time it ended
    assert ended_at == pytest.approx(t - 0.4, abs=1e-9)  # 0.5 s clip from t+0.05 → +0.6


# ------------------------------------------------------------------ files and seed


def test_read_files_hash_each_file_once_with_its_first_role(tmp_path):
    a, b = tmp_path / "a.bin", tmp_path / "b.bin"
    a.write_bytes(b"one")
    b.write_bytes(b"two")
    files = read_files(
        [("model", a), ("clip", b), ("clip", a), ("clip", tmp_path / "gone.bin"), ("x", tmp_path)]
    )
    assert files == (
        ReadFile(str(a), file_sha256(a), "model"),
        ReadFile(str(b), file_sha256(b), "clip"),
    )
    meta = SessionMetadata(participant="P", seed=7, files=files).to_json(None)
    assert meta["files"] == [
        {"path": str(a), "sha256": file_sha256(a), "role": "model"},
        {"path": str(b), "sha256": file_sha256(b), "role": "clip"},
    ]
    for key in ("character", "utterances", "behaviour", "seed", "clock_epoch"):  # Contract
        assert key in meta


def test_a_character_whose_model_and_clips_live_outside_its_folder_lists_them(tmp_path):
    outside = tmp_path / "shared"
    outside.mkdir()
    model = outside / "figure.glb"
    shutil.copy(RIGGED, model)
    clip = outside / "wave.clip.json"
    shutil.copy(ADA / "clips" / "wave.clip.json", clip)
    folder = tmp_path / "char"
    folder.mkdir()
    (folder / "character.toml").write_text(
        'model = "../shared/figure.glb"\n[clips]\nwave = "../shared/wave.clip.json"\n'
    )
    with use_limits(replace(current_limits(), allow_outside_files=True)):
        character = load_character(folder)
    entries = character_files(folder, character)
    assert [(role, Path(p).resolve()) for role, p in entries] == [
        ("character", (folder / "character.toml").resolve()),
        ("model", model.resolve()),
        ("clip", clip.resolve()),
    ]
    clock = ManualClock()
    desk = DeskController(
        DeskConfig(sessions_dir=tmp_path / "sessions", seed=123, files=tuple(entries)),
        clock,
        lambda: WHEN,
    )
    session_folder = desk.start_session(SessionForm(participant="P1")).folder
    desk.stop_session()
    meta = json.loads((session_folder / "session.json").read_text())
    assert meta["seed"] == 123
    listed = {f["role"]: f for f in meta["files"]}
    assert listed["model"]["sha256"] == file_sha256(model)
    assert listed["clip"]["sha256"] == file_sha256(clip)
    assert Path(listed["model"]["path"]).resolve() == model.resolve()


# ------------------------------------------------------------------ woz-app simulate


@pytest.mark.audio
def test_a_simulated_session_logs_exact_ticks_blinks_smiles_the_seed_and_every_file(
    tmp_path, monkeypatch
):
    scenario = json.loads(LISTENING.read_text())
    scenario["parameters"] = [[0.0, "blink.rate_per_min", 40], [0.0, "smile.rate_per_min", 10]]
    scenario_file = tmp_path / "scenario.json"
    scenario_file.write_text(json.dumps(scenario))
    sampled: dict[float, dict] = {}
    original = ClipLayer.sample

    def spy(self, t):  # the top of the simulated tree: what was sampled at each time
        pose = original(self, t)
        sampled[t] = character_state(t, pose).fields
        return pose

    monkeypatch.setattr(ClipLayer, "sample", spy)
    result = simulate(
        SimulateOptions(scenario=scenario_file, seconds=8.0, out=tmp_path / "out"),
        wall_clock=lambda: WHEN,
    )
    loaded = load_session(result.folder)
    states = loaded.log.of_type("character_state")
    assert [s.t for s in states] == [k / 10 for k in range(81)]
    for state in states:  # each the pose sampled at its tick (the frame k·9/90 is the tick)
        near = [t for t in sampled if abs(t - state.t) <= 1e-9]
        assert near and state.fields == sampled[near[0]]

    blinks = loaded.log.of_type("blink")
    smiles = loaded.log.of_type("smile")
    assert len(blinks) >= 2 and smiles
    assert all(b.source.value == "auto" and {"double", "cause"} <= set(b.fields) for b in blinks)
    assert all(s.source.value == "auto" and s.fields["duration_s"] > 0 for s in smiles)

    meta = json.loads((result.folder / "session.json").read_text())
    assert meta["seed"] == 7  # the behaviour file's seed="7"
    roles = {}
    for entry in meta["files"]:
        assert entry["sha256"] == file_sha256(Path(entry["path"])), entry
        roles.setdefault(entry["role"], []).append(Path(entry["path"]))
    assert roles["scenario"] == [scenario_file]
    assert roles["model"] == [ADA / "ada.glb"] and roles["behaviour"] == [ADA / "behaviour.xml"]
    assert ADA / "clips" / "wave.clip.json" in roles["clip"]
    assert roles["utterances"] == [REPO / "utterances" / "demo" / "utterances.toml"]
    assert len(roles["utterance_audio"]) == len(roles["utterance_track"]) > 10


@pytest.mark.audio
def test_a_simulated_seed_drawn_or_given_is_the_one_recorded(tmp_path):
    behaviour = tmp_path / "behaviour.xml"
    text = (ADA / "behaviour.xml").read_text().replace('seed="7"', "", 1)
    behaviour.write_text(text.replace('src="clips/', f'src="{ADA}/clips/'))
    scenario = tmp_path / "s.json"
    scenario.write_text(json.dumps({"participant": {"path": [[0, 0, 1.6, 1.2]]}}))
    seeds = []
    with use_limits(replace(current_limits(), allow_outside_files=True)):
        for seed in (None, 99):
            result = simulate(
                SimulateOptions(
                    scenario, 0.2, tmp_path / f"out{seed}", seed=seed, behaviour=behaviour
                ),
                wall_clock=lambda: WHEN,
            )
            seeds.append(json.loads((result.folder / "session.json").read_text())["seed"])
    assert isinstance(seeds[0], int) and seeds[0] >= 0  # drawn from fresh entropy, recorded
    assert seeds[1] == 99
