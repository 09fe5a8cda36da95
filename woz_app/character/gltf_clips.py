"""A model's own glTF animations → :class:`~woz_app.motion.clip.ClipData` (the Pose convention).

Each rotation channel becomes a rest-relative rotation in the joint's world-aligned rest frame
(``docs/conventions.md``).  For a channel ``j`` whose nearest channel ancestor is ``p`` the Pose
rotation is ``q_j = D_p⁻¹ · D_j = G_p · (∏ local_i(t) along the path p→j) · G_j⁻¹`` (``G`` the
global rest rotations, ``p`` = the skeleton root frame at the top), which folds animated
intermediate nodes that get no channel into their channel descendants.

Exactness
---------
When at most one node on that path is animated, ``q_j(t) = A · local_k(t) · B`` with constant
``A`` and ``B``: a *linear* map of quaternion components.  Keys, STEP/LINEAR/CUBICSPLINE and the
CUBICSPLINE tangents (quaternion units per second) are then converted **exactly** by that same
map (Hermite evaluation and normalisation commute with it).  Otherwise (two or more animated
nodes on a path, and the hips' heading split below when it is not per-key) the channel is
**resampled**: the glTF samplers are evaluated (glTF Appendix C) at the union of their key
times and a ``rate`` Hz grid, and written as LINEAR (STEP if every source is STEP) tracks.

Channels
--------
* ``joints="humanoid"`` (default): one channel per humanoid bone, named by the bone; the clip
  transfers to any humanoid character.  ``joints="all"``: additionally every other animated node,
  named by its (unique) node name, so the file's own clip plays on its own skeleton; the Pose
  layout extends itself with these names.
* Root: if ``hips`` is mapped and is the top channel, its world delta is split into the heading
  (``root_rotation``) and the remainder (``hips``), and ``root_position(t) = p_hips(t) −
  heading(t) · p_hips_rest`` (character space, metres; zero at rest).  A LINEAR/STEP hips
  rotation is split per key (its keys kept); CUBICSPLINE, or animated hips ancestors, resample.
  Translations of other nodes and every ``scale`` channel have no Pose channel and are dropped.
* ``weights`` channels → one morph track per target, named by the mesh's target names
  (CUBICSPLINE tangents kept); a name already taken by an earlier mesh is skipped.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from woz_app.character.model import Animation, AnimationChannel, Character
from woz_app.character.retarget import heading_split
from woz_app.errors import InputLimitError
from woz_app.limits import Limits, current_limits
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray, IntArray
from woz_app.motion.clip import ClipData, Interpolation, Track
from woz_app.motion.errors import ClipError

__all__ = ["animation_clip", "character_clips", "sample_channel_at"]

_BLOCK = 65_536
"""Samples per block where resampling builds a matrix per sample."""

_INTERP = {
    "STEP": Interpolation.STEP,
    "LINEAR": Interpolation.LINEAR,
    "CUBICSPLINE": Interpolation.CUBIC,
}


def character_clips(character: Character, *, joints: str = "humanoid") -> dict[str, ClipData]:
    """Every animation of a model as a clip, by animation name (see :func:`animation_clip`)."""
    return {a.name: animation_clip(character, a, joints=joints) for a in character.animations}


def animation_clip(
    character: Character,
    animation: str | Animation,
    *,
    joints: str = "humanoid",
    humanoid: Mapping[str, int] | None = None,
    name: str | None = None,
    rate: float = 60.0,
) -> ClipData:
    """Convert one of a model's animations to a clip (module docstring for the rules).

    Parameters
    ----------
    character
        The loaded model (its skeleton gives the rest pose).
    animation
        The animation or its name.
    joints
        ``"humanoid"`` or ``"all"``.
    humanoid
        Bone → node index; default the skeleton's humanoid map.
    name
        Clip name; default the animation's name.
    rate
        Resampling rate in Hz where exact conversion is impossible.

    Raises
    ------
    ClipError
        Unknown animation name or option.
    InputLimitError
        Resampling would make more than ``max_clip_keys`` keys (all tracks together).
    """
    anim = character.animation(animation) if isinstance(animation, str) else animation
    if anim is None:
        known = ", ".join(a.name for a in character.animations) or "none"
        raise ClipError(f"{character.path}: no animation '{animation}' (known: {known})")
    if joints not in ("humanoid", "all"):
        raise ClipError(f"joints must be 'humanoid' or 'all', got '{joints}'")
    if not (rate > 0 and np.isfinite(rate)):
        raise ClipError(f"resampling rate must be a positive number, got {rate}")
    return _Converter(character, anim, joints, humanoid, rate).run(name or anim.name)


class _Converter:
    def __init__(
        self,
        character: Character,
        anim: Animation,
        joints: str,
        humanoid: Mapping[str, int] | None,
        rate: float,
    ) -> None:
        self.character = character
        self.anim = anim
        self.rate = rate
        self.limits = current_limits()
        self.resampled_keys = 0
        skel = character.skeleton
        self.parents = [int(p) for p in skel.parents]
        self.rest_rot = skel.rest.rotations
        self.g = skel.rest_global_rotation
        self.rest_global = skel.rest_global
        self.root_rot = quat.rotation_of(skel.root_matrix)
        hmap = dict(skel.humanoid if humanoid is None else humanoid)
        self.bone_of = {node: bone for bone, node in hmap.items()}
        self.hips = hmap.get("hips")
        self.by_path: dict[str, dict[int, AnimationChannel]] = {}
        for ch in anim.channels:
            self.by_path.setdefault(ch.path, {})[ch.node] = ch
        rot = self.by_path.get("rotation", {})
        self.channel_name: dict[int, str] = dict(self.bone_of.items())
        if joints == "all":
            for node in rot:
                self.channel_name.setdefault(node, skel.names[node])

    # ------------------------------------------------------------------ structure
    def _path(self, node: int) -> tuple[int | None, list[int]]:
        """Nearest channel ancestor of ``node`` and the nodes from below it down to ``node``."""
        path = [node]
        p = self.parents[node]
        while p >= 0 and p not in self.channel_name:
            path.append(p)
            p = self.parents[p]
        path.reverse()
        return (p if p >= 0 else None), path

    def _top_rotation(self, p: int | None) -> FloatArray:
        return self.root_rot if p is None else self.g[p]

    def run(self, name: str) -> ClipData:
        rot = self.by_path.get("rotation", {})
        rotations: dict[str, Track] = {}
        root_position = root_rotation = None
        for node, cname in self.channel_name.items():
            parent, path = self._path(node)
            animated = [n for n in path if n in rot]
            top_hips = node == self.hips and parent is None
            if top_hips:
                root_position, root_rotation, hips = self._hips(node, path)
                if hips is not None:
                    rotations[cname] = hips
            elif animated:
                rotations[cname] = self._rotation_track(node, parent, path, animated)
        return ClipData(
            name=name,
            rotations=rotations,
            weights=self._weights(),
            root_position=root_position,
            root_rotation=root_rotation,
            duration=self.anim.duration,
        )

    # ------------------------------------------------------------------ rotations
    def _rotation_track(
        self, node: int, parent: int | None, path: list[int], animated: list[int]
    ) -> Track:
        rot = self.by_path["rotation"]
        if len(animated) == 1:
            k = animated[0]
            a, b = self._linear_map(node, parent, path, k)
            ch = rot[k]
            return _mapped_track(ch, a, b)
        times, interp = self._grid([rot[n] for n in animated])
        return Track(times, quat.make_continuous(self._delta(node, parent, path, times)), interp)

    def _linear_map(
        self, node: int, parent: int | None, path: list[int], k: int
    ) -> tuple[FloatArray, FloatArray]:
        """Return ``A, B`` with ``q = A · local_k · B`` (``k``: the animated node on the path)."""
        a = self._top_rotation(parent)
        i = path.index(k)
        for n in path[:i]:
            a = quat.mul(a, self.rest_rot[n])
        b = np.array([0.0, 0.0, 0.0, 1.0])
        for n in path[i + 1 :]:
            b = quat.mul(b, self.rest_rot[n])
        return a, quat.mul(b, quat.conj(self.g[node]))

    def _delta(
        self, node: int, parent: int | None, path: list[int], times: FloatArray
    ) -> FloatArray:
        """``(n, 4)`` Pose rotations of a channel sampled at ``times`` (glTF evaluation)."""
        rot = self.by_path.get("rotation", {})
        q = np.broadcast_to(self._top_rotation(parent), (times.size, 4)).copy()
        for n in path:
            local = sample_channel_at(rot[n], times) if n in rot else self.rest_rot[n]
            q = quat.mul(q, local)
        return quat.normalize(quat.mul(q, quat.conj(self.g[node])))

    def _grid(
        self, channels: Sequence[AnimationChannel], tracks: int = 1
    ) -> tuple[FloatArray, Interpolation]:
        """Resampling times for ``channels`` (keys ∪ a ``rate`` grid) for ``tracks`` tracks.

        The keys this makes (``tracks`` × times) count against ``max_clip_keys`` before
        anything is allocated.
        """
        keys = np.concatenate([c.times for c in channels])
        end = max(self.anim.duration, float(keys.max()))
        n = int(np.ceil(end * self.rate - 1e-9)) + 1
        # resampling is where a short file could ask for many keys: count them first
        self.resampled_keys += (n + keys.size) * tracks
        if self.resampled_keys > self.limits.max_clip_keys:
            raise InputLimitError(
                f"{self.character.path}: animation '{self.anim.name}' resampled at "
                f"{self.rate:g} Hz needs {self.resampled_keys} keys or more, more than the limit "
                f"max_clip_keys={self.limits.max_clip_keys}; "
                + Limits.how_to_raise("max_clip_keys")
            )
        grid = np.linspace(0.0, end, max(n, 1)) if end > 0 else np.zeros(1)
        times = np.unique(np.concatenate([keys, grid]))
        steps = all(c.interpolation == "STEP" for c in channels)
        return times, Interpolation.STEP if steps else Interpolation.LINEAR

    # ------------------------------------------------------------------ hips and root
    def _hips(self, node: int, path: list[int]) -> tuple[Track | None, Track | None, Track | None]:
        rot = self.by_path.get("rotation", {})
        others = [
            c
            for n in path
            for p in ("rotation", "translation", "scale")
            if not (n == node and p in ("rotation", "translation"))
            and (c := self.by_path.get(p, {}).get(n)) is not None
            and self._moves(c)
        ]
        ancestors_moved = bool(others)
        r_ch = rot.get(node)
        t_ch = self.by_path.get("translation", {}).get(node)
        if r_ch is None and t_ch is None and not ancestors_moved:
            return None, None, None
        p_rest = self.rest_global[node, :3, 3]
        parent = self.parents[node]
        parent_mat = self.rest_global[parent] if parent >= 0 else self._root_matrix()
        if not ancestors_moved and r_ch is None and t_ch is not None:
            # heading stays identity: root_position = M_parent · t(t) − p_rest, a linear map
            lin = parent_mat[:3, :3]
            return _affine_track(t_ch, lin, parent_mat[:3, 3] - p_rest), None, None
        simple = (
            not ancestors_moved
            and r_ch is not None
            and r_ch.interpolation in ("LINEAR", "STEP")
            and (
                t_ch is None
                or (
                    t_ch.interpolation == r_ch.interpolation
                    and np.array_equal(t_ch.times, r_ch.times)
                )
            )
        )
        if simple:
            assert r_ch is not None
            times, interp = r_ch.times, _INTERP[r_ch.interpolation]
        else:
            chans = [c for c in (r_ch, t_ch, *others) if c is not None]
            times, interp = self._grid(chans, tracks=3)  # root position, heading, hips
        keep = _unique_last(times)
        times = times[keep]
        total = self._delta(node, None, path, times)
        heading, remainder = heading_split(total)
        positions = self._hips_world(node, path, times) - quat.rotate(heading, p_rest)
        return (
            Track(times, positions, interp),
            Track(times, heading, interp),
            Track(times, remainder, interp),
        )

    def _moves(self, ch: AnimationChannel) -> bool:
        """Whether a channel changes its node (constant rest-valued T/S channels do not)."""
        rest = {
            "translation": self.character.skeleton.rest.translations,
            "rotation": self.rest_rot,
            "scale": self.character.skeleton.rest.scales,
        }[ch.path][ch.node]
        vals = ch.values[:, 1] if ch.interpolation == "CUBICSPLINE" else ch.values
        if ch.path == "rotation":
            return bool(np.any(np.abs(np.abs(vals @ rest) - 1.0) > 1e-9))
        return bool(np.any(np.abs(vals - rest) > 1e-9))

    def _root_matrix(self) -> FloatArray:
        return np.asarray(self.character.skeleton.root_matrix, dtype=np.float64)

    def _hips_world(self, node: int, path: list[int], times: FloatArray) -> FloatArray:
        """``(n, 3)`` world (character-space) hips positions, evaluating T/R/S on the chain."""
        chain = [node]
        p = self.parents[node]
        while p >= 0:
            chain.append(p)
            p = self.parents[p]
        chain.reverse()
        skel = self.character.skeleton
        out = np.empty((times.size, 3))
        # in blocks: a (n, 4, 4) matrix stack per chain node would be 128 bytes a sample
        for start in range(0, times.size, _BLOCK):
            block = times[start : start + _BLOCK]
            mats = np.broadcast_to(self._root_matrix(), (block.size, 4, 4)).copy()
            for n in chain:
                t = self._sample_or(n, "translation", block, skel.rest.translations[n])
                r = self._sample_or(n, "rotation", block, skel.rest.rotations[n])
                s = self._sample_or(n, "scale", block, skel.rest.scales[n])
                mats = mats @ quat.compose_trs(t, quat.normalize(r), s)
            out[start : start + block.size] = mats[:, :3, 3]
        return out

    def _sample_or(self, node: int, path: str, times: FloatArray, rest: FloatArray) -> FloatArray:
        ch = self.by_path.get(path, {}).get(node)
        if ch is None:
            return np.broadcast_to(rest, (times.size, rest.size)).copy()
        return sample_channel_at(ch, times)

    # ------------------------------------------------------------------ morphs
    def _weights(self) -> dict[str, Track]:
        out: dict[str, Track] = {}
        for node, ch in self.by_path.get("weights", {}).items():
            mesh = next((m for m in self.character.meshes if m.node == node), None)
            if mesh is None:
                continue
            keep = _unique_last(ch.times)
            interp = _INTERP[ch.interpolation]
            for i, target in enumerate(mesh.target_names):
                if target in out:
                    continue
                if ch.interpolation == "CUBICSPLINE":
                    if i >= ch.values.shape[2]:
                        continue
                    vals = ch.values[keep]
                    out[target] = Track(
                        ch.times[keep], vals[:, 1, i], interp, vals[:, 0, i : i + 1],
                        vals[:, 2, i : i + 1],
                    )  # fmt: skip
                elif i < ch.values.shape[1]:
                    out[target] = Track(ch.times[keep], ch.values[keep, i], interp)
        return out


def _unique_last(times: FloatArray) -> IntArray:
    """Return indices keeping the last of equal consecutive times (glTF allows equal times)."""
    t = np.asarray(times)
    if t.size < 2:
        return np.arange(t.size)
    return np.flatnonzero(np.append(np.diff(t) > 0, True))


def _mapped_track(ch: AnimationChannel, a: FloatArray, b: FloatArray) -> Track:
    """Rotation track ``A · v · B`` of a channel, tangents mapped alike (exact)."""
    keep = _unique_last(ch.times)
    times = ch.times[keep]
    interp = _INTERP[ch.interpolation]
    if ch.interpolation == "CUBICSPLINE":
        vals = ch.values[keep]
        tin, v, tout = (quat.mul(quat.mul(a, vals[:, i]), b) for i in range(3))
        return Track(times, v, interp, tin, tout)
    values = quat.mul(quat.mul(a, quat.normalize(ch.values[keep])), b)
    return Track(
        times, values if interp is Interpolation.CUBIC else quat.make_continuous(values), interp
    )


def _affine_track(ch: AnimationChannel, lin: FloatArray, off: FloatArray) -> Track:
    """Position track ``lin · v + off`` of a translation channel (tangents: ``lin · m``)."""
    keep = _unique_last(ch.times)
    times = ch.times[keep]
    interp = _INTERP[ch.interpolation]
    if ch.interpolation == "CUBICSPLINE":
        vals = ch.values[keep]
        tin, v, tout = (vals[:, i] @ lin.T for i in range(3))
        return Track(times, v + off, interp, tin, tout)
    return Track(times, ch.values[keep] @ lin.T + off, interp)


def sample_channel_at(ch: AnimationChannel, ts: FloatArray) -> FloatArray:
    """Evaluate a glTF channel at many times (Appendix C; clamped outside the keys).

    Returns ``(n, m)``; rotations are unit quaternions (shortest-path slerp for LINEAR,
    normalised Hermite for CUBICSPLINE).
    """
    ts = np.asarray(ts, dtype=np.float64).reshape(-1)
    times = ch.times
    cubic = ch.interpolation == "CUBICSPLINE"
    vals = ch.values[:, 1] if cubic else ch.values
    rotation = ch.path == "rotation"
    k = times.size
    if k == 1:
        out = np.broadcast_to(vals[0], (ts.size, vals.shape[1])).copy()
        return quat.normalize(out) if rotation else out
    i = np.clip(np.searchsorted(times, ts, side="right") - 1, 0, k - 2)
    t0, t1 = times[i], times[i + 1]
    td = t1 - t0
    u = np.clip((ts - t0) / np.where(td > 0, td, 1.0), 0.0, 1.0)[:, None]
    v0, v1 = vals[i], vals[i + 1]
    if ch.interpolation == "STEP":
        out = np.where(u >= 1.0, v1, v0)
    elif not cubic:
        if rotation:
            dot = np.sum(v0 * v1, axis=1, keepdims=True)
            v1 = np.where(dot < 0, -v1, v1)
            ang = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
            s = np.sin(ang)
            small = s < 1e-9
            w0 = np.where(small, 1.0 - u, np.sin((1.0 - u) * ang) / np.where(small, 1.0, s))
            w1 = np.where(small, u, np.sin(u * ang) / np.where(small, 1.0, s))
            out = w0 * v0 + w1 * v1
        else:
            out = (1.0 - u) * v0 + u * v1
    else:
        b0, a1 = ch.values[i, 2], ch.values[i + 1, 0]
        u2, u3 = u * u, u * u * u
        h = td[:, None]
        out = (
            (2 * u3 - 3 * u2 + 1) * v0 + h * (u3 - 2 * u2 + u) * b0
            + (-2 * u3 + 3 * u2) * v1 + h * (u3 - u2) * a1
        )  # fmt: skip
    out = np.where((ts <= times[0])[:, None], vals[0], out)
    out = np.where((ts >= times[-1])[:, None], vals[-1], out)
    return quat.normalize(out) if rotation else np.asarray(out, dtype=np.float64)
