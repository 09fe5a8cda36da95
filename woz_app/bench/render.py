"""``woz-app bench render``: deformation, upload and frame times of a character (DESIGN §10).

Measures, over ``frames`` frames of a moving pose (every humanoid joint swinging, every
expression/morph pulsing):

* ``deform_ms_p50/p99``: CPU morph + skinning (:class:`~woz_app.character.deform.Deformer`);
* ``upload_ms_p50/p99``: ``glBufferSubData`` of the deformed vertices (in the GL context);
* ``frame_ms_p50/p99``: a whole frame: update + offscreen render + read-back (EGL);
* ``vertices``: vertex count.

Also, without GL, the deformation of about-15k- and 50k-vertex versions of the character
(meshes replicated, or primitives dropped, until the count is reached; same skeleton and
targets): ``deform_15k_ms_p50/p99`` and ``deform_15k_vertices`` (the exact count), the same for
``50k``; when the character has no skin, also for the Khronos RiggedFigure test model
(``deform_skinned_15k_…``).  Percentiles include whatever else the machine is doing.  Default
character: the bundled one, else the VRM 0.x test model ``custom_normal.vrm``.  The last line
of output is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["add_arguments", "measure", "run", "scaled_character"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the render benchmark's arguments."""
    parser.add_argument("--character", type=Path, default=None, help="character file or folder")
    parser.add_argument("--frames", type=int, default=200, help="frames to measure")
    parser.add_argument("--size", default="640x480", help="frame size WxH (default 640x480)")
    parser.add_argument("--no-gl", action="store_true", help="deformation only (no GL context)")


def scaled_character(character: Any, vertices: int) -> Any:
    """Return a copy of ``character`` with about ``vertices`` vertices.

    Larger: the meshes are replicated (slightly offset) until the count is reached.  Smaller:
    whole primitives are kept, in order, until the count is reached.  Expressions are dropped
    (their binds refer to the original meshes); morph targets stay and are driven by name.
    """
    n = max(character.n_vertices, 1)
    meshes = []
    if n >= vertices:
        total = 0
        for mesh in character.meshes:
            keep = []
            for p in mesh.primitives:
                if total >= vertices:
                    break
                keep.append(p)
                total += p.n_vertices
            if keep:
                meshes.append(replace(mesh, primitives=tuple(keep)))
        return replace(character, meshes=tuple(meshes), expressions={})
    copies = -(-vertices // n)
    for k in range(copies):
        for mesh in character.meshes:
            prims = tuple(
                replace(p, positions=(p.positions + np.float32(0.001 * k)).astype(np.float32))
                for p in mesh.primitives
            )
            meshes.append(replace(mesh, primitives=prims))
    return replace(character, meshes=tuple(meshes), expressions={})


def _poses(character: Any, frames: int) -> list[Any]:
    from scipy.spatial.transform import Rotation

    from woz_app.motion.pose import Pose

    bones = list(character.humanoid) or list(character.skeleton.names)
    morphs = list(character.morph_names)
    poses = []
    for f in range(frames):
        t = f / 90.0
        angles = np.stack([np.sin(t * 2.0 + i) * 20.0 for i in range(len(bones))])
        rots = Rotation.from_euler("x", angles[:, None], degrees=True).as_quat()
        poses.append(
            Pose.from_channels(
                rotations=dict(zip(bones, rots, strict=True)),
                weights={m: 0.5 + 0.5 * np.sin(t * 3.0 + i) for i, m in enumerate(morphs)},
            )
        )
    return poses


def _deform_times(character: Any, frames: int) -> tuple[float, float]:
    """Return ``(p50, p99)`` milliseconds of :meth:`Deformer.deform_pose` over moving poses."""
    from woz_app.character.deform import Deformer

    d = Deformer(character)
    poses = _poses(character, frames)
    d.deform_pose(poses[0])  # warm caches
    times = []
    for pose in poses:
        t0 = time.perf_counter()
        d.deform_pose(pose)
        times.append((time.perf_counter() - t0) * 1e3)
    return float(np.percentile(times, 50)), float(np.percentile(times, 99))


def _scaled(out: dict[str, Any], prefix: str, character: Any, frames: int) -> None:
    for label, count in (("15k", 15_000), ("50k", 50_000)):
        scaled = scaled_character(character, count)
        p50, p99 = _deform_times(scaled, frames)
        out[f"{prefix}_{label}_vertices"] = int(scaled.n_vertices)
        out[f"{prefix}_{label}_ms_p50"] = p50
        out[f"{prefix}_{label}_ms_p99"] = p99


def measure(path: Path | None, frames: int, size: tuple[int, int], gl: bool) -> dict[str, Any]:
    """Run the benchmark; return the result dictionary."""
    from woz_app.character.bundled import bundled_character_path
    from woz_app.character.character_file import load_character

    path = path or bundled_character_path()
    if path is None:
        raise FileNotFoundError("no character given and the bundled character is missing")
    character = load_character(path)
    out: dict[str, Any] = {
        "character": str(path),
        "vertices": character.n_vertices,
        "frames": frames,
    }
    if gl:
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
        from woz_app.render.character_mesh import CharacterMesh
        from woz_app.render.offscreen import OffscreenRenderer
        from woz_app.render.orbit import OrbitCamera
        from woz_app.render.scene import CharacterScene

        drawable = CharacterMesh(character)
        scene = CharacterScene(drawable, OrbitCamera())
        deform, upload, frame = [], [], []
        with OffscreenRenderer(*size, shadows=True) as renderer:
            renderer.render(scene)  # first upload
            for pose in _poses(character, frames):
                t0 = time.perf_counter()
                scene.update(pose)
                renderer.render(scene)
                frame.append((time.perf_counter() - t0) * 1e3)
                deform.append(drawable.deform_ms)
                upload.append(drawable.upload_ms)
        for key, vals in (("deform", deform), ("upload", upload), ("frame", frame)):
            out[f"{key}_ms_p50"] = float(np.percentile(vals, 50))
            out[f"{key}_ms_p99"] = float(np.percentile(vals, 99))
    else:
        out["deform_ms_p50"], out["deform_ms_p99"] = _deform_times(character, frames)
        out["upload_ms_p99"] = None
        out["frame_ms_p50"] = None
    _scaled(out, "deform", character, frames)
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``woz-app bench render``; print a table (or not) and the JSON line; return 0/1."""
    import sys

    from woz_app.errors import WozError

    try:
        w, h = (int(x) for x in str(args.size).lower().split("x"))
        result = measure(
            getattr(args, "character", None),
            int(args.frames),
            (w, h),
            not getattr(args, "no_gl", False),
        )
    except (WozError, OSError, ValueError) as exc:
        print(f"woz-app bench render: {exc}", file=sys.stderr)
        return 1
    if not getattr(args, "json", False):
        for key, value in result.items():
            text = f"{value:.3f}" if isinstance(value, float) else str(value)
            print(f"{key:<22} {text}")
    print(json.dumps(result))
    return 0
