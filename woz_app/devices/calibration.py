"""The map from a tracker's frame to scene space (DESIGN §6).

A tracker reports the head in its own frame: its own origin, orientation, units, often Z up
and sometimes left-handed.  A :class:`Calibration` maps it to the scene (metres, +Y up, the
character at the origin facing +Z) in three steps, applied in this order::

    p_scene = scale · R · (A · p_tracker) + translation
    Q_scene = R · (A · Q_tracker · Aᵀ)                       (orientations, as matrices)

``A`` is the **axis swap**: a signed permutation written as three tracker axes, the ones that
become scene x, y and z before the rotation (``("x", "z", "-y")`` for a right-handed Z-up
tracker, ``("x", "y", "-z")`` for a left-handed Y-up one such as Unity's).  ``R`` is a
rotation, ``scale`` converts units (0.001 for millimetres).  An orientation is conjugated by
``A`` (the head's own axes follow the same convention as its position), so the result is a
proper rotation even when ``A`` mirrors; scale and translation do not change it.

A calibration comes from the identity, from a TOML file, or from a least-squares fit to
points measured in both frames (:meth:`Calibration.fit`; at least 3 that are not on a line).

>>> c = Calibration(scale=0.001, axes=("x", "z", "-y"), translation=(0.0, 0.0, 1.0))
>>> c.apply_position((100.0, 2000.0, 1600.0))           # mm, Z up → m, Y up
(0.1, 1.6, -1.0)
>>> Calibration.identity().apply_position((1.0, 2.0, 3.0))
(1.0, 2.0, 3.0)
"""

from __future__ import annotations

import math
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from woz_app.control.input_samples import Quat, Vec3
from woz_app.devices.errors import CalibrationError
from woz_app.limits import current_limits
from woz_app.motion import quat
from woz_app.safe_files import decode_text, parse_toml, read_bytes

__all__ = ["Calibration"]

Axes = tuple[str, str, str]
_IDENTITY_AXES: Axes = ("x", "y", "z")
_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}
_FILE_KEYS = (
    "scale",
    "rotation",
    "yaw_deg",
    "translation",
    "axes",
    "tracker_points",
    "scene_points",
)
_MIN_SPREAD = 1e-9  # m (or tracker units): below this the points coincide
_MIN_PLANARITY = 1e-6  # second singular value over the first: below it the points are a line


def _axis_matrix(axes: Axes) -> npt.NDArray[np.float64]:
    """Return the signed permutation ``A`` of ``axes``; raise ValueError when it is not one."""
    matrix = np.zeros((3, 3))
    used = set()
    for row, name in enumerate(axes):
        text = str(name).strip().lower()
        sign = -1.0 if text.startswith("-") else 1.0
        letter = text.lstrip("+-")
        if letter not in _AXIS_INDEX or len(text) - len(letter) > 1:
            raise ValueError(f"axis {str(name)[:12]!r} is not x, y or z with an optional sign")
        if letter in used:
            raise ValueError(f"the axes name {letter} twice")
        used.add(letter)
        matrix[row, _AXIS_INDEX[letter]] = sign
    return matrix


def _as_quat(values: Any) -> Quat:
    x, y, z, w = (float(v) for v in values)
    return (x, y, z, w)


@dataclass(frozen=True, slots=True)
class Calibration:
    """Tracker frame → scene space: axis swap, then rotation and scale, then translation.

    Attributes
    ----------
    scale
        Scene metres per tracker unit (positive, finite).
    rotation
        ``R`` as a quaternion ``(x, y, z, w)`` (normalised on construction; not zero).
    translation
        Added last (m, scene space).
    axes
        The tracker axes that become scene x, y, z before the rotation, each ``x``, ``y`` or
        ``z`` with an optional ``-`` (a signed permutation; a mirror is allowed).

    Raises
    ------
    CalibrationError
        A value that is not finite, a scale that is not positive, a zero quaternion, an
        axis list that is not a signed permutation, or a magnitude above the limit
        ``max_coordinate``.
    """

    scale: float = 1.0
    rotation: Quat = (0.0, 0.0, 0.0, 1.0)
    translation: Vec3 = (0.0, 0.0, 0.0)
    axes: Axes = _IDENTITY_AXES
    _linear: tuple[Vec3, Vec3, Vec3] = field(init=False, repr=False, compare=False)
    _pre: Quat = field(init=False, repr=False, compare=False)
    _post: Quat = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        limit = current_limits().max_coordinate
        numbers = (self.scale, *self.rotation, *self.translation)
        if len(self.rotation) != 4 or len(self.translation) != 3 or len(self.axes) != 3:
            raise CalibrationError("calibration: rotation needs 4 numbers, translation 3, axes 3")
        if not all(math.isfinite(v) and abs(v) <= limit for v in numbers):
            raise CalibrationError(
                f"calibration: every number must be finite and at most max_coordinate={limit}"
            )
        if not self.scale > 0:
            raise CalibrationError(f"calibration: scale must be positive, not {self.scale!r}")
        norm = math.sqrt(sum(v * v for v in self.rotation))
        if norm < 1e-9:
            raise CalibrationError("calibration: the rotation quaternion is zero")
        try:
            axis_matrix = _axis_matrix(self.axes)
        except ValueError as exc:
            raise CalibrationError(f"calibration: {exc}") from None
        rotation = _as_quat(v / norm for v in self.rotation)
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "scale", float(self.scale))
        object.__setattr__(self, "translation", tuple(float(v) for v in self.translation))
        object.__setattr__(self, "axes", tuple(str(a).strip().lower() for a in self.axes))
        linear = self.scale * Rotation.from_quat(rotation).as_matrix() @ axis_matrix
        rows = tuple(tuple(float(v) for v in row) for row in linear)
        object.__setattr__(self, "_linear", rows)
        # A Q Aᵀ = A' Q A'ᵀ with A' = ±A a proper rotation (det +1), quaternion q_a:
        # Q_scene = R A' Q A'ᵀ  ↔  q_r q_a q conj(q_a).
        proper = axis_matrix if np.linalg.det(axis_matrix) > 0 else -axis_matrix
        q_a = _as_quat(Rotation.from_matrix(proper).as_quat())
        object.__setattr__(self, "_pre", quat.mul_tuple(rotation, q_a))
        object.__setattr__(self, "_post", (-q_a[0], -q_a[1], -q_a[2], q_a[3]))

    @classmethod
    def identity(cls) -> Calibration:
        """Return the calibration of a tracker that already reports scene space."""
        return cls()

    @property
    def is_identity(self) -> bool:
        """Whether this calibration changes nothing (sources then skip it)."""
        return (
            self.scale == 1.0
            and self.rotation[3] in (1.0, -1.0)
            and self.translation == (0.0, 0.0, 0.0)
            and self.axes == _IDENTITY_AXES
        )

    # ------------------------------------------------------------------ applying
    def apply_position(self, position: Sequence[float]) -> Vec3:
        """Map a tracker position (tracker units) to scene space (m)."""
        x, y, z = position
        (a, b, c), (d, e, f), (g, h, i) = self._linear
        tx, ty, tz = self.translation
        return (
            a * x + b * y + c * z + tx,
            d * x + e * y + f * z + ty,
            g * x + h * y + i * z + tz,
        )

    def apply_orientation(self, orientation: Sequence[float]) -> Quat:
        """Map a tracker orientation ``(x, y, z, w)`` (unit) to scene space (unit)."""
        return quat.mul_tuple(quat.mul_tuple(self._pre, _as_quat(orientation)), self._post)

    def apply(
        self, position: Sequence[float], orientation: Sequence[float] | None = None
    ) -> tuple[Vec3, Quat | None]:
        """Map a position and an optional orientation together."""
        return (
            self.apply_position(position),
            None if orientation is None else self.apply_orientation(orientation),
        )

    # ------------------------------------------------------------------ fitting
    @classmethod
    def fit(
        cls,
        tracker_points: npt.ArrayLike,
        scene_points: npt.ArrayLike,
        *,
        axes: Axes = _IDENTITY_AXES,
        with_scale: bool = True,
    ) -> Calibration:
        """Fit scale, rotation and translation to points measured in both frames.

        Least squares (Kabsch/Umeyama through :meth:`scipy.spatial.transform.Rotation.
        align_vectors` on the centred points, then the optimal scale for that rotation).
        The axis swap is not fitted: a mirrored (left-handed) tracker needs ``axes`` given,
        because a rotation cannot undo a mirror; :meth:`rms_error_m` tells how well it fits.

        Parameters
        ----------
        tracker_points, scene_points
            ``(N, 3)`` arrays of the same points in the tracker frame and in scene space (m),
            ``N >= 3``, not all on one line.
        with_scale
            Fit the scale too (else it is 1: the tracker already reports metres).

        Raises
        ------
        CalibrationError
            Fewer than 3 points, shapes that differ, values that are not finite, or points
            that coincide or lie on one line.
        """
        try:
            tracker = np.asarray(tracker_points, dtype=np.float64)
            scene = np.asarray(scene_points, dtype=np.float64)
        except (TypeError, ValueError):
            raise CalibrationError("calibration points must be numbers") from None
        if tracker.ndim != 2 or tracker.shape[1:] != (3,) or scene.shape != tracker.shape:
            raise CalibrationError(
                f"calibration points must be two (N, 3) arrays of the same N, "
                f"not {tracker.shape} and {scene.shape}"
            )
        if tracker.shape[0] < 3:
            raise CalibrationError(f"calibration needs at least 3 points, got {tracker.shape[0]}")
        if not (np.isfinite(tracker).all() and np.isfinite(scene).all()):
            raise CalibrationError("calibration points must be finite")
        try:
            axis_matrix = _axis_matrix(axes)
        except ValueError as exc:
            raise CalibrationError(f"calibration: {exc}") from None
        swapped = tracker @ axis_matrix.T
        b = swapped - swapped.mean(axis=0)
        a = scene - scene.mean(axis=0)
        spread = np.linalg.svd(b, compute_uv=False)
        if spread[0] < _MIN_SPREAD or spread[1] < _MIN_PLANARITY * spread[0]:
            raise CalibrationError(
                "calibration points lie on one line (or coincide): measure at least 3 points "
                "that span a triangle"
            )
        with warnings.catch_warnings():
            # "not uniquely defined": only for mirrored data once the points span a triangle;
            # the fit is still a least-squares one and rms_error_m shows how bad it is
            warnings.simplefilter("ignore", UserWarning)
            rotation, _ = Rotation.align_vectors(a, b)
        rotated = rotation.apply(b)
        scale = float(np.sum(rotated * a) / np.sum(b * b)) if with_scale else 1.0
        if not scale > 0:
            raise CalibrationError(
                "calibration points do not fit a rotation (a mirrored tracker? give axes)"
            )
        translation = scene.mean(axis=0) - scale * rotation.apply(swapped.mean(axis=0))
        return cls(
            scale=scale,
            rotation=_as_quat(rotation.as_quat()),
            translation=(float(translation[0]), float(translation[1]), float(translation[2])),
            axes=axes,
        )

    def rms_error_m(self, tracker_points: npt.ArrayLike, scene_points: npt.ArrayLike) -> float:
        """Root-mean-square distance (m) between mapped tracker points and scene points."""
        tracker = np.asarray(tracker_points, dtype=np.float64).reshape(-1, 3)
        scene = np.asarray(scene_points, dtype=np.float64).reshape(-1, 3)
        mapped = np.array([self.apply_position(tuple(p)) for p in tracker]).reshape(-1, 3)
        return float(np.sqrt(np.mean(np.sum((mapped - scene) ** 2, axis=1))))

    # ------------------------------------------------------------------ files
    @classmethod
    def from_file(cls, path: Path | str, *, folder: Path | str | None = None) -> Calibration:
        """Read a calibration from a small TOML file.

        The keys (all optional; unknown keys are an error)::

            scale = 0.001                    # tracker units → m
            axes = ["x", "z", "-y"]          # tracker axes that become scene x, y, z
            rotation = [0.0, 0.0, 0.0, 1.0]  # quaternion (x, y, z, w), or:
            yaw_deg = 90.0                   # a rotation about scene +Y
            translation = [0.0, 0.0, 1.5]    # m, added last

        or, instead of ``scale``/``rotation``/``yaw_deg``/``translation``, measured points
        to fit (:meth:`fit`)::

            tracker_points = [[...], [...], [...]]
            scene_points = [[...], [...], [...]]

        Raises
        ------
        InputFileError, OutsideFolderError, InputLimitError
            Missing, not a regular file, outside ``folder``, larger than ``max_text_mb``,
            nested deeper than ``max_toml_depth``, not UTF-8.
        CalibrationError
            Not TOML, an unknown key, a value of the wrong type, or what the constructor or
            :meth:`fit` refuses.
        """
        what = "calibration file"
        data = read_bytes(path, "max_text_mb", folder=folder, what=what)
        try:
            table = parse_toml(decode_text(data, path, what=what), path, what=what)
        except tomllib.TOMLDecodeError as exc:
            raise CalibrationError(f"{path}: not a TOML {what} ({exc})") from None
        try:
            return cls._from_table(table)
        except CalibrationError as exc:
            message = str(exc).removeprefix("calibration: ")
            raise CalibrationError(f"{path}: {message}") from None

    @classmethod
    def _from_table(cls, table: Mapping[str, Any]) -> Calibration:
        unknown = sorted(k for k in table if k not in _FILE_KEYS)
        if unknown:
            shown = ", ".join(repr(k[:40]) for k in unknown[:3])
            raise CalibrationError(f"unknown key(s) {shown}; expected {', '.join(_FILE_KEYS)}")
        axes_value = table.get("axes", list(_IDENTITY_AXES))
        if not (
            isinstance(axes_value, list)
            and len(axes_value) == 3
            and all(isinstance(a, str) for a in axes_value)
        ):
            raise CalibrationError("axes must be a list of 3 strings such as ['x', 'z', '-y']")
        axes: Axes = (axes_value[0], axes_value[1], axes_value[2])
        if "tracker_points" in table or "scene_points" in table:
            clash = [k for k in ("scale", "rotation", "yaw_deg", "translation") if k in table]
            if clash:
                raise CalibrationError(f"give either points to fit or {', '.join(clash)}, not both")
            tracker = _points(table, "tracker_points")
            scene = _points(table, "scene_points")
            return cls.fit(tracker, scene, axes=axes)
        if "rotation" in table and "yaw_deg" in table:
            raise CalibrationError("give rotation or yaw_deg, not both")
        rotation: Quat = (0.0, 0.0, 0.0, 1.0)
        if "rotation" in table:
            rotation = _as_quat(_numbers(table, "rotation", 4))
        elif "yaw_deg" in table:
            yaw = _number(table, "yaw_deg")
            half = math.radians(yaw) / 2
            rotation = (0.0, math.sin(half), 0.0, math.cos(half))
        tx, ty, tz = _numbers(table, "translation", 3) if "translation" in table else (0, 0, 0)
        scale = _number(table, "scale") if "scale" in table else 1.0
        return cls(scale=scale, rotation=rotation, translation=(tx, ty, tz), axes=axes)

    def to_toml(self) -> str:
        """Return the text of a calibration file that :meth:`from_file` reads back exactly."""
        return (
            f"scale = {self.scale!r}\n"
            f"axes = [{', '.join(repr(a) for a in self.axes)}]\n"
            f"rotation = [{', '.join(repr(v) for v in self.rotation)}]\n"
            f"translation = [{', '.join(repr(v) for v in self.translation)}]\n"
        ).replace("'", '"')


def _number(table: Mapping[str, Any], key: str) -> float:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise CalibrationError(f"{key} must be a number")
    number = float(value)
    limit = current_limits().max_coordinate
    if not (math.isfinite(number) and abs(number) <= limit):
        raise CalibrationError(f"{key} must be finite and at most max_coordinate={limit}")
    return number


def _numbers(table: Mapping[str, Any], key: str, count: int) -> tuple[float, ...]:
    value = table[key]
    if not isinstance(value, list) or len(value) != count:
        raise CalibrationError(f"{key} must be a list of {count} numbers")
    return tuple(_number({key: v}, key) for v in value)


def _points(table: Mapping[str, Any], key: str) -> list[tuple[float, ...]]:
    value = table.get(key)
    if not isinstance(value, list) or not value:
        raise CalibrationError(f"{key} must be a list of [x, y, z] points")
    return [_numbers({key: p}, key, 3) for p in value]
