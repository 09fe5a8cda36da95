"""Per-clip options of ``character.toml`` ``[clips]``: :class:`ClipOptions` and their effect.

``[clips]`` entries are a file (the defaults) or a table::

    [clips]
    nod = "clips/nod.clip.json"
    walk = { file = "clips/walk.bvh", root = "in_place" }
    box = { file = "clips/boxing.bvh", heading = 180, trim = [1.5, 6.0] }

``heading``
    ``"auto"`` (default): a BVH, VRMA or glTF clip is turned about +Y so that its performer
    faces +Z, the character's forward, in its first frames (:mod:`woz_app.character.clip_heading`;
    within 20° of an axis it is snapped to the axis).  Woz clip JSON is authored in character
    space and is never turned by ``"auto"``.  A number: turn the clip by that many degrees
    about +Y (counter-clockwise seen from above: 90 turns a clip facing −X to face +Z);
    ``0`` keeps it as the file has it.
``root``
    ``"keep"`` (default): the root moves as recorded.  ``"in_place"``: the horizontal travel
    (X and Z) is removed, the root stays over its first frame, its height (the bob of a walk, a
    crouch) and every turn are kept: a walk plays on the spot.  ``"horizontal"``: only the
    horizontal travel is kept, the height stays that of the first frame (for a clip whose
    vertical motion would make the character float or sink).
``scale``
    ``"auto"`` (default): the root translation is fitted to the character's legs (the ratio of
    the hip heights above the ankles, :func:`~woz_app.character.fitting.fit_clip`).  A positive
    number (at most 100): the clip's own root translation (metres as loaded) times that
    number, no fitting.
``trim``
    ``[start_s, end_s]``: play only that part of the clip (seconds, ``0 <= start < end <=``
    the clip's duration); it then starts at 0 and its root's horizontal path starts at the
    origin, as every loaded clip's does.

The desk plays every clip from where the character stands and the way it faces (its clip
layer moves the clip's root path there and cancels the clip's first heading), so there a
``heading`` shows no difference; it decides what is seen where a clip is sampled as it is
(``woz-app render --clip``, a player without repositioning).  The turn moves the whole clip,
its travel included: a walk recorded along −Z walks along +Z once turned.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray
from woz_app.motion.clip import ClipData, Interpolation, Track
from woz_app.motion.errors import ClipError

__all__ = [
    "OPTION_KEYS",
    "ROOT_MODES",
    "ClipOptions",
    "apply_root_mode",
    "parse_clip_entry",
    "scale_root",
    "trim_clip",
    "turn_clip",
]

OPTION_KEYS = ("file", "heading", "root", "scale", "trim")
"""The keys a ``[clips]`` table entry may hold."""
ROOT_MODES = ("keep", "in_place", "horizontal")
"""The values of ``root``."""
RootMode = Literal["keep", "in_place", "horizontal"]
_MAX_SCALE = 100.0
"""The largest ``scale`` factor accepted."""


@dataclass(frozen=True)
class ClipOptions:
    """How a ``[clips]`` clip is adapted to the character (module notes).

    Attributes
    ----------
    heading
        ``"auto"`` or a turn about +Y in degrees (finite).
    root
        ``"keep"``, ``"in_place"`` or ``"horizontal"``.
    scale
        ``"auto"`` or a positive finite factor on the root translation.
    trim
        ``(start_s, end_s)`` or ``None`` for the whole clip.
    """

    heading: float | Literal["auto"] = "auto"
    root: RootMode = "keep"
    scale: float | Literal["auto"] = "auto"
    trim: tuple[float, float] | None = None


Fail = Callable[[str, str], Exception]
"""``fail(key, message)`` → the exception to raise (the caller names its file)."""


def _suggest(word: str, known: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(word, known, n=1)
    return f"did you mean {close[0]!r}?" if close else f"known: {', '.join(known)}"


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, list):
        return "an array"
    return "a table" if isinstance(value, dict) else type(value).__name__


def _finite(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    x = float(value)
    return x if math.isfinite(x) else None


def parse_clip_entry(key: str, value: Any, fail: Fail) -> tuple[str, ClipOptions]:
    """Parse one ``[clips]`` value: a file name, or a table with ``file`` and options.

    Parameters
    ----------
    key
        ``clips.NAME`` (for messages; already cut to a sensible length).
    value
        The TOML value.
    fail
        Builds the exception for ``(key, message)``.

    Returns
    -------
    tuple
        ``(file, options)``; a plain string gives the default options.
    """
    if isinstance(value, str):
        if not value:
            raise fail(key, "must be a clip file name")
        return value, ClipOptions()
    if not isinstance(value, dict):
        raise fail(
            key, f"must be a clip file name or a table {{ file = ... }}, not {_describe(value)}"
        )
    for option in value:
        if option not in OPTION_KEYS:
            raise fail(
                f"{key}.{option[:80]}",
                f"unknown clip option {option[:80]!r} ({_suggest(option, OPTION_KEYS)})",
            )
    file = value.get("file")
    if not isinstance(file, str) or not file:
        raise fail(f"{key}.file", "required: the clip file name")
    return file, ClipOptions(
        heading=_heading(value.get("heading", "auto"), f"{key}.heading", fail),
        root=_root(value.get("root", "keep"), f"{key}.root", fail),
        scale=_scale(value.get("scale", "auto"), f"{key}.scale", fail),
        trim=_trim(value["trim"], f"{key}.trim", fail) if "trim" in value else None,
    )


def _heading(value: Any, key: str, fail: Fail) -> float | Literal["auto"]:
    if value == "auto":
        return "auto"
    x = _finite(value)
    if x is None:
        shown = repr(value[:20]) if isinstance(value, str) else _describe(value)
        raise fail(key, f'must be "auto" or a finite number of degrees, not {shown}')
    return x


def _root(value: Any, key: str, fail: Fail) -> RootMode:
    if isinstance(value, str) and value in ROOT_MODES:
        mode: RootMode = value  # type: ignore[assignment]
        return mode
    if isinstance(value, str):
        raise fail(key, f"unknown root mode {value[:40]!r} ({_suggest(value, ROOT_MODES)})")
    raise fail(key, f"must be one of {', '.join(ROOT_MODES)}, not {_describe(value)}")


def _scale(value: Any, key: str, fail: Fail) -> float | Literal["auto"]:
    if value == "auto":
        return "auto"
    x = _finite(value)
    if x is None or not 0.0 < x <= _MAX_SCALE:
        if isinstance(value, int | float) and not isinstance(value, bool):
            raise fail(
                key, f"{float(value):g} is not a positive finite number (at most {_MAX_SCALE:g})"
            )
        raise fail(key, f'must be "auto" or a positive number, not {_describe(value)}')
    return x


def _trim(value: Any, key: str, fail: Fail) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise fail(key, "must be [start_s, end_s]: two numbers of seconds")
    start, end = _finite(value[0]), _finite(value[1])
    if start is None or end is None:
        raise fail(key, "must be [start_s, end_s]: two finite numbers of seconds")
    if start < 0.0 or end <= start:
        raise fail(key, f"[{start:g}, {end:g}] must have 0 <= start < end")
    return start, end


# ---------------------------------------------------------------------- applying options


def _with(clip: ClipData, **changes: Any) -> ClipData:
    fields: dict[str, Any] = {
        "name": clip.name,
        "rotations": clip.rotations,
        "weights": clip.weights,
        "root_position": clip.root_position,
        "root_rotation": clip.root_rotation,
        "duration": clip.duration,
    }
    fields.update(changes)
    return ClipData(**fields)


def _map_track(track: Track, f: Callable[[FloatArray], FloatArray]) -> Track:
    """Apply a linear map to every key and tangent of a track (shape kept)."""
    tin = None if track.in_tangents is None else f(track.in_tangents)
    tout = None if track.out_tangents is None else f(track.out_tangents)
    return Track(track.times, f(track.values), track.interpolation, tin, tout)


def turn_clip(clip: ClipData, degrees: float) -> ClipData:
    """Turn a whole clip by ``degrees`` about +Y through the character-space origin.

    The root rotation is pre-multiplied by the turn and the root position rotated by it; a
    clip without a root rotation has its ``hips`` track turned instead (the hips carry the
    heading then).  A clip with neither is returned as it is (its rotations are relative to
    the hips, so turning means nothing), as is a turn of 0.
    """
    degrees = math.fmod(degrees, 360.0)
    if abs(degrees) < 1e-12:
        return clip
    q = quat.from_yaw(np.array(math.radians(degrees)))

    def turn_q(v: FloatArray) -> FloatArray:
        return quat.mul(q, v)

    def turn_p(v: FloatArray) -> FloatArray:
        return quat.rotate(q, v)

    changes: dict[str, Any] = {}
    if clip.root_position is not None:
        changes["root_position"] = _map_track(clip.root_position, turn_p)
    if clip.root_rotation is not None:
        changes["root_rotation"] = _map_track(clip.root_rotation, turn_q)
    elif "hips" in clip.rotations:
        rotations = dict(clip.rotations)
        rotations["hips"] = _map_track(clip.rotations["hips"], turn_q)
        changes["rotations"] = rotations
    return _with(clip, **changes) if changes else clip


def scale_root(clip: ClipData, factor: float) -> ClipData:
    """Multiply the root translation (keys and tangents) by ``factor``."""
    if clip.root_position is None or factor == 1.0:
        return clip
    return _with(clip, root_position=_map_track(clip.root_position, lambda v: v * factor))


def apply_root_mode(clip: ClipData, mode: str) -> ClipData:
    """Apply a ``root`` mode (module notes): ``keep``, ``in_place`` or ``horizontal``.

    ``in_place`` sets X and Z of every root key to the first key's (their tangents to 0);
    ``horizontal`` does the same to Y.  Root rotations are kept in both.
    """
    if mode not in ROOT_MODES:
        raise ClipError(f"clip '{clip.name}': unknown root mode {mode[:40]!r}")
    rp = clip.root_position
    if mode == "keep" or rp is None:
        return clip
    axes = [0, 2] if mode == "in_place" else [1]

    def pin(v: FloatArray) -> FloatArray:
        out = np.array(v, dtype=np.float64)
        out[:, axes] = rp.values[0, axes]
        return out

    def flat(v: FloatArray) -> FloatArray:
        out = np.array(v, dtype=np.float64)
        out[:, axes] = 0.0
        return out

    tin = None if rp.in_tangents is None else flat(rp.in_tangents)
    tout = None if rp.out_tangents is None else flat(rp.out_tangents)
    return _with(clip, root_position=Track(rp.times, pin(rp.values), rp.interpolation, tin, tout))


def _trim_track(track: Track, is_quat: bool, start: float, end: float) -> Track:
    """Return the part of a track in ``[start, end]``, shifted to start at 0.

    Keys inside the interval are kept; keys are added at both ends with the track's values
    there.  LINEAR and STEP tracks are reproduced exactly; CUBIC ones get explicit tangents
    read from the original curve (one-sided differences), so their shape is kept too.
    """
    from woz_app.motion.interp import ClipSampler

    if track.times.size == 1:
        return Track(np.zeros(1), track.values, track.interpolation)
    sampler = ClipSampler([track], [is_quat])
    eps = 1e-9
    inner = track.times[(track.times > start + eps) & (track.times < end - eps)]
    times = np.concatenate([[start], inner, [end]])

    def at(t: float) -> FloatArray:
        return np.asarray(sampler(min(max(t, 0.0), float(track.times[-1]))), dtype=np.float64)

    values = np.stack([at(float(t)) for t in times])
    if is_quat:
        values /= np.linalg.norm(values, axis=1, keepdims=True)
    if track.interpolation is not Interpolation.CUBIC:
        return Track(times - start, values, track.interpolation)
    h = 1e-5
    raw = np.stack([at(float(t)) for t in times])
    norms = np.linalg.norm(raw, axis=1, keepdims=True) if is_quat else np.ones((times.size, 1))
    tin = np.stack([(at(float(t)) - at(float(t) - h)) / h for t in times]) / norms
    tout = np.stack([(at(float(t) + h) - at(float(t))) / h for t in times]) / norms
    return Track(times - start, values, Interpolation.CUBIC, tin, tout)


def trim_clip(clip: ClipData, start: float, end: float) -> ClipData:
    """Keep the part of ``clip`` between ``start`` and ``end`` seconds (module notes).

    Raises
    ------
    ClipError
        The interval is not inside the clip (``0 <= start < end <= duration``).
    """
    length = clip.length
    if not (0.0 <= start < end <= length + 1e-6):
        raise ClipError(
            f"clip '{clip.name}': trim [{start:g}, {end:g}] s lies outside the clip "
            f"(0 to {length:g} s)"
        )
    end = min(end, length)
    rotations = {n: _trim_track(t, True, start, end) for n, t in clip.rotations.items()}
    weights = {n: _trim_track(t, False, start, end) for n, t in clip.weights.items()}
    rr = None if clip.root_rotation is None else _trim_track(clip.root_rotation, True, start, end)
    rp = None
    if clip.root_position is not None:
        rp = _trim_track(clip.root_position, False, start, end)
        origin = np.array([rp.values[0, 0], 0.0, rp.values[0, 2]])
        rp = Track(rp.times, rp.values - origin, rp.interpolation, rp.in_tangents, rp.out_tangents)
    return ClipData(
        name=clip.name,
        rotations=rotations,
        weights=weights,
        root_position=rp,
        root_rotation=rr,
        duration=end - start,
    )
