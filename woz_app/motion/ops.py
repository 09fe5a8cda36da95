"""Pose algebra: the per-sample arithmetic of every combinator, on one shared layout.

All functions take poses on the **same** layout (combinators align their children at
construction) and return a new pose; arrays of an operand are shared, not copied, when the
result equals it on a channel kind (poses are immutable values).

The neutral invariant: a channel a pose does not define holds the neutral value (identity
rotation, weight 0) in its arrays, so composition (``add``, ``subtract``) needs no masking.

Channel rules:

* ``add``/``subtract``: an undefined operand channel acts as neutral; the result defines the
  union.
* ``blend``/``multiblend``/``override``: a channel only some operands define falls through
  (the defining operands decide it); the result defines the union.
* ``crossfade`` (transitions): joints and morphs fade to/from neutral where only one side
  defines them (a fading-in morph starts at 0); the root falls through.
"""

from __future__ import annotations

import numpy as np

from woz_app.motion import quat
from woz_app.motion.pose import BoolArray, FloatArray, Pose

__all__ = ["add", "blend", "crossfade", "multiblend", "override", "scale", "smoothstep", "subtract"]


def smoothstep(x: float) -> float:
    """Return the cubic ease ``3x² − 2x³`` of ``x`` clamped to ``[0, 1]``."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


def _or(a: BoolArray, b: BoolArray) -> BoolArray:
    if a is b:
        return a
    return a | b


def _root_pos(a: FloatArray | None, b: FloatArray | None, sign: float = 1.0) -> FloatArray | None:
    if b is None:
        return a
    if a is None:
        return b if sign > 0 else -b
    out: FloatArray = a + sign * b
    return out


def add(a: Pose, b: Pose) -> Pose:
    """Layer ``b`` on ``a``: rotations ``q_a · q_b``, weights and root positions add."""
    a_j, b_j = a.any_joint, b.any_joint
    if a_j and b_j:
        rot = quat.mul(a.rotations, b.rotations)
    else:
        rot = a.rotations if a_j or not b_j else b.rotations
    a_m, b_m = a.any_morph, b.any_morph
    if a_m and b_m:
        w = a.weights + b.weights
    else:
        w = a.weights if a_m or not b_m else b.weights
    ra, rb = a.defined_root_rotation, b.defined_root_rotation
    rr = ra if rb is None else (rb if ra is None else quat.mul(ra, rb))
    return Pose(
        a.layout,
        rot,
        _or(a.joint_mask, b.joint_mask),
        w,
        _or(a.morph_mask, b.morph_mask),
        _root_pos(a.defined_root_position, b.defined_root_position),
        rr,
        any_joint=a_j or b_j,
        any_morph=a_m or b_m,
    )


def subtract(a: Pose, b: Pose) -> Pose:
    """Offset of ``a`` from ``b``: rotations ``q_a · q_b⁻¹``, weights and positions subtract."""
    rot = quat.mul(a.rotations, quat.conj(b.rotations)) if b.any_joint else a.rotations
    w = a.weights - b.weights if b.any_morph else a.weights
    ra, rb = a.defined_root_rotation, b.defined_root_rotation
    if rb is None:
        rr = ra
    else:
        rr = quat.mul(quat.IDENTITY if ra is None else ra, quat.conj(rb))
    return Pose(
        a.layout,
        rot,
        _or(a.joint_mask, b.joint_mask),
        w,
        _or(a.morph_mask, b.morph_mask),
        _root_pos(a.defined_root_position, b.defined_root_position, -1.0),
        rr,
        any_joint=a.any_joint or b.any_joint,
        any_morph=a.any_morph or b.any_morph,
    )


def override(a: Pose, b: Pose) -> Pose:
    """Return ``a`` on every channel it defines, filled in by ``b``."""
    am, bm = a.joint_mask, b.joint_mask
    if am is bm or not b.any_joint or am.all():
        rot, jm = a.rotations, am
    elif not a.any_joint:
        rot, jm = b.rotations, bm
    else:
        rot, jm = np.where(am[:, None], a.rotations, b.rotations), am | bm
    amm, bmm = a.morph_mask, b.morph_mask
    if amm is bmm or not b.any_morph or amm.all():
        w, mm = a.weights, amm
    elif not a.any_morph:
        w, mm = b.weights, bmm
    else:
        w, mm = np.where(amm, a.weights, b.weights), amm | bmm
    rp = a.defined_root_position
    rr = a.defined_root_rotation
    return Pose(
        a.layout,
        rot,
        jm,
        w,
        mm,
        b.defined_root_position if rp is None else rp,
        b.defined_root_rotation if rr is None else rr,
        any_joint=a.any_joint or b.any_joint,
        any_morph=a.any_morph or b.any_morph,
    )


def _mix_rot(a: FloatArray, am: BoolArray, b: FloatArray, bm: BoolArray, w: float) -> FloatArray:
    if am is bm or np.array_equal(am, bm):
        return quat.slerp(a, b, w)
    both = am & bm
    out: FloatArray = np.where(am[:, None], a, b)
    if both.any():
        out[both] = quat.slerp(a[both], b[both], w)
    return out


def _mix_w(a: FloatArray, am: BoolArray, b: FloatArray, bm: BoolArray, w: float) -> FloatArray:
    if am is bm or np.array_equal(am, bm):
        mixed: FloatArray = a + w * (b - a)
        return mixed
    both = am & bm
    out: FloatArray = np.where(am, a, b)
    out[both] = a[both] + w * (b[both] - a[both])
    return out


def blend(a: Pose, b: Pose, w: float) -> Pose:
    """Weight ``w`` of ``b``: rotations ``slerp(a, b, w)``, the rest lerp; fall-through."""
    if a.joint_mask is b.joint_mask and a.morph_mask is b.morph_mask:
        same_root = (a.has_root_position, a.has_root_rotation) == (
            b.has_root_position,
            b.has_root_rotation,
        )
        if same_root and w <= 0.0:
            return a
        if same_root and w >= 1.0:
            return b
    am, bm = a.joint_mask, b.joint_mask
    if not b.any_joint:
        rot, jm = a.rotations, am
    elif not a.any_joint:
        rot, jm = b.rotations, bm
    else:
        rot, jm = _mix_rot(a.rotations, am, b.rotations, bm, w), _or(am, bm)
    amm, bmm = a.morph_mask, b.morph_mask
    if not b.any_morph:
        wt, mm = a.weights, amm
    elif not a.any_morph:
        wt, mm = b.weights, bmm
    else:
        wt, mm = _mix_w(a.weights, amm, b.weights, bmm, w), _or(amm, bmm)
    return Pose(
        a.layout,
        rot,
        jm,
        wt,
        mm,
        *_mix_root(a, b, w),
        any_joint=a.any_joint or b.any_joint,
        any_morph=a.any_morph or b.any_morph,
    )


def _mix_root(a: Pose, b: Pose, w: float) -> tuple[FloatArray | None, FloatArray | None]:
    pa, pb = a.defined_root_position, b.defined_root_position
    if pa is None or pb is None:
        rp = pa if pb is None else pb
    else:
        rp = pa + w * (pb - pa)
    ra, rb = a.defined_root_rotation, b.defined_root_rotation
    if ra is None or rb is None:
        rr = ra if rb is None else rb
    else:
        rr = quat.slerp(ra, rb, w)
    return rp, rr


def crossfade(a: Pose, b: Pose, w: float) -> Pose:
    """Transition weight ``w`` from ``a`` to ``b`` (neutral-filled joints/morphs, see above)."""
    if w <= 0.0:
        return a
    if w >= 1.0:
        return b
    rot = quat.slerp(a.rotations, b.rotations, w)
    wt = a.weights + w * (b.weights - a.weights)
    return Pose(
        a.layout,
        rot,
        _or(a.joint_mask, b.joint_mask),
        wt,
        _or(a.morph_mask, b.morph_mask),
        *_mix_root(a, b, w),
        any_joint=a.any_joint or b.any_joint,
        any_morph=a.any_morph or b.any_morph,
    )


def _same(a: BoolArray, b: BoolArray) -> bool:
    return a is b or bool(np.array_equal(a, b))


def multiblend(poses: list[Pose], weights: FloatArray) -> Pose:
    """Normalised weighted blend of ``poses`` (weights ``(k,)``, negatives count as 0).

    Per channel the weights of the poses defining it are normalised; quaternions are aligned
    to the hemisphere of the heaviest one, summed and normalised.  All-zero weights count as
    equal weights.
    """
    k = len(poses)
    wts = np.maximum(np.asarray(weights, dtype=np.float64), 0.0)
    if not wts.sum() > 0.0:
        wts = np.ones(k)
    first = poses[0]
    wsum = float(wts.sum())
    same_j = all(_same(p.joint_mask, first.joint_mask) for p in poses)
    same_m = all(_same(p.morph_mask, first.morph_mask) for p in poses)
    if same_j:
        # one channel set (the common case): scalar weights, normalised first so that tiny
        # weights (1e-200) do not underflow the sum to the zero quaternion
        heavy = poses[int(np.argmax(wts))].rotations
        acc = np.zeros_like(heavy)
        for w, p in zip((wts / wsum).tolist(), poses, strict=True):
            if w > 0.0:
                acc += (np.copysign(w, np.vecdot(p.rotations, heavy)))[:, None] * (p.rotations)
        rot = quat.normalize(acc)
        jmask = first.joint_mask
    else:
        jm = np.stack([p.joint_mask for p in poses])
        rots = np.stack([p.rotations for p in poses])
        wj = wts[:, None] * jm
        sj = wj.sum(axis=0)
        wj /= np.where(sj > 0.0, sj, 1.0)
        ref = rots[np.argmax(wj, axis=0), np.arange(rots.shape[1])]
        signs = np.where(np.einsum("knj,nj->kn", rots, ref) < 0.0, -1.0, 1.0)
        rot = quat.normalize(np.einsum("kn,knj->nj", wj * signs, rots))
        undefined = sj <= 0.0
        if undefined.any():
            rot[undefined] = quat.IDENTITY
        jmask = np.asarray(jm.any(axis=0))
    if same_m:
        wt = np.sum([(w / wsum) * p.weights for w, p in zip(wts.tolist(), poses, strict=True)], 0)
        mmask = first.morph_mask
    else:
        mm = np.stack([p.morph_mask for p in poses])
        wm = wts[:, None] * mm
        sm = wm.sum(axis=0)
        wm /= np.where(sm > 0.0, sm, 1.0)
        wt = np.einsum("km,km->m", wm, np.stack([p.weights for p in poses]))
        mmask = np.asarray(mm.any(axis=0))
    rp: FloatArray | None = None
    pairs = list(zip(wts.tolist(), poses, strict=True))
    rp_def = [(w, p.root_position) for w, p in pairs if p.has_root_position]
    if rp_def:
        tot = sum(w for w, _ in rp_def)
        if not tot > 0.0:
            rp_def, tot = [(1.0, x) for _, x in rp_def], float(len(rp_def))
        rp = np.sum([w * x for w, x in rp_def], axis=0) / tot
    rr: FloatArray | None = None
    rr_def = [(w, p.root_rotation) for w, p in pairs if p.has_root_rotation]
    if rr_def:
        heavy = max(rr_def, key=lambda e: e[0])[1]
        acc = np.sum([(w + 1e-12) * quat.align(x, heavy) for w, x in rr_def], axis=0)
        rr = quat.normalize(acc)
    return Pose(first.layout, rot, jmask, wt, mmask, rp, rr)


def scale(p: Pose, factor: float) -> Pose:
    """Rotation angles × ``factor`` (quaternion power); weights and root position × ``factor``."""
    if factor == 1.0:
        return p
    rot = quat.power(p.rotations, factor) if p.any_joint else p.rotations
    rp = p.defined_root_position
    rr = p.defined_root_rotation
    return Pose(
        p.layout,
        rot,
        p.joint_mask,
        p.weights * factor,
        p.morph_mask,
        None if rp is None else rp * factor,
        None if rr is None else quat.power(rr, factor),
    )
