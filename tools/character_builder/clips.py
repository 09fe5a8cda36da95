"""The bundled character's clip library, authored as data tables and written as woz clips.

Every clip holds the idle pose (:data:`BASE`: arms relaxed at the sides, fingers softly curled)
at its first and last key, so it blends with idle.  Joint keys are rotations *relative to
the rest T-pose* in world-aligned frames (``docs/conventions.md``); authored here as products
of axis rotations and written as quaternions.  Steps and turns compute the legs with inverse
kinematics so that a planted foot stays where it is.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation as R

from tools.character_builder.kinematics import forward, leg_ik, min_arc
from tools.character_builder.rig import REST

__all__ = ["BASE", "CLIPS", "base_rotations", "clip_documents"]


def rx(d: float) -> R:
    """Rotation about X by ``d`` degrees."""
    return R.from_euler("x", d, degrees=True)


def ry(d: float) -> R:
    """Rotation about Y by ``d`` degrees."""
    return R.from_euler("y", d, degrees=True)


def rz(d: float) -> R:
    """Rotation about Z by ``d`` degrees."""
    return R.from_euler("z", d, degrees=True)


def _arm(side: float, down: float, fwd: float, elbow: float, twist: float = 0.0) -> dict[str, R]:
    """Arm pose: ``down`` degrees below horizontal, ``fwd`` swung forward, elbow flexed."""
    nm = "left" if side > 0 else "right"
    upper = ry(-side * fwd) * rz(-side * down) * rx(side * twist)
    lower = ry(-side * elbow)
    return {f"{nm}UpperArm": upper, f"{nm}LowerArm": lower}


def _reach(
    side: float,
    upper: tuple[float, float, float],
    fore: tuple[float, float, float],
    twist: float = 0.0,
) -> dict[str, R]:
    """Arm pose from directions, in the side's frame ``(out, up, forward)``.

    ``upper`` and ``fore`` are where the upper arm and forearm point; ``twist`` (degrees)
    turns the forearm (and hand) about its own axis, + turning the palm inward/up.
    """
    nm = "left" if side > 0 else "right"
    rest = np.array([side, 0.0, 0.0])
    u = np.array([side * upper[0], upper[1], upper[2]])
    f = np.array([side * fore[0], fore[1], fore[2]])
    q_up = min_arc(rest, u)
    f_n = f / np.linalg.norm(f)
    w_lo = R.from_rotvec(-side * np.radians(twist) * f_n) * min_arc(q_up.apply(rest), f) * q_up
    return {f"{nm}UpperArm": q_up, f"{nm}LowerArm": q_up.inv() * w_lo}


def _fingers(side: float, curl: float) -> dict[str, R]:
    nm = "left" if side > 0 else "right"
    out: dict[str, R] = {}
    for f in ("Index", "Middle", "Ring", "Little"):
        extra = {"Index": 0.0, "Middle": 4.0, "Ring": 8.0, "Little": 12.0}[f]
        for seg, k in (("Proximal", 1.0), ("Intermediate", 1.2), ("Distal", 0.8)):
            out[f"{nm}{f}{seg}"] = rz(-side * (curl + extra) * k)
    out[f"{nm}ThumbProximal"] = ry(side * curl * 0.3)
    return out


def base_rotations() -> dict[str, R]:
    """Return the idle pose: arms at the sides, elbows and fingers relaxed."""
    out: dict[str, R] = {}
    for side in (1.0, -1.0):
        nm = "left" if side > 0 else "right"
        out |= _arm(side, 70.0, 6.0, 14.0, 0.0)
        out[f"{nm}Shoulder"] = rz(-side * 4.0)
        out[f"{nm}Hand"] = ry(-side * 4.0)
        out |= _fingers(side, 14.0)
    return out


BASE: dict[str, R] = base_rotations()

Keys = list[tuple[float, dict[str, R]]]


def _doc(
    name: str,
    keys: Keys,
    duration: float | None = None,
    morphs: Mapping[str, tuple[list[float], list[float]]] | None = None,
    root: list[tuple[float, list[float], float]] | None = None,
    interpolation: str = "cubic",
) -> dict[str, Any]:
    """Build a woz clip document; each key overrides BASE for the joints it names."""
    times = [t for t, _ in keys]
    joints = sorted(set(BASE) | {j for _, k in keys for j in k})
    jdoc: dict[str, Any] = {}
    for j in joints:
        qs: list[list[float]] = []
        for _, k in keys:
            q = k.get(j, BASE.get(j, R.identity())).as_quat()
            if qs and float(np.dot(qs[-1], q)) < 0:
                q = -q
            qs.append([round(float(v), 6) for v in q])
        if all(np.allclose(q, qs[0], atol=1e-7) for q in qs):
            jdoc[j] = {"times": [0.0], "quat": [qs[0]]}
        else:
            jdoc[j] = {"times": [round(t, 4) for t in times], "quat": qs}
    doc: dict[str, Any] = {
        "format": "woz-clip",
        "version": 1,
        "name": name,
        "duration": round(duration if duration is not None else times[-1], 4),
        "interpolation": interpolation,
        "joints": jdoc,
    }
    if morphs:
        doc["morphs"] = {m: {"times": t, "values": v} for m, (t, v) in morphs.items()}
    if root:
        doc["root"] = {
            "position": {
                "times": [round(t, 4) for t, _, _ in root],
                "values": [[round(float(x), 6) for x in p] for _, p, _ in root],
            },
            "rotation": {
                "times": [round(t, 4) for t, _, _ in root],
                "euler": [[0.0, round(h, 4), 0.0] for _, _, h in root],
            },
        }
    return doc


def _keys(times: list[float], poses: list[dict[str, R]]) -> Keys:
    return list(zip(times, poses, strict=True))


def _compose(*parts: dict[str, R]) -> dict[str, R]:
    out: dict[str, R] = {}
    for p in parts:
        for j, q in p.items():
            out[j] = out[j] * q if j in out else q
    return out


def _spine(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> dict[str, R]:
    """Distribute a trunk rotation over spine, chest and upperChest."""
    q = rx(x / 3.0) * ry(y / 3.0) * rz(z / 3.0)
    return {"spine": q, "chest": q, "upperChest": q}


# ----------------------------------------------------------------- simple gestures


def idle() -> dict[str, Any]:
    """Breathing (4 s cycles) with a slow weight shift, 8 s, loops seamlessly."""
    ts = np.linspace(0.0, 8.0, 17)
    keys: Keys = []
    root = []
    for t in ts:
        breathe = np.sin(2.0 * np.pi * t / 4.0)
        shift = np.sin(2.0 * np.pi * t / 8.0)
        dx = 0.008 * shift
        pose = _compose(
            {
                "chest": rx(-0.8 * breathe),
                "upperChest": rx(-0.6 * breathe),
                "neck": rx(0.5 * breathe),
                "head": rx(0.4 * breathe) * rz(0.6 * shift),
            },
            {"hips": rz(1.2 * shift)},
            {"spine": rz(-0.8 * shift)},
        )
        for side in (1.0, -1.0):
            nm = "left" if side > 0 else "right"
            arm = _arm(side, 70.0 + 0.8 * breathe * side * 0.0 - 0.6 * breathe, 6.0, 14.0)
            pose |= arm
            pose[f"{nm}Shoulder"] = rz(-side * (4.0 + 1.0 * breathe))
        keys.append((float(t), pose))
        root.append((float(t), [dx, 0.0, 0.0], 0.0))
    doc = _doc("idle", keys, root=root)
    return _plant_feet(doc, keys, root)


def _plant_feet(
    doc: dict[str, Any],
    keys: Keys,
    root: list[tuple[float, list[float], float]],
    feet: Callable[[float], dict[str, tuple[np.ndarray, float]]] | None = None,
) -> dict[str, Any]:
    """Solve the legs so the feet stay at ``feet(t)`` (world ankle position, yaw).

    Without ``feet``, both feet stay on the rest footprint.
    """
    leg_keys: dict[str, list[list[float]]] = {}
    for (t, pose), (_, rpos, head) in zip(keys, root, strict=True):
        rr = ry(head)
        fk = forward(pose, np.asarray(rpos), rr)
        for side in ("left", "right"):
            if feet is None:
                target, yaw = REST[f"{side}Foot"], 0.0
            else:
                target, yaw = feet(t)[side]
            hip_pos, _ = fk[f"{side}UpperLeg"]
            _, hips_rot = fk["hips"]
            knee_dir = ry(yaw).apply([0.0, 0.0, 1.0])
            sol = leg_ik(side, hip_pos, hips_rot, np.asarray(target), ry(yaw), knee_dir)
            for j, q in sol.items():
                qq = q.as_quat()
                prev = leg_keys.get(j)
                if prev and float(np.dot(prev[-1], qq)) < 0:
                    qq = -qq
                leg_keys.setdefault(j, []).append([round(float(v), 6) for v in qq])
    times = [round(t, 4) for t, _ in keys]
    for j, qs in leg_keys.items():
        doc["joints"][j] = {"times": times, "quat": qs}
    return doc


def nod(name: str, depth: float, count: int) -> dict[str, Any]:
    """Head nods: ``count`` dips of ``depth`` degrees."""
    keys: Keys = [(0.0, {})]
    t = 0.0
    for i in range(count):
        d = depth * (1.0 if i == 0 else 0.75)
        keys.append((t + 0.22, {"head": rx(d), "neck": rx(d * 0.3)}))
        keys.append((t + 0.45, {"head": rx(-d * 0.15), "neck": rx(0.0)}))
        t += 0.45
    keys.append((t + 0.25, {}))
    return _doc(name, keys)


def head_shake() -> dict[str, Any]:
    """Three side-to-side head turns."""
    amp = [0.0, 14.0, -14.0, 11.0, -8.0, 0.0]
    times = [0.0, 0.22, 0.5, 0.78, 1.04, 1.3]
    return _doc(
        "head_shake",
        [(t, {"head": ry(a), "neck": ry(a * 0.25)}) for t, a in zip(times, amp, strict=True)],
    )


def wave() -> dict[str, Any]:
    """Raise the right hand beside the head and wave three times."""

    def up(swing: float) -> dict[str, R]:
        return _reach(-1.0, (0.85, 0.35, 0.25), (swing, 1.0, 0.12), 80.0) | _fingers(-1.0, 3.0)

    keys: Keys = [(0.0, {}), (0.55, up(0.0))]
    t = 0.55
    for _ in range(3):
        keys.append((t + 0.18, up(0.35) | {"rightHand": rz(-8.0)}))
        keys.append((t + 0.36, up(-0.25) | {"rightHand": rz(8.0)}))
        t += 0.36
    keys.append((t + 0.2, up(0.0)))
    keys.append((t + 0.8, {}))
    return _doc("wave", keys)


def shrug() -> dict[str, Any]:
    """Shoulders up, forearms out, palms up; back."""
    s = _compose(
        {"leftShoulder": rz(12.0), "rightShoulder": rz(-12.0), "head": rz(5.0) * rx(-3.0)},
        _reach(1.0, (0.3, -1.0, 0.1), (0.75, -0.15, 0.65), 95.0),
        _reach(-1.0, (0.3, -1.0, 0.1), (0.75, -0.15, 0.65), 95.0),
    )
    return _doc(
        "shrug",
        [(0.0, {}), (0.45, s), (0.85, s), (1.4, {})],
        morphs={"browsUp": ([0.0, 0.45, 0.85, 1.4], [0.0, 0.6, 0.6, 0.0])},
    )


def point() -> dict[str, Any]:
    """Point forward with the right index finger."""
    arm = _reach(-1.0, (0.25, -0.25, 1.0), (0.12, 0.02, 1.0), 60.0)
    hand: dict[str, R] = {}
    for f in ("Middle", "Ring", "Little"):
        for seg, k in (("Proximal", 1.0), ("Intermediate", 1.1), ("Distal", 0.9)):
            hand[f"right{f}{seg}"] = rz(80.0 * k * 0.9)
    hand |= {
        "rightIndexProximal": rz(2.0),
        "rightIndexIntermediate": rz(2.0),
        "rightIndexDistal": rz(2.0),
        "rightThumbProximal": ry(-25.0),
    }
    p = arm | hand | {"head": ry(-6.0)}
    return _doc("point", [(0.0, {}), (0.55, p), (1.5, p), (2.1, {})])


def beat(name: str, side: float, amp: float, forward: float, count: int) -> dict[str, Any]:
    """Speech beat: the forearm(s) drop and rebound ``count`` times (``amp`` degrees)."""
    sides = (side,) if side != 0 else (1.0, -1.0)
    fz = np.radians(forward)

    def arm(s: float, drop: float) -> dict[str, R]:
        d = np.radians(drop)
        fore = (0.35 * np.cos(fz), -np.sin(d) - 0.15, np.cos(d))
        return _reach(s, (0.2, -1.0, 0.28), fore, 70.0)

    ready: dict[str, R] = {}
    for s in sides:
        ready |= arm(s, 0.0)
    keys: Keys = [(0.0, {}), (0.35, ready)]
    t = 0.35
    for _ in range(count):
        hit: dict[str, R] = {}
        for s in sides:
            hit |= arm(s, amp)
            hit[("left" if s > 0 else "right") + "Hand"] = rz(-s * amp * 0.6)
        keys.append((t + 0.16, hit))
        keys.append((t + 0.36, ready))
        t += 0.36
    keys.append((t + 0.45, {}))
    return _doc(name, keys)


def thinking() -> dict[str, Any]:
    """Right hand to the chin, the left forearm across the waist, head tilted."""
    p = _compose(
        _reach(-1.0, (0.05, -0.86, 0.5), (-0.45, 0.88, 0.14), 100.0),
        {"rightHand": rz(25.0), "head": rz(-6.0) * rx(4.0), "neck": rx(3.0)},
        _reach(1.0, (0.12, -1.0, 0.3), (-0.85, 0.05, 0.55), 30.0),
    )
    return _doc(
        "thinking",
        [(0.0, {}), (0.8, p), (3.2, p), (4.0, {})],
        morphs={"browsConcern": ([0.0, 0.8, 3.2, 4.0], [0.0, 0.5, 0.5, 0.0])},
    )


def posture(name: str, shift: float, extra: dict[str, R]) -> dict[str, Any]:
    """Move into a posture (1 s), hold it (3 s, small sway), and back to idle (1 s)."""
    ts = [0.0, 1.0, 2.5, 4.0, 5.0]
    amount = [0.0, 1.0, 1.0, 1.0, 0.0]
    keys: Keys = []
    root = []
    for t, a in zip(ts, amount, strict=True):
        pose = _compose(
            {"hips": rz(-5.0 * shift * a)}, _spine(z=4.0 * shift * a), {"head": rz(1.5 * shift * a)}
        )
        if a:
            pose |= extra
        keys.append((t, pose))
        root.append((t, [0.035 * shift * a, -0.004 * a, 0.0], 0.0))
    doc = _doc(name, keys, root=root)
    return _plant_feet(doc, keys, root)


# ----------------------------------------------------------------- steps and turns


def _smooth(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


def step(name: str, distance: float) -> dict[str, Any]:
    """One step forward (``distance`` > 0) or back: lead foot, then trailing foot."""
    dur = 1.5
    lead, trail = "left", "right"
    la, lb = 0.1, 0.6  # lead foot swing
    ta, tb = 0.75, 1.25  # trailing foot swing

    def feet(t: float) -> dict[str, tuple[np.ndarray, float]]:
        out = {}
        for side, (a, b) in ((lead, (la, lb)), (trail, (ta, tb))):
            u = _smooth((t - a) / (b - a))
            lift = 0.045 * np.sin(np.pi * min(max((t - a) / (b - a), 0.0), 1.0))
            p = REST[f"{side}Foot"] + np.array([0.0, lift, distance * u])
            out[side] = (p, 0.0)
        return out

    ts = np.round(np.linspace(0.0, dur, 46), 4)
    keys: Keys = []
    root = []
    for t in ts:
        z = distance * (0.5 * _smooth((t - 0.05) / 0.65) + 0.5 * _smooth((t - 0.7) / 0.65))
        spread = abs(feet(t)["left"][0][2] - feet(t)["right"][0][2])
        dip = -0.03 * min(spread / max(abs(distance), 1e-9), 1.0) ** 1.5
        sway = 0.012 * np.sin(np.pi * min(t / dur, 1.0))
        keys.append((float(t), {"spine": rx(2.0 * np.sign(distance) * np.sin(np.pi * t / dur))}))
        root.append((float(t), [-sway if t < 0.7 else sway * 0.5, dip, z], 0.0))
    doc = _doc(name, keys, root=root, interpolation="linear")
    doc["interpolation"] = "cubic"
    for j in doc["joints"].values():
        j["interpolation"] = "cubic"
    doc["root"]["position"]["interpolation"] = "linear"
    return _plant_feet(doc, keys, root, feet)


def turn(name: str, degrees: float) -> dict[str, Any]:
    """Turn on the spot by ``degrees`` (+ = left, towards +X) in two foot placements."""
    dur = 1.6
    first = "left" if degrees > 0 else "right"
    second = "right" if degrees > 0 else "left"
    win = {first: (0.1, 0.7), second: (0.8, 1.4)}

    def feet(t: float) -> dict[str, tuple[np.ndarray, float]]:
        out = {}
        for side, (a, b) in win.items():
            u = _smooth((t - a) / (b - a))
            lift = 0.035 * np.sin(np.pi * min(max((t - a) / (b - a), 0.0), 1.0))
            yaw = degrees * u
            p = ry(yaw).apply(REST[f"{side}Foot"]) + np.array([0.0, lift, 0.0])
            out[side] = (p, yaw)
        return out

    ts = np.round(np.linspace(0.0, dur, 49), 4)
    keys: Keys = []
    root = []
    for t in ts:
        h = degrees * _smooth((t - 0.05) / 1.4)
        keys.append((float(t), {"head": ry(0.15 * degrees * np.sin(np.pi * t / dur))}))
        root.append((float(t), [0.0, -0.006 * np.sin(np.pi * t / dur), 0.0], float(h)))
    doc = _doc(name, keys, root=root)
    return _plant_feet(doc, keys, root, feet)


def morph_clip(name: str, morph: str, times: list[float], values: list[float]) -> dict[str, Any]:
    """Return a clip of one morph (and the idle pose)."""
    return _doc(
        name,
        [(times[0], {}), (times[-1], {})],
        morphs={morph: (times, values)},
        interpolation="linear",
    )


CLIPS: dict[str, Callable[[], dict[str, Any]]] = {
    "idle": idle,
    "posture_weight_left": lambda: posture("posture_weight_left", 1.0, {}),
    "posture_weight_right": lambda: posture("posture_weight_right", -1.0, {}),
    "posture_hands_clasped": lambda: posture(
        "posture_hands_clasped",
        0.3,
        _compose(
            _reach(1.0, (0.1, -1.0, 0.3), (-0.6, -0.45, 0.7), 60.0),
            _reach(-1.0, (0.1, -1.0, 0.3), (-0.6, -0.45, 0.7), 60.0),
        ),
    ),
    "nod_small": lambda: nod("nod_small", 7.0, 1),
    "nod_big": lambda: nod("nod_big", 15.0, 2),
    "head_shake": head_shake,
    "wave": wave,
    "shrug": shrug,
    "point": point,
    "beat_right": lambda: beat("beat_right", -1.0, 14.0, 30.0, 2),
    "beat_left": lambda: beat("beat_left", 1.0, 14.0, 30.0, 2),
    "beat_both": lambda: beat("beat_both", 0.0, 12.0, 26.0, 3),
    "beat_open": lambda: beat("beat_open", -1.0, 22.0, 45.0, 1),
    "thinking": thinking,
    "step_forward": lambda: step("step_forward", 0.3),
    "step_back": lambda: step("step_back", -0.25),
    "turn_left": lambda: turn("turn_left", 45.0),
    "turn_right": lambda: turn("turn_right", -45.0),
    "blink": lambda: morph_clip("blink", "blink", [0.0, 0.07, 0.12, 0.25], [0, 1, 1, 0]),
    "smile": lambda: morph_clip("smile", "happy", [0.0, 0.5, 2.0, 2.6], [0, 0.8, 0.8, 0]),
}
"""Clip name → function returning its woz clip document."""


def clip_documents() -> dict[str, dict[str, Any]]:
    """Return every clip document by name."""
    return {n: f() for n, f in CLIPS.items()}
