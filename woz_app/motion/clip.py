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

from woz_app.errors import InputFileError, InputLimitError
from woz_app.limits import Limits, current_limits
from woz_app.motion.errors import ClipError
from woz_app.motion.pose import FloatArray
from woz_app.safe_files import parse_json, read_bytes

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


_TOP_KEYS = frozenset(
    {"format", "version", "name", "duration", "interpolation", "joints", "morphs", "root"}
)
_TRACK_KEYS = frozenset({"times", "interpolation", "in_tangents", "out_tangents"})
_ROTATION_KEYS = _TRACK_KEYS | {"quat", "euler"}
_VECTOR_KEYS = _TRACK_KEYS | {"values"}


def load_clip_json(path: str | Path, *, limits: Limits | None = None) -> ClipData:
    """Read a woz clip JSON file; raises :class:`ClipError` naming the file and the problem.

    The file is read as UTF-8 (or UTF-16/32 with a BOM) of at most ``max_text_mb`` and parsed
    strictly (:func:`woz_app.safe_files.parse_json`: no ``NaN``, at most ``max_json_depth``
    levels); every key is checked (:func:`clip_from_dict`).

    Raises
    ------
    ClipError
        The file cannot be read, is not UTF-8 text or JSON, or is not a valid woz clip.
    InputLimitError
        The file, its nesting, its number of keys or a value is beyond a limit.
    """
    p = Path(path)
    lim = limits if limits is not None else current_limits()
    try:
        raw = read_bytes(p, "max_text_mb", what="clip file", limits=lim)
        doc = parse_json(raw, p, what="clip file", limits=lim)
    except InputLimitError:
        raise
    except InputFileError as exc:
        reason = str(exc).removeprefix(f"{p}: ")
        raise ClipError(f"{p}: cannot read clip file ({reason})") from exc
    except json.JSONDecodeError as exc:
        raise ClipError(f"{p}:{exc.lineno}: not valid JSON: {exc.msg}") from None
    except ValueError as exc:
        raise ClipError(f"{p}: not valid JSON: {exc}") from None
    try:
        return clip_from_dict(doc, default_name=p.name.split(".")[0], limits=lim)
    except InputLimitError as exc:
        raise InputLimitError(f"{p}: {exc}") from None
    except ClipError as exc:
        raise ClipError(f"{p}: {exc}") from exc


def clip_from_dict(
    doc: Any, default_name: str = "clip", *, limits: Limits | None = None
) -> ClipData:
    """Build a :class:`ClipData` from a parsed woz clip JSON document.

    Unknown keys, values of the wrong type, non-finite numbers, times beyond
    ``max_duration_s``, values beyond ``max_coordinate``, rotation keys that are not unit
    quaternions (lengths within ``[0.5, 1.5]`` are normalised) and more than
    ``max_clip_keys`` keys in all are errors naming the track.

    Raises
    ------
    ClipError
        The document is not a valid woz clip.
    InputLimitError
        A limit is exceeded (the message says which and how to raise it).
    """
    lim = limits if limits is not None else current_limits()
    if not isinstance(doc, dict) or doc.get("format") != "woz-clip":
        raise ClipError('not a woz clip: expected {"format": "woz-clip", "version": 1, ...}')
    if doc.get("version") != 1 or isinstance(doc.get("version"), bool):
        shown = doc["version"] if isinstance(doc.get("version"), int) else "missing or not 1"
        raise ClipError(f"unsupported woz clip version {shown} (expected 1)")
    _no_unknown(doc, _TOP_KEYS, "the clip")
    reader = _Reader(lim, _interpolation(doc.get("interpolation", "cubic"), "interpolation"))
    rotations = {
        name: reader.rotation(spec, f"joint '{name[:80]}'")
        for name, spec in _mapping(doc.get("joints", {}), "joints").items()
    }
    weights = {
        name: reader.vector(spec, 1, f"morph '{name[:80]}'")
        for name, spec in _mapping(doc.get("morphs", {}), "morphs").items()
    }
    root = _mapping(doc.get("root", {}), "root")
    unknown_root = set(root) - {"position", "rotation"}
    if unknown_root:
        raise ClipError(
            f"unknown root keys {sorted(k[:40] for k in unknown_root)}: expected position, rotation"
        )
    root_position = (
        reader.vector(root["position"], 3, "root position") if "position" in root else None
    )
    root_rotation = (
        reader.rotation(root["rotation"], "root rotation") if "rotation" in root else None
    )
    name = doc.get("name", default_name)
    if not isinstance(name, str):
        raise ClipError("name must be a string")
    duration = doc.get("duration")
    if duration is not None:
        duration = _number(duration, "duration")
        if not 0.0 <= duration <= lim.max_duration_s:
            if duration < 0:
                raise ClipError(f"duration {duration:g} is negative")
            raise _limit(f"duration {duration:g} s", "max_duration_s", lim)
    return ClipData(
        name=name,
        rotations=rotations,
        weights=weights,
        root_position=root_position,
        root_rotation=root_rotation,
        duration=duration,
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


def _no_unknown(spec: dict[str, Any], known: frozenset[str], what: str) -> None:
    unknown = sorted(set(spec) - known)
    if unknown:
        raise ClipError(
            f"{what}: unknown key '{unknown[0][:40]}' (known: {', '.join(sorted(known))})"
        )


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ClipError(f"{what} must be a number, not {_kind(value)}")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x):
        raise ClipError(f"{what} is not a finite number")
    return x


def _kind(value: Any) -> str:
    """Name the JSON type of ``value`` (never its content)."""
    if isinstance(value, bool):
        return "a boolean"
    if value is None:
        return "null"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    return "an object" if isinstance(value, dict) else "a number"


def _interpolation(value: Any, what: str) -> Interpolation:
    if not isinstance(value, str):
        raise ClipError(f"{what} must be cubic, linear or step, not {_kind(value)}")
    return Interpolation.parse(value[:40])


def _limit(what: str, name: str, lim: Limits) -> InputLimitError:
    return lim.exceeded(what, name)


class _Reader:
    """Reads the tracks of one clip document, counting keys against ``max_clip_keys``."""

    def __init__(self, limits: Limits, default: Interpolation) -> None:
        self.limits = limits
        self.default = default
        self.keys = 0

    def array(self, value: Any, what: str, bound: float, name: str) -> FloatArray:
        """Return numbers (nested at most two deep), finite and at most ``bound`` in size."""
        if not isinstance(value, list):
            raise ClipError(f"{what} must be a list of numbers, not {_kind(value)}")
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise ClipError(f"{what} must be a list of numbers (rows of equal length)") from None
        if arr.ndim > 2:
            raise ClipError(f"{what} must be a list of numbers or of rows of numbers")
        if arr.size and not np.all(np.isfinite(arr)):
            raise ClipError(f"{what} has a non-finite value")
        if arr.size and float(np.max(np.abs(arr))) > bound:
            raise _limit(f"{what}: the value {float(np.max(np.abs(arr))):g}", name, self.limits)
        return arr

    def _common(
        self, spec: Any, what: str, known: frozenset[str]
    ) -> tuple[FloatArray, Interpolation]:
        if not isinstance(spec, dict) or "times" not in spec:
            raise ClipError(f"{what}: expected an object with 'times'")
        _no_unknown(spec, known, what)
        times = self.array(
            spec["times"], f"{what} times", self.limits.max_duration_s, "max_duration_s"
        ).reshape(-1)
        self.keys += times.size
        if self.keys > self.limits.max_clip_keys:
            raise _limit(f"{what}: the clip's {self.keys} keys", "max_clip_keys", self.limits)
        interp = spec.get("interpolation")
        return times, self.default if interp is None else _interpolation(
            interp, f"{what} interpolation"
        )

    def _values(self, spec: dict[str, Any], key: str, what: str) -> FloatArray:
        return self.array(spec[key], f"{what} {key}", self.limits.max_coordinate, "max_coordinate")

    def _tangents(
        self, spec: dict[str, Any], what: str, size: int
    ) -> tuple[FloatArray | None, FloatArray | None]:
        has_in, has_out = "in_tangents" in spec, "out_tangents" in spec
        if has_in != has_out:
            raise ClipError(f"{what}: in_tangents and out_tangents must be given together")
        if not has_in:
            return None, None
        tin = self._values(spec, "in_tangents", what)
        tout = self._values(spec, "out_tangents", what)
        if tin.size != size or tout.size != size:
            raise ClipError(f"{what}: in_tangents and out_tangents need {size} numbers each")
        return tin, tout

    def rotation(self, spec: Any, what: str) -> Track:
        times, interp = self._common(spec, what, _ROTATION_KEYS)
        if "quat" in spec:
            quat = self._values(spec, "quat", what)
            if quat.size != times.size * 4:
                raise ClipError(f"{what}: {times.size} times need {times.size} quaternions")
            values = quat.reshape(-1, 4)
            norms = np.linalg.norm(values, axis=1)
            bad = ~((norms >= 0.5) & (norms <= 1.5))
            if np.any(bad):
                raise ClipError(
                    f"{what} quat: key {int(np.flatnonzero(bad)[0])} is not a unit quaternion "
                    f"(length {float(norms[bad][0]):g})"
                )
        elif "euler" in spec:
            euler = self._values(spec, "euler", what)
            if euler.size != times.size * 3:
                raise ClipError(f"{what}: {times.size} times need {times.size} euler angles")
            values = Rotation.from_euler("XYZ", euler.reshape(-1, 3), degrees=True).as_quat()
        else:
            raise ClipError(f"{what}: expected 'quat' or 'euler' keys")
        tin, tout = self._tangents(spec, what, values.size)
        try:
            return Track(times, values, interp, tin, tout)
        except ClipError as exc:
            raise ClipError(f"{what}: {exc}") from None

    def vector(self, spec: Any, width: int, what: str) -> Track:
        times, interp = self._common(spec, what, _VECTOR_KEYS)
        if "values" not in spec:
            raise ClipError(f"{what}: expected 'values'")
        values = self._values(spec, "values", what)
        if values.size != times.size * width:
            raise ClipError(
                f"{what}: {times.size} times need {times.size * width} numbers, got {values.size}"
            )
        tin, tout = self._tangents(spec, what, values.size)
        try:
            return Track(times, values.reshape(-1, width), interp, tin, tout)
        except ClipError as exc:
            raise ClipError(f"{what}: {exc}") from None
