"""The :class:`Motion` contract: a function of time to a :class:`~woz_app.motion.pose.Pose`.

Every clip, procedural motion, transform and combinator is a :class:`Motion`, so any of them
composes with any other (DESIGN §3.2)::

    motion.duration -> float          seconds; math.inf for unbounded motions
    motion.sample(t) -> Pose          t in seconds, local to the motion; also motion(t)
    motion.send(event, t) -> None     deliver a named event at time t

Sampling within the duration is defined; past the end a finite motion holds its last pose and
before 0 it holds its first.  Motions may keep live state (a choice's current child, a loop's
random draws), but every decision comes from the seeded generator they were given, their inputs
and their events, so the same seed, inputs and events reproduce the same samples exactly.

Subclasses implement :meth:`Motion.sample` and, when they have sub-motions, :attr:`children`;
:meth:`Motion.send` walks the tree once per motion instance (a shared sub-tree is reached once)
and calls :meth:`Motion.handle_event` on each.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol, Self

from woz_app.motion.node import Node
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.tree_copy import copy_tree

if TYPE_CHECKING:
    from woz_app.motion.signals import Signal

__all__ = ["Motion", "SamplePlan", "adopt", "adopt_all", "union_layout", "wrap"]


class SamplePlan(Protocol):
    """A compiled evaluation of one motion tree (:mod:`woz_app.motion.plan`)."""

    def sample_one(self, t: float) -> Pose:
        """Return the pose the tree gives at local time ``t`` seconds."""
        ...


class Motion(Node, ABC):
    """Abstract base of every motion.

    Attributes
    ----------
    layout
        The channel layout of the poses this motion returns.  All motions of one tree share a
        layout; combinators re-index children built on another layout once, at construction.
    name
        Optional name (from the behaviour file's ``name=`` or given in Python); used as the
        event name that selects this motion inside a ``Choice``.
    """

    layout: ChannelLayout
    name: str | None = None
    _plan: SamplePlan | None = None
    """The compiled plan that samples this subtree, set by :func:`woz_app.motion.plan.compile`;
    motion kinds the compiler handles hand their ``sample`` to it when it is set."""

    @property
    @abstractmethod
    def duration(self) -> float:
        """Length in seconds (``math.inf`` when unbounded); never negative."""

    @abstractmethod
    def sample(self, t: float) -> Pose:
        """Return the pose at local time ``t`` seconds.

        Before 0 the first pose holds, past :attr:`duration` the last pose holds.
        """

    def __call__(self, t: float) -> Pose:
        """Shorthand for :meth:`sample`."""
        return self.sample(t)

    @property
    def children(self) -> Sequence[Motion]:
        """The direct sub-motions, in order (empty for primitives)."""
        return ()

    @property
    def signals(self) -> Sequence[Signal]:
        """Parameter signals this motion samples (a blend weight, a time warp), in order."""
        return ()

    @property
    def nodes(self) -> Sequence[Node]:
        """Child motions followed by parameter signals (for tree walks)."""
        return (*self.children, *self.signals)

    def set_layout(self, layout: ChannelLayout) -> None:
        """Move this tree onto ``layout`` (a superset of its names), in place, once.

        Moves this motion and its children only (a child lies in no other tree: parents store
        private copies, :func:`adopt`).  Parents call it on the children they own at
        construction so that every motion of a tree shares one layout and sampling never
        re-indexes.  Subclasses with layout-dependent precomputed data override
        :meth:`_layout_changed`.
        """
        if layout is self.layout:
            return
        self.layout = layout
        self._plan = None
        self._layout_changed()
        for child in self.children:
            child.set_layout(layout)

    def copy_tree(self) -> Self:
        """Return a private deep copy of this tree (:func:`woz_app.motion.tree_copy.copy_tree`).

        The copy shares immutable data and live inputs, copies live state, has no compiled
        plan, and no parent.
        """
        return copy_tree(self)

    def _layout_changed(self) -> None:
        """Rebuild layout-dependent index arrays (hook: :attr:`layout` changed)."""

    @property
    def is_bounded(self) -> bool:
        """Whether :attr:`duration` is finite."""
        return math.isfinite(self.duration)

    def send(self, event: str, t: float) -> None:
        """Deliver the named ``event`` at local time ``t`` to every motion in this tree.

        Each motion instance receives it once, however often it is shared.  Events that no
        motion handles are ignored.
        """
        self._deliver(event, t, set())

    def _deliver(self, event: str, t: float, visited: set[int]) -> None:
        key = id(self)
        if key in visited:
            return
        visited.add(key)
        self.handle_event(event, t)
        for child in self.children:
            child._deliver(event, self.child_time(child, t), visited)

    def handle_event(self, event: str, t: float) -> None:
        """React to an event at local time ``t``; the default ignores it."""
        del event, t

    def child_time(self, child: Motion, t: float) -> float:
        """Map this motion's local time ``t`` to ``child``'s local time, for event delivery.

        The default is the identity; time transforms override it so events arrive at the time
        the child is actually sampled at.
        """
        del child
        return t

    def count_nodes(self) -> int:
        """Count the distinct motion instances in this tree (benchmarks, diagnostics)."""
        seen: set[int] = set()
        stack: list[Motion] = [self]
        while stack:
            m = stack.pop()
            if id(m) in seen:
                continue
            seen.add(id(m))
            stack.extend(m.children)
        return len(seen)

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<{type(self).__name__}{label} duration={self.duration:g}>"


def adopt(child: Motion, layout: ChannelLayout) -> Motion:
    """Return what a new parent stores for ``child`` on ``layout``, and mark it owned.

    That is ``child`` itself when no parent owns it yet and it already lies on ``layout`` (an
    equal layout is taken over in place: nothing about its samples changes); otherwise a
    private copy (:meth:`Motion.copy_tree`) moved onto ``layout``, so that building a tree
    never changes another tree and a subtree used in two places behaves as two independent
    copies (DESIGN §3.2).
    """
    if child._owned or (child.layout is not layout and child.layout != layout):
        child = child.copy_tree()
    child.set_layout(layout)
    child._owned = True
    return child


def wrap(child: Motion, layout: ChannelLayout) -> Motion:
    """Return what a layer that *stands for* ``child`` stores, on ``layout``; mark it owned.

    For the desk's layers over a whole behaviour (an utterance layer, character stages): the
    caller keeps using ``child`` (it plays clips on it, finds its behaviours), so an unowned
    ``child`` is moved onto ``layout`` in place, its samples unchanged but for the extra
    (undefined) channels, rather than copied.  A ``child`` another parent owns is copied as
    :func:`adopt` does.  Combinators use :func:`adopt`.
    """
    if child._owned:
        child = child.copy_tree()
    child.set_layout(layout)
    child._owned = True
    return child


def adopt_all(
    motions: Sequence[Motion], layout: ChannelLayout | None = None
) -> tuple[tuple[Motion, ...], ChannelLayout]:
    """Adopt ``motions`` onto one layout, the union of theirs (and ``layout``).

    Returns the children to store (each as :func:`adopt` gives it, in order) and the layout.
    With no motions and no ``layout`` the layout is the standard one.
    """
    out = union_layout(motions, layout)
    return tuple(adopt(m, out) for m in motions), out


def union_layout(motions: Sequence[Motion], layout: ChannelLayout | None = None) -> ChannelLayout:
    """Return the union of ``layout`` and the motions' layouts (standard when there are none)."""
    out = layout
    for m in motions:
        out = m.layout if out is None else out.union(m.layout)
    return ChannelLayout.standard() if out is None else out
