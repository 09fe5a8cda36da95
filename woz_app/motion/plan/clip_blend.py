"""A constant-weight blend of clips in one step: the lookup, the slerps and the blend together.

The commonest blend in animation is a weighted mix of clips that run on one clock (a locomotion
blend, idle variations, three.js's mixer): ``MultiBlend`` with constant weights whose children
are the same time chain over clips with the same channels and key times.  Sampled as a fused
:class:`~woz_app.motion.plan.keyframe_step.KeyframesStep` followed by a
:class:`~woz_app.motion.plan.steps.MultiBlendStep` it costs two steps' overhead and a transpose
between them; :class:`ClipBlendStep` does the same arithmetic in one step, component-major
throughout:

* one key lookup per character (every clip is at the same time), not one per clip;
* the rotations slerped for every clip as ``(4, k, C)`` (one character) or ``(k, B, 4, C)``
  (a batch) and blended in place: signs aligned with the heaviest clip, weighted, summed and
  normalised (``ops.multiblend``'s rule);
* the morph weights **folded** into one table when the plan is built: a weighted sum of linear
  or cubic segments is a linear or cubic segment, so ``Σ wₖ·pₖ(s)`` is one polynomial per
  segment, evaluated once.

It applies when every clip's rotations form one slerped group and its morphs one polynomial
group, the clips define no root, and (in a batch) every character has the same weights and the
same clip at each position; otherwise the compiler keeps the two-step form.  The result equals
the interpreter to rounding, like every plan step.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from woz_app.motion.arrays import BoolArray, FloatArray, IndexArray
from woz_app.motion.keyframes import Keyframes
from woz_app.motion.plan.batch import Channels, PoseBatch, neutral_rotations
from woz_app.motion.plan.keyframe_step import _POLY_SIN_MIN, KeyframesStep, _Group, _small_sin
from woz_app.motion.plan.steps import Step
from woz_app.motion.pose import ChannelLayout

__all__ = ["ClipBlendStep", "clip_blend_parts"]


class _Parts:
    """What :func:`clip_blend_parts` found: the fused clips' groups and their key times."""

    __slots__ = ("inner", "key_times", "morph", "rot")

    def __init__(
        self,
        inner: KeyframesStep,
        rot: _Group | None,
        morph: _Group | None,
        key_times: FloatArray,
    ) -> None:
        self.inner = inner
        self.rot = rot
        self.morph = morph
        self.key_times = key_times


def clip_blend_parts(
    clips: Sequence[Keyframes], layout: ChannelLayout, batch: int, weights: FloatArray
) -> _Parts | None:
    """Check that ``k·B`` clips (clip-major) and ``(B, k)`` weights suit a :class:`ClipBlendStep`.

    Returns the prepared tables, or ``None`` when the two-step form must be used (see the
    module docstring).  Raises ``NotCompilable`` when the clips differ in structure at all.
    """
    if batch > 1 and not np.all(weights == weights[0]):
        return None
    seen: list[FloatArray] = []

    def record(times: FloatArray) -> int:
        seen.append(times)
        return -1  # the real lookup register is given to the step once it is known to apply

    inner = KeyframesStep(clips, layout, -1, record, merged=batch == 1)
    if inner.has_rp or inner.has_rr:
        return None
    rot = [g for g in inner.groups if g.field == "rot"]
    morph = [g for g in inner.groups if g.field == "morph"]
    if len(rot) > 1 or len(morph) > 1 or len(rot) + len(morph) != len(inner.groups):
        return None
    if rot and not rot[0].slerp:
        return None
    if len({t.tobytes() for t in seen}) != 1:
        return None
    if batch > 1:
        for g in inner.groups:
            table = g.theta if g.slerp else g.coeffs
            assert table is not None
            which = _which(table.which, len(clips), batch)
            if not np.all(which == which[:, :1]):
                return None  # characters with different clips at one position
    return _Parts(inner, rot[0] if rot else None, morph[0] if morph else None, seen[0])


def _which(which: IndexArray | None, rows: int, batch: int) -> IndexArray:
    """Return the distinct-table index of each (clip, character): ``(k, B)``."""
    if which is None:
        return np.zeros((rows // batch, batch), dtype=np.intp)
    out: IndexArray = which.reshape(rows // batch, batch)
    return out


class ClipBlendStep(Step):
    """``MultiBlend`` of ``k`` clips at one time with constant weights (see the module docstring).

    Parameters
    ----------
    parts
        From :func:`clip_blend_parts`.
    weights
        ``(B, k)`` constant weights as the ``MultiBlend`` holds them (normalised here).
    lookup
        The register of the shared key lookup at the clips' time.
    out
        The output register.
    """

    __slots__ = (
        "batch",
        "column",
        "ends",
        "fixed_many",
        "fixed_one",
        "heavy",
        "j_idx",
        "k",
        "linear",
        "lookup",
        "m_idx",
        "morphs",
        "n_joints",
        "n_morphs",
        "n_tracks",
        "signed",
        "small",
        "theta",
        "which",
    )

    def __init__(self, parts: _Parts, weights: FloatArray, lookup: int, out: int) -> None:
        super().__init__(out)
        inner = parts.inner
        self.batch = int(weights.shape[0])
        self.k = int(weights.shape[1])
        self.lookup = lookup
        self.n_joints = inner.n_joints
        self.n_morphs = inner.n_morphs
        self.j_idx = inner.j_idx
        self.m_idx = inner.m_idx
        wts = np.maximum(np.asarray(weights[0], dtype=np.float64), 0.0)
        if not wts.sum() > 0.0:
            wts = np.ones_like(wts)
        norm = wts / wts.sum()
        self.heavy = int(np.argmax(wts))
        merged = self.batch == 1
        self.theta: FloatArray | None = None
        self.ends: FloatArray | None = None
        self.which: IndexArray | None = None
        self.small = False
        self.n_tracks = inner.n_rot
        if parts.rot is not None:
            rot = parts.rot
            assert rot.theta is not None and rot.ends is not None
            self.small = rot.small_angles
            if merged:
                self.theta = rot.theta.data  # (n, k·C)
                self.ends = rot.ends.data  # (n, 2, 4, k·C)
                self.column: FloatArray = norm[:, None]  # (k, 1)
            else:
                self.which = _which(rot.theta.which, self.k * self.batch, self.batch)
                self.theta = rot.theta.data  # (U, n, C)
                self.ends = rot.ends.data  # (U, n, 2, 4, C)
                self.column = norm[:, None, None]  # (k, 1, 1)
        else:
            self.column = norm[:, None]
        self.fixed_one: list[bool] = []  # per segment, one character (merged tables)
        self.fixed_many: BoolArray | None = None  # per segment, a batch
        self.signed: FloatArray | None = None
        if parts.rot is not None and self.k > 1:
            self._sign_tables()
        self.morphs: FloatArray | None = None
        self.linear = False
        if parts.morph is not None:
            coeffs = parts.morph.coeffs
            assert coeffs is not None
            if merged:
                n = coeffs.data.shape[0]
                per_clip = coeffs.data.reshape(n, 4, self.k, -1)  # (n, 4, k, Cm)
                folded = np.einsum("nckm,k->ncm", per_clip, norm)
            else:
                rows = _which(coeffs.which, self.k * self.batch, self.batch)[:, 0]
                per_clip = coeffs.data[rows][:, :, :, 0]  # (k, n, 4, Cm)
                folded = np.einsum("kncm,k->ncm", per_clip, norm)
            self.linear = bool(np.all(folded[:, 2:] == 0.0))
            if self.linear:
                folded = folded[:, :2]
            if self.m_idx is not None:  # widen to every morph: undefined ones stay 0
                wide = np.zeros((*folded.shape[:2], self.n_morphs))
                wide[:, :, self.m_idx] = folded
                folded = wide
            self.morphs = np.ascontiguousarray(folded)

    def _sign_tables(self) -> None:
        """Find the segments where each clip's sign against the heaviest cannot change.

        On a segment, clip ``k`` and the heaviest clip ``h`` move along their arcs by at most
        ``θₖ`` and ``θₕ`` (4D angles), so the angle ``φ`` between them stays within ``φ₀ ±
        (θₖ + θₕ)`` of its value at the segment's start.  Where that interval lies clear of a
        right angle for every clip and track, the sign of ``q_k · q_h`` (which flips a clip
        into the heaviest's hemisphere) is fixed on the whole segment, so the signed weights
        are a table row instead of a dot product and a ``copysign`` each frame.
        """
        assert self.theta is not None and self.ends is not None
        k, h = self.k, self.heavy
        if self.which is None:  # merged: (n, k·C) → (k, n, C)
            n = self.theta.shape[0]
            theta = self.theta.reshape(n, k, -1).transpose(1, 0, 2)
            start = (self.ends[:, 0] * np.sin(self.theta)[:, None]).reshape(n, 4, k, -1)
            start = start.transpose(2, 0, 1, 3)  # (k, n, 4, C)
        else:  # every character has the same clip at each position
            u = self.which[:, 0]
            theta = self.theta[u]  # (k, n, C)
            start = self.ends[u][:, :, 0] * np.sin(theta)[:, :, None]  # (k, n, 4, C)
        dots = np.einsum("knxc,nxc->knc", start, start[h])
        phi = np.arccos(np.clip(dots, -1.0, 1.0))
        reach = theta + theta[h]
        margin = 1e-6  # radians: far from where rounding could tip a dot product's sign
        positive = phi + reach < 0.5 * np.pi - margin
        negative = phi - reach > 0.5 * np.pi + margin
        fixed = np.all(positive | negative, axis=(0, 2))  # (n,) segments
        column = self.column.reshape(k, 1, 1)
        signed = np.where(positive, column, -column)  # (k, n, C)
        if self.which is None:
            self.fixed_one = fixed.tolist()
            self.signed = np.ascontiguousarray(signed.transpose(1, 0, 2))  # (n, k, C)
        else:
            self.fixed_many = fixed
            self.signed = signed

    def channels(self, parts: _Parts, layout: ChannelLayout) -> Channels:
        """Return the channels of the blend: the clips' (they all define the same)."""
        return parts.inner.channels(layout)

    def run(self, regs: list[Any]) -> None:
        """Look up, slerp and blend the rotations; evaluate the folded morph table."""
        i, s = regs[self.lookup]
        if isinstance(s, float):
            rot, weights = self._one(i, s)
        else:
            rot, weights = self._many(i, s)
        regs[self.out] = PoseBatch(rot, weights, None, None)

    def _one(self, i: int, s: float) -> tuple[FloatArray, FloatArray]:
        rot: FloatArray
        if self.theta is not None:
            assert self.ends is not None
            # slerp weights sin((1-s)θ), sin(sθ) for every track, then the ends' weighted sum
            # (the einsums write track-major (C, 4) rows, as a pose holds them)
            w = np.sin(np.multiply.outer((1.0 - s, s), self.theta[i]))  # (2, k·C)
            q = np.einsum("axc,ac->cx", self.ends[i], w)  # (k·C, 4)
            if self.k == 1:  # one clip: its slerp as it is
                return self._place_one(q[None]), self._morphs_one(i, s)
            q = q.reshape(self.k, -1, 4)
            if self.fixed_one and self.fixed_one[i]:
                assert self.signed is not None
                signed = self.signed[i]
            else:
                signed = np.copysign(self.column, np.einsum("kcx,cx->kc", q, q[self.heavy]))
            acc = np.einsum("kcx,kc->cx", q, signed)  # (C, 4)
            unit = acc / np.sqrt(np.einsum("cx,cx->c", acc, acc))[:, None]
            rot = self._place_one(unit[None])  # (1, C, 4) tracks
        else:
            rot = neutral_rotations(1, self.n_joints)
        return rot, self._morphs_one(i, s)

    def _place_one(self, tracks: FloatArray) -> FloatArray:
        if self.j_idx is None:
            return tracks
        rot = neutral_rotations(1, self.n_joints)
        rot[0, self.j_idx] = tracks[0]
        return rot

    def _morphs_one(self, i: int, s: float) -> FloatArray:
        if self.morphs is None:
            return np.zeros((1, self.n_morphs))
        c = self.morphs[i]
        v = c[0] + s * c[1] if self.linear else c[0] + s * (c[1] + s * (c[2] + s * c[3]))
        out: FloatArray = v[None]
        return out

    def _many(self, idx: IndexArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        b = len(s)
        rot: FloatArray
        if self.theta is not None:
            assert self.ends is not None and self.which is not None
            th = self.theta[self.which, idx]  # (k, B, C)
            e = self.ends[self.which, idx]  # (k, B, 2, 4, C)
            s2 = s[:, None]
            sin = _small_sin if self.small and th.size >= _POLY_SIN_MIN else np.sin
            q = (
                e[:, :, 0] * sin((1.0 - s2) * th)[:, :, None]
                + e[:, :, 1] * sin(s2 * th)[:, :, None]
            )  # (k, B, 4, C)
            if self.k == 1:
                return self._place_many(q[0].transpose(0, 2, 1)), self._morphs_many(idx, s)
            if self.fixed_many is not None and bool(self.fixed_many[idx].all()):
                assert self.signed is not None
                signed = self.signed[:, idx]
            else:
                signed = np.copysign(self.column, (q * q[self.heavy]).sum(axis=2))  # (k, B, C)
            acc = (q * signed[:, :, None]).sum(axis=0)  # (B, 4, C)
            unit = acc / np.sqrt((acc * acc).sum(axis=1))[:, None]
            rot = self._place_many(unit.transpose(0, 2, 1))  # (B, C, 4) tracks
        else:
            rot = neutral_rotations(b, self.n_joints)
        return rot, self._morphs_many(idx, s)

    def _place_many(self, tracks: FloatArray) -> FloatArray:
        if self.j_idx is None:
            return tracks
        rot = neutral_rotations(len(tracks), self.n_joints)
        rot[:, self.j_idx] = tracks
        return rot

    def _morphs_many(self, idx: IndexArray, s: FloatArray) -> FloatArray:
        b = len(s)
        if self.morphs is None:
            return np.zeros((b, self.n_morphs))
        c = self.morphs[idx]  # (B, 2 or 4, Cm)
        s3 = s[:, None]
        if self.linear:
            v = c[:, 0] + s3 * c[:, 1]
        else:
            v = c[:, 0] + s3 * (c[:, 1] + s3 * (c[:, 2] + s3 * c[:, 3]))
        out: FloatArray = v
        return out
