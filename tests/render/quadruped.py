"""A synthetic quadruped .glb: a dog-like skeleton, a skinned box body and its own trot clip.

:func:`write_quadruped` writes, in metres with +Y up and the head towards +Z (the glTF
forward):

* 19 joints named ``Bone_000`` … (no humanoid names, and a shape the humanoid inference
  rejects): pelvis, a level spine to the chest, a raised neck and head, a tail and four legs
  of four joints each;
* one mesh of boxes around the bone segments (the body box pelvis→chest, one thin box per
  leg, neck and tail segment), each vertex rigidly skinned to the segment's first joint;
* an animation ``trot`` (1 s, linear): the four upper leg joints swing ±25° about X, the
  diagonal pairs in phase, so the clip visibly moves the legs.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

_JSON = 0x4E4F534A
_BIN = 0x004E4942

LEG_TOPS = ("front_left", "front_right", "hind_left", "hind_right")
CLIP = "trot"
HEIGHT_M = 0.9
"""Top of the head above the floor (the mesh's top: head joint plus its box)."""


def _skeleton() -> tuple[list[int], np.ndarray, dict[str, int]]:
    joints: list[tuple[int, tuple[float, float, float]]] = [(-1, (0.0, 0.6, 0.0))]  # pelvis
    legs: dict[str, int] = {}

    def chain(parent: int, points: list[tuple[float, float, float]]) -> int:
        first = -1
        for p in points:
            joints.append((parent, p))
            parent = len(joints) - 1
            first = parent if first < 0 else first
        return first

    chain(0, [(0.0, 0.62, 0.3), (0.0, 0.63, 0.6)])
    chest = 2
    chain(chest, [(0.0, 0.72, 0.72), (0.0, 0.8, 0.8), (0.0, 0.78, 0.95)])  # neck, head, nose
    chain(0, [(0.0, 0.62, -0.2), (0.0, 0.65, -0.4)])  # tail
    for side, x in (("left", 0.12), ("right", -0.12)):
        legs[f"hind_{side}"] = chain(0, [(x, 0.5, 0.0), (x, 0.3, -0.05), (x, 0.04, 0.0)])
        legs[f"front_{side}"] = chain(chest, [(x, 0.5, 0.6), (x, 0.3, 0.62), (x, 0.04, 0.6)])
    parents = [p for p, _ in joints]
    return parents, np.array([q for _, q in joints], dtype=np.float64), legs


def _box(a: np.ndarray, b: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the 8 corners and 12 triangles of an axis-aligned box around segment a–b."""
    lo = np.minimum(a, b) - half
    hi = np.maximum(a, b) + half
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
        ]
    )  # fmt: skip
    return corners, faces


def _pad(data: bytes) -> bytes:
    return data + b"\0" * (-len(data) % 4)


def write_quadruped(path: Path) -> Path:
    """Write the quadruped to ``path`` (a .glb); return ``path``."""
    parents, pos, legs = _skeleton()
    n = len(parents)
    verts: list[np.ndarray] = []
    tris: list[np.ndarray] = []
    joint_of: list[int] = []
    segments = [(0, 2, 0.12)]  # the body: pelvis to chest, thick
    segments += [(parents[j], j, 0.04) for j in range(n) if parents[j] > 0]
    segments += [(4, 5, 0.09)]  # the head
    for a, b, half in segments:
        corners, faces = _box(pos[a], pos[b], half)
        tris.append(faces + sum(len(v) for v in verts))
        verts.append(corners)
        joint_of += [a] * len(corners)
    positions = np.concatenate(verts).astype(np.float32)
    indices = np.concatenate(tris).astype(np.uint16).reshape(-1)
    joints = np.zeros((len(positions), 4), dtype=np.uint8)
    joints[:, 0] = joint_of
    weights = np.zeros((len(positions), 4), dtype=np.float32)
    weights[:, 0] = 1.0
    inverse_binds = np.stack([np.eye(4) for _ in range(n)])
    inverse_binds[:, :3, 3] = -pos
    ibm = inverse_binds.transpose(0, 2, 1).astype(np.float32)  # column-major
    times = np.linspace(0.0, 1.0, 9, dtype=np.float32)
    buffers: list[bytes] = []
    views: list[dict[str, int]] = []
    accessors: list[dict[str, object]] = []

    def add(data: np.ndarray, ctype: int, kind: str, target: int | None = None) -> int:
        raw = _pad(np.ascontiguousarray(data).tobytes())
        offset = sum(len(b) for b in buffers)
        buffers.append(raw)
        view: dict[str, int] = {"buffer": 0, "byteOffset": offset, "byteLength": data.nbytes}
        if target is not None:
            view["target"] = target
        views.append(view)
        acc: dict[str, object] = {
            "bufferView": len(views) - 1,
            "componentType": ctype,
            "count": len(data),
            "type": kind,
        }
        if kind == "VEC3" and ctype == 5126:
            acc["min"] = data.min(axis=0).tolist()
            acc["max"] = data.max(axis=0).tolist()
        if kind == "SCALAR" and ctype == 5126:
            acc["min"], acc["max"] = [float(data.min())], [float(data.max())]
        accessors.append(acc)
        return len(accessors) - 1

    a_pos = add(positions, 5126, "VEC3", 34962)
    a_idx = add(indices, 5123, "SCALAR", 34963)
    a_jnt = add(joints, 5121, "VEC4", 34962)
    a_wgt = add(weights, 5126, "VEC4", 34962)
    a_ibm = add(ibm.reshape(n, 16), 5126, "MAT4")
    a_time = add(times, 5126, "SCALAR")
    channels, samplers = [], []
    for name in LEG_TOPS:
        phase = 0.0 if name in ("front_left", "hind_right") else np.pi
        angle = np.radians(25.0) * np.sin(2 * np.pi * times + phase)
        quats = np.stack(
            [np.sin(angle / 2), np.zeros_like(angle), np.zeros_like(angle), np.cos(angle / 2)],
            axis=1,
        ).astype(np.float32)
        samplers.append({"input": a_time, "output": add(quats, 5126, "VEC4")})
        channels.append(
            {"sampler": len(samplers) - 1, "target": {"node": legs[name], "path": "rotation"}}
        )
    nodes: list[dict[str, object]] = []
    for j in range(n):
        local = pos[j] - (pos[parents[j]] if parents[j] >= 0 else 0.0)
        node: dict[str, object] = {"name": f"Bone_{j:03d}", "translation": local.tolist()}
        kids = [k for k in range(n) if parents[k] == j]
        if kids:
            node["children"] = kids
        nodes.append(node)
    nodes.append({"name": "quadruped", "mesh": 0, "skin": 0})
    doc = {
        "asset": {"version": "2.0", "generator": "tests/render/quadruped.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, n]}],
        "nodes": nodes,
        "meshes": [
            {
                "name": "quadruped",
                "primitives": [
                    {
                        "attributes": {"POSITION": a_pos, "JOINTS_0": a_jnt, "WEIGHTS_0": a_wgt},
                        "indices": a_idx,
                        "material": 0,
                    }
                ],
            }
        ],
        "materials": [
            {
                "name": "fur",
                "pbrMetallicRoughness": {
                    "baseColorFactor": [0.75, 0.55, 0.3, 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 0.8,
                },
            }
        ],
        "skins": [{"joints": list(range(n)), "inverseBindMatrices": a_ibm, "skeleton": 0}],
        "animations": [{"name": CLIP, "channels": channels, "samplers": samplers}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": sum(len(b) for b in buffers)}],
    }
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    blob = b"".join(buffers)
    body = struct.pack("<II", len(text), _JSON) + text + struct.pack("<II", len(blob), _BIN) + blob
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)
    return path


HUMANOID_BEHAVIOUR = """<?xml version="1.0" encoding="utf-8"?>
<!-- The automatic humanoid behaviours over the dog's own trot (no joint or morph named). -->
<Behaviour version="1" seed="3">
  <Add name="main">
    <Loop><Keyframes src="dog.glb#trot"/></Loop>
    <Posture name="posture">
      <Keyframes src="clips/posture_weight_left.clip.json"/>
    </Posture>
    <Nod name="nod"/>
    <Gaze name="gaze"/>
    <Blink name="blink"/>
    <Smile name="smile"/>
  </Add>
</Behaviour>
"""
"""A behaviour of humanoid automatic behaviours, for the "which behaviours are off" tests."""


def write_quadruped_folder(folder: Path, clips_from: Path) -> Path:
    """Write a character folder: the quadruped, :data:`HUMANOID_BEHAVIOUR` and a clips copy.

    ``clips_from``: a folder holding ``posture_weight_left.clip.json`` (the bundled Ada's
    ``clips``).  Returns ``folder``.
    """
    import shutil

    folder.mkdir(parents=True, exist_ok=True)
    write_quadruped(folder / "dog.glb")
    (folder / "clips").mkdir(exist_ok=True)
    shutil.copy(clips_from / "posture_weight_left.clip.json", folder / "clips")
    (folder / "behaviour.xml").write_text(HUMANOID_BEHAVIOUR)
    (folder / "character.toml").write_text(
        'name = "Dog"\nmodel = "dog.glb"\nbehaviour = "behaviour.xml"\n'
    )
    return folder
