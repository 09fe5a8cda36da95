"""Keyframe data independent of its source: :class:`Track`, :class:`ClipData`, clip JSON.

Loaders (woz clip JSON, BVH, glTF/VRMA animations) produce :class:`ClipData`; the
:class:`~woz_app.motion.keyframes.Keyframes` motion plays it.  Rotations are rest-relative and
expressed in each joint's world-aligned rest frame (``docs/conventions.md``), root positions are
metres in scene space, morph weights are plain floats.

The woz clip JSON format (``*.clip.json``, version 1)::

    {
      "format": "woz-clip", "version": 1,
      "name": "nod_small",                 # optional; defaults to the file stem
      "duration": 1.2,                     # optional; defaults to the last key time
      "interpolation": "cubic",            # default for every track: cubic | linear | step
      "joints": {
        "head": {"times": [0, 0.3, 0.6], "euler": [[0,0,0], [8,0,0], [0,0,0]]},
        "neck": {"times": [0, 0.6], "quat": [[0,0,0,1], [0,0,0,1]], "interpolation": "linear"}
      },
      "morphs": {"blink": {"times": [0, 0.08, 0.2], "values": [0, 1, 0]}},
      "root": {
        "position": {"times": [0, 1], "values": [[0,0,0], [0,0,0.3]]},
        "rotation": {"times": [0, 1], "euler": [[0,0,0], [0,30,0]]}
      }
    }

``euler`` angles are degrees, intrinsic XYZ (as in the behaviour XML); ``quat`` is
``(x, y, z, w)``.  Times are seconds, non-negative and strictly increasing per track.
"""

from __future__ import annotations

import enum
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from woz_app.motion.errors import ClipError
from woz_app.motion.pose import FloatArray

__all__ = [
    "ClipData",
    "Interpolation",
    "Track",
    "load_clip_json",
    "save_clip_json",
]


class Interpolation(enum.Enum):
    """How a track is evaluated between keys.

    ``CUBIC`` passes through the keys with C1 continuity (Catmull-Rom style tangents, or the
    explicit tangents a :class:`Track` carries, e.g. from a glTF CUBICSPLINE sampler); rotations
    stay unit quaternions.  ``LINEAR`` is lerp (slerp on the shortest arc for rotations).
    ``STEP`` holds each key until the next.
    """

    CUBIC = "cubic"
    LINEAR = "linear"
    STEP = "step"

    @classmethod
    def parse(cls, text: str) -> Interpolation:
        """Parse a name case-insensitively (``cubicspline`` is accepted as ``cubic``)."""
        key = text.strip().lower()
        if key == "cubicspline":
            key = "cubic"
        try:
            return cls(key)
        except ValueError:
            raise ClipError(
                f"unknown interpolation '{text}': expected cubic, linear or step"
            ) from None


@dataclass(frozen=True, eq=False)
class Track:
    """Keys of one channel.

    Attributes
    ----------
    times
        ``(n,)`` seconds, non-negative, strictly increasing, ``n >= 1``.
    values
        ``(n, k)``: ``k = 4`` unit quaternions for rotations, ``k = 3`` for positions,
        ``k = 1`` for morph weights.
    interpolation
        How to evaluate between keys.
    in_tangents, out_tangents
        Optional ``(n, k)`` explicit Hermite tangents (value units per second), used with
        ``CUBIC`` only; glTF CUBICSPLINE samplers supply them.  ``None`` means automatic.
    """

    times: FloatArray
    values: FloatArray
    interpolation: Interpolation = Interpolation.CUBIC
    in_tangents: FloatArray | None = None
    out_tangents: FloatArray | None = None

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=np.float64).reshape(-1)
        values = np.asarray(self.values, dtype=np.float64)
        if values.ndim == 1:
            values = values.reshape(-1, 1)
        if times.size == 0:
            raise ClipError("a track needs at least one key")
        if values.shape[0] != times.size:
            raise ClipError(f"a track has {times.size} times but {values.shape[0]} values")
        if not np.all(np.isfinite(times)) or not np.all(np.isfinite(values)):
            raise ClipError("a track contains NaN or infinite numbers")
        if times[0] < 0 or np.any(np.diff(times) <= 0):
            raise ClipError("track times must be non-negative and strictly increasing")
        if values.shape[1] == 4:
            norms = np.linalg.norm(values, axis=1)
            if np.any(norms < 1e-9):
                raise ClipError("a rotation key is a zero quaternion")
            values = values / norms[:, None]
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)
        for name in ("in_tangents", "out_tangents"):
            tan = getattr(self, name)
            if tan is not None:
                tan = np.asarray(tan, dtype=np.float64).reshape(values.shape)
                object.__setattr__(self, name, tan)

    @property
    def width(self) -> int:
        """Number of components per key (4 rotation, 3 position, 1 weight)."""
        return int(self.values.shape[1])

    @property
    def end_time(self) -> float:
        """Time of the last key in seconds."""
        return float(self.times[-1])


@dataclass(frozen=True, eq=False)
class ClipData:
    """A named set of tracks on the standard channels.

    Attributes
    ----------
    name
        Clip name (file stem or the animation's name).
    rotations
        Joint name → rotation track (``width == 4``), rest-relative, world-aligned rest frame.
    weights
        Morph name → weight track (``width == 1``).
    root_position
        Root position track (``width == 3``, metres) or ``None``.
    root_rotation
        Root rotation track (``width == 4``) or ``None``.
    duration
        Seconds; at least the last key time of every track.  ``None`` at construction means
        "the last key time".
    """

    name: str
    rotations: Mapping[str, Track] = field(default_factory=dict)
    weights: Mapping[str, Track] = field(default_factory=dict)
    root_position: Track | None = None
    root_rotation: Track | None = None
    duration: float | None = None

    def __post_init__(self) -> None:
        for joint, track in self.rotations.items():
            if track.width != 4:
                raise ClipError(f"clip '{self.name}': joint '{joint}' needs quaternion keys")
        for morph, track in self.weights.items():
            if track.width != 1:
                raise ClipError(f"clip '{self.name}': morph '{morph}' needs scalar keys")
        if self.root_position is not None and self.root_position.width != 3:
            raise ClipError(f"clip '{self.name}': root position needs xyz keys")
        if self.root_rotation is not None and self.root_rotation.width != 4:
            raise ClipError(f"clip '{self.name}': root rotation needs quaternion keys")
        last = max((t.end_time for t in self.tracks()), default=0.0)
        duration = last if self.duration is None else float(self.duration)
        if not math.isfinite(duration) or duration < last - 1e-9:
            raise ClipError(
                f"clip '{self.name}': duration {duration} is shorter than its last key {last}"
            )
        object.__setattr__(self, "rotations", dict(self.rotations))
        object.__setattr__(self, "weights", dict(self.weights))
        object.__setattr__(self, "duration", duration)

    def tracks(self) -> list[Track]:
        """Every track of the clip."""
        out = list(self.rotations.values()) + list(self.weights.values())
        out += [t for t in (self.root_position, self.root_rotation) if t is not None]
        return out

    @property
    def length(self) -> float:
        """The duration in seconds (never ``None`` after construction)."""
        assert self.duration is not None
        return self.duration


# ---------------------------------------------------------------------- JSON format


def load_clip_json(path: str | Path) -> ClipData:
    """Read a woz clip JSON file; raises :class:`ClipError` naming the file and the problem."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ClipError(f"{p}: cannot read clip file: {exc.strerror or exc}") from exc
    except json.JSONDecodeError as exc:
        raise ClipError(f"{p}:{exc.lineno}: not valid JSON: {exc.msg}") from exc
    try:
        return clip_from_dict(doc, default_name=p.name.split(".")[0])
    except ClipError as exc:
        raise ClipError(f"{p}: {exc}") from exc


def clip_from_dict(doc: Any, default_name: str = "clip") -> ClipData:
    """Build a :class:`ClipData` from a parsed woz clip JSON document."""
    if not isinstance(doc, dict) or doc.get("format") != "woz-clip":
        raise ClipError('not a woz clip: expected {"format": "woz-clip", "version": 1, ...}')
    if doc.get("version") != 1:
        raise ClipError(f"unsupported woz clip version {doc.get('version')!r} (expected 1)")
    default = Interpolation.parse(str(doc.get("interpolation", "cubic")))
    rotations = {
        str(name): _rotation_track(spec, default, f"joint '{name}'")
        for name, spec in _mapping(doc.get("joints", {}), "joints").items()
    }
    weights = {
        str(name): _vector_track(spec, default, 1, f"morph '{name}'")
        for name, spec in _mapping(doc.get("morphs", {}), "morphs").items()
    }
    root = _mapping(doc.get("root", {}), "root")
    unknown_root = set(root) - {"position", "rotation"}
    if unknown_root:
        raise ClipError(f"unknown root keys {sorted(unknown_root)}: expected position, rotation")
    root_position = (
        _vector_track(root["position"], default, 3, "root position") if "position" in root else None
    )
    root_rotation = (
        _rotation_track(root["rotation"], default, "root rotation") if "rotation" in root else None
    )
    duration = doc.get("duration")
    return ClipData(
        name=str(doc.get("name", default_name)),
        rotations=rotations,
        weights=weights,
        root_position=root_position,
        root_rotation=root_rotation,
        duration=None if duration is None else _number(duration, "duration"),
    )


def clip_to_dict(clip: ClipData) -> dict[str, Any]:
    """Return the woz clip JSON document of ``clip`` (rotations written as quaternions)."""

    def track_doc(track: Track, key: str) -> dict[str, Any]:
        values = track.values[:, 0].tolist() if track.width == 1 else track.values.tolist()
        out: dict[str, Any] = {"times": track.times.tolist(), key: values}
        out["interpolation"] = track.interpolation.value
        if track.in_tangents is not None and track.out_tangents is not None:
            out["in_tangents"] = track.in_tangents.tolist()
            out["out_tangents"] = track.out_tangents.tolist()
        return out

    doc: dict[str, Any] = {
        "format": "woz-clip",
        "version": 1,
        "name": clip.name,
        "duration": clip.length,
        "joints": {n: track_doc(t, "quat") for n, t in clip.rotations.items()},
        "morphs": {n: track_doc(t, "values") for n, t in clip.weights.items()},
    }
    root: dict[str, Any] = {}
    if clip.root_position is not None:
        root["position"] = track_doc(clip.root_position, "values")
    if clip.root_rotation is not None:
        root["rotation"] = track_doc(clip.root_rotation, "quat")
    if root:
        doc["root"] = root
    return doc


def save_clip_json(clip: ClipData, path: str | Path) -> None:
    """Write ``clip`` as woz clip JSON (UTF-8, indented)."""
    Path(path).write_text(json.dumps(clip_to_dict(clip), indent=1) + "\n", encoding="utf-8")


def _mapping(value: Any, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ClipError(f"'{what}' must be an object")
    return value


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ClipError(f"{what} must be a number, got {value!r}")
    return float(value)


def _array(value: Any, what: str) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ClipError(f"{what} must be a list of numbers") from None
    return arr


def _common(spec: Any, default: Interpolation, what: str) -> tuple[FloatArray, Interpolation]:
    if not isinstance(spec, dict) or "times" not in spec:
        raise ClipError(f"{what}: expected an object with 'times'")
    interp = spec.get("interpolation")
    return (
        _array(spec["times"], f"{what} times"),
        default if interp is None else Interpolation.parse(str(interp)),
    )


def _tangents(spec: dict[str, Any], what: str) -> tuple[FloatArray | None, FloatArray | None]:
    if "in_tangents" in spec and "out_tangents" in spec:
        return (
            _array(spec["in_tangents"], f"{what} in_tangents"),
            _array(spec["out_tangents"], f"{what} out_tangents"),
        )
    return None, None


def _rotation_track(spec: Any, default: Interpolation, what: str) -> Track:
    times, interp = _common(spec, default, what)
    if "quat" in spec:
        values = _array(spec["quat"], f"{what} quat").reshape(-1, 4)
    elif "euler" in spec:
        euler = _array(spec["euler"], f"{what} euler").reshape(-1, 3)
        values = Rotation.from_euler("XYZ", euler, degrees=True).as_quat()
    else:
        raise ClipError(f"{what}: expected 'quat' or 'euler' keys")
    tin, tout = _tangents(spec, what)
    return Track(times, values, interp, tin, tout)


def _vector_track(spec: Any, default: Interpolation, width: int, what: str) -> Track:
    times, interp = _common(spec, default, what)
    if "values" not in spec:
        raise ClipError(f"{what}: expected 'values'")
    values = _array(spec["values"], f"{what} values")
    if values.size != times.size * width:
        raise ClipError(
            f"{what}: {times.size} times need {times.size * width} numbers, got {values.size}"
        )
    tin, tout = _tangents(spec, what)
    return Track(times, values.reshape(-1, width), interp, tin, tout)
