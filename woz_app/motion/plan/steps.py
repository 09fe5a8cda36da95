"""The steps of a plan: time transforms, pose combinators, a loop's wrap fade.

Each step reads registers and writes one (``out``).  Time registers hold ``(B,)`` local times,
pose registers hold :class:`~woz_app.motion.plan.batch.PoseBatch`.  Everything that is the
same for every frame (which channels each operand defines, which branch of the pose algebra
applies, loop periods) is decided when the step is built; the per-frame work is array
arithmetic over all ``B`` characters.  The arithmetic follows :mod:`woz_app.motion.ops`
channel rule for channel rule, so a plan and the interpreter agree to rounding.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from woz_app.motion import quat
from woz_app.motion.arrays import BoolArray, FloatArray, IndexArray
from woz_app.motion.errors import MotionError
from woz_app.motion.ops import smoothstep
from woz_app.motion.plan.batch import Channels, PoseBatch
from woz_app.motion.signals import Signal

__all__ = [
    "AddStep",
    "BlendStep",
    "ConstantStep",
    "FadeStep",
    "LoopTimeStep",
    "MaskStep",
    "MultiBlendStep",
    "NotCompilable",
    "OverrideStep",
    "ScaleStep",
    "ScaleTimeStep",
    "ShiftTimeStep",
    "Step",
    "SubtractStep",
    "TileTimeStep",
    "WarpTimeStep",
    "WindowTimeStep",
    "signal_values",
]


class NotCompilable(MotionError):
    """A tree (or a set of trees to batch) the compiler does not handle; the caller falls back."""


class Step(ABC):
    """One operation of a plan (see the module docstring)."""

    __slots__ = ("out",)

    constant = False
    """Whether the step's output never changes (run once when the plan is built)."""

    def __init__(self, out: int) -> None:
        self.out = out

    @abstractmethod
    def run(self, regs: list[Any]) -> None:
        """Compute register ``out`` from the registers it reads."""


def _rows(fn: Any, a: FloatArray, *rest: FloatArray) -> FloatArray:
    """Apply a row-wise quaternion function to ``(..., 4)`` arrays of one shape."""
    shape = a.shape
    out: FloatArray = fn(a.reshape(-1, 4), *(r.reshape(-1, 4) for r in rest)).reshape(shape)
    return out


Weight = float | FloatArray
"""One weight (one character) or ``(B,)`` weights."""


def _col(w: Weight) -> Weight:
    """``w`` shaped to scale ``(B, n)`` rows."""
    return w if isinstance(w, float) else w[:, None]


def _row_slerp(a: FloatArray, b: FloatArray, w: Weight) -> FloatArray:
    """Slerp ``(B, n, 4)`` rows with one weight per character."""
    ww: Weight = w if isinstance(w, float) else np.repeat(w, a.shape[1])
    out: FloatArray = quat.slerp(a.reshape(-1, 4), b.reshape(-1, 4), ww).reshape(a.shape)
    return out


def signal_values(signals: Sequence[Signal], times: Weight) -> Weight:
    """Per-character values of per-character signals at their times (a float for one)."""
    if isinstance(times, float):
        return signals[0].value(times)
    return np.array([s.value(float(t)) for s, t in zip(signals, times.tolist(), strict=True)])


# ---------------------------------------------------------------------- time
class ConstantStep(Step):
    """A register that never changes (a ``Zero``'s rest pose)."""

    __slots__ = ("value",)
    constant = True

    def __init__(self, out: int, value: object) -> None:
        super().__init__(out)
        self.value = value

    def run(self, regs: list[Any]) -> None:
        """Store the value."""
        regs[self.out] = self.value


class ScaleTimeStep(Step):
    """``t · factor`` (``TimeScale``)."""

    __slots__ = ("factor", "src")

    def __init__(self, src: int, out: int, factor: Weight) -> None:
        super().__init__(out)
        self.src = src
        self.factor = factor

    def run(self, regs: list[Any]) -> None:
        """Scale the times."""
        regs[self.out] = regs[self.src] * self.factor


class ShiftTimeStep(Step):
    """``t − offset`` (``TimeOffset``)."""

    __slots__ = ("offset", "src")

    def __init__(self, src: int, out: int, offset: Weight) -> None:
        super().__init__(out)
        self.src = src
        self.offset = offset

    def run(self, regs: list[Any]) -> None:
        """Shift the times."""
        regs[self.out] = regs[self.src] - self.offset


class WindowTimeStep(Step):
    """``start + clamp(t, 0, end − start)`` (``SubMotion``)."""

    __slots__ = ("length", "src", "start")

    def __init__(self, src: int, out: int, start: Weight, end: Weight) -> None:
        super().__init__(out)
        self.src = src
        self.start = start
        self.length = end - start

    def run(self, regs: list[Any]) -> None:
        """Clamp to the window and re-base."""
        t, d = regs[self.src], self.length
        if isinstance(t, float):
            regs[self.out] = self.start + (0.0 if t < 0.0 else (d if t > d else t))
        else:
            regs[self.out] = self.start + np.minimum(np.maximum(t, 0.0), d)


class WarpTimeStep(Step):
    """``h(t)`` for each character's warp signal (``TimeWarp``)."""

    __slots__ = ("signals", "src")

    def __init__(self, src: int, out: int, signals: Sequence[Signal]) -> None:
        super().__init__(out)
        self.src = src
        self.signals = list(signals)

    def run(self, regs: list[Any]) -> None:
        """Evaluate the warp signals."""
        regs[self.out] = signal_values(self.signals, regs[self.src])


class LoopTimeStep(Step):
    """A pure ``Loop``'s cycle and phase, and (with a smoothed wrap) the fade into the cycle.

    Writes the phase to ``out``; with ``smooth > 0`` also the previous cycle's time
    (``phase + period``), the fade weight ``smoothstep(phase / smooth)`` and whether each
    character is inside a wrap fade (``cycle > 0 and phase < smooth``).
    """

    __slots__ = ("count", "fade_out", "period", "prev_out", "smooth", "src", "weight_out")

    def __init__(
        self,
        src: int,
        out: int,
        period: Weight,
        count: int | None,
        smooth: Weight | None,
        extra: tuple[int, int, int] | None,
    ) -> None:
        super().__init__(out)
        self.src = src
        self.period = period
        self.count = count
        self.smooth = smooth
        self.prev_out, self.weight_out, self.fade_out = extra or (-1, -1, -1)

    def run(self, regs: list[Any]) -> None:
        """Cycle ``k = floor(t / period + 1e-9)`` (clamped), phase on a 1 ns grid."""
        t = regs[self.src]
        if isinstance(t, float):
            self._one(regs, t)
            return
        k = np.maximum(0.0, np.floor(t / self.period + 1e-9))
        if self.count is not None:
            k = np.minimum(k, self.count - 1)
        tau = np.maximum(0.0, np.round(t - k * self.period, 9))
        regs[self.out] = tau
        if self.smooth is not None:
            regs[self.prev_out] = tau + self.period
            x = tau / self.smooth
            regs[self.weight_out] = np.where(
                x <= 0.0, 0.0, np.where(x >= 1.0, 1.0, x * x * (3.0 - 2.0 * x))
            )
            regs[self.fade_out] = (k > 0) & (tau < self.smooth)

    def _one(self, regs: list[Any], t: float) -> None:
        """One character: the interpreter's arithmetic (``Loop.sample``) exactly."""
        period = self.period
        assert isinstance(period, float)
        k = max(0, math.floor(t / period + 1e-9))
        if self.count is not None:
            k = min(k, self.count - 1)
        tau = max(0.0, round(t - k * period, 9))
        regs[self.out] = tau
        smooth = self.smooth
        if smooth is not None:
            assert isinstance(smooth, float)
            regs[self.prev_out] = tau + period
            regs[self.weight_out] = smoothstep(tau / smooth)
            regs[self.fade_out] = k > 0 and tau < smooth


# ---------------------------------------------------------------------- pose algebra
class AddStep(Step):
    """``c₁ + c₂ + …`` (``ops.add`` folded left)."""

    __slots__ = ("flags", "rows", "srcs")

    def __init__(self, srcs: Sequence[int], channels: Sequence[Channels], out: int) -> None:
        super().__init__(out)
        self.srcs = list(srcs)
        flags = []
        rows: list[IndexArray | None] = []
        aj, am = channels[0].any_joint, channels[0].any_morph
        for ch in channels[1:]:
            flags.append((aj, ch.any_joint, am, ch.any_morph))
            # a layer on a few joints: in a batch, multiply those rows only (q · 1 = q
            # elsewhere); for one character the gather costs more than it saves
            defined = np.flatnonzero(ch.joints)
            rows.append(defined if 2 * defined.size < ch.joints.size else None)
            aj, am = aj or ch.any_joint, am or ch.any_morph
        self.flags = flags
        self.rows = rows

    def run(self, regs: list[Any]) -> None:
        """Fold the operands."""
        p: PoseBatch = regs[self.srcs[0]]
        for src, (aj, bj, am, bm), rows in zip(self.srcs[1:], self.flags, self.rows, strict=True):
            q: PoseBatch = regs[src]
            if aj and bj and rows is not None and len(p.rotations) > 1:  # a batch
                rot = p.rotations.copy()
                rot[:, rows] = _rows(quat.mul, p.rotations[:, rows], q.rotations[:, rows])
            elif aj and bj:
                rot = _rows(quat.mul, p.rotations, q.rotations)
            else:
                rot = p.rotations if aj or not bj else q.rotations
            if am and bm:
                w = p.weights + q.weights
            else:
                w = p.weights if am or not bm else q.weights
            ra, rb = p.root_rotation, q.root_rotation
            rr = ra if rb is None else (rb if ra is None else quat.mul(ra, rb))
            pa, pb = p.root_position, q.root_position
            rp = pa if pb is None else (pb if pa is None else pa + pb)
            p = PoseBatch(rot, w, rp, rr)
        regs[self.out] = p


class SubtractStep(Step):
    """``a − b`` (``ops.subtract``)."""

    __slots__ = ("a", "b", "bj", "bm")

    def __init__(self, a: int, b: int, b_channels: Channels, out: int) -> None:
        super().__init__(out)
        self.a, self.b = a, b
        self.bj, self.bm = b_channels.any_joint, b_channels.any_morph

    def run(self, regs: list[Any]) -> None:
        """Offset of ``a`` from ``b``."""
        p: PoseBatch = regs[self.a]
        q: PoseBatch = regs[self.b]
        rot = (
            _rows(quat.mul, p.rotations, _rows(quat.conj, q.rotations))
            if self.bj
            else (p.rotations)
        )
        w = p.weights - q.weights if self.bm else p.weights
        ra, rb = p.root_rotation, q.root_rotation
        if rb is None:
            rr = ra
        else:
            rr = quat.mul(quat.IDENTITY if ra is None else ra, quat.conj(rb))
        pa, pb = p.root_position, q.root_position
        rp = pa if pb is None else (-pb if pa is None else pa - pb)
        regs[self.out] = PoseBatch(rot, w, rp, rr)


class OverrideStep(Step):
    """The first operand wins on its channels, the later ones fill in (``ops.override``)."""

    __slots__ = ("srcs", "stages")

    def __init__(self, srcs: Sequence[int], channels: Sequence[Channels], out: int) -> None:
        super().__init__(out)
        self.srcs = list(srcs)
        # folded from the right: stage k combines operand k (a) over the accumulated rest (b)
        stages: list[tuple[str, BoolArray | None, str, BoolArray | None]] = []
        acc = channels[-1]
        for ch in reversed(channels[:-1]):
            am, bm = ch.joints, acc.joints
            if ch.same_joints(acc) or not acc.any_joint or am.all():
                jrule: tuple[str, BoolArray | None] = ("a", None)
            elif not ch.any_joint:
                jrule = ("b", None)
            else:
                jrule = ("mix", am)
            amm, bmm = ch.morphs, acc.morphs
            if ch.same_morphs(acc) or not acc.any_morph or amm.all():
                mrule: tuple[str, BoolArray | None] = ("a", None)
            elif not ch.any_morph:
                mrule = ("b", None)
            else:
                mrule = ("mix", amm)
            stages.append((jrule[0], jrule[1], mrule[0], mrule[1]))
            acc = Channels.of(
                am | bm,
                amm | bmm,
                ch.root_position or acc.root_position,
                ch.root_rotation or acc.root_rotation,
            )
        self.stages = stages

    def run(self, regs: list[Any]) -> None:
        """Layer the operands by priority."""
        srcs = self.srcs
        q: PoseBatch = regs[srcs[-1]]
        for src, (jr, jm, mr, mm) in zip(reversed(srcs[:-1]), self.stages, strict=True):
            p: PoseBatch = regs[src]
            if jr == "a":
                rot = p.rotations
            elif jr == "b":
                rot = q.rotations
            else:
                assert jm is not None
                rot = np.where(jm[:, None], p.rotations, q.rotations)
            if mr == "a":
                w = p.weights
            elif mr == "b":
                w = q.weights
            else:
                assert mm is not None
                w = np.where(mm, p.weights, q.weights)
            rp = q.root_position if p.root_position is None else p.root_position
            rr = q.root_rotation if p.root_rotation is None else p.root_rotation
            q = PoseBatch(rot, w, rp, rr)
        regs[self.out] = q


def _clip01(w: Weight) -> Weight:
    """Clamp weights to ``[0, 1]``."""
    if isinstance(w, float):
        return 0.0 if w < 0.0 else (1.0 if w > 1.0 else w)
    out: FloatArray = np.clip(w, 0.0, 1.0)
    return out


def _mix_rot(
    a: FloatArray, b: FloatArray, both: BoolArray | None, am: BoolArray | None, w: Weight
) -> FloatArray:
    """``ops._mix_rot``: ``both is None`` means equal masks (slerp every row)."""
    if both is None or am is None:
        return _row_slerp(a, b, w)
    out: FloatArray = np.where(am[:, None], a, b)
    if both.any():
        out[:, both] = _row_slerp(a[:, both], b[:, both], w)
    return out


def _mix_w(
    a: FloatArray, b: FloatArray, both: BoolArray | None, am: BoolArray | None, w: Weight
) -> FloatArray:
    """``ops._mix_w``: lerp weights where both define them."""
    w2 = _col(w)
    if both is None or am is None:
        mixed: FloatArray = a + w2 * (b - a)
        return mixed
    out: FloatArray = np.where(am, a, b)
    out[:, both] = a[:, both] + w2 * (b[:, both] - a[:, both])
    return out


def _mix_root(p: PoseBatch, q: PoseBatch, w: Weight) -> tuple[FloatArray | None, FloatArray | None]:
    pa, pb = p.root_position, q.root_position
    if pa is None or pb is None:
        rp = pa if pb is None else pb
    else:
        rp = pa + _col(w) * (pb - pa)
    ra, rb = p.root_rotation, q.root_rotation
    if ra is None or rb is None:
        rr = ra if rb is None else rb
    else:
        rr = quat.slerp(ra, rb, w)
    return rp, rr


def _mix_rule(
    a: Channels, b: Channels, joints: bool
) -> tuple[str, BoolArray | None, BoolArray | None]:
    """Which part of ``ops.blend`` applies to the joints (or morphs) of ``a`` and ``b``."""
    a_any = a.any_joint if joints else a.any_morph
    b_any = b.any_joint if joints else b.any_morph
    if not b_any:
        return "a", None, None
    if not a_any:
        return "b", None, None
    same = a.same_joints(b) if joints else a.same_morphs(b)
    if same:
        return "mix", None, None
    am, bm = (a.joints, b.joints) if joints else (a.morphs, b.morphs)
    return "mix", am & bm, am


class BlendStep(Step):
    """``weight`` of ``b`` (``ops.blend``); the weight is a constant or per-character signals."""

    __slots__ = ("a", "b", "jrule", "mrule", "signals", "time", "weight")

    def __init__(
        self,
        a: int,
        b: int,
        channels: tuple[Channels, Channels],
        weight: Weight | None,
        signals: Sequence[Signal] | None,
        time: int,
        out: int,
    ) -> None:
        super().__init__(out)
        self.a, self.b, self.time = a, b, time
        self.weight = None if weight is None else _clip01(weight)
        self.signals = None if signals is None else list(signals)
        self.jrule = _mix_rule(channels[0], channels[1], True)
        self.mrule = _mix_rule(channels[0], channels[1], False)

    def run(self, regs: list[Any]) -> None:
        """Blend the operands."""
        if self.weight is not None:
            w = self.weight
        else:
            assert self.signals is not None
            w = _clip01(signal_values(self.signals, regs[self.time]))
        p: PoseBatch = regs[self.a]
        q: PoseBatch = regs[self.b]
        kind, both, am = self.jrule
        if kind == "a":
            rot = p.rotations
        elif kind == "b":
            rot = q.rotations
        else:
            rot = _mix_rot(p.rotations, q.rotations, both, am, w)
        kind, both, am = self.mrule
        if kind == "a":
            wt = p.weights
        elif kind == "b":
            wt = q.weights
        else:
            wt = _mix_w(p.weights, q.weights, both, am, w)
        regs[self.out] = PoseBatch(rot, wt, *_mix_root(p, q, w))


class MultiBlendStep(Step):
    """Normalised weighted blend of ``k`` operands (``ops.multiblend``).

    The operands are ``k`` registers, or one register holding all ``k`` stacked along the
    batch axis (``(k·B, …)``, operand-major: clips sampled by one fused step).  Constant
    weights are normalised once, and the heaviest operand is found once when it is the same
    for every character.
    """

    __slots__ = (
        "column",
        "heavy",
        "jm",
        "k",
        "mm",
        "morph_weights",
        "rp_def",
        "rr_def",
        "same_j",
        "same_m",
        "signals",
        "srcs",
        "stacked",
        "time",
        "weights",
    )

    def __init__(
        self,
        srcs: Sequence[int],
        channels: Sequence[Channels],
        weights: FloatArray | None,
        signals: Sequence[Sequence[Signal]] | None,
        time: int,
        out: int,
        *,
        stacked: bool = False,
    ) -> None:
        super().__init__(out)
        self.srcs = list(srcs)
        self.stacked = stacked
        self.k = len(channels)
        self.time = time
        self.signals = None if signals is None else [list(s) for s in signals]
        first = channels[0]
        self.same_j = all(first.same_joints(c) for c in channels)
        self.same_m = all(first.same_morphs(c) for c in channels)
        self.jm = np.stack([c.joints for c in channels])
        self.mm = np.stack([c.morphs for c in channels])
        self.rp_def = [k for k, c in enumerate(channels) if c.root_position]
        self.rr_def = [k for k, c in enumerate(channels) if c.root_rotation]
        self.weights: FloatArray | None = None
        self.morph_weights: FloatArray | None = None
        self.column: FloatArray | None = None
        self.heavy: int | None = None
        if weights is not None:
            wts = self._normalised(weights)
            self.weights = wts
            self.morph_weights = wts / wts.sum(axis=1)[:, None]  # (B, k), each row sums to 1
            self.column = np.ascontiguousarray(self.morph_weights.T[:, :, None])  # (k, B, 1)
            heavy = np.argmax(wts, axis=1)
            if np.all(heavy == heavy[0]):
                self.heavy = int(heavy[0])

    @staticmethod
    def _normalised(w: FloatArray) -> FloatArray:
        """Negative weights count as 0; a character whose weights are all 0 gets equal ones."""
        wts = np.maximum(np.asarray(w, dtype=np.float64), 0.0)
        dead = ~(wts.sum(axis=1) > 0.0)
        wts[dead] = 1.0
        return wts

    def _operands(
        self, regs: list[Any]
    ) -> tuple[FloatArray, FloatArray, Callable[[], list[PoseBatch]]]:
        """Return rotations ``(k, B, J, 4)``, weights ``(k, B, M)`` and the operands.

        The operands one by one are made only when asked for (the roots need them).
        """
        if self.stacked:
            p: PoseBatch = regs[self.srcs[0]]
            k = self.k
            rots = p.rotations.reshape(k, -1, *p.rotations.shape[1:])
            weights = p.weights.reshape(k, -1, p.weights.shape[1])

            def split() -> list[PoseBatch]:
                rp = None if p.root_position is None else p.root_position.reshape(k, -1, 3)
                rr = None if p.root_rotation is None else p.root_rotation.reshape(k, -1, 4)
                return [
                    PoseBatch(
                        rots[i],
                        weights[i],
                        None if rp is None else rp[i],
                        None if rr is None else rr[i],
                    )
                    for i in range(k)
                ]

            return rots, weights, split
        poses = [regs[s] for s in self.srcs]
        return (
            np.stack([q.rotations for q in poses]),
            np.stack([q.weights for q in poses]),
            lambda: poses,
        )

    def run(self, regs: list[Any]) -> None:
        """Blend the operands with their weights, per character."""
        rots, morphs, poses = self._operands(regs)
        mw: FloatArray | None = self.morph_weights  # (B, k), rows summing to 1
        if self.weights is not None:
            wts = self.weights
        else:
            assert self.signals is not None
            t = regs[self.time]
            values = [signal_values(per_child, t) for per_child in self.signals]
            wts = self._normalised(
                np.array([values]) if isinstance(t, float) else np.stack(values, axis=1)
            )
            mw = wts / wts.sum(axis=1)[:, None]
        rows = np.arange(len(wts))
        if self.column is not None:
            column = self.column
        else:
            assert mw is not None
            column = mw.T[:, :, None]  # (k, B, 1)
        if self.same_j:
            if self.heavy is not None:
                heavy = rots[self.heavy]
            else:
                heavy = rots[np.argmax(wts, axis=1), rows]
            signed = np.copysign(column, np.vecdot(rots, heavy))
            acc = (signed[..., None] * rots).sum(axis=0)
            # aligned unit quaternions with positive weights never sum to zero
            rot = acc / np.sqrt(np.vecdot(acc, acc))[..., None]
        else:
            wj = wts[:, :, None] * self.jm[None]  # (B, k, J)
            sj = wj.sum(axis=1)
            wj = wj / np.where(sj > 0.0, sj, 1.0)[:, None]
            best = np.argmax(wj, axis=1)  # (B, J)
            ref = rots[best, rows[:, None], np.arange(rots.shape[2])[None]]
            signs = np.where(np.einsum("kbjx,bjx->bkj", rots, ref) < 0.0, -1.0, 1.0)
            rot = _rows(quat.normalize, np.einsum("bkj,kbjx->bjx", wj * signs, rots))
            undefined = sj <= 0.0
            if undefined.any():
                rot[undefined] = quat.IDENTITY
        if self.same_m:
            wt = (column * morphs).sum(axis=0)
        else:
            wm = wts[:, :, None] * self.mm[None]
            sm = wm.sum(axis=1)
            wm = wm / np.where(sm > 0.0, sm, 1.0)[:, None]
            wt = np.einsum("bkm,kbm->bm", wm, morphs)
        if self.rp_def or self.rr_def:
            regs[self.out] = PoseBatch(rot, wt, *self._roots(poses(), wts, rows))
        else:
            regs[self.out] = PoseBatch(rot, wt, None, None)

    def _roots(
        self, poses: list[PoseBatch], wts: FloatArray, rows: IndexArray
    ) -> tuple[FloatArray | None, FloatArray | None]:
        """Blend the root position and rotation (``ops.multiblend``'s root rules)."""
        rp: FloatArray | None = None
        if self.rp_def:
            wr = wts[:, self.rp_def]
            tot = wr.sum(axis=1)
            dead = ~(tot > 0.0)
            if dead.any():
                wr = np.where(dead[:, None], 1.0, wr)
                tot = np.where(dead, float(len(self.rp_def)), tot)
            pos = np.stack([_given(poses[k].root_position) for k in self.rp_def], axis=1)
            rp = (wr[:, :, None] * pos).sum(axis=1) / tot[:, None]
        rr: FloatArray | None = None
        if self.rr_def:
            wr = wts[:, self.rr_def]
            qs = np.stack([_given(poses[k].root_rotation) for k in self.rr_def], axis=1)
            heavy_r = qs[rows, np.argmax(wr, axis=1)]
            acc_r = np.zeros((len(wts), 4))
            for k in range(len(self.rr_def)):
                acc_r += (wr[:, k, None] + 1e-12) * quat.align(qs[:, k], heavy_r)
            rr = quat.normalize(acc_r)
        return rp, rr


class TileTimeStep(Step):
    """The times repeated ``k`` times (``(k·B,)``), for ``k`` clips fused into one step."""

    __slots__ = ("k", "src")

    def __init__(self, src: int, out: int, k: int) -> None:
        super().__init__(out)
        self.src = src
        self.k = k

    def run(self, regs: list[Any]) -> None:
        """Tile the times (one character's float time is left as it is)."""
        t = regs[self.src]
        regs[self.out] = t if isinstance(t, float) else np.tile(t, self.k)


class ScaleStep(Step):
    """Rotation angles, weights and root position × ``factor`` (``ops.scale``)."""

    __slots__ = ("any_j", "factor", "src")

    def __init__(self, src: int, channels: Channels, factor: Weight, out: int) -> None:
        super().__init__(out)
        self.src = src
        self.factor = factor
        self.any_j = channels.any_joint

    def run(self, regs: list[Any]) -> None:
        """Scale the pose."""
        p: PoseBatch = regs[self.src]
        f = self.factor
        if self.any_j:
            s = f if isinstance(f, float) else np.repeat(f, p.rotations.shape[1])
            rot = quat.power(p.rotations.reshape(-1, 4), s).reshape(p.rotations.shape)
        else:
            rot = p.rotations
        rp = None if p.root_position is None else p.root_position * _col(f)
        rr = None if p.root_rotation is None else quat.power(p.root_rotation, f)
        regs[self.out] = PoseBatch(rot, p.weights * _col(f), rp, rr)


class MaskStep(Step):
    """Keeps only some channels (``Mask``), decided from the operand's channels once."""

    __slots__ = ("drop_j", "keep_m", "keep_root", "src")

    def __init__(
        self, src: int, channels: Channels, keep: Channels, keep_root: bool, out: int
    ) -> None:
        super().__init__(out)
        self.src = src
        jm = channels.joints & keep.joints
        mm = channels.morphs & keep.morphs
        self.drop_j: BoolArray | None = None if np.array_equal(jm, channels.joints) else ~jm
        self.keep_m: BoolArray | None = None if np.array_equal(mm, channels.morphs) else mm
        self.keep_root = keep_root

    def run(self, regs: list[Any]) -> None:
        """Drop the masked-out channels to neutral."""
        p: PoseBatch = regs[self.src]
        rot = p.rotations
        if self.drop_j is not None:
            rot = rot.copy()
            rot[:, self.drop_j] = quat.IDENTITY
        w = p.weights if self.keep_m is None else np.where(self.keep_m, p.weights, 0.0)
        if self.keep_root:
            regs[self.out] = PoseBatch(rot, w, p.root_position, p.root_rotation)
        else:
            regs[self.out] = PoseBatch(rot, w, None, None)


class FadeStep(Step):
    """A smoothed loop wrap: the previous cycle's tail cross-faded into the new cycle.

    The previous cycle's steps run only on frames where some character is inside a fade.
    """

    __slots__ = ("branch", "cur", "fade", "prev", "weight")

    def __init__(
        self, cur: int, prev: int, branch: list[Step], weight: int, fade: int, out: int
    ) -> None:
        super().__init__(out)
        self.cur, self.prev, self.weight, self.fade = cur, prev, weight, fade
        self.branch = branch

    def run(self, regs: list[Any]) -> None:
        """``ops.crossfade(previous, current, w)`` where fading, else the current cycle."""
        fade: bool | BoolArray = regs[self.fade]
        b: PoseBatch = regs[self.cur]
        if fade is False or (not isinstance(fade, bool) and not fade.any()):
            regs[self.out] = b
            return
        for step in self.branch:
            step.run(regs)
        a: PoseBatch = regs[self.prev]
        w: Weight = regs[self.weight]
        if isinstance(w, float):
            regs[self.out] = a if w <= 0.0 else (b if w >= 1.0 else _crossfade(a, b, w))
            return
        assert not isinstance(fade, bool)
        mixed = _crossfade(a, b, w)
        rot, wt, rp, rr = mixed.rotations, mixed.weights, mixed.root_position, mixed.root_rotation
        take_b = ~fade | (w >= 1.0)
        take_a = fade & (w <= 0.0)
        regs[self.out] = PoseBatch(
            _pick(take_a, take_b, a.rotations, b.rotations, rot),
            _pick(take_a, take_b, a.weights, b.weights, wt),
            None if rp is None else _pick(take_a, take_b, a.root_position, b.root_position, rp),
            None if rr is None else _pick(take_a, take_b, a.root_rotation, b.root_rotation, rr),
        )


def _crossfade(a: PoseBatch, b: PoseBatch, w: Weight) -> PoseBatch:
    """``ops.crossfade`` of two batches on the same channels, inside the fade."""
    return PoseBatch(
        _row_slerp(a.rotations, b.rotations, w),
        a.weights + _col(w) * (b.weights - a.weights),
        *_mix_root(a, b, w),
    )


def _given(a: FloatArray | None) -> FloatArray:
    """Return ``a``, which the channels say is defined."""
    assert a is not None
    return a


def _pick(take_a: BoolArray, take_b: BoolArray, a: Any, b: Any, mixed: FloatArray) -> FloatArray:
    """Per character: ``a`` where ``take_a``, ``b`` where ``take_b``, else ``mixed``."""
    shape = (-1,) + (1,) * (mixed.ndim - 1)
    out: FloatArray = np.where(take_b.reshape(shape), b, np.where(take_a.reshape(shape), a, mixed))
    return out
