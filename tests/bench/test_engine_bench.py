"""``woz-app bench engine``: output shape (no timing assertions)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from woz_app.bench.engine import REFERENCE, generate_clips, load_reference
from woz_app.cli import main


def test_json_last_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "engine", "--seconds", "1", "--crowd", "4", "--json"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    result = json.loads(last)
    for key in (
        "frame_ms_p50",
        "frame_ms_p99",
        "frame_ms_mean",
        "nodes",
        "joints",
        "morphs",
        "characters_per_core_at_90hz",
        "characters_per_core_measured",
        "interpreted_frame_cpu_ms_p50",
        "interpreted_frame_cpu_ms_p99",
        "samework_interpreted_us_p50",
        "samework_compiled_us_p50",
        "samework_batched_4_us_p50",
        "characters_per_core_at_90hz_batched",
    ):
        assert key in result
    assert result["plan_islands"] >= 5  # clips and their blends below the FSMs and choices
    assert result["joints"] >= 55 and result["morphs"] >= 25
    assert result["nodes"] >= 40
    assert result["frames"] == 90


def test_table_then_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "engine", "--seconds", "0.5", "--crowd", "0"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("frame_ms_p50")
    assert json.loads(lines[-1])["frames"] == 45


def test_unavailable_kind(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from woz_app.commands import bench

    monkeypatch.setattr(bench, "_module", lambda kind: None)
    assert main(["bench", "av", "--json"]) == 2
    assert "not available yet" in capsys.readouterr().err


def test_reference_behaviour_checks_and_is_deterministic(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    generate_clips(tmp_path)
    shutil.copy(REFERENCE, tmp_path / "behaviour.xml")
    assert main(["check", str(tmp_path / "behaviour.xml")]) == 0
    out = capsys.readouterr().out
    assert "inputs: eye_pitch, eye_yaw, participant_head, participant_speaking" in out
    a = load_reference(tmp_path / "a")
    b = load_reference(tmp_path / "b")
    for i in range(0, 300, 7):
        t = i / 90
        if i == 70:
            a.main.send("greeting", t)
            b.main.send("greeting", t)
        pa, pb = a.main.sample(t), b.main.sample(t)
        assert (pa.weights == pb.weights).all() and (pa.rotations == pb.rotations).all()


def test_reference_behaviour_does_what_it_says(tmp_path: Path) -> None:
    b = load_reference(tmp_path / "speaking")
    quiet = load_reference(tmp_path / "quiet")
    m = b.main
    visemes = [f"viseme_{v}" for v in ("aa", "PP", "E", "oh")]
    seen = {"visemes": 0.0, "arm": 0.0, "root_z": 0.0, "nod": 0.0}
    from woz_app.motion import quat

    for i in range(12 * 90):
        t = i / 90
        for motion in (m, quiet.main):
            if i == 90:
                motion.send("greeting", t)
            if i == 5 * 90:
                motion.send("step_forward", t)
            if i == int(6.5 * 90):
                motion.send("hold_distance", t)
        b.feed("participant_speaking", t, 1.0 if 8 <= t < 11 else 0.0)
        pose = m.sample(t)
        if 1.5 < t < 3.5:
            seen["visemes"] = max(seen["visemes"], max(pose.weight(v) for v in visemes))
            arm = float(quat.angle(pose.rotation("rightUpperArm"), quat.identity(1)[0]))
            seen["arm"] = max(seen["arm"], arm)
        seen["root_z"] = max(seen["root_z"], float(pose.root_position[2]))
        quiet_pose = quiet.main.sample(t)
        diff = float(quat.angle(pose.rotation("head"), quiet_pose.rotation("head")))
        if t < 8.0:
            assert diff < 1e-6  # identical until the participant speaks
        else:
            seen["nod"] = max(seen["nod"], diff)
    assert seen["visemes"] > 0.3  # lip sync plays during the utterance
    assert seen["arm"] > 0.1  # gestures move the arm (radians)
    assert seen["root_z"] > 0.2  # the proxemics step moved the character
    assert seen["nod"] > 0.08  # nods (about 10°) while the participant speaks
