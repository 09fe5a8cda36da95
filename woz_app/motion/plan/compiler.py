"""Motion trees to flat plans: what compiles, and how each node kind becomes steps.

The compiler walks ``B`` structurally identical trees in lockstep (``B = 1`` for one tree) and
emits one list of steps over registers (:mod:`woz_app.motion.plan.steps`).  Register 0 is the
time.  Per-character parameters (offsets, factors, weights, clip values) are stacked along the
batch axis; key times, channel sets, interpolation and loop shapes must agree, else
:class:`~woz_app.motion.plan.steps.NotCompilable` is raised and the caller falls back.

Node kinds compiled: ``Keyframes`` (up to :data:`MAX_KEY_GROUPS` key-time groups), ``Zero``,
``Add``, ``Subtract``, ``Override``, ``Blend``, ``MultiBlend``, ``Scale``, ``Mask``,
``TimeScale``, ``TimeOffset``, ``SubMotion``, ``TimeWarp`` and a random-access ``Loop``, when
they draw no random parameters.  Anything else (choices, FSMs, sequences, procedural and
live motions) stays interpreted; the compilable subtrees below it get plans of their own.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from woz_app.motion.arrays import FloatArray
from woz_app.motion.base import Motion
from woz_app.motion.combiners import Add, Blend, MultiBlend, Override, Subtract
from woz_app.motion.keyframes import Keyframes
from woz_app.motion.loop import Loop
from woz_app.motion.plan.batch import Channels, PoseBatch, neutral_rotations
from woz_app.motion.plan.clip_blend import ClipBlendStep, clip_blend_parts
from woz_app.motion.plan.keyframe_step import (
    MAX_KEY_GROUPS,
    KeyframesStep,
    LookupStep,
    keyframe_groups,
)
from woz_app.motion.plan.steps import (
    AddStep,
    BlendStep,
    ConstantStep,
    FadeStep,
    LoopTimeStep,
    MaskStep,
    MultiBlendStep,
    NotCompilable,
    OverrideStep,
    ScaleStep,
    ScaleTimeStep,
    ShiftTimeStep,
    Step,
    SubtractStep,
    TileTimeStep,
    WarpTimeStep,
    WindowTimeStep,
)
from woz_app.motion.pose import ChannelLayout
from woz_app.motion.primitives import Zero
from woz_app.motion.signals import Signal
from woz_app.motion.transforms import Mask, Scale, SubMotion, TimeOffset, TimeScale, TimeWarp

__all__ = ["Compiled", "can_compile", "compile_plan"]

_KINDS: tuple[type[Motion], ...] = (
    Keyframes,
    Zero,
    Add,
    Subtract,
    Override,
    Blend,
    MultiBlend,
    Scale,
    Mask,
    TimeScale,
    TimeOffset,
    SubMotion,
    TimeWarp,
    Loop,
)


def can_compile(motion: Motion) -> bool:
    """Whether ``motion`` and everything below it compile (see the module docstring)."""
    kind = type(motion)
    if kind not in _KINDS:
        return False
    if kind is Zero:
        return True  # a drawn duration changes no sample
    if motion.needs_rng:
        return False
    if isinstance(motion, Loop) and not motion.random_access:
        return False
    if isinstance(motion, Keyframes) and keyframe_groups(motion) > MAX_KEY_GROUPS:
        return False
    return all(c.layout == motion.layout and can_compile(c) for c in motion.children)


class Compiled:
    """What :func:`compile_plan` returns: the steps, the registers and the output."""

    def __init__(
        self,
        steps: list[Step],
        n_registers: int,
        output: int,
        channels: Channels,
        signature: tuple[object, ...],
    ) -> None:
        self.steps = steps
        self.n_registers = n_registers
        self.output = output
        self.channels = channels
        self.signature = signature


def compile_plan(roots: Sequence[Motion]) -> Compiled:
    """Compile ``B = len(roots)`` structurally identical trees into one batched plan.

    Raises
    ------
    NotCompilable
        When a tree holds a node kind that does not compile, or the trees differ in structure.
    """
    if not roots:
        raise NotCompilable("nothing to compile")
    layout = roots[0].layout
    if any(r.layout != layout for r in roots):
        raise NotCompilable("trees on different layouts")
    if not all(can_compile(r) for r in roots):
        raise NotCompilable("a node kind that does not compile")
    comp = _Compiler(layout, len(roots))
    out, channels = comp.pose(list(roots), 0)
    return Compiled(comp.steps, comp.n_regs, out, channels, tuple(comp.signature))


def _union(channels: Sequence[Channels]) -> Channels:
    jm = np.logical_or.reduce([c.joints for c in channels])
    mm = np.logical_or.reduce([c.morphs for c in channels])
    return Channels.of(
        jm,
        mm,
        any(c.root_position for c in channels),
        any(c.root_rotation for c in channels),
    )


def _constant_weight(signal: Signal) -> float | None:
    """Return the signal's value if it is a constant that never changes, else ``None``."""
    if signal.needs_rng:
        return None
    return signal.constant


def _time_chain(node: Motion) -> tuple[tuple[object, ...], Keyframes] | None:
    """Return the time transforms above a clip (a comparable key) and the clip, or ``None``.

    Only transforms that map time alone qualify: pure loops without a smoothed wrap and with
    a finite child, ``TimeScale``, ``TimeOffset`` and ``SubMotion``.
    """
    key: list[object] = []
    while not isinstance(node, Keyframes) or type(node) is not Keyframes:
        kind = type(node)
        if kind is Loop and isinstance(node, Loop):
            d, period = node._shape()
            if not math.isfinite(d) or d - period > 0.0:
                return None
            key.append(("loop", period, node.count))
        elif kind is TimeScale and isinstance(node, TimeScale):
            key.append(("scale", node.factor))
        elif kind is TimeOffset and isinstance(node, TimeOffset):
            key.append(("shift", node.offset))
        elif kind is SubMotion and isinstance(node, SubMotion):
            key.append(("window", node.start, node.end))
        else:
            return None
        node = node.children[0]
    return tuple(key), node


def _params(nodes: Sequence[Motion], attr: str) -> float | FloatArray:
    """Return a parameter of every character: a float for one, else ``(B,)``."""
    if len(nodes) == 1:
        return float(getattr(nodes[0], attr))
    return np.array([float(getattr(n, attr)) for n in nodes])


class _Compiler:
    """Emits steps for trees walked in lockstep (see the module docstring)."""

    def __init__(self, layout: ChannelLayout, batch: int) -> None:
        self.layout = layout
        self.batch = batch
        self.steps: list[Step] = []
        self.n_regs = 1
        self.signature: list[object] = []
        self._lookups: dict[tuple[int, bytes], int] = {}
        self._times: dict[tuple[object, ...], int] = {}
        self._handlers: dict[type[Motion], Callable[[list[Motion], int], tuple[int, Channels]]] = {
            Keyframes: self._keyframes,
            Zero: self._zero,
            Add: self._add,
            Subtract: self._subtract,
            Override: self._override,
            Blend: self._blend,
            MultiBlend: self._multiblend,
            Scale: self._scale,
            Mask: self._mask,
            TimeScale: self._time_scale,
            TimeOffset: self._time_offset,
            SubMotion: self._sub_motion,
            TimeWarp: self._time_warp,
            Loop: self._loop,
        }

    def reg(self) -> int:
        """Allocate a register."""
        self.n_regs += 1
        return self.n_regs - 1

    def emit(self, step: Step) -> int:
        """Append a step; return its output register."""
        self.steps.append(step)
        return step.out

    # ------------------------------------------------------------------ dispatch
    def pose(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        """Emit the steps of ``nodes`` (one per character) sampled at register ``time``."""
        kind = type(nodes[0])
        if any(type(n) is not kind for n in nodes):
            raise NotCompilable("trees of different structure")
        counts = {len(n.children) for n in nodes}
        if len(counts) != 1:
            raise NotCompilable("trees of different structure")
        self.signature.append((kind.__name__, counts.pop()))
        return self._handlers[kind](nodes, time)

    def children(self, nodes: list[Motion], time: int) -> list[tuple[int, Channels]]:
        """Emit every child position of ``nodes`` at ``time``."""
        width = len(nodes[0].children)
        return [self.pose([n.children[k] for n in nodes], time) for k in range(width)]

    def lookup(self, time: int) -> Callable[[FloatArray], int]:
        """Return a function giving the (shared) lookup register of key times at ``time``."""

        def find(times: FloatArray) -> int:
            key = (time, times.tobytes())
            reg = self._lookups.get(key)
            if reg is None:
                reg = self.emit(LookupStep(time, self.reg(), times))
                self._lookups[key] = reg
            return reg

        return find

    def time(
        self, kind: str, src: int, params: Sequence[object], make: Callable[[int], Step]
    ) -> int:
        """Return the register of a time transform, shared by every identical one at ``src``."""
        key = (kind, src, *(np.asarray(p).tobytes() if p is not None else None for p in params))
        reg = self._times.get(key)
        if reg is None:
            reg = self.emit(make(self.reg()))
            self._times[key] = reg
        return reg

    # ------------------------------------------------------------------ leaves
    def _keyframes(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        clips = [n for n in nodes if isinstance(n, Keyframes)]
        ones = np.ones((len(clips), 1))
        try:
            parts = clip_blend_parts(clips, self.layout, len(clips), ones)
        except NotCompilable:
            parts = None  # the general step below says why
        if parts is not None:  # one slerped and one polynomial group: the lean step
            lean = ClipBlendStep(parts, ones, self.lookup(time)(parts.key_times), self.reg())
            self.signature.append(("clip", parts.inner.structure))
            lean_channels = lean.channels(parts, self.layout)
            self.signature.append(lean_channels.signature())
            return self.emit(lean), lean_channels
        step = KeyframesStep(
            clips, self.layout, self.reg(), self.lookup(time), merged=self.batch == 1
        )
        self.signature.append(step.structure)
        channels = step.channels(self.layout)
        self.signature.append(channels.signature())
        return self.emit(step), channels

    def _zero(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        del time
        lay, b = self.layout, len(nodes)
        value = PoseBatch(
            neutral_rotations(b, lay.n_joints),
            np.zeros((b, lay.n_morphs)),
            np.zeros((b, 3)),
            np.tile([0.0, 0.0, 0.0, 1.0], (b, 1)),
        )
        for arr in (value.rotations, value.weights, value.root_position, value.root_rotation):
            if arr is not None:
                arr.setflags(write=False)
        channels = Channels.of(
            np.ones(lay.n_joints, dtype=bool), np.ones(lay.n_morphs, dtype=bool), True, True
        )
        return self.emit(ConstantStep(self.reg(), value)), channels

    # ------------------------------------------------------------------ combiners
    def _add(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        kids = self.children(nodes, time)
        if len(kids) == 1:
            return kids[0]
        chans = [c for _, c in kids]
        return self.emit(AddStep([r for r, _ in kids], chans, self.reg())), _union(chans)

    def _subtract(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        (a, ca), (b, cb) = self.children(nodes, time)
        return self.emit(SubtractStep(a, b, cb, self.reg())), _union([ca, cb])

    def _override(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        kids = self.children(nodes, time)
        if len(kids) == 1:
            return kids[0]
        chans = [c for _, c in kids]
        return self.emit(OverrideStep([r for r, _ in kids], chans, self.reg())), _union(chans)

    def _blend(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        (a, ca), (b, cb) = self.children(nodes, time)
        signals = [n.weight for n in nodes if isinstance(n, Blend)]
        constants = [_constant_weight(s) for s in signals]
        weight: float | FloatArray | None = None
        if None not in constants:
            weight = np.array(constants, dtype=np.float64)
            if len(nodes) == 1:
                weight = float(weight[0])
        self.signature.append(weight is None)
        step = BlendStep(
            a, b, (ca, cb), weight, None if weight is not None else signals, time, self.reg()
        )
        return self.emit(step), _union([ca, cb])

    def _multiblend(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        blends = [n for n in nodes if isinstance(n, MultiBlend)]
        width = len(blends[0].children)
        per_child = [[m.weights[k] for m in blends] for k in range(width)]
        constants = [[_constant_weight(s) for s in row] for row in per_child]
        flat = [c for row in constants for c in row]
        weights = None if None in flat else np.array(constants, dtype=np.float64).T.copy()  # (B, k)
        if width > 1 and weights is not None:
            blended = self._clip_blend(nodes, time, weights)
            if blended is not None:
                return blended
        fused = self._fused_clips(nodes, time) if width > 1 else None
        if fused is not None:
            reg, channels, _ = fused
            kids = [(reg, channels)] * width
        else:
            kids = self.children(nodes, time)
        if len(kids) == 1:
            return kids[0]
        self.signature.append(weights is None)
        chans = [c for _, c in kids]
        step = MultiBlendStep(
            [kids[0][0]] if fused is not None else [r for r, _ in kids],
            chans,
            weights,
            None if weights is not None else per_child,
            time,
            self.reg(),
            stacked=fused is not None,
        )
        return self.emit(step), _union(chans)

    def _clip_chains(self, nodes: list[Motion]) -> list[Keyframes] | None:
        """Return the clips under a blend's children (clip-major) when each is one time chain.

        Each child must be a chain of the same time transforms with equal parameters (pure
        loops without a smoothed wrap, time scales, offsets, windows) ending in a
        ``Keyframes``; ``None`` otherwise.
        """
        width = len(nodes[0].children)
        chains = [[_time_chain(n.children[k]) for k in range(width)] for n in nodes]
        if any(c is None for row in chains for c in row):
            return None
        keys = [[c[0] for c in row if c is not None] for row in chains]
        if any(len(set(row)) != 1 for row in keys):
            return None
        return [c[1] for k in range(width) for row in chains if (c := row[k]) is not None]

    def _clip_blend(
        self, nodes: list[Motion], time: int, weights: FloatArray
    ) -> tuple[int, Channels] | None:
        """Emit a constant-weight blend of clips on one clock as one :class:`ClipBlendStep`."""
        clips = self._clip_chains(nodes)
        if clips is None:
            return None
        try:
            parts = clip_blend_parts(clips, self.layout, len(nodes), weights)
        except NotCompilable:
            return None
        if parts is None:
            return None
        tau = self._chain_time([n.children[0] for n in nodes], time)
        step = ClipBlendStep(parts, weights, self.lookup(tau)(parts.key_times), self.reg())
        self.signature.append(("clip_blend", len(clips) // len(nodes), parts.inner.structure))
        channels = step.channels(parts, self.layout)
        self.signature.append(channels.signature())
        return self.emit(step), channels

    def _fused_clips(self, nodes: list[Motion], time: int) -> tuple[int, Channels, int] | None:
        """Sample a blend's clips in one step when they share time transforms and key times.

        Each child must be a chain of the same time transforms with equal parameters (pure
        loops without a smoothed wrap, time scales, offsets, windows) ending in a
        ``Keyframes``, and the clips must have the same channels and key times.  Returns the
        register holding all ``k`` clips stacked operand-major (``(k·B, …)``), their channels
        and ``k``; ``None`` when the children are not like that (they compile one by one).
        """
        width = len(nodes[0].children)
        clips = self._clip_chains(nodes)
        if clips is None:
            return None
        # the first child's chain gives the time register every child's clip is sampled at
        tau = self._chain_time([n.children[0] for n in nodes], time)
        src = tau if len(nodes) == 1 else self.emit(TileTimeStep(tau, self.reg(), width))
        mark = len(self.steps)
        try:
            step = KeyframesStep(
                clips, self.layout, self.reg(), self.lookup(src), merged=len(nodes) == 1
            )
        except NotCompilable:
            del self.steps[mark:]
            return None
        self.signature.append(("fused", width, step.structure))
        return self.emit(step), step.channels(self.layout), width

    def _chain_time(self, nodes: list[Motion], time: int) -> int:
        """Emit the time transforms above a clip (``nodes``: one chain head per character)."""
        while not isinstance(nodes[0], Keyframes):
            self.signature.append((type(nodes[0]).__name__, 1))
            time = self._time_of(nodes, time)
            nodes = [n.children[0] for n in nodes]
        return time

    # ------------------------------------------------------------------ filters
    def _scale(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        ((src, ch),) = self.children(nodes, time)
        factor = _params(nodes, "factor")
        if np.all(np.asarray(factor) == 1.0):
            return src, ch
        return self.emit(ScaleStep(src, ch, factor, self.reg())), ch

    def _mask(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        masks = [n for n in nodes if isinstance(n, Mask)]
        first = masks[0]
        for m in masks[1:]:
            if not (
                np.array_equal(m._keep_j, first._keep_j)
                and np.array_equal(m._keep_m, first._keep_m)
                and m.keep_root == first.keep_root
            ):
                raise NotCompilable("masks that differ")
        ((src, ch),) = self.children(nodes, time)
        keep = Channels.of(first._keep_j, first._keep_m, first.keep_root, first.keep_root)
        self.signature.append(keep.signature())
        out = Channels.of(
            ch.joints & keep.joints,
            ch.morphs & keep.morphs,
            ch.root_position and first.keep_root,
            ch.root_rotation and first.keep_root,
        )
        return self.emit(MaskStep(src, ch, keep, first.keep_root, self.reg())), out

    def _time_scale(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        return self.pose([n.children[0] for n in nodes], self._time_of(nodes, time))

    _time_offset = _time_scale
    _sub_motion = _time_scale

    def _time_of(self, nodes: list[Motion], time: int) -> int:
        """Emit one time transform of ``nodes`` at ``time``; return its register.

        The kinds: ``TimeScale``, ``TimeOffset``, ``SubMotion``, a pure ``Loop`` without a
        smoothed wrap.
        """
        kind = type(nodes[0])
        if kind is TimeScale:
            factor = _params(nodes, "factor")
            return self.time("scale", time, [factor], lambda r: ScaleTimeStep(time, r, factor))
        if kind is TimeOffset:
            offset = _params(nodes, "offset")
            return self.time("shift", time, [offset], lambda r: ShiftTimeStep(time, r, offset))
        if kind is SubMotion:
            start, end = _params(nodes, "start"), _params(nodes, "end")
            return self.time(
                "window", time, [start, end], lambda r: WindowTimeStep(time, r, start, end)
            )
        loops = [n for n in nodes if isinstance(n, Loop)]
        periods = np.array([lp._shape()[1] for lp in loops])
        period: float | FloatArray = float(periods[0]) if len(loops) == 1 else periods
        count = loops[0].count
        return self.time(
            "loop",
            time,
            [period, count],
            lambda r: LoopTimeStep(time, r, period, count, None, None),
        )

    def _time_warp(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        warps = [n.h for n in nodes if isinstance(n, TimeWarp)]
        t = self.emit(WarpTimeStep(time, self.reg(), warps))
        return self.pose([n.children[0] for n in nodes], t)

    def _loop(self, nodes: list[Motion], time: int) -> tuple[int, Channels]:
        loops = [n for n in nodes if isinstance(n, Loop)]
        shapes = [lp._shape() for lp in loops]
        durations = np.array([d for d, _ in shapes])
        periods = np.array([p for _, p in shapes])
        finite = {math.isfinite(d) for d in durations.tolist()}
        counts = {lp.count for lp in loops}
        if len(finite) != 1 or len(counts) != 1:
            raise NotCompilable("loops of different shape")
        children = [lp.child for lp in loops]
        if not finite.pop():  # an unbounded child plays once
            return self.pose(children, time)
        smooth = durations - periods
        faded = {bool(s > 0.0) for s in smooth.tolist()}
        if len(faded) != 1:
            raise NotCompilable("loops of different shape")
        count = counts.pop()
        fade = faded.pop()
        self.signature.append((count, fade))
        period_p: float | FloatArray = float(periods[0]) if len(loops) == 1 else periods
        smooth_p: float | FloatArray = float(smooth[0]) if len(loops) == 1 else smooth
        if not fade:
            tau = self._time_of(nodes, time)
            return self.pose(children, tau)
        extra = (self.reg(), self.reg(), self.reg())
        tau = self.emit(LoopTimeStep(time, self.reg(), period_p, count, smooth_p, extra))
        cur, channels = self.pose(children, tau)
        outer, self.steps = self.steps, []
        prev, _ = self.pose(children, extra[0])
        branch, self.steps = self.steps, outer
        step = FadeStep(cur, prev, branch, extra[1], extra[2], self.reg())
        return self.emit(step), channels
