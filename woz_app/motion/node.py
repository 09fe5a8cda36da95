"""The machinery motions and signals share: tree walks, seeded randomness and restarts.

Reset / redraw protocol
-----------------------
* :meth:`Node.bind_rng` seeds a whole tree: it walks it depth-first in child order and gives
  every node that draws random numbers its own generator, spawned from the one passed in
  (``Generator.spawn``), then restarts the tree.  A node's stream therefore depends only on the
  seed and its position in the tree, not on how often other nodes drew.  A node of a tree
  never bound gets its own generator from fresh entropy (``numpy.random.SeedSequence()``) the
  first time it draws, so two unseeded nodes draw independently (never from a shared default);
  bind the tree for reproducible draws.
* :meth:`Node.restart` returns a tree to its initial live state and re-draws every random
  parameter (:mod:`woz_app.motion.params`).  Children restart before their parent, so a
  parent sees its children's new durations.  ``Loop`` restarts its child at each cycle,
  ``Choice``/``FSM``/``RandomChoice`` restart a child when they switch to it.
* :attr:`Node.random_access` says whether a node may be sampled at any time in any order.
  Nodes with live state (choices, FSMs, random parameters, live inputs) are not; their
  time must only move forward in live use (backwards sampling is clamped, never an error).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import ClassVar

import numpy as np

from woz_app.motion.params import Number, Random

__all__ = ["Node"]


class Node:
    """Base of :class:`~woz_app.motion.base.Motion` and :class:`~woz_app.motion.signals.Signal`."""

    uses_rng: ClassVar[bool] = False
    """Whether instances draw random numbers besides their random parameters."""

    stateful: ClassVar[bool] = False
    """Whether instances hold live state, so that time must move forward."""

    shared_attributes: ClassVar[frozenset[str]] = frozenset()
    """Attributes a copy (:func:`woz_app.motion.tree_copy.copy_tree`) shares, not copies:
    live outputs (a decision log) and large data that never changes."""

    _rng: np.random.Generator | None = None
    _random: dict[str, Random] | None = None
    _owned: bool = False
    """Whether a parent holds this node (then a second parent gets a copy)."""

    @property
    def nodes(self) -> Sequence[Node]:
        """Direct sub-nodes: child motions followed by parameter signals."""
        return ()

    def walk(self) -> Iterator[Node]:
        """Yield every distinct node of the tree once, depth-first, parents first."""
        seen: set[int] = set()
        stack: list[Node] = [self]
        while stack:
            n = stack.pop()
            if id(n) in seen:
                continue
            seen.add(id(n))
            yield n
            stack.extend(reversed(n.nodes))

    # ------------------------------------------------------------------ randomness
    @property
    def rng(self) -> np.random.Generator:
        """Return the node's generator (from fresh entropy until :meth:`bind_rng` is called)."""
        if self._rng is None:
            self._rng = np.random.default_rng(np.random.SeedSequence())
        return self._rng

    @property
    def needs_rng(self) -> bool:
        """Whether this node draws random numbers."""
        return self.uses_rng or bool(self._random)

    def _number(self, attr: str, value: Number) -> float:
        """Register parameter ``attr`` (a float or a distribution) and return its value now."""
        if isinstance(value, Random):
            if self._random is None:
                self._random = {}
            self._random[attr] = value
            return value.draw(self.rng)
        if self._random is not None:
            self._random.pop(attr, None)
        return float(value)

    def random_spec(self, attr: str) -> Random | None:
        """Return the distribution ``attr`` is drawn from, or ``None`` for a literal."""
        return None if self._random is None else self._random.get(attr)

    def bind_rng(self, rng: np.random.Generator) -> None:
        """Seed this tree from ``rng`` (see the module docstring) and restart it."""
        for n in self.walk():
            if n.needs_rng:
                n._rng = rng.spawn(1)[0]
        self.restart()

    def seed(self, seed: int | np.random.SeedSequence) -> None:
        """Shorthand for ``bind_rng(numpy.random.default_rng(seed))``."""
        self.bind_rng(np.random.default_rng(seed))

    def _redraw(self) -> None:
        """Re-draw the random parameters (sets the attributes, then :meth:`_params_changed`)."""
        if self._random:
            rng = self.rng
            for attr, spec in self._random.items():
                setattr(self, attr, spec.draw(rng))
            self._params_changed()

    def _params_changed(self) -> None:
        """Recompute derived values (hook: parameters were re-drawn)."""

    # ------------------------------------------------------------------ restart
    def restart(self) -> None:
        """Return the tree to its initial state and re-draw random parameters (children first)."""
        self._restart(set())

    def _restart(self, visited: set[int]) -> None:
        if id(self) in visited:
            return
        visited.add(id(self))
        for n in self.nodes:
            n._restart(visited)
        self._redraw()
        self.on_restart()

    def on_restart(self) -> None:
        """Reset live state (hook, called after the children restarted and params re-drew)."""

    @property
    def random_access(self) -> bool:
        """Whether this node may be sampled at any time, in any order (see module docstring)."""
        if self.stateful or self.needs_rng:
            return False
        return all(n.random_access for n in self.nodes)
