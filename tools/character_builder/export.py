"""Write the character as a VRM 1.0 binary glTF (``.glb`` with the ``VRMC_vrm`` extension).

Two skinned meshes share one skin: ``Body`` (clothes, hands, eyeballs; no morphs) and ``Face``
(skin of the head, lids, brows, teeth, mouth) whose morph targets are stored as sparse
accessors, named by ``mesh.extras.targetNames`` and bound 1:1 by VRM expressions.  Every joint
has an identity rest rotation (world-aligned frames, the VRM T-pose).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pygltflib as G

from tools.character_builder.assemble import Piece
from tools.character_builder.face import MORPHS
from tools.character_builder.materials import MATERIALS
from tools.character_builder.rig import BONES, PARENT, REST
from woz_app.motion.names import EXPRESSION_PRESETS

__all__ = ["CHARACTER_NAME", "to_glb"]

CHARACTER_NAME = "Ada"

GENERATOR = "woz-app tools.character_builder"
"""The tool's name as ``ada.glb`` records it (``asset.generator``, the VRM meta's copyright)."""
_FLOAT, _U8, _U16, _U32 = 5126, 5121, 5123, 5125


class _Buffer:
    def __init__(self, gltf: G.GLTF2) -> None:
        self.gltf = gltf
        self.data = bytearray()

    def view(self, raw: bytes, target: int | None = None) -> int:
        while len(self.data) % 4:
            self.data.append(0)
        self.gltf.bufferViews.append(
            G.BufferView(buffer=0, byteOffset=len(self.data), byteLength=len(raw), target=target)
        )
        self.data.extend(raw)
        return len(self.gltf.bufferViews) - 1

    def accessor(
        self,
        arr: np.ndarray,
        ctype: int,
        kind: str,
        target: int | None = None,
        minmax: bool = False,
        normalized: bool = False,
    ) -> int:
        raw = np.ascontiguousarray(arr).tobytes()
        bv = self.view(raw, target)
        acc = G.Accessor(
            bufferView=bv,
            componentType=ctype,
            count=int(arr.shape[0]),
            type=kind,
            normalized=True if normalized else None,
        )
        if minmax:
            acc.min = [float(v) for v in arr.min(axis=0)]
            acc.max = [float(v) for v in arr.max(axis=0)]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def sparse_vec3(self, delta: np.ndarray, tol: float) -> int:
        d = delta.astype(np.float32)
        idx = np.flatnonzero(np.abs(d).max(axis=1) > tol).astype(np.uint32)
        if idx.size == 0:
            idx = np.array([0], dtype=np.uint32)
        ib = self.view(idx.tobytes())
        vb = self.view(np.ascontiguousarray(d[idx]).tobytes())
        acc = G.Accessor(
            componentType=_FLOAT,
            count=int(d.shape[0]),
            type="VEC3",
            sparse=G.Sparse(
                count=int(idx.size),
                indices=G.AccessorSparseIndices(bufferView=ib, componentType=_U32),
                values=G.AccessorSparseValues(bufferView=vb),
            ),
        )
        acc.min = [float(v) for v in np.minimum(d.min(axis=0), 0.0)]
        acc.max = [float(v) for v in np.maximum(d.max(axis=0), 0.0)]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1


def _u16_weights(w: np.ndarray) -> np.ndarray:
    """Quantise weights to normalised uint16 whose rows sum exactly to 65535."""
    q = np.round(w * 65535.0).astype(np.int64)
    q[:, 0] += 65535 - q.sum(axis=1)
    return q.astype(np.uint16)


def _primitives(
    pieces: list[Piece], buf: _Buffer, mat_index: dict[str, int], morphs: bool
) -> list[G.Primitive]:
    out: list[G.Primitive] = []
    for piece in pieces:
        g = piece.geometry
        for k, mat in enumerate(piece.materials):
            faces = g.faces[piece.face_material == k]
            if faces.size == 0:
                continue
            used = np.unique(faces)
            remap = np.full(g.positions.shape[0], -1, dtype=np.int64)
            remap[used] = np.arange(used.size)
            tri = remap[faces]
            pos = g.positions[used].astype(np.float32)
            nor = g.normals[used]
            nor = (nor / np.linalg.norm(nor, axis=1, keepdims=True)).astype(np.float32)
            attrs = G.Attributes(
                POSITION=buf.accessor(pos, _FLOAT, "VEC3", 34962, minmax=True),
                NORMAL=buf.accessor(nor, _FLOAT, "VEC3", 34962),
                JOINTS_0=buf.accessor(piece.joints[used].astype(np.uint8), _U8, "VEC4", 34962),
                WEIGHTS_0=buf.accessor(
                    _u16_weights(piece.weights[used]), _U16, "VEC4", 34962, normalized=True
                ),
            )
            if piece.colors is not None:
                rgba = np.round(np.clip(piece.colors[k][used], 0.0, 1.0) * 255.0)
                rgba = rgba.astype(np.uint8)
                attrs.COLOR_0 = buf.accessor(rgba, _U8, "VEC4", 34962, normalized=True)
            if used.size < 65536:
                ind = buf.accessor(tri.astype(np.uint16).ravel(), _U16, "SCALAR", 34963)
            else:
                ind = buf.accessor(tri.astype(np.uint32).ravel(), _U32, "SCALAR", 34963)
            prim = G.Primitive(attributes=attrs, indices=ind, material=mat_index[mat])
            if morphs:
                prim.targets = [
                    {
                        "POSITION": buf.sparse_vec3(piece.morphs[m][0][used], 2e-5),
                        "NORMAL": buf.sparse_vec3(piece.morphs[m][1][used], 4e-3),
                    }
                    for m in MORPHS
                ]
            out.append(prim)
    return out


def _vrm(face_node: int, bone_nodes: dict[str, int]) -> dict[str, Any]:
    preset: dict[str, Any] = {}
    custom: dict[str, Any] = {}
    for i, name in enumerate(MORPHS):
        expr: dict[str, Any] = {
            "morphTargetBinds": [{"node": face_node, "index": i, "weight": 1.0}],
            "isBinary": False,
            "overrideBlink": "blend" if name in ("happy", "surprised", "angry") else "none",
            "overrideLookAt": "none",
            "overrideMouth": "none",
        }
        (preset if name in EXPRESSION_PRESETS else custom)[name] = expr
    return {
        "specVersion": "1.0",
        "meta": {
            "name": CHARACTER_NAME,
            "version": "1",
            "authors": ["woz_app contributors"],
            "copyrightInformation": f"Generated by {GENERATOR}",
            "licenseUrl": "https://opensource.org/licenses/MIT",
            "avatarPermission": "everyone",
            "commercialUsage": "corporation",
            "allowExcessivelyViolentUsage": False,
            "allowExcessivelySexualUsage": False,
            "allowPoliticalOrReligiousUsage": False,
            "allowAntisocialOrHateUsage": False,
            "creditNotation": "unnecessary",
            "allowRedistribution": True,
            "modification": "allowModificationRedistribution",
        },
        "humanoid": {"humanBones": {b: {"node": bone_nodes[b]} for b in BONES}},
        "expressions": {"preset": preset, "custom": custom},
        "lookAt": {
            "type": "bone",
            "offsetFromHeadBone": [
                0.0,
                float(REST["leftEye"][1] - REST["head"][1]),
                float(REST["leftEye"][2] - REST["head"][2]),
            ],
            # identity maps over the gaze's own eye limits (behaviour.xml <Gaze>: 30° / 20°)
            "rangeMapHorizontalInner": {"inputMaxValue": 30.0, "outputScale": 30.0},
            "rangeMapHorizontalOuter": {"inputMaxValue": 30.0, "outputScale": 30.0},
            "rangeMapVerticalDown": {"inputMaxValue": 20.0, "outputScale": 20.0},
            "rangeMapVerticalUp": {"inputMaxValue": 20.0, "outputScale": 20.0},
        },
    }


def to_glb(pieces: list[Piece]) -> bytes:
    """Return the character as VRM 1.0 GLB bytes (deterministic for the same pieces)."""
    gltf = G.GLTF2(asset=G.Asset(version="2.0", generator=GENERATOR))
    buf = _Buffer(gltf)
    names = list(MATERIALS)
    mat_index = {n: i for i, n in enumerate(names)}
    for n in names:
        m = MATERIALS[n]
        gltf.materials.append(
            G.Material(
                name=n,
                pbrMetallicRoughness=G.PbrMetallicRoughness(
                    baseColorFactor=list(m.color), metallicFactor=0.0, roughnessFactor=m.roughness
                ),
                doubleSided=n in ("brows", "mouth", "teeth"),
            )
        )
    # nodes: 0 = root, then the bones, then the two mesh nodes
    gltf.nodes.append(G.Node(name=CHARACTER_NAME, children=[]))
    bone_nodes: dict[str, int] = {}
    for b in BONES:
        par = PARENT[b]
        t = REST[b] - (REST[par] if par is not None else 0.0)
        bone_nodes[b] = len(gltf.nodes)
        gltf.nodes.append(G.Node(name=b, translation=[round(float(v), 6) for v in t], children=[]))
    for b in BONES:
        par = PARENT[b]
        if par is None:
            gltf.nodes[0].children.append(bone_nodes[b])
        else:
            gltf.nodes[bone_nodes[par]].children.append(bone_nodes[b])
    for n in gltf.nodes:
        if not n.children:
            n.children = []
    ibm = np.zeros((len(BONES), 4, 4), dtype=np.float32)
    for i, b in enumerate(BONES):
        # global rest = translation by REST (rounded as stored in the nodes)
        mat = np.eye(4)
        g = np.zeros(3)
        chain = []
        cur: str | None = b
        while cur is not None:
            chain.append(cur)
            cur = PARENT[cur]
        for c in chain:
            par = PARENT[c]
            g += np.round(REST[c] - (REST[par] if par is not None else 0.0), 6)
        mat[:3, 3] = -g
        ibm[i] = mat.T  # column-major
    ibm_acc = buf.accessor(ibm.reshape(len(BONES), 16), _FLOAT, "MAT4")
    gltf.skins.append(
        G.Skin(
            name="skeleton",
            joints=[bone_nodes[b] for b in BONES],
            inverseBindMatrices=ibm_acc,
            skeleton=bone_nodes["hips"],
        )
    )
    body = [p for p in pieces if p.mesh == "body"]
    facep = [p for p in pieces if p.mesh == "face"]
    gltf.meshes.append(G.Mesh(name="Body", primitives=_primitives(body, buf, mat_index, False)))
    gltf.meshes.append(
        G.Mesh(
            name="Face",
            primitives=_primitives(facep, buf, mat_index, True),
            weights=[0.0] * len(MORPHS),
            extras={"targetNames": list(MORPHS)},
        )
    )
    body_node = len(gltf.nodes)
    gltf.nodes.append(G.Node(name="Body", mesh=0, skin=0))
    face_node = len(gltf.nodes)
    gltf.nodes.append(G.Node(name="Face", mesh=1, skin=0))
    gltf.nodes[0].children += [body_node, face_node]
    for n in gltf.nodes:
        if n.children == []:
            n.children = None
    gltf.scenes.append(G.Scene(name=CHARACTER_NAME, nodes=[0]))
    gltf.scene = 0
    gltf.extensionsUsed = ["VRMC_vrm"]
    gltf.extensions = {"VRMC_vrm": _vrm(face_node, bone_nodes)}
    gltf.buffers.append(G.Buffer(byteLength=len(buf.data)))
    gltf.set_binary_blob(bytes(buf.data))
    return (
        bytes(gltf.save_to_bytes())
        if isinstance(gltf.save_to_bytes(), bytes)
        else b"".join(gltf.save_to_bytes())
    )
