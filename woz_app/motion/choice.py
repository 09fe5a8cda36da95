"""The choice family: :class:`Choice`, :class:`RandomChoice` and :class:`FSM`.

All are live (stateful) motions built on :class:`~woz_app.motion.transition.Switcher`: one
active child, cross-faded switches with a captured :class:`~woz_app.motion.transition.Fade`
(bounded state however many switches), and time that only moves forward.  Events that name
no child (or no transition) are ignored.  Events reach every child too
(:meth:`~woz_app.motion.base.Motion.send`).

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Choice(children, default=None, blend=0.5, *, accumulate_root=False, name=None)``
    ``children``: a sequence of *named* motions (``motion.name``) or a mapping name → motion.
    ``default``: the name of the idle child (default: the first).  ``send(name, t)``
    cross-fades into that child from its start; a non-default child is a one-shot: when it
    ends the choice fades back to the default.  A bounded default restarts (loops) when it
    ends.  Duration inf.  :attr:`Choice.current` names the active child.
``RandomChoice(children, p=None, blend=0.0, *, name=None)``
    Picks one child at each restart (e.g. each cycle of an enclosing ``Loop``) with
    probabilities ``p`` (per child, normalised; default equal); an event naming a child forces
    the next pick.  With ``blend > 0`` the new pick fades in from the previous output.
    Duration = the picked child's.  Draws from its own seeded generator.
``FSM(states, transitions=(), initial=None, blend=0.5, *, accumulate_root=False, name=None)``
    ``states``: a sequence of :class:`State` (``State(name, motion)``) or a mapping name →
    motion; ``transitions``: :class:`Transition` ``(source, target, on)`` (``source="*"``
    matches every state).  The active state's motion loops while it is active; an event with
    a transition from the current state moves to its target with a cross-fade (a transition
    into the current state restarts it).  Duration inf.  :attr:`FSM.state` names the state.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from woz_app.motion.base import Motion
from woz_app.motion.errors import MotionError
from woz_app.motion.pose import Pose
from woz_app.motion.transition import Switcher

__all__ = ["FSM", "Choice", "RandomChoice", "State", "Transition"]


def _named(
    cls: str, children: Sequence[Motion] | Mapping[str, Motion]
) -> tuple[list[str], list[Motion]]:
    if isinstance(children, Mapping):
        names = [str(k) for k in children]
        motions = list(children.values())
    else:
        motions = list(children)
        names = []
        for i, m in enumerate(motions):
            if not isinstance(m, Motion):
                raise MotionError(f"{cls}: child {i} is not a motion: {m!r}")
            if not m.name:
                raise MotionError(f"{cls}: child {i} ({type(m).__name__}) needs a name")
            names.append(m.name)
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise MotionError(f"{cls}: duplicate child names {dup}")
    return names, motions


class Choice(Switcher):
    """Default child plus interrupting one-shots selected by events (see module docstring)."""

    def __init__(
        self,
        children: Sequence[Motion] | Mapping[str, Motion],
        default: str | None = None,
        blend: float = 0.5,
        *,
        accumulate_root: bool = False,
        name: str | None = None,
    ) -> None:
        names, motions = _named("Choice", children)
        if not motions:
            raise MotionError("Choice: needs at least one child motion")
        super().__init__(motions, blend, accumulate_root=accumulate_root, name=name)
        self.names: tuple[str, ...] = tuple(names)
        self._by_name = {n: i for i, n in enumerate(names)}
        if default is None:
            default = names[0]
        if default not in self._by_name:
            raise MotionError(f"Choice: default '{default}' is not a child name {names}")
        self.default = default
        self._default = self._by_name[default]
        self._index = self._default

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    @property
    def current(self) -> str:
        """Name of the active child."""
        return self.names[self._index]

    def initial_index(self) -> int:
        """Return the default child."""
        return self._default

    def next_index(self) -> int:
        """Back to (or round again on) the default child."""
        return self._default

    def handle_event(self, event: str, t: float) -> None:
        """Cross-fade into the child named ``event`` (other events are ignored)."""
        i = self._by_name.get(event)
        if i is not None:
            self.switch(t, i)


@dataclass(frozen=True)
class State:
    """An FSM state: a name and the motion that loops while it is active."""

    name: str
    motion: Motion


@dataclass(frozen=True)
class Transition:
    """An FSM edge: on event ``on`` in state ``source`` (``"*"``: any) go to ``target``."""

    source: str
    target: str
    on: str


class FSM(Switcher):
    """A finite-state machine of looping motions (see the module docstring)."""

    def __init__(
        self,
        states: Sequence[State] | Mapping[str, Motion],
        transitions: Sequence[Transition] = (),
        initial: str | None = None,
        blend: float = 0.5,
        *,
        accumulate_root: bool = False,
        name: str | None = None,
    ) -> None:
        if isinstance(states, Mapping):
            pairs = [(str(k), v) for k, v in states.items()]
        else:
            pairs = []
            for s in states:
                if not isinstance(s, State):
                    raise MotionError(f"FSM: expected State(name, motion), got {s!r}")
                pairs.append((s.name, s.motion))
        if not pairs:
            raise MotionError("FSM: needs at least one state")
        names = [n for n, _ in pairs]
        if len(set(names)) != len(names):
            raise MotionError(f"FSM: duplicate state names {names}")
        super().__init__([m for _, m in pairs], blend, accumulate_root=accumulate_root, name=name)
        self.states: tuple[str, ...] = tuple(names)
        self._by_name = {n: i for i, n in enumerate(names)}
        self.transitions: tuple[Transition, ...] = tuple(transitions)
        self._table: dict[tuple[str, str], int] = {}
        for tr in self.transitions:
            for end in (tr.target,) + (() if tr.source == "*" else (tr.source,)):
                if end not in self._by_name:
                    raise MotionError(f"FSM: transition {tr} names unknown state '{end}'")
            self._table[(tr.source, tr.on)] = self._by_name[tr.target]
        if initial is None:
            initial = names[0]
        if initial not in self._by_name:
            raise MotionError(f"FSM: initial state '{initial}' is not one of {names}")
        self.initial = initial
        self._initial = self._by_name[initial]
        self._index = self._initial

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    @property
    def state(self) -> str:
        """Name of the current state."""
        return self.states[self._index]

    def initial_index(self) -> int:
        """Return the initial state."""
        return self._initial

    def next_index(self) -> int:
        """Return the current state: its motion loops while it is active."""
        return self._index

    def handle_event(self, event: str, t: float) -> None:
        """Follow the transition on ``event`` from the current state, if there is one."""
        target = self._table.get((self.states[self._index], event))
        if target is None:
            target = self._table.get(("*", event))
        if target is not None:
            self.switch(t, target)


class RandomChoice(Switcher):
    """Picks a child at random at each restart (see the module docstring)."""

    uses_rng = True

    def __init__(
        self,
        children: Sequence[Motion],
        p: Sequence[float] | None = None,
        blend: float = 0.0,
        *,
        name: str | None = None,
    ) -> None:
        super().__init__(list(children), blend, name=name)
        probs = np.ones(len(children)) if p is None else np.asarray(p, dtype=np.float64)
        if probs.shape != (len(children),):
            raise MotionError(f"RandomChoice: {len(children)} children but {probs.size} p values")
        if not np.all(np.isfinite(probs)) or np.any(probs < 0) or not probs.sum() > 0:
            raise MotionError(f"RandomChoice: p must be >= 0 with a positive sum, got {p}")
        self.p: tuple[float, ...] = tuple(float(x) for x in probs / probs.sum())
        self._cdf = np.cumsum(probs / probs.sum())
        self._names = {c.name: i for i, c in enumerate(children) if c.name}
        self._forced: int | None = None
        self._index = self._pick()

    def _pick(self) -> int:
        if self._forced is not None:
            i, self._forced = self._forced, None
            return i
        u = float(self.rng.random())
        return min(int(np.searchsorted(self._cdf, u, "right")), len(self._cdf) - 1)

    @property
    def duration(self) -> float:
        """The picked child's duration."""
        return self._slots[self._index].duration

    def on_restart(self) -> None:
        """Pick again; with ``blend`` fade in from the previous output."""
        last = self._last
        self._index = self._pick()
        self._start = 0.0
        self._end = None
        self._fade.active = False
        self._last = None
        if last is not None and self.blend > 0.0:
            window = self._window(self._slots[self._index])
            self._fade.capture(0.0, last[1], window)
            self._last = (0.0, last[1])

    def handle_event(self, event: str, t: float) -> None:
        """Force the next pick to the child named ``event`` (others are ignored)."""
        i = self._names.get(event)
        if i is not None:
            self._forced = i

    def sample(self, t: float) -> Pose:
        """Return the picked child's pose (faded in after a restart)."""
        return super().sample(t)
