"""Shared helpers for the motion tests: pose comparison, strategies and small clips."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np
from hypothesis import strategies as st

from woz_app.motion import ChannelLayout, Keyframes, Motion, Pose, quat

LAYOUT = ChannelLayout.standard()


def assert_pose_close(
    actual: Pose, expected: Pose, *, atol: float = 1e-9, channels: bool = True
) -> None:
    """Assert that two poses are equal up to ``atol`` (rotations up to sign).

    With ``channels`` the defined channel sets must match too.
    """
    __tracebackhide__ = True
    if channels:
        assert actual.joints == expected.joints, (
            f"joints differ: {sorted(actual.joints ^ expected.joints)}"
        )
        assert actual.morphs == expected.morphs, (
            f"morphs differ: {sorted(actual.morphs ^ expected.morphs)}"
        )
        assert actual.has_root_position == expected.has_root_position, "root position presence"
        assert actual.has_root_rotation == expected.has_root_rotation, "root rotation presence"
    for j in actual.joints | expected.joints:
        a, e = actual.rotation(j), expected.rotation(j)
        err = 1.0 - abs(float(np.dot(a, e)))
        assert err <= atol, f"joint {j}: {a.tolist()} != {e.tolist()} (1-|dot|={err:.3g})"
    for m in actual.morphs | expected.morphs:
        a_w, e_w = actual.weight(m), expected.weight(m)
        assert abs(a_w - e_w) <= atol, f"morph {m}: {a_w} != {e_w}"
    np.testing.assert_allclose(actual.root_position, expected.root_position, atol=atol)
    err = 1.0 - abs(float(np.dot(actual.root_rotation, expected.root_rotation)))
    assert err <= atol, f"root rotation: {actual.root_rotation} != {expected.root_rotation}"


def assert_unit(pose: Pose, atol: float = 1e-9) -> None:
    """Assert that every rotation of ``pose`` is a unit quaternion."""
    __tracebackhide__ = True
    norms = np.linalg.norm(pose.rotations, axis=1)
    assert np.all(np.abs(norms - 1.0) <= atol), f"non-unit rotations: {norms}"
    assert abs(float(np.linalg.norm(pose.root_rotation)) - 1.0) <= atol


def max_step(
    motion: Motion | Callable[[float], Pose], times: Iterable[float]
) -> tuple[float, float, float]:
    """Largest change between consecutive samples: (rotation angle rad, weight, position m)."""
    prev: Pose | None = None
    worst = [0.0, 0.0, 0.0]
    for t in times:
        p = motion(t)
        if prev is not None:
            ang = quat.angle(p.rotations, prev.rotations)
            worst[0] = max(worst[0], float(ang.max()) if ang.size else 0.0)
            if p.weights.size:
                worst[1] = max(worst[1], float(np.abs(p.weights - prev.weights).max()))
            worst[2] = max(worst[2], float(np.linalg.norm(p.root_position - prev.root_position)))
            rr = float(quat.angle(p.root_rotation, prev.root_rotation))
            worst[0] = max(worst[0], rr)
        prev = p
    return worst[0], worst[1], worst[2]


def euler(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    """Quaternion from intrinsic XYZ degrees."""
    return quat.from_euler([x, y, z])


def nod(name: str = "nod", amp: float = 10.0, dur: float = 1.0) -> Keyframes:
    """A head nod: 0 → amp° → 0 about X over ``dur`` s, with a blink and a root step."""
    return Keyframes.from_keys(
        rotations={
            "head": [(0.0, euler(0)), (dur / 2, euler(amp)), (dur, euler(0))],
            "neck": [(0.0, euler(0, 5)), (dur, euler(0, -5))],
        },
        weights={"blink": [(0.0, 0.0), (dur / 2, 1.0), (dur, 0.0)]},
        root_position=[(0.0, [0.0, 0.0, 0.0]), (dur, [0.0, 0.0, 0.2])],
        name=name,
    )


def sway(name: str = "sway", dur: float = 2.0) -> Keyframes:
    """A slow spine sway with a smile weight, keyed differently from :func:`nod`."""
    return Keyframes.from_keys(
        rotations={
            "spine": [(0.0, euler(0, 0, -4)), (dur / 2, euler(0, 0, 4)), (dur, euler(0, 0, -4))],
            "head": [(0.0, euler(-3)), (dur, euler(3))],
        },
        weights={"happy": [(0.0, 0.2), (dur, 0.6)]},
        root_rotation=[(0.0, euler(0, 0)), (dur, euler(0, 20))],
        name=name,
    )


# ---------------------------------------------------------------------- hypothesis


@st.composite
def unit_quats(draw: st.DrawFn) -> np.ndarray:
    """A random unit quaternion."""
    v = np.array(draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    if np.linalg.norm(v) < 1e-3:
        v = np.array([0.0, 0.0, 0.0, 1.0])
    return v / np.linalg.norm(v)


@st.composite
def clips(draw: st.DrawFn, max_keys: int = 5) -> Keyframes:
    """A small random clip over a few joints and morphs with random interpolation."""
    joints = draw(
        st.lists(
            st.sampled_from(["head", "neck", "spine", "leftHand"]),
            min_size=1,
            max_size=3,
            unique=True,
        )
    )
    morphs = draw(st.lists(st.sampled_from(["blink", "happy", "aa"]), max_size=2, unique=True))
    interp = draw(st.sampled_from(["cubic", "linear", "step"]))

    def times() -> list[float]:
        n = draw(st.integers(1, max_keys))
        gaps = draw(st.lists(st.floats(0.05, 0.8), min_size=n, max_size=n))
        return np.cumsum([0.0, *gaps[:-1]]).tolist()

    rotations = {}
    for j in joints:
        ts = times()
        rotations[j] = [
            (t, quat.from_euler(draw(st.lists(st.floats(-60, 60), min_size=3, max_size=3))))
            for t in ts
        ]
    weights = {m: [(t, draw(st.floats(0, 1))) for t in times()] for m in morphs}
    root = [(t, draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))) for t in times()]
    return Keyframes.from_keys(
        rotations=rotations, weights=weights, root_position=root, interpolation=interp
    )


times_st = st.floats(-0.5, 4.0, allow_nan=False)
