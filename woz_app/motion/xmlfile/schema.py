"""The declarative schema of the behaviour language.

One :class:`TagSpec` per element describes its attributes (name → :class:`Attr` with a value
parser, default, units and whether random values or signals are allowed), what children it takes
(:class:`Children`), the per-child parameters it gives its children (``weight`` under
``MultiBlend``), the documentation, an example and the function that builds the motion.  The
validator, the builder, the saver and ``docs/behaviour-language.md`` all read this one table.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from woz_app.motion.xmlfile.values import NAME, ValueKind

if TYPE_CHECKING:
    from woz_app.motion.xmlfile.build import Builder

__all__ = ["NAME_ATTR", "Attr", "Children", "Node", "Produces", "SpecError", "TagSpec"]

Produces = Literal["motion", "signal", "part"]
"""What an element makes: a motion, a signal, or a part of its parent (``Key``, ``State`` …)."""


class SpecError(Exception):
    """Raised by a tag's ``check`` or ``build``: what is wrong, and with which attribute."""

    def __init__(
        self, message: str, attribute: str | None = None, node: Node | None = None
    ) -> None:
        super().__init__(message)
        self.message = message
        self.attribute = attribute
        self.node = node


@dataclass(frozen=True)
class Attr:
    """One attribute of a tag.

    Attributes
    ----------
    name
        Attribute name as written in XML.
    kind
        Value parser.
    doc
        One-line description for the documentation.
    default
        Value when absent (``None``: absent means "not given").
    required
        Whether the attribute must be present.
    random
        Whether ``uniform(a, b)`` / ``normal(mu, sigma)`` are accepted and re-drawn whenever
        the motion restarts.
    once
        Whether random values are accepted but drawn only once, when the instance is built
        (parameters the class fixes at construction, such as cross-fade lengths).
    signal
        Whether ``$name`` and a lowercase ``<name>`` child element (a signal) are accepted.
    units
        Units for the documentation (``s``, ``m``, ``deg`` …).
    channels
        When the value names joints or morphs, which: the loader adds them to the layout.
    """

    name: str
    kind: ValueKind
    doc: str
    default: Any = None
    required: bool = False
    random: bool = False
    once: bool = False
    signal: bool = False
    units: str = ""
    channels: Literal["joints", "morphs"] | None = None


NAME_ATTR = Attr("name", NAME, "names the element (unique in the file); also its event name")


@dataclass(frozen=True)
class Children:
    """The child elements a tag takes.

    Attributes
    ----------
    min, max
        Allowed count (``max=None``: no limit).
    accepts
        ``"motion"``, ``"signal"`` and/or specific part tags (``"Key"``, ``"State"`` …).
    doc
        Description for the documentation (``"two motions: first, second"``).
    signal_last
        When true, the last child must be a signal and the others motions (``TimeWarp``).
    """

    min: int = 0
    max: int | None = 0
    accepts: frozenset[str] = frozenset({"motion"})
    doc: str = "none"
    signal_last: bool = False

    def describe_count(self) -> str:
        """``"exactly 2"``, ``"at least 1"``, ``"1 to 3"`` or ``"no"``."""
        if self.max == 0:
            return "no"
        if self.max == self.min:
            return f"exactly {self.min}"
        if self.max is None:
            return f"at least {self.min}" if self.min else "any number"
        return f"{self.min} to {self.max}"


@dataclass(frozen=True)
class TagSpec:
    """Everything the language knows about one element.

    Attributes
    ----------
    tag
        The element name (CamelCase).
    produces
        What the element makes.
    category
        Documentation group (``primitive``, ``signal``, ``transform`` …).
    doc
        A paragraph for researchers.
    attrs
        The element's own attributes (``name`` is added for motions and signals).
    children
        The children it takes.
    child_attrs
        Per-child parameters this element gives its children.
    example
        A small XML example for the documentation (a complete ``<Behaviour>`` body element).
    build
        ``build(builder, node)`` → the motion or signal (``None`` for parts).
    check
        Extra validation of a node (combinations of attributes); raises :class:`SpecError`.
    """

    tag: str
    produces: Produces
    category: str
    doc: str
    attrs: tuple[Attr, ...] = ()
    children: Children = Children()
    child_attrs: tuple[Attr, ...] = ()
    example: str = ""
    build: Callable[[Builder, Node], Any] | None = None
    check: Callable[[Node], None] | None = None
    attr_map: Mapping[str, Attr] = field(init=False, repr=False, compare=False)
    child_attr_map: Mapping[str, Attr] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        attrs = self.attrs
        if self.produces != "part" and all(a.name != "name" for a in attrs):
            attrs = (*attrs, NAME_ATTR)
            object.__setattr__(self, "attrs", attrs)
        object.__setattr__(self, "attr_map", {a.name: a for a in attrs})
        object.__setattr__(self, "child_attr_map", {a.name: a for a in self.child_attrs})


@dataclass(eq=False)
class Node:
    """A validated element: parsed attribute values, signal parameters and children.

    Attributes
    ----------
    spec
        The element's tag specification.
    line
        Line of the start tag.
    values
        Attribute name → parsed value, for the attributes given (a number, a
        :class:`~woz_app.motion.xmlfile.values.RandomValue`, a
        :class:`~woz_app.motion.xmlfile.values.Binding` …).
    raw
        Attribute name → the text as written (what the saver writes back).
    signals
        Parameter name → signal node, for parameters given as lowercase child elements.
    children
        Child nodes in order.
    child_values, child_raw
        Per-child parameters this element carries for its parent.
    """

    spec: TagSpec
    line: int
    values: dict[str, Any] = field(default_factory=dict)
    raw: dict[str, str] = field(default_factory=dict)
    signals: dict[str, Node] = field(default_factory=dict)
    children: list[Node] = field(default_factory=list)
    child_values: dict[str, Any] = field(default_factory=dict)
    child_raw: dict[str, str] = field(default_factory=dict)

    @property
    def tag(self) -> str:
        """The element name."""
        return self.spec.tag

    @property
    def name(self) -> str | None:
        """The ``name=`` attribute, if any."""
        value = self.values.get("name")
        return None if value is None else str(value)

    def get(self, attr: str) -> Any:
        """Return the attribute's value, a signal node given as a child element, or its default."""
        if attr in self.signals:
            return self.signals[attr]
        if attr in self.values:
            return self.values[attr]
        return self.spec.attr_map[attr].default

    def has(self, attr: str) -> bool:
        """Whether the attribute was given (as an attribute or a signal child)."""
        return attr in self.values or attr in self.signals
