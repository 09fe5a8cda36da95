"""Building motions from validated nodes: :class:`Builder`.

A builder belongs to one :class:`~woz_app.motion.behaviour_file.Behaviour` instance request: it
turns a node into a fresh motion (or signal) tree, resolving ``<Use>`` to fresh copies, ``$name``
to the behaviour's shared inputs or to fresh copies of named signals, and random attribute
values to :mod:`woz_app.motion.params` distributions.  Construction errors from the motion
classes are reported as :class:`~woz_app.motion.errors.BehaviourError` at the element that
caused them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from woz_app.errors import WozError
from woz_app.limits import Limits, current_limits
from woz_app.motion.base import Motion
from woz_app.motion.clip import ClipData
from woz_app.motion.errors import BehaviourError, BehaviourLimitError
from woz_app.motion.keyframes import ClipLoaders
from woz_app.motion.params import Random, normal, uniform
from woz_app.motion.pose import ChannelLayout
from woz_app.motion.signals import Input, Signal, SignalValue
from woz_app.motion.xmlfile.document import USE_TAG, Document
from woz_app.motion.xmlfile.schema import Node, SpecError
from woz_app.motion.xmlfile.values import NONNEG, Binding, RandomValue

__all__ = ["Builder", "RootTime", "TimedInput"]


class RootTime:
    """The time the root of one motion tree was last sampled at (seconds).

    ``None`` until a root sets it: a signal instantiated on its own reads at its own time.
    """

    __slots__ = ("t",)

    def __init__(self) -> None:
        self.t: float | None = None


class TimedInput(Signal):
    """A view of a shared :class:`~woz_app.motion.signals.Input` read at the root's time.

    Inputs are fed in the behaviour's own time, so wherever this signal sits in the tree (under
    a ``TimeScale``, say) it reads the input at the time the root was sampled at.
    """

    stateful = True

    def __init__(self, store: Input, clock: RootTime) -> None:
        self.store = store
        self.clock = clock
        self.name = store.name

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def sample(self, t: float) -> SignalValue:
        """Return the input's value at the root's current time (``t`` if there is no root)."""
        root = self.clock.t
        return self.store.sample(t if root is None else root)


class Builder:
    """Builds one motion tree from a :class:`Document` (see the module docstring).

    Parameters
    ----------
    doc
        The validated file.
    layout
        The channel layout every leaf is built on.
    inputs
        The behaviour's shared inputs by name (created on first use).
    clip_source
        ``clip_source(node)`` → the clip of a ``src=`` node (loaded once per behaviour).
    clock
        The root time the tree's inputs read at.
    base_dir, loaders
        Where relative ``src=`` paths start, and the clip loaders.
    cache
        Per-behaviour cache of expensive, immutable analysis results by node id (PCA models,
        motion-graph transitions), shared by every instance.
    rng
        Draws the random values of attributes fixed at construction (``Attr.once``), in tree
        order; seeded by the behaviour so builds are reproducible.  Default: fresh entropy.
    """

    def __init__(
        self,
        doc: Document,
        layout: ChannelLayout,
        inputs: dict[str, Input],
        clip_source: Callable[[Node], ClipData],
        clock: RootTime,
        base_dir: Path | None,
        loaders: ClipLoaders,
        cache: dict[int, Any],
        rng: np.random.Generator | None = None,
    ) -> None:
        self.doc = doc
        self.layout = layout
        self.inputs = inputs
        self.clip_source = clip_source
        self.clock = clock
        self.base_dir = base_dir
        self.loaders = loaders
        self.uses_inputs = False
        self.inputs_read: set[str] = set()
        """Names of the inputs this build read (``$name`` bindings and tags' default inputs)."""
        self.cache = cache
        self.rng = rng if rng is not None else np.random.default_rng(np.random.SeedSequence())

    # ------------------------------------------------------------------ nodes
    def build(self, node: Node) -> Any:
        """Return a fresh motion or signal for ``node`` (``<Use>`` resolved), named as in file."""
        if node.tag == USE_TAG:
            target = self.doc.named[str(node.values["name"])]
            return self.build(target)
        spec = node.spec
        assert spec.build is not None, spec.tag
        try:
            built = spec.build(self, node)
        except BehaviourError:
            raise
        except SpecError as exc:
            at = exc.node if exc.node is not None else node
            raise self.doc.error(exc.message, at, exc.attribute) from None
        except (WozError, ValueError) as exc:
            raise self.doc.error(str(exc), node) from None
        if node.name is not None and hasattr(built, "name"):
            built.name = node.name
        return built

    def motion(self, node: Node) -> Motion:
        """Build ``node`` and check it is a motion."""
        out = self.build(node)
        if not isinstance(out, Motion):
            raise self.doc.error("expected a motion here", node)
        return out

    def signal(self, node: Node) -> Signal:
        """Build ``node`` and check it is a signal."""
        out = self.build(node)
        if not isinstance(out, Signal):
            raise self.doc.error("expected a signal here", node)
        return out

    def check_analysis(self, node: Node, clips: list[Motion], rate: float) -> None:
        """Refuse clips that sampled at ``rate`` Hz give more than ``max_analysis_frames``.

        The frames are counted as :func:`~woz_app.motion.pca.sample_frames` samples them, so
        a motion graph (whose cost grows with the square of the frames) or a PCA is refused
        before any work.
        """
        most = current_limits().max_analysis_frames
        total = 0.0
        for clip in clips:
            if math.isfinite(clip.duration):
                total += max(2.0, math.floor(min(clip.duration * rate, 1e18) + 1e-9) + 1.0)
        if total > most:
            raise BehaviourLimitError(
                f"its clips sampled at {rate:g} Hz give {total:.0f} frames, more than the limit "
                f"max_analysis_frames={most}; " + Limits.how_to_raise("max_analysis_frames"),
                file=self.doc.file,
                line=node.line,
                element=node.tag,
                attribute="rate",
            )

    def children(self, node: Node) -> list[Motion]:
        """Return the node's motion children, built in order."""
        return [self.motion(c) for c in node.children if c.spec.produces != "part"]

    # ------------------------------------------------------------------ values
    def number(self, node: Node, attr: str) -> float | Random:
        """Return a numeric attribute: a float or a distribution (random values)."""
        return self._number(node.get(attr))

    def optional_number(self, node: Node, attr: str) -> float | Random | None:
        """Like :meth:`number`, ``None`` when absent with no default."""
        value = node.get(attr)
        return None if value is None else self._number(value)

    @staticmethod
    def _number(value: Any) -> float | Random:
        if isinstance(value, RandomValue):
            if value.kind == "uniform":
                return uniform(value.a, value.b)
            return normal(value.a, value.b)
        return float(value)

    def fixed(self, node: Node, attr: str) -> float:
        """Return a numeric attribute fixed for this instance: random values drawn once now.

        Draws of a ``number >= 0`` attribute are clamped at 0 (``normal`` can go below).
        """
        value = node.get(attr)
        if not isinstance(value, RandomValue):
            return float(value)
        if value.kind == "uniform":
            drawn = float(self.rng.uniform(value.a, value.b))
        else:
            drawn = float(self.rng.normal(value.a, value.b))
        spec = node.spec.attr_map.get(attr)
        if spec is not None and spec.kind is NONNEG:
            drawn = max(0.0, drawn)
        return drawn

    def signal_like(self, node: Node, attr: str) -> float | Random | Signal:
        """Return a parameter that may be a number, a distribution, ``$name`` or a signal."""
        out: float | Random | Signal = self.value_or_signal(node.get(attr))
        return out

    def per_child(self, node: Node, attr: str) -> list[Any]:
        """Per-child parameter ``attr`` of each motion child (the parent's default if absent)."""
        default = node.spec.child_attr_map[attr].default
        return [
            self.value_or_signal(c.child_values.get(attr, default))
            for c in node.children
            if c.spec.produces != "part"
        ]

    def value_or_signal(self, value: Any) -> Any:
        """Resolve a parsed value: bindings and signal nodes become signals."""
        if isinstance(value, Binding):
            return self.bound(value.name)
        if isinstance(value, Node):
            return self.signal(value)
        if isinstance(value, RandomValue):
            return self._number(value)
        return value

    def bound(self, name: str) -> Signal:
        """Return the signal ``$name`` refers to: a fresh named signal, or the shared input."""
        target = self.doc.named.get(name)
        if target is not None:
            return self.signal(target)
        return self.input(name, 0.0)

    def input(self, name: str, default: float | np.ndarray[Any, Any]) -> Signal:
        """Return the behaviour's input ``name`` (made with ``default``), read at root time."""
        store = self.inputs.get(name)
        if store is None:
            store = Input(name, default)
            self.inputs[name] = store
        self.uses_inputs = True
        self.inputs_read.add(name)
        return TimedInput(store, self.clock)
