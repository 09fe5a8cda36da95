"""The :class:`Keyframes` motion: plays :class:`~woz_app.motion.clip.ClipData`.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Keyframes(clip, *, interpolation=None, layout=None, name=None)``
    ``clip``: a :class:`~woz_app.motion.clip.ClipData`; ``interpolation``: ``cubic`` |
    ``linear`` | ``step`` (or an :class:`~woz_app.motion.clip.Interpolation`) overriding every
    track's own, ``None`` keeps them; ``layout``: the channel layout (default: the standard one
    extended with the clip's names).
``Keyframes.from_keys(rotations=, weights=, root_position=, root_rotation=, *,
interpolation="cubic", duration=None, name=None, layout=None)``
    Inline keys: each a list of ``(t, value)`` pairs; rotation values are quaternions
    ``(x, y, z, w)`` (convert Euler angles with :func:`woz_app.motion.quat.from_euler`).
``Keyframes.from_file(src, *, loaders=None, base_dir=None, interpolation=None,
layout=None, name=None)``
    ``src``: a path, optionally with ``#clip`` (``file.glb#wave``); relative paths are
    resolved against ``base_dir``.  ``loaders``: a :class:`ClipLoaders` (or a mapping of
    suffix → loader); the default reads woz clip JSON only.  The app layer registers the
    BVH/glTF/VRMA loaders of ``woz_app.character`` so that ``motion`` never imports it.

Sampling is random access and costs one ``searchsorted`` per group of tracks (rotations,
weights, root position) plus a Horner evaluation, whatever the number of keys.  Before 0 the
first keys hold, past the last key of a track its last value holds.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from woz_app.motion.base import Motion
from woz_app.motion.clip import ClipData, Interpolation, Track, load_clip_json
from woz_app.motion.errors import ClipError
from woz_app.motion.interp import ClipSampler
from woz_app.motion.pose import BoolArray, ChannelLayout, FloatArray, Pose

__all__ = ["ClipLoader", "ClipLoaders", "Keyframes"]

ClipLoader = Callable[[Path, "str | None"], ClipData]
"""``loader(path, clip_name_or_None) -> ClipData``; raises ``ClipError`` (or any WozError)."""


def _json_loader(path: Path, fragment: str | None) -> ClipData:
    if fragment:
        raise ClipError(f"{path}: a woz clip file holds one clip; drop '#{fragment}'")
    return load_clip_json(path)


class ClipLoaders:
    """A registry of clip loaders by file suffix, with a cache of loaded clips.

    Parameters
    ----------
    loaders
        Extra ``suffix -> loader`` entries (suffixes like ``".bvh"``, matched
        case-insensitively, longest first).  ``.clip.json`` and ``.json`` are always known.
    cache
        Keep loaded clips (they are immutable) so that many copies of one clip read it once.
    """

    def __init__(
        self, loaders: Mapping[str, ClipLoader] | None = None, *, cache: bool = True
    ) -> None:
        self._loaders: dict[str, ClipLoader] = {".clip.json": _json_loader, ".json": _json_loader}
        for suffix, fn in (loaders or {}).items():
            self.register(suffix, fn)
        self._cache: dict[tuple[str, str | None], ClipData] | None = {} if cache else None

    def register(self, suffix: str, loader: ClipLoader) -> None:
        """Use ``loader`` for files whose name ends with ``suffix`` (e.g. ``".glb"``)."""
        key = suffix.lower()
        if not key.startswith("."):
            key = "." + key
        self._loaders[key] = loader

    @property
    def suffixes(self) -> frozenset[str]:
        """The suffixes a loader is registered for."""
        return frozenset(self._loaders)

    @staticmethod
    def split(src: str | Path, base_dir: str | Path | None = None) -> tuple[Path, str | None]:
        """Split ``path#clip`` into the path (joined to ``base_dir`` when relative) and clip."""
        text = str(src)
        fragment: str | None = None
        if "#" in text:
            text, fragment = text.rsplit("#", 1)
            fragment = fragment or None
        path = Path(text)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        return path, fragment

    def load(self, src: str | Path, base_dir: str | Path | None = None) -> ClipData:
        """Load ``src`` (``path`` or ``path#clip``), resolving it against ``base_dir``."""
        path, fragment = self.split(src, base_dir)
        key = (str(path.resolve()), fragment)
        if self._cache is not None and key in self._cache:
            return self._cache[key]
        name = path.name.lower()
        for suffix in sorted(self._loaders, key=len, reverse=True):
            if name.endswith(suffix):
                clip = self._loaders[suffix](path, fragment)
                break
        else:
            known = ", ".join(sorted(self._loaders))
            raise ClipError(f"{path}: no clip loader for this file type (known: {known})")
        if self._cache is not None:
            self._cache[key] = clip
        return clip


class Keyframes(Motion):
    """Keyframe data played as a motion (see the module docstring).

    Parameters
    ----------
    clip
        The keys.
    interpolation
        Override for every track's interpolation; ``None`` keeps each track's own.
    layout
        Channel layout; default the standard layout extended with the clip's names.
    name
        Motion name (default: the clip's name).
    """

    def __init__(
        self,
        clip: ClipData,
        *,
        interpolation: Interpolation | str | None = None,
        layout: ChannelLayout | None = None,
        name: str | None = None,
    ) -> None:
        self.clip = clip
        self.name = name if name is not None else clip.name
        self.interpolation: Interpolation | None = (
            interpolation
            if interpolation is None or isinstance(interpolation, Interpolation)
            else Interpolation.parse(interpolation)
        )
        self.layout = (layout or ChannelLayout.standard()).extended(
            clip.rotations.keys(), clip.weights.keys()
        )
        self._duration = clip.length
        self._rot_names = list(clip.rotations)
        self._w_names = list(clip.weights)
        tracks = list(clip.rotations.values())
        has_rr = clip.root_rotation is not None
        if clip.root_rotation is not None:
            tracks.append(clip.root_rotation)
        n_rot = len(tracks)
        tracks.extend(clip.weights.values())
        if clip.root_position is not None:
            tracks.append(clip.root_position)
        self._sampler = ClipSampler(
            tracks, [k < n_rot for k in range(len(tracks))], self.interpolation
        )
        self._n_rot = n_rot
        self._n_joint_tracks = len(self._rot_names)
        self._has_rr = has_rr
        self._has_rp = clip.root_position is not None
        self._w_start = 4 * n_rot
        self._w_end = self._w_start + len(self._w_names)
        self._layout_changed()

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_keys(
        cls,
        rotations: Mapping[str, Sequence[tuple[float, npt.ArrayLike]]] | None = None,
        weights: Mapping[str, Sequence[tuple[float, float]]] | None = None,
        root_position: Sequence[tuple[float, npt.ArrayLike]] | None = None,
        root_rotation: Sequence[tuple[float, npt.ArrayLike]] | None = None,
        *,
        interpolation: Interpolation | str = Interpolation.CUBIC,
        duration: float | None = None,
        name: str | None = None,
        layout: ChannelLayout | None = None,
    ) -> Keyframes:
        """Build a clip from inline ``(t, value)`` keys (see the module docstring).

        Keys of one channel may come in any order; two keys at the same time are an error.
        """
        interp = (
            interpolation
            if isinstance(interpolation, Interpolation)
            else Interpolation.parse(interpolation)
        )

        def track(keys: Sequence[tuple[float, npt.ArrayLike]], width: int, what: str) -> Track:
            if not keys:
                raise ClipError(f"{what}: no keys")
            ordered = sorted(keys, key=lambda k: float(k[0]))
            times = np.array([float(k[0]) for k in ordered])
            try:
                values = np.array(
                    [np.asarray(k[1], dtype=np.float64).reshape(width) for k in ordered]
                )
            except ValueError:
                raise ClipError(f"{what}: every key needs {width} number(s)") from None
            if np.any(np.diff(times) == 0):
                raise ClipError(f"{what}: two keys at the same time")
            try:
                return Track(times, values, interp)
            except ClipError as exc:
                raise ClipError(f"{what}: {exc}") from None

        clip = ClipData(
            name=name or "keys",
            rotations={j: track(k, 4, f"joint '{j}'") for j, k in (rotations or {}).items()},
            weights={
                m: track([(t, [v]) for t, v in k], 1, f"morph '{m}'")
                for m, k in (weights or {}).items()
            },
            root_position=track(root_position, 3, "root position") if root_position else None,
            root_rotation=track(root_rotation, 4, "root rotation") if root_rotation else None,
            duration=duration,
        )
        return cls(clip, name=name, layout=layout)

    @classmethod
    def from_file(
        cls,
        src: str | Path,
        *,
        loaders: ClipLoaders | Mapping[str, ClipLoader] | None = None,
        base_dir: str | Path | None = None,
        interpolation: Interpolation | str | None = None,
        layout: ChannelLayout | None = None,
        name: str | None = None,
    ) -> Keyframes:
        """Load a clip file (``path`` or ``path#clip``) with the given loaders."""
        reg = loaders if isinstance(loaders, ClipLoaders) else ClipLoaders(loaders)
        clip = reg.load(src, base_dir)
        return cls(clip, interpolation=interpolation, layout=layout, name=name)

    # ------------------------------------------------------------------ layout
    def _layout_changed(self) -> None:
        lay = self.layout
        self._rot_template = np.zeros((lay.n_joints, 4))
        self._rot_template[:, 3] = 1.0
        self._w_template = np.zeros(lay.n_morphs)
        self._j_idx = np.array([lay.joint_index[n] for n in self._rot_names], dtype=np.intp)
        self._w_idx = np.array([lay.morph_index[m] for m in self._w_names], dtype=np.intp)
        # every joint / every morph keyed: the sampled block is the whole array, in order
        self._j_all = bool(np.array_equal(self._j_idx, np.arange(lay.n_joints)))
        self._w_all = bool(np.array_equal(self._w_idx, np.arange(lay.n_morphs)))
        jmask = np.zeros(lay.n_joints, dtype=bool)
        mmask = np.zeros(lay.n_morphs, dtype=bool)
        jmask[self._j_idx] = True
        mmask[self._w_idx] = True
        jmask.setflags(write=False)
        mmask.setflags(write=False)
        self._jmask: BoolArray = jmask
        self._mmask: BoolArray = mmask
        self._any_j = bool(jmask.any())
        self._any_m = bool(mmask.any())

    # ------------------------------------------------------------------ motion
    @property
    def duration(self) -> float:
        """The clip's duration in seconds."""
        return self._duration

    def sample(self, t: float) -> Pose:
        """Return the pose at clip time ``t`` (keys hold outside their range)."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        flat = self._sampler(t)
        root_rot: FloatArray | None = None
        nj = self._n_joint_tracks
        if self._n_rot:
            q = flat[: 4 * self._n_rot].reshape(-1, 4)
            q /= np.sqrt(np.vecdot(q, q))[:, None]
            if self._has_rr:
                root_rot = q[nj]
        if self._j_all:
            rot = q[:nj] if nj else self._rot_template.copy()
        else:
            rot = self._rot_template.copy()
            if nj:
                rot[self._j_idx] = q[:nj]
        if self._w_all:
            weights = flat[self._w_start : self._w_end]
        else:
            weights = self._w_template.copy()
            if self._w_idx.size:
                weights[self._w_idx] = flat[self._w_start : self._w_end]
        root_pos = flat[self._w_end :] if self._has_rp else None
        return Pose(
            self.layout,
            rot,
            self._jmask,
            weights,
            self._mmask,
            root_pos,
            root_rot,
            any_joint=self._any_j,
            any_morph=self._any_m,
        )
