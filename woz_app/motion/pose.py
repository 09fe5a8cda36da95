"""The character state at one instant: :class:`Pose` over a :class:`ChannelLayout`.

A pose has three kinds of channel (DESIGN §3.1):

* the root: ``root_position`` (metres, scene space) and ``root_rotation`` (unit quaternion,
  ``(x, y, z, w)``), where the character stands and faces;
* joints: one unit quaternion per joint, **relative to the rest pose** (identity = rest),
  expressed in the joint's *world-aligned rest frame* (the VRM "normalised humanoid"
  convention, see ``docs/conventions.md``) so that the same rotation means the same movement on
  any skeleton;
* morphs: one float weight per expression or morph name.

Internally a pose is a handful of numpy arrays indexed by a :class:`ChannelLayout`, with a
boolean mask saying which channels the pose *defines*.  A channel a pose does not define falls
through combinators (the other operand wins).  The public accessors are views on those arrays.

Poses are treated as immutable values: nothing in the motion model writes into a pose it did
not just create, and the arrays handed out by accessors must not be modified by callers.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Final

import numpy as np
import numpy.typing as npt

from woz_app.motion.arrays import BoolArray, FloatArray
from woz_app.motion.errors import MotionError
from woz_app.motion.names import EXPRESSION_PRESETS, HUMANOID_BONES

__all__ = ["IDENTITY_QUAT", "BoolArray", "ChannelLayout", "FloatArray", "Pose"]


IDENTITY_QUAT: Final = np.array([0.0, 0.0, 0.0, 1.0])
"""The identity rotation in ``(x, y, z, w)`` order.  Do not modify."""
IDENTITY_QUAT.setflags(write=False)

_ZERO3: Final = np.zeros(3)
_ZERO3.setflags(write=False)


class ChannelLayout:
    """An immutable, ordered set of joint and morph names: the index space of a :class:`Pose`.

    Every motion in one behaviour tree shares one layout, so combining poses is elementwise
    array arithmetic.  :meth:`standard` holds the 55 VRM humanoid bones and the 18 expression
    presets; :meth:`extended` adds custom names (a new layout; this one is unchanged).

    Parameters
    ----------
    joints
        Joint names in index order; duplicates are an error.
    morphs
        Morph/expression names in index order; duplicates are an error.
    """

    __slots__ = ("_hash", "_maps", "joint_index", "joints", "morph_index", "morphs")

    def __init__(self, joints: Iterable[str], morphs: Iterable[str]) -> None:
        self.joints: tuple[str, ...] = tuple(joints)
        self.morphs: tuple[str, ...] = tuple(morphs)
        self.joint_index: dict[str, int] = {n: i for i, n in enumerate(self.joints)}
        self.morph_index: dict[str, int] = {n: i for i, n in enumerate(self.morphs)}
        if len(self.joint_index) != len(self.joints):
            raise MotionError("ChannelLayout: duplicate joint names")
        if len(self.morph_index) != len(self.morphs):
            raise MotionError("ChannelLayout: duplicate morph names")
        self._hash = hash((self.joints, self.morphs))
        self._maps: dict[ChannelLayout, _LayoutMap] = {}

    def map_from(self, source: ChannelLayout) -> _LayoutMap:
        """Index arrays that re-index poses on ``source`` onto this layout (cached)."""
        m = self._maps.get(source)
        if m is None:
            m = _LayoutMap(source, self)
            if len(self._maps) < 64:
                self._maps[source] = m
        return m

    @classmethod
    def standard(cls) -> ChannelLayout:
        """Return the layout of the VRM humanoid bones and expression presets."""
        return _STANDARD

    def extended(self, joints: Iterable[str] = (), morphs: Iterable[str] = ()) -> ChannelLayout:
        """Return a layout with these names appended where missing (``self`` if none are)."""
        new_joints = [j for j in dict.fromkeys(joints) if j not in self.joint_index]
        new_morphs = [m for m in dict.fromkeys(morphs) if m not in self.morph_index]
        if not new_joints and not new_morphs:
            return self
        return ChannelLayout(self.joints + tuple(new_joints), self.morphs + tuple(new_morphs))

    def union(self, other: ChannelLayout) -> ChannelLayout:
        """Return a layout holding this layout's names followed by the other's new ones."""
        if other is self:
            return self
        return self.extended(other.joints, other.morphs)

    @property
    def n_joints(self) -> int:
        """Number of joint channels."""
        return len(self.joints)

    @property
    def n_morphs(self) -> int:
        """Number of morph channels."""
        return len(self.morphs)

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if not isinstance(other, ChannelLayout):
            return NotImplemented
        return self.joints == other.joints and self.morphs == other.morphs

    def __hash__(self) -> int:
        return self._hash

    def __repr__(self) -> str:
        return f"ChannelLayout({self.n_joints} joints, {self.n_morphs} morphs)"


class _LayoutMap:
    """Where each channel of a source layout lives in a target layout."""

    __slots__ = ("j_dst", "j_missing", "j_src", "m_dst", "m_missing", "m_src")

    def __init__(self, src: ChannelLayout, dst: ChannelLayout) -> None:
        js = [(i, dst.joint_index[n]) for i, n in enumerate(src.joints) if n in dst.joint_index]
        ms = [(i, dst.morph_index[n]) for i, n in enumerate(src.morphs) if n in dst.morph_index]
        self.j_src = np.array([a for a, _ in js], dtype=np.intp)
        self.j_dst = np.array([b for _, b in js], dtype=np.intp)
        self.m_src = np.array([a for a, _ in ms], dtype=np.intp)
        self.m_dst = np.array([b for _, b in ms], dtype=np.intp)
        self.j_missing = np.ones(src.n_joints, dtype=bool)
        self.j_missing[self.j_src] = False
        self.m_missing = np.ones(src.n_morphs, dtype=bool)
        self.m_missing[self.m_src] = False


_STANDARD: Final = ChannelLayout(HUMANOID_BONES, EXPRESSION_PRESETS)


class Pose:
    """The state of one character at one instant.

    Build poses with :meth:`from_channels` (by name), :meth:`empty` (defines nothing) or
    :meth:`neutral` (defines every channel as rest); the array constructor is for motion
    implementations and takes ownership of the arrays it is given.

    Parameters
    ----------
    layout
        The channel index space.
    rotations
        ``(n_joints, 4)`` unit quaternions ``(x, y, z, w)``, rest-relative.
    joint_mask
        ``(n_joints,)`` which joints this pose defines.
    weights
        ``(n_morphs,)`` morph weights (usually in ``[0, 1]``; not clamped here).
    morph_mask
        ``(n_morphs,)`` which morphs this pose defines.
    root_position
        ``(3,)`` metres in scene space, or ``None`` if the pose does not define it.
    root_rotation
        ``(4,)`` unit quaternion, or ``None`` if the pose does not define it.
    any_joint, any_morph
        Optional precomputed ``joint_mask.any()`` / ``morph_mask.any()`` (a speed hint).

    Channels a pose does not define hold the neutral value (identity rotation, weight 0);
    the motion model keeps this invariant so that composition needs no masking.
    """

    __slots__ = (
        "_any_j",
        "_any_m",
        "_root_position",
        "_root_rotation",
        "joint_mask",
        "layout",
        "morph_mask",
        "rotations",
        "weights",
    )

    def __init__(
        self,
        layout: ChannelLayout,
        rotations: FloatArray,
        joint_mask: BoolArray,
        weights: FloatArray,
        morph_mask: BoolArray,
        root_position: FloatArray | None = None,
        root_rotation: FloatArray | None = None,
        *,
        any_joint: bool | None = None,
        any_morph: bool | None = None,
    ) -> None:
        self.layout = layout
        self.rotations = rotations
        self.joint_mask = joint_mask
        self.weights = weights
        self.morph_mask = morph_mask
        self._root_position = root_position
        self._root_rotation = root_rotation
        self._any_j = any_joint
        self._any_m = any_morph

    # ------------------------------------------------------------------ constructors
    @classmethod
    def empty(cls, layout: ChannelLayout | None = None) -> Pose:
        """Return a pose that defines no channel."""
        lay = layout or _STANDARD
        rotations = np.zeros((lay.n_joints, 4))
        rotations[:, 3] = 1.0
        return cls(
            lay,
            rotations,
            np.zeros(lay.n_joints, dtype=bool),
            np.zeros(lay.n_morphs),
            np.zeros(lay.n_morphs, dtype=bool),
        )

    @classmethod
    def neutral(cls, layout: ChannelLayout | None = None) -> Pose:
        """Return the rest pose: every channel defined, identity rotations, zero weights/root."""
        lay = layout or _STANDARD
        rotations = np.zeros((lay.n_joints, 4))
        rotations[:, 3] = 1.0
        return cls(
            lay,
            rotations,
            np.ones(lay.n_joints, dtype=bool),
            np.zeros(lay.n_morphs),
            np.ones(lay.n_morphs, dtype=bool),
            np.zeros(3),
            IDENTITY_QUAT.copy(),
        )

    @classmethod
    def from_channels(
        cls,
        *,
        rotations: Mapping[str, npt.ArrayLike] | None = None,
        weights: Mapping[str, float] | None = None,
        root_position: npt.ArrayLike | None = None,
        root_rotation: npt.ArrayLike | None = None,
        layout: ChannelLayout | None = None,
    ) -> Pose:
        """Build a pose by channel name.

        Names missing from ``layout`` (default: the standard layout) extend it.  Quaternions
        are normalised; a zero-length quaternion is an error.
        """
        rotations = dict(rotations or {})
        weights = dict(weights or {})
        lay = (layout or _STANDARD).extended(rotations.keys(), weights.keys())
        pose = cls.empty(lay)
        for name, q in rotations.items():
            i = lay.joint_index[name]
            pose.rotations[i] = _unit(q, f"rotation of '{name}'")
            pose.joint_mask[i] = True
        for name, w in weights.items():
            i = lay.morph_index[name]
            pose.weights[i] = float(w)
            pose.morph_mask[i] = True
        if root_position is not None:
            rp = np.asarray(root_position, dtype=np.float64).reshape(-1)
            if rp.shape != (3,):
                raise MotionError(f"root_position must have 3 components, got {rp.shape}")
            pose._root_position = rp.copy()
        if root_rotation is not None:
            pose._root_rotation = _unit(root_rotation, "root_rotation")
        return pose

    # ------------------------------------------------------------------ fast flags
    @property
    def any_joint(self) -> bool:
        """Whether the pose defines at least one joint (cached)."""
        v = self._any_j
        if v is None:
            v = self._any_j = bool(self.joint_mask.any())
        return v

    @property
    def any_morph(self) -> bool:
        """Whether the pose defines at least one morph (cached)."""
        v = self._any_m
        if v is None:
            v = self._any_m = bool(self.morph_mask.any())
        return v

    # ------------------------------------------------------------------ public accessors
    @property
    def root_position(self) -> FloatArray:
        """Root position ``(3,)`` in metres; zeros if the pose does not define it."""
        return _ZERO3 if self._root_position is None else self._root_position

    @property
    def root_rotation(self) -> FloatArray:
        """Root rotation ``(4,)`` ``(x, y, z, w)``; identity if the pose does not define it."""
        return IDENTITY_QUAT if self._root_rotation is None else self._root_rotation

    @property
    def has_root(self) -> bool:
        """Whether the pose defines the root position or the root rotation."""
        return self._root_position is not None or self._root_rotation is not None

    @property
    def has_root_position(self) -> bool:
        """Whether the pose defines the root position."""
        return self._root_position is not None

    @property
    def has_root_rotation(self) -> bool:
        """Whether the pose defines the root rotation."""
        return self._root_rotation is not None

    @property
    def defined_root_position(self) -> FloatArray | None:
        """The root position if defined, else ``None`` (for combinators)."""
        return self._root_position

    @property
    def defined_root_rotation(self) -> FloatArray | None:
        """The root rotation if defined, else ``None`` (for combinators)."""
        return self._root_rotation

    def rotation(self, joint: str) -> FloatArray:
        """Return the rest-relative rotation ``(4,)`` of ``joint``; identity if undefined."""
        i = self.layout.joint_index.get(joint)
        if i is None or not self.joint_mask[i]:
            return IDENTITY_QUAT
        row: FloatArray = self.rotations[i]
        return row

    def weight(self, morph: str) -> float:
        """Return the weight of ``morph``; 0.0 if undefined."""
        i = self.layout.morph_index.get(morph)
        if i is None or not self.morph_mask[i]:
            return 0.0
        return float(self.weights[i])

    @property
    def joints(self) -> frozenset[str]:
        """Names of the joints this pose defines."""
        names = self.layout.joints
        return frozenset(names[i] for i in np.flatnonzero(self.joint_mask))

    @property
    def morphs(self) -> frozenset[str]:
        """Names of the morphs this pose defines."""
        names = self.layout.morphs
        return frozenset(names[i] for i in np.flatnonzero(self.morph_mask))

    # ------------------------------------------------------------------ helpers
    def with_layout(self, layout: ChannelLayout) -> Pose:
        """Return this pose re-indexed onto ``layout`` (which must contain its defined names).

        Returns ``self`` when the layout is already the same.
        """
        if layout is self.layout or layout == self.layout:
            return self
        m = layout.map_from(self.layout)
        bad_j = self.joint_mask & m.j_missing
        if bad_j.any():
            name = self.layout.joints[int(np.flatnonzero(bad_j)[0])]
            raise MotionError(f"joint '{name}' is not in the target layout")
        bad_m = self.morph_mask & m.m_missing
        if bad_m.any():
            name = self.layout.morphs[int(np.flatnonzero(bad_m)[0])]
            raise MotionError(f"morph '{name}' is not in the target layout")
        out = Pose.empty(layout)
        out.rotations[m.j_dst] = self.rotations[m.j_src]
        out.joint_mask[m.j_dst] = self.joint_mask[m.j_src]
        out.weights[m.m_dst] = self.weights[m.m_src]
        out.morph_mask[m.m_dst] = self.morph_mask[m.m_src]
        out._root_position = self._root_position
        out._root_rotation = self._root_rotation
        return out

    def as_dict(self) -> dict[str, object]:
        """Return the defined channels as plain Python data (for logs, tests and JSON)."""
        return {
            "root_position": None if self._root_position is None else self._root_position.tolist(),
            "root_rotation": None if self._root_rotation is None else self._root_rotation.tolist(),
            "rotations": {
                self.layout.joints[i]: self.rotations[i].tolist()
                for i in np.flatnonzero(self.joint_mask)
            },
            "weights": {
                self.layout.morphs[i]: float(self.weights[i])
                for i in np.flatnonzero(self.morph_mask)
            },
        }

    def __repr__(self) -> str:
        return (
            f"Pose({int(self.joint_mask.sum())} joints, {int(self.morph_mask.sum())} morphs, "
            f"root={'yes' if self.has_root else 'no'})"
        )


def _unit(q: npt.ArrayLike, what: str) -> FloatArray:
    arr = np.asarray(q, dtype=np.float64).reshape(-1)
    if arr.shape != (4,):
        raise MotionError(f"{what} must be a quaternion (x, y, z, w), got shape {arr.shape}")
    norm = math.sqrt(float(np.dot(arr, arr)))
    if not np.isfinite(norm) or norm < 1e-12:
        raise MotionError(f"{what} is not a valid rotation: {arr.tolist()}")
    out: FloatArray = arr / norm
    return out
