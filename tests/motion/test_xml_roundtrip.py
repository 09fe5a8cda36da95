"""Saving a behaviour round-trips: load → save → load gives the same samples (same seed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.motion.helpers import assert_pose_close
from tests.motion.xml_samples import CATALOGUE, DESIGN_EXAMPLE
from woz_app.limits import Limits, use_limits
from woz_app.motion import (
    BehaviourError,
    ClipData,
    Track,
    load_behaviour,
    parse_behaviour,
    quat,
    save_clip_json,
)


def run(behaviour, seconds: float = 6.0, rate: float = 30.0):  # type: ignore[no-untyped-def]
    """Sample ``main`` with a fixed script of events and inputs."""
    m = behaviour.main
    poses = []
    for i in range(int(seconds * rate)):
        t = i / rate
        if i == 20:
            m.send("nod", t)
        if i == 50:
            m.send("lean", t)
            if "gaze_yaw" in behaviour.inputs:
                behaviour.feed("gaze_yaw", t, 12.0)
        if i == 120:
            m.send("straighten", t)
        poses.append(m.sample(t))
    return poses


@pytest.mark.parametrize("text", [DESIGN_EXAMPLE, CATALOGUE], ids=["design", "catalogue"])
def test_round_trip_same_samples(text: str, tmp_path: Path) -> None:
    first = parse_behaviour(text)
    path = tmp_path / "saved.xml"
    first.save(path)
    second = load_behaviour(path)
    assert second.definitions == first.definitions
    assert second.inputs == first.inputs
    assert second.seed == first.seed
    for a, b in zip(run(parse_behaviour(text)), run(second), strict=True):
        assert_pose_close(a, b, atol=1e-12)
    # saving again gives the same text (a fixed point)
    assert second.to_xml(tmp_path) == path.read_text()


def test_saved_file_carries_the_effective_seed(tmp_path: Path) -> None:
    b = parse_behaviour(DESIGN_EXAMPLE, seed=99)
    b.save(tmp_path / "s.xml")
    again = load_behaviour(tmp_path / "s.xml")
    assert again.seed == 99
    for t in np.arange(0.0, 20.0, 0.05):
        assert_pose_close(again.main.sample(float(t)), b.main.sample(float(t)), atol=1e-12)


def test_round_trip_keeps_text_of_values() -> None:
    text = CATALOGUE
    saved = parse_behaviour(text).to_xml()
    for fragment in (
        'duration="uniform(0.5, 1.5)"',
        'weight="$ramp"',
        'root="TRUE"',
        'euler="12 0 0"',
        "<weight>",
        'p="3"',
        'from="*"',
    ):
        assert fragment in saved


def test_save_rebases_clip_paths(tmp_path: Path) -> None:
    clip = ClipData(
        "c",
        rotations={"head": Track(np.array([0.0, 1.0]), quat.from_euler([[0, 0, 0], [20, 0, 0]]))},
    )
    (tmp_path / "char" / "clips").mkdir(parents=True)
    save_clip_json(clip, tmp_path / "char" / "clips" / "c.clip.json")
    src = tmp_path / "char" / "behaviour.xml"
    src.write_text(
        '<Behaviour version="1"><Keyframes name="main" src="clips/c.clip.json"/></Behaviour>'
    )
    b = load_behaviour(src)
    (tmp_path / "elsewhere").mkdir()
    out = tmp_path / "elsewhere" / "copy.xml"
    b.save(out)
    assert 'src="../char/clips/c.clip.json"' in out.read_text()
    # the clip is outside the copy's folder: refused by default, loaded when allowed
    with pytest.raises(BehaviourError, match="outside the behaviour's folder"):
        load_behaviour(out)
    with use_limits(Limits.from_text("allow_outside_files=1")):
        again = load_behaviour(out)
    assert_pose_close(again.main.sample(0.5), b.main.sample(0.5))
