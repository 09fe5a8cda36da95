"""Compiled motion trees: flat plans of batched array work (DESIGN §3.2).

A motion tree is a composition of small objects, which is how behaviours are written and read;
sampled node by node it costs a few hundred small numpy calls per frame.  :func:`compile_tree`
finds the subtrees that are pure functions of time (clips, their blends, layers, masks, time
transforms and loops, see :mod:`woz_app.motion.plan.compiler`) and gives each such *island* a
:class:`Plan`: one list of array operations over tables in the tree's layout order, with
everything that is the same for every frame decided once (which channels each operand defines,
the normalised constant weights, loop periods, key lookups shared by clips with the same key
times).  The island's root then hands :meth:`~woz_app.motion.base.Motion.sample` to its plan;
interpreted nodes above it (choices, FSMs, sequences, procedural motions) keep working as they
did and call into the plans below them.  A plan equals the interpreted tree to rounding (the
tests hold it to 1e-9 on every node kind).

:func:`sample_all` samples many characters at one time; characters whose whole trees compile
to the same structure are evaluated together, their parameters and clips stacked along a
leading batch axis (a crowd of agents, many participants' replays).

Compiling is a cache: it changes no sample, a layout change drops it
(:meth:`~woz_app.motion.base.Motion.set_layout`), and a plan never reads the clock.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from woz_app.motion.arrays import FloatArray
from woz_app.motion.base import Motion
from woz_app.motion.plan.batch import Channels, PoseBatch
from woz_app.motion.plan.compiler import can_compile, compile_plan
from woz_app.motion.plan.steps import NotCompilable
from woz_app.motion.pose import Pose

__all__ = ["NotCompilable", "Plan", "can_compile", "clear_plans", "compile_tree", "sample_all"]

_MAX_BATCHES = 8
"""Batched plans a plan keeps for :func:`sample_all` (one per distinct set of characters)."""


class Plan:
    """The compiled evaluation of ``B`` structurally identical motion trees.

    Parameters
    ----------
    roots
        The trees (one per character), all on one layout.

    Raises
    ------
    NotCompilable
        When a tree does not compile or the trees differ in structure.
    """

    def __init__(self, roots: Sequence[Motion]) -> None:
        compiled = compile_plan(roots)
        self.roots: tuple[Motion, ...] = tuple(roots)
        self.layout = roots[0].layout
        self.channels: Channels = compiled.channels
        self.signature = compiled.signature
        # hashed once: a signature is a deep tuple, and sample_all groups by it every frame
        self.group_key: tuple[int, int] = (hash(self.layout), hash(self.signature))
        self._output = compiled.output
        self._registers: list[object] = [None] * compiled.n_registers
        self._steps = []
        for step in compiled.steps:
            if step.constant:
                step.run(self._registers)
            else:
                self._steps.append(step)
        self._one = np.zeros(1)
        self._batches: dict[tuple[int, ...], Plan | None] = {}

    @property
    def batch_size(self) -> int:
        """Number of characters ``B`` evaluated together."""
        return len(self.roots)

    @property
    def n_steps(self) -> int:
        """Number of per-frame steps (constant ones are evaluated once)."""
        return len(self._steps)

    def run(self, times: float | FloatArray) -> PoseBatch:
        """Evaluate at per-character local times ``(B,)`` seconds (a float for one character)."""
        regs = self._registers.copy()
        regs[0] = times
        for step in self._steps:
            step.run(regs)
        out: PoseBatch = regs[self._output]  # type: ignore[assignment]
        return out

    def sample_one(self, t: float) -> Pose:
        """Return the first character's pose at ``t`` (a one-tree plan's ``Motion.sample``)."""
        times = float(t) if len(self.roots) == 1 else np.full(len(self.roots), t)
        return self.run(times).pose(0, self.layout, self.channels)

    def sample(self, t: float) -> list[Pose]:
        """Every character's pose at ``t``; their arrays are views of one batch."""
        batch = self.run(float(t) if len(self.roots) == 1 else np.full(len(self.roots), t))
        return [batch.pose(b, self.layout, self.channels) for b in range(len(self.roots))]

    def batched_with(self, others: Sequence[Plan]) -> Plan | None:
        """Return a plan evaluating this tree and ``others``' together (``None`` if they differ).

        Kept for the next call with the same plans (up to 8 sets).
        """
        key = tuple(id(p) for p in (self, *others))
        if key in self._batches:
            return self._batches[key]
        batched: Plan | None
        if any(p.signature != self.signature or p.layout != self.layout for p in others):
            batched = None
        else:
            try:
                batched = Plan([*self.roots, *(r for p in others for r in p.roots)])
                batched._members = (self, *others)
            except NotCompilable:
                batched = None
        if len(self._batches) >= _MAX_BATCHES:
            self._batches.pop(next(iter(self._batches)))
        self._batches[key] = batched
        return batched

    _members: tuple[Plan, ...] = ()
    """The plans a batched plan was made of (held so that their ids stay theirs)."""


def compile_tree(motion: Motion) -> int:
    """Give every maximal compilable subtree of ``motion`` a plan; return how many got one.

    A lone leaf gets none: a clip samples itself as fast as a plan of one step would.
    Calling it again recompiles.  Subtrees that do not compile are left to the interpreter.
    """
    count = 0
    seen: set[int] = set()
    stack: list[Motion] = [motion]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if node.children and can_compile(node):
            try:
                node._plan = Plan([node])
                count += 1
                continue
            except NotCompilable:
                node._plan = None
        stack.extend(node.children)
    return count


def clear_plans(motion: Motion) -> None:
    """Drop every plan in ``motion``'s tree: the interpreter samples it all again."""
    seen: set[int] = set()
    stack: list[Motion] = [motion]
    while stack:
        node = stack.pop()
        if id(node) not in seen:
            seen.add(id(node))
            node._plan = None
            stack.extend(node.children)


def sample_all(motions: Sequence[Motion], t: float) -> list[Pose]:
    """Sample many characters' trees at one time ``t`` (seconds); DESIGN §3.2 (Contract).

    Returns the same poses as ``[m.sample(t) for m in motions]``.  Trees that compile whole
    (see :func:`compile_tree`, which this calls for a tree not compiled yet) and share one
    structure are evaluated together as one batched plan; the others are sampled one by one.
    """
    out: list[Pose | None] = [None] * len(motions)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, m in enumerate(motions):
        if m._plan is None and can_compile(m):
            compile_tree(m)
        plan = m._plan
        if isinstance(plan, Plan) and plan.roots == (m,):
            groups.setdefault(plan.group_key, []).append(i)  # checked in full by batched_with
        else:
            out[i] = m.sample(t)
    for members in groups.values():
        plans = [motions[i]._plan for i in members]
        lead = plans[0]
        assert isinstance(lead, Plan)
        batched = (
            lead.batched_with([p for p in plans[1:] if isinstance(p, Plan)])
            if len(members) > 1
            else None
        )
        if batched is None:
            for i in members:
                out[i] = motions[i].sample(t)
            continue
        for i, pose in zip(members, batched.sample(t), strict=True):
            out[i] = pose
    return [p for p in out if p is not None]
