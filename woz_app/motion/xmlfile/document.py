"""Validation of a parsed behaviour file against the schema: XML tree → :class:`Document`.

Everything that can be checked without building motions is checked here, in one pass over the
tree plus a pass over the names: tags, attributes and their values, child counts and kinds,
per-child parameters, unique names, ``<Use>`` references and their cycles, ``$name`` bindings
and a ``main`` definition.  Every problem raises
:class:`~woz_app.motion.errors.BehaviourError` naming the file, line, element and attribute.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from woz_app.limits import Limits, current_limits
from woz_app.motion.errors import BehaviourError, BehaviourLimitError
from woz_app.motion.names import HUMANOID_BONES
from woz_app.motion.xmlfile.schema import Attr, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.tree import XmlElement
from woz_app.motion.xmlfile.values import (
    Binding,
    RandomValue,
    ValueSyntaxError,
    parse_binding,
    parse_random,
    shown,
)

__all__ = ["ROOT_TAG", "USE_TAG", "Document", "reachable", "validate"]

ROOT_TAG = "Behaviour"
USE_TAG = "Use"
_VERSION = "1"
_BONES = frozenset(HUMANOID_BONES)


@dataclass(eq=False)
class Document:
    """A validated behaviour file.

    Attributes
    ----------
    file
        File name for messages (``None`` for text).
    definitions
        Top-level name → node, in file order.
    named
        Every named node (nested ones too) by name.
    seed
        The root's ``seed`` attribute, or ``None``.
    joints, morphs
        Channel names the file mentions, in first-use order.
    bindings
        Every ``$name`` binding: name → the first node that uses it.
    inputs
        Names read as live inputs (``$name`` with no signal of that name, plus ``<Input>`` names).
    """

    file: str | None
    definitions: dict[str, Node] = field(default_factory=dict)
    named: dict[str, Node] = field(default_factory=dict)
    seed: int | None = None
    joints: dict[str, None] = field(default_factory=dict)
    morphs: dict[str, None] = field(default_factory=dict)
    bindings: dict[str, Node] = field(default_factory=dict)
    inputs: frozenset[str] = frozenset()
    uses: list[Node] = field(default_factory=list)
    expected: dict[int, str] = field(default_factory=dict)

    def error(
        self, message: str, node: Node | None = None, attribute: str | None = None
    ) -> BehaviourError:
        """Return a :class:`BehaviourError` located at ``node``."""
        return BehaviourError(
            message,
            file=self.file,
            line=None if node is None else node.line,
            element=None if node is None else node.tag,
            attribute=attribute,
        )


def validate(
    root: XmlElement,
    specs: Mapping[str, TagSpec],
    file: str | None,
    *,
    limits: Limits | None = None,
) -> Document:
    """Check ``root`` against ``specs`` and return the validated :class:`Document`.

    ``limits`` (default: :func:`~woz_app.limits.current_limits`) bounds the times and
    durations attributes give (``max_duration_s``).
    """
    return _Validator(specs, file, limits or current_limits()).document(root)


class _Validator:
    def __init__(self, specs: Mapping[str, TagSpec], file: str | None, limits: Limits) -> None:
        self.specs = specs
        self.doc = Document(file)
        self.limits = limits

    # ------------------------------------------------------------------ errors
    def fail(
        self, message: str, element: XmlElement, attribute: str | None = None
    ) -> BehaviourError:
        return BehaviourError(
            message, file=self.doc.file, line=element.line, element=element.tag, attribute=attribute
        )

    # ------------------------------------------------------------------ root
    def document(self, root: XmlElement) -> Document:
        if root.tag != ROOT_TAG:
            raise self.fail(f'the root element must be <{ROOT_TAG} version="1">', root)
        for key, text in root.attrs.items():
            if key == "version":
                if text.strip() != _VERSION:
                    raise self.fail(f'unsupported version {shown(text)}: expected "1"', root, key)
            elif key == "seed":
                try:
                    self.doc.seed = int(text.strip())
                except ValueError:
                    raise self.fail(f"{shown(text)} is not a whole number", root, key) from None
                if self.doc.seed < 0:
                    raise self.fail(f"{shown(text)} must be >= 0", root, key)
            else:
                raise self.fail("unknown attribute: expected version, seed", root, key)
        if "version" not in root.attrs:
            raise self.fail('missing attribute version="1"', root, "version")
        for child in root.children:
            node = self.element(child, None)
            if node.spec.produces == "part" or node.tag == USE_TAG:
                raise self.fail("a top-level element must define a motion or signal", child)
            if node.name is None:
                raise self.fail(
                    "a top-level definition needs a name (the behaviour is the one named 'main')",
                    child,
                    "name",
                )
            self.doc.definitions[node.name] = node
        if "main" not in self.doc.definitions:
            raise self.fail("no definition named 'main' (the behaviour to play)", root)
        if self.doc.definitions["main"].spec.produces != "motion":
            raise self.doc.error("'main' must be a motion", self.doc.definitions["main"], "name")
        self.resolve()
        return self.doc

    # ------------------------------------------------------------------ elements
    def element(self, el: XmlElement, parent: TagSpec | None) -> Node:
        spec = self.specs.get(el.tag)
        if spec is None:
            if el.tag[:1].islower():
                raise self.fail(
                    "a lowercase element is a parameter given as a signal and belongs directly "
                    "inside the element whose parameter it is",
                    el,
                )
            raise self.fail(f"unknown element: expected one of {_tag_list(self.specs)}", el)
        node = Node(spec, el.line)
        for key, text in el.attrs.items():
            attr = spec.attr_map.get(key)
            if attr is None:
                per_child = None if parent is None else parent.child_attr_map.get(key)
                if per_child is None:
                    raise self.fail(self.unknown_attr(spec, parent), el, key)
                node.child_values[key] = self.value(per_child, text, el, node)
                node.child_raw[key] = text
                continue
            node.values[key] = self.value(attr, text, el, node)
            node.raw[key] = text
            if attr.channels is not None:
                self.channels(attr, node.values[key], el)
        for attr in spec.attrs:
            if attr.required and attr.name not in node.values:
                raise self.fail(
                    f"missing attribute: {attr.name} ({attr.kind.expected})", el, attr.name
                )
        if spec.tag == USE_TAG:
            self.doc.uses.append(node)
        elif node.name is not None and spec.produces != "part":
            first = self.doc.named.get(node.name)
            if first is not None:
                raise self.fail(
                    f"duplicate name {shown(node.name)} (first defined on line {first.line}); "
                    "names are unique in a file",
                    el,
                    "name",
                )
            self.doc.named[node.name] = node
        for child in el.children:
            if child.tag[:1].islower() and child.tag not in self.specs:
                self.signal_param(node, child)
            else:
                node.children.append(self.element(child, spec))
        self.arity(node, el)
        if spec.check is not None:
            try:
                spec.check(node)
            except SpecError as exc:
                if exc.node is not None:
                    raise self.doc.error(exc.message, exc.node, exc.attribute) from None
                raise self.fail(exc.message, el, exc.attribute) from None
        return node

    def unknown_attr(self, spec: TagSpec, parent: TagSpec | None) -> str:
        allowed = sorted(spec.attr_map)
        message = f"unknown attribute: <{spec.tag}> takes {', '.join(allowed) or 'none'}"
        if parent is not None and parent.child_attrs:
            names = ", ".join(a.name for a in parent.child_attrs)
            message += f"; as a child of <{parent.tag}> also {names}"
        return message

    def value(self, attr: Attr, text: str, el: XmlElement, node: Node) -> object:
        value = self.parse_value(attr, text, el, node)
        if attr.units == "s":
            self.seconds(attr, value, el)
        return value

    def seconds(self, attr: Attr, value: object, el: XmlElement) -> None:
        """Refuse a time or duration (or a distribution's parameter) past ``max_duration_s``."""
        if isinstance(value, RandomValue):
            numbers: tuple[object, ...] = (value.a, value.b)
        elif isinstance(value, tuple):
            numbers = value
        else:
            numbers = (value,)
        most = self.limits.max_duration_s
        if any(isinstance(x, float) and abs(x) > most for x in numbers):
            raise BehaviourLimitError(
                f"a time of more than {most:g} s, more than the limit max_duration_s={most}; "
                + Limits.how_to_raise("max_duration_s"),
                file=self.doc.file,
                line=el.line,
                element=el.tag,
                attribute=attr.name,
            )

    def parse_value(self, attr: Attr, text: str, el: XmlElement, node: Node) -> object:
        try:
            if attr.signal:
                binding = parse_binding(text)
                if binding is not None:
                    self.doc.bindings.setdefault(binding.name, node)
                    return binding
            random = parse_random(text)
            if random is not None:
                if attr.random or attr.once:
                    return random
                raise ValueSyntaxError(
                    f"{shown(text)}: this attribute cannot be random (only those marked random in "
                    "docs/behaviour-language.md are re-drawn per cycle)"
                )
            if not attr.signal and parse_binding(text) is not None:
                raise ValueSyntaxError(f"{shown(text)}: this attribute cannot follow a signal")
            return attr.kind.parse(text)
        except ValueSyntaxError as exc:
            extra = []
            if attr.random or attr.once:
                extra.append("uniform(a, b) or normal(mu, sigma)")
            if attr.signal:
                extra.append("$name")
            expected = attr.kind.expected + "".join(f" or {e}" for e in extra)
            raise self.fail(f"{exc}: expected {expected}", el, attr.name) from None

    def channels(self, attr: Attr, value: object, el: XmlElement) -> None:
        names = (value,) if isinstance(value, str) else value
        assert isinstance(names, tuple)
        for name in names:
            if attr.channels == "joints":
                if name not in _BONES:
                    raise self.fail(
                        f"{shown(name)} is not a VRM humanoid bone name "
                        "(e.g. head, neck, leftUpperArm)",
                        el,
                        attr.name,
                    )
                self.doc.joints.setdefault(name)
            else:
                self.doc.morphs.setdefault(name)

    def signal_param(self, node: Node, el: XmlElement) -> None:
        attr = node.spec.attr_map.get(el.tag)
        if attr is None or not attr.signal:
            takes = [a.name for a in node.spec.attrs if a.signal]
            raise self.fail(
                f"<{node.tag}> has no parameter {shown(el.tag)} that takes a signal"
                + (f" (signal parameters: {', '.join(takes)})" if takes else ""),
                el,
            )
        if el.tag in node.values or el.tag in node.signals:
            raise self.fail(f"parameter {shown(el.tag)} is given twice", el, el.tag)
        if el.attrs:
            raise self.fail("a parameter element takes no attributes", el, next(iter(el.attrs)))
        if len(el.children) != 1:
            raise self.fail(
                f"<{el.tag}> must hold exactly one signal (Curve, Const, Input or Use), "
                f"found {len(el.children)}",
                el,
            )
        child = self.element(el.children[0], None)
        if child.tag == USE_TAG:
            self.doc.expected[id(child)] = "signal"
        elif child.spec.produces != "signal":
            raise self.fail(
                f"<{child.tag}> is not a signal: expected Curve, Const, Input or Use", el
            )
        node.signals[el.tag] = child

    def arity(self, node: Node, el: XmlElement) -> None:
        rule = node.spec.children
        count = len(node.children)
        if count < rule.min or (rule.max is not None and count > rule.max):
            raise self.fail(
                f"takes {rule.describe_count()} child element(s) ({rule.doc}), found {count}", el
            )
        for i, child in enumerate(node.children):
            if child.tag == USE_TAG:
                want = "signal" if rule.signal_last and i == count - 1 else "motion"
                self.doc.expected[id(child)] = want
                continue
            kind = child.spec.produces
            if kind == "part":
                ok = child.tag in rule.accepts
            elif rule.signal_last:
                ok = kind == ("signal" if i == count - 1 else "motion")
            else:
                ok = kind in rule.accepts
            if not ok:
                raise BehaviourError(
                    f"<{child.tag}> cannot be a child of <{node.tag}>: expected {rule.doc}",
                    file=self.doc.file,
                    line=child.line,
                    element=child.tag,
                )

    # ------------------------------------------------------------------ names
    def resolve(self) -> None:
        doc = self.doc
        for use in doc.uses:
            want = doc.expected.get(id(use), "")
            target_name = str(use.values["name"])
            target = doc.named.get(target_name)
            if target is None:
                raise doc.error(
                    f"<Use> refers to {shown(target_name)}, which is not defined in this file",
                    use,
                    "name",
                )
            if want in ("motion", "signal") and target.spec.produces != want:
                raise doc.error(
                    f"{shown(target_name)} is a {target.spec.produces} (line {target.line}) but a "
                    f"{want} is expected here",
                    use,
                    "name",
                )
        inputs: set[str] = set()
        for name, user in doc.bindings.items():
            target = doc.named.get(name)
            if target is None:
                inputs.add(name)
            elif target.spec.produces != "signal":
                raise doc.error(
                    f"${name} refers to a {target.spec.produces} (line {target.line}); $name "
                    "binds an input or a named signal",
                    user,
                )
        inputs.update(n for n, node in doc.named.items() if node.tag == "Input")
        doc.inputs = frozenset(inputs)
        self.cycles()

    def cycles(self) -> None:
        """Refuse ``<Use>``/``$name`` cycles: an iterative depth-first search (no recursion)."""
        doc = self.doc
        refs: dict[str, list[tuple[str, Node]]] = {
            name: [(r, at) for r, at in _references(node) if r in doc.named]
            for name, node in doc.named.items()
        }
        done: set[str] = set()
        for start in doc.named:
            if start in done:
                continue
            path: list[str] = [start]
            on_path: dict[str, int] = {start: 0}
            todo: list[int] = [0]  # per path entry: the next reference to follow
            while path:
                name = path[-1]
                out = refs[name]
                if todo[-1] == len(out):
                    done.add(name)
                    del on_path[name]
                    path.pop()
                    todo.pop()
                    continue
                ref, at = out[todo[-1]]
                todo[-1] += 1
                if ref in on_path:
                    loop = [*path[on_path[ref] :], ref]
                    if len(loop) > 8:
                        loop = [*loop[:4], "…", *loop[-3:]]
                    chain = " → ".join(n if n == "…" else shown(n)[1:-1] for n in loop)
                    raise doc.error(f"<Use>/$ references form a cycle: {chain}", at, "name")
                if ref not in done:
                    on_path[ref] = len(path)
                    path.append(ref)
                    todo.append(0)


def _references(node: Node) -> list[tuple[str, Node]]:
    """Return the names referenced from ``node``'s subtree by ``<Use>`` and ``$name``."""
    out: list[tuple[str, Node]] = []
    stack = [node]
    while stack:
        n = stack.pop()
        if n.tag == USE_TAG:
            out.append((str(n.values["name"]), n))
        for value in (*n.values.values(), *n.child_values.values()):
            if isinstance(value, Binding):
                out.append((value.name, n))
        stack.extend(n.children)
        stack.extend(n.signals.values())
    return out


def reachable(doc: Document, start: str = "main") -> frozenset[str]:
    """Return the names ``start``'s tree reaches through ``<Use>`` and ``$name`` (itself too)."""
    seen: set[str] = set()
    stack = [start]
    while stack:
        name = stack.pop()
        if name in seen or name not in doc.named:
            continue
        seen.add(name)
        node = doc.named[name]
        stack.extend(r for r, _ in _references(node))
        inner = [node]
        while inner:  # nested named elements are part of the tree
            n = inner.pop()
            if (
                n is not node
                and n.tag != USE_TAG
                and n.name is not None
                and n.spec.produces != "part"
            ):
                seen.add(n.name)
            inner.extend(n.children)
            inner.extend(n.signals.values())
    return frozenset(seen)


def _tag_list(specs: Mapping[str, TagSpec]) -> str:
    return ", ".join(sorted(t for t, s in specs.items() if s.produces != "part"))
