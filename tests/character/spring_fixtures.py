"""Builders for spring bone tests: VRM files with hair chains, and a tiny rig in memory.

* :func:`read_glb` / :func:`write_glb`: a GLB's JSON and BIN chunks (12-byte header, JSON
  chunk padded with spaces, BIN chunk padded with zeros).
* :func:`add_chain`: append a straight chain of nodes below a node of a glTF JSON.
* :func:`vrm_with_springs`: a copy of a real VRM file with chains under its head and a spring
  section written by the caller.
* :func:`hair_rig`: a :class:`Character` of a body, a head and chains hanging from the head,
  built directly (no file), for the simulation tests.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from woz_app.character.model import Character
from woz_app.character.skeleton import Skeleton
from woz_app.character.spring_bones import (
    Collider,
    ColliderGroup,
    SpringBones,
    SpringChain,
    SpringJoint,
)

__all__ = ["add_chain", "hair_rig", "read_glb", "vrm_with_springs", "write_glb"]


def read_glb(path: Path) -> tuple[dict[str, Any], bytes]:
    """Return the JSON document and the BIN chunk (``b""`` if none) of a GLB file."""
    raw = path.read_bytes()
    n_json = struct.unpack_from("<I", raw, 12)[0]
    doc = json.loads(raw[20 : 20 + n_json])
    rest = raw[20 + n_json :]
    blob = b""
    if len(rest) >= 8:
        n_bin = struct.unpack_from("<I", rest, 0)[0]
        blob = rest[8 : 8 + n_bin]
    return doc, blob


def write_glb(path: Path, doc: dict[str, Any], blob: bytes) -> Path:
    """Write ``doc`` and ``blob`` as a GLB file; return ``path``."""
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob = blob + b"\0" * (-len(blob) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js
    if blob:
        body += struct.pack("<II", len(blob), 0x004E4942) + blob
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    return path


def add_chain(
    doc: dict[str, Any], parent: int, count: int, step: Sequence[float], name: str
) -> list[int]:
    """Append ``count`` nodes, each ``step`` (metres, parent frame) below the one before."""
    nodes = doc["nodes"]
    out: list[int] = []
    above = parent
    for i in range(count):
        index = len(nodes)
        nodes.append({"name": f"{name}_{i}", "translation": list(step)})
        nodes[above].setdefault("children", []).append(index)
        out.append(index)
        above = index
    return out


def vrm_with_springs(
    src: Path,
    dst: Path,
    spring_section: Callable[[dict[str, Any], list[list[int]], int], None],
    *,
    chains: int = 2,
    length: int = 4,
) -> Path:
    """Copy ``src`` to ``dst`` with ``chains`` chains of ``length`` nodes under the head.

    ``spring_section(doc, chain_nodes, head)`` writes the spring extension into ``doc``.
    """
    doc, blob = read_glb(src)
    ext = doc["extensions"]
    if "VRMC_vrm" in ext:
        head = ext["VRMC_vrm"]["humanoid"]["humanBones"]["head"]["node"]
    else:
        head = next(b["node"] for b in ext["VRM"]["humanoid"]["humanBones"] if b["bone"] == "head")
    made = [
        add_chain(doc, head, length, (0.03 * (c - (chains - 1) / 2), -0.04, -0.02), f"hair{c}")
        for c in range(chains)
    ]
    spring_section(doc, made, head)
    if "VRMC_vrm" in ext and "VRMC_springBone" in ext:
        doc.setdefault("extensionsUsed", []).append("VRMC_springBone")
    return write_glb(dst, doc, blob)


def hair_rig(
    *,
    chains: int = 3,
    joints: int = 5,
    bone: float = 0.05,
    direction: Sequence[float] = (1.0, 0.0, 0.0),
    stiffness: float = 1.0,
    drag: float = 0.4,
    gravity_power: float = 0.0,
    gravity_dir: Sequence[float] = (0.0, -1.0, 0.0),
    hit_radius: float = 0.0,
    colliders: Sequence[Collider] = (),
    center: bool = False,
) -> Character:
    """A body (node 0, at 1.5 m) with a head (node 1) and ``chains`` straight chains.

    Chain ``c`` is ``joints + 1`` nodes (the last one only a tail), each ``bone`` metres along
    ``direction`` turned by ``c · 30°`` about +Y; every chain collides with every collider
    (one group, on the nodes the colliders name).  ``center``: the chains' inertia is in the
    head's space.
    """
    names = ["body", "head"]
    parents = [-1, 0]
    trans: list[Sequence[float]] = [(0.0, 1.5, 0.0), (0.0, 0.1, 0.0)]
    spring_chains = []
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    for c in range(chains):
        a = np.radians(30.0 * c)
        rot = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
        step = rot @ d * bone
        nodes = []
        for j in range(joints + 1):
            nodes.append(len(names))
            names.append(f"hair{c}_{j}")
            parents.append(1 if j == 0 else nodes[-2])
            trans.append(tuple(step) if j else (0.0, 0.05, 0.0))
        spring_chains.append(
            SpringChain(
                f"hair{c}",
                tuple(
                    SpringJoint(
                        node=nodes[j],
                        tail=nodes[j + 1],
                        parent=j - 1,
                        stiffness=stiffness,
                        drag=drag,
                        gravity_power=gravity_power,
                        gravity_dir=(
                            float(gravity_dir[0]),
                            float(gravity_dir[1]),
                            float(gravity_dir[2]),
                        ),
                        hit_radius=hit_radius,
                    )
                    for j in range(joints)
                ),
                (0,) if colliders else (),
                1 if center else None,
            )
        )
    skeleton = Skeleton(names, parents, trans)
    springs = SpringBones(
        tuple(spring_chains),
        tuple(colliders),
        (ColliderGroup("all", tuple(range(len(colliders)))),) if colliders else (),
    )
    return Character(
        name="hair rig",
        path=None,
        format="gltf",
        skeleton=skeleton,
        skins=(),
        meshes=(),
        materials=(),
        spring_bones=springs,
        humanoid_source={"none": "none"},
    )
