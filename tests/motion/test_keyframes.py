from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings

from tests.motion.helpers import assert_unit, clips, euler, max_step, times_st
from woz_app.motion import (
    ClipData,
    ClipError,
    ClipLoaders,
    Interpolation,
    Keyframes,
    Track,
    quat,
)
from woz_app.motion.names import HUMANOID_BONES

# blink keys (linear):  t  0 ---- 0.08 ---------- 0.2 ....  (holds 0 after)
#                       w  0       1               0
BLINK = Keyframes.from_keys(
    weights={"blink": [(0.0, 0.0), (0.08, 1.0), (0.2, 0.0)]}, interpolation="linear"
)


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (-1.0, 0.0),  # before the start: first key holds
        (0.0, 0.0),
        (0.04, 0.5),
        (0.08, 1.0),  # exactly at a key
        (0.08 - 1e-7, 1.0 - 1e-7 / 0.08),
        (0.08 + 1e-7, 1.0 - 1e-7 / 0.12),
        (0.14, 0.5),
        (0.2, 0.0),
        (5.0, 0.0),  # past the end: last key holds
    ],
)
def test_linear_weight_table(t: float, expected: float) -> None:
    assert BLINK(t).weight("blink") == pytest.approx(expected, abs=1e-9)
    assert BLINK(t).morphs == {"blink"}
    assert BLINK(t).joints == frozenset()


def test_duration_is_last_key_or_given() -> None:
    assert BLINK.duration == pytest.approx(0.2)
    k = Keyframes.from_keys(weights={"blink": [(0, 0), (1, 1)]}, duration=3.0)
    assert k.duration == 3.0


STEP = Keyframes.from_keys(
    weights={"aa": [(0.0, 0.1), (0.5, 0.7), (1.0, 0.3)]}, interpolation="step"
)


@pytest.mark.parametrize(
    ("t", "expected"),
    [(-1, 0.1), (0, 0.1), (0.5 - 1e-7, 0.1), (0.5, 0.7), (0.99, 0.7), (1.0, 0.3), (9, 0.3)],
)
def test_step_table(t: float, expected: float) -> None:
    assert STEP(t).weight("aa") == pytest.approx(expected)


HEAD = Keyframes.from_keys(
    rotations={"head": [(0.0, euler(0)), (0.5, euler(20)), (1.0, euler(0)), (1.5, euler(-10))]}
)


@pytest.mark.parametrize(("t", "deg"), [(-1, 0), (0, 0), (0.5, 20), (1.0, 0), (1.5, -10), (3, -10)])
def test_cubic_passes_through_keys(t: float, deg: float) -> None:
    q = HEAD(t).rotation("head")
    assert quat.to_euler(q)[0] == pytest.approx(deg, abs=1e-7)


def test_cubic_is_c1_at_keys() -> None:
    h = 1e-6
    for key in (0.5, 1.0):
        before = quat.log(
            quat.mul(HEAD(key).rotation("head"), quat.conj(HEAD(key - h).rotation("head")))
        )
        after = quat.log(
            quat.mul(HEAD(key + h).rotation("head"), quat.conj(HEAD(key).rotation("head")))
        )
        np.testing.assert_allclose(before / h, after / h, atol=1e-3)


def test_cubic_eases_at_clip_ends() -> None:
    h = 1e-4
    v0 = quat.angle(HEAD(h).rotation("head"), HEAD(0).rotation("head")) / h
    assert v0 < 1e-2


def test_linear_rotation_is_slerp() -> None:
    k = Keyframes.from_keys(
        rotations={"head": [(0, euler(0)), (1, euler(90))]}, interpolation="linear"
    )
    for w in (0.1, 0.25, 0.5, 0.9):
        assert np.degrees(quat.angle(k(w).rotation("head"), euler(0))) == pytest.approx(90 * w)


def test_rotation_keys_in_opposite_hemispheres_take_short_way() -> None:
    k = Keyframes.from_keys(
        rotations={"head": [(0, euler(10)), (1, -euler(30))]}, interpolation="linear"
    )
    assert quat.to_euler(k(0.5).rotation("head"))[0] == pytest.approx(20)
    c = Keyframes.from_keys(rotations={"head": [(0, euler(10)), (1, -euler(30))]})
    assert quat.to_euler(c(0.5).rotation("head"))[0] == pytest.approx(20)


def test_root_channels() -> None:
    k = Keyframes.from_keys(
        root_position=[(0, [0, 0, 0]), (2, [0, 0, 1])],
        root_rotation=[(0, euler(0, 0)), (2, euler(0, 90))],
        interpolation="linear",
    )
    p = k(1.0)
    assert p.has_root_position and p.has_root_rotation
    np.testing.assert_allclose(p.root_position, [0, 0, 0.5])
    assert quat.to_euler(p.root_rotation)[1] == pytest.approx(45)
    assert not BLINK(0.1).has_root


def test_explicit_hermite_tangents_are_used() -> None:
    # one segment 0 → 1 with out-tangent 0 and in-tangent 0: smoothstep; with slope 1: linear
    flat = Track(
        np.array([0.0, 1.0]),
        np.array([0.0, 1.0]),
        Interpolation.CUBIC,
        np.zeros((2, 1)),
        np.zeros((2, 1)),
    )
    slope = Track(
        np.array([0.0, 1.0]),
        np.array([0.0, 1.0]),
        Interpolation.CUBIC,
        np.ones((2, 1)),
        np.ones((2, 1)),
    )
    k = Keyframes(ClipData("t", weights={"aa": flat, "oh": slope}))
    assert k(0.25).weight("aa") == pytest.approx(0.25 * 0.25 * (3 - 0.5))
    assert k(0.25).weight("oh") == pytest.approx(0.25)


def test_interpolation_override() -> None:
    k = Keyframes(BLINK.clip, interpolation="step")
    assert k(0.07).weight("blink") == 0.0


def test_single_key_track_is_constant() -> None:
    k = Keyframes.from_keys(rotations={"head": [(0.3, euler(15))]}, weights={"aa": [(0.0, 0.4)]})
    for t in (-1, 0, 0.3, 7):
        assert quat.to_euler(k(t).rotation("head"))[0] == pytest.approx(15)
        assert k(t).weight("aa") == pytest.approx(0.4)


def test_tracks_with_different_times_match_separate_clips() -> None:
    rng = np.random.default_rng(3)
    tracks = {}
    for j in HUMANOID_BONES[:12]:
        times = np.sort(rng.uniform(0, 3, size=rng.integers(2, 9)))
        times = np.unique(times)
        tracks[j] = Track(times, quat.exp(rng.normal(scale=0.4, size=(len(times), 3))))
    together = Keyframes(ClipData("all", tracks))
    for t in np.linspace(-0.5, 3.5, 41):
        p = together(float(t))
        for j, tr in tracks.items():
            alone = Keyframes(ClipData(j, {j: tr}))(float(t)).rotation(j)
            assert 1 - abs(np.dot(p.rotation(j), alone)) < 1e-12


def test_random_access_any_order() -> None:
    ts = np.linspace(-1, 2, 50)
    forward = [HEAD(float(t)).rotation("head") for t in ts]
    backward = [HEAD(float(t)).rotation("head") for t in ts[::-1]][::-1]
    np.testing.assert_array_equal(forward, backward)
    assert HEAD.random_access


@settings(max_examples=40, deadline=None)
@given(clips(), times_st)
def test_unit_quaternions_everywhere(k: Keyframes, t: float) -> None:
    assert_unit(k(t))


@settings(max_examples=25, deadline=None)
@given(clips())
def test_cubic_and_linear_clips_are_continuous(k: Keyframes) -> None:
    if any(tr.interpolation is Interpolation.STEP for tr in k.clip.tracks()):
        return
    rot, w, pos = max_step(k, np.linspace(-0.1, k.duration + 0.1, 4000))
    assert rot < 0.05 and w < 0.05 and pos < 0.05


def test_from_keys_errors() -> None:
    with pytest.raises(ClipError, match="same time"):
        Keyframes.from_keys(weights={"aa": [(0, 0), (0, 1)]})
    with pytest.raises(ClipError, match="4 number"):
        Keyframes.from_keys(rotations={"head": [(0, [1, 2, 3])]})
    with pytest.raises(ClipError, match="zero quaternion"):
        Keyframes.from_keys(rotations={"head": [(0, [0, 0, 0, 0])]})
    with pytest.raises(ClipError, match="interpolation"):
        Keyframes.from_keys(weights={"aa": [(0, 0)]}, interpolation="bezier")


def test_from_file_json_and_plugged_loaders(tmp_path: Path) -> None:
    doc = {
        "format": "woz-clip",
        "version": 1,
        "interpolation": "linear",
        "morphs": {"blink": {"times": [0, 0.1, 0.2], "values": [0, 1, 0]}},
    }
    (tmp_path / "blink.clip.json").write_text(json.dumps(doc))
    k = Keyframes.from_file("blink.clip.json", base_dir=tmp_path)
    assert k.name == "blink"
    assert k(0.05).weight("blink") == pytest.approx(0.5)

    calls: list[tuple[Path, str | None]] = []

    def fake_glb(path: Path, fragment: str | None) -> ClipData:
        calls.append((path, fragment))
        return BLINK.clip

    loaders = ClipLoaders({".glb": fake_glb})
    a = Keyframes.from_file(tmp_path / "char.GLB#wave", loaders=loaders)
    b = Keyframes.from_file(tmp_path / "char.GLB#wave", loaders=loaders)
    assert calls == [(tmp_path / "char.GLB", "wave")]  # cached: read once
    assert a(0.08).weight("blink") == b(0.08).weight("blink") == 1.0
    with pytest.raises(ClipError, match="no clip loader"):
        Keyframes.from_file(tmp_path / "x.bvh")
    with pytest.raises(ClipError, match="cannot read"):
        Keyframes.from_file(tmp_path / "missing.clip.json")


def test_layout_extends_with_custom_names() -> None:
    k = Keyframes.from_keys(weights={"myCustomMorph": [(0, 0.5)]})
    assert "myCustomMorph" in k.layout.morph_index
    assert k(0).weight("myCustomMorph") == 0.5


def test_mixed_time_groups_match_separate_clips() -> None:
    """Shared and distinct key times, every channel kind and interpolation, in one clip."""
    rng = np.random.default_rng(8)
    common = np.linspace(0, 2, 7)
    rotations, weights = {}, {}
    for k, j in enumerate(HUMANOID_BONES[:10]):
        times = common if k % 2 else np.unique(np.sort(rng.uniform(0, 2, size=5)))
        interp = [Interpolation.CUBIC, Interpolation.LINEAR, Interpolation.STEP][k % 3]
        rotations[j] = Track(times, quat.exp(rng.normal(scale=0.5, size=(len(times), 3))), interp)
    for k, m in enumerate(["aa", "oh", "blink", "happy", "sad"]):
        times = common if k % 2 else np.unique(np.sort(rng.uniform(0, 2, size=4)))
        weights[m] = Track(times, rng.random(len(times)))
    root_p = Track(np.array([0.0, 0.7, 1.9]), rng.normal(size=(3, 3)))
    root_r = Track(common, quat.exp(rng.normal(scale=0.3, size=(7, 3))), Interpolation.LINEAR)
    clip = ClipData("mixed", rotations, weights, root_p, root_r)
    together = Keyframes(clip)
    assert together._sampler.n_groups >= 3
    for t in np.linspace(-0.3, 2.3, 27):
        p = together(float(t))
        for j, tr in rotations.items():
            alone = Keyframes(ClipData(j, {j: tr}))(float(t)).rotation(j)
            assert 1 - abs(np.dot(p.rotation(j), alone)) < 1e-12, j
        for m, tr in weights.items():
            assert p.weight(m) == pytest.approx(
                Keyframes(ClipData(m, weights={m: tr}))(t).weight(m)
            )
        rp = Keyframes(ClipData("p", root_position=root_p))(float(t)).root_position
        rr = Keyframes(ClipData("r", root_rotation=root_r))(float(t)).root_rotation
        np.testing.assert_allclose(p.root_position, rp, atol=1e-12)
        assert 1 - abs(np.dot(p.root_rotation, rr)) < 1e-12
