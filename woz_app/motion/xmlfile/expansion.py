"""How big and deep a behaviour's motion trees become once every ``<Use>`` is expanded.

``<Use name="x"/>`` builds a fresh copy of ``x``, and so does ``$x`` for a named signal, so a
few kilobytes of definitions that each use the previous one twice describe ``2³⁰`` motion
nodes.  :func:`check_expansion` counts them on the validated
:class:`~woz_app.motion.xmlfile.document.Document` *before* anything is built, in time linear
in the file (each node is counted once, results are shared), without recursion, and refuses a
file whose definitions together build more than ``max_motion_nodes`` nodes or whose trees
nest deeper than ``max_xml_depth`` once expanded (building and sampling recurse through the
tree).
"""

from __future__ import annotations

from woz_app.limits import Limits
from woz_app.motion.errors import BehaviourLimitError
from woz_app.motion.xmlfile.document import USE_TAG, Document
from woz_app.motion.xmlfile.schema import Node
from woz_app.motion.xmlfile.values import Binding, shown

__all__ = ["check_expansion", "expanded_sizes"]


def _dependencies(node: Node, doc: Document) -> list[Node]:
    """Return what building ``node`` builds: children, signal parameters, ``$name`` targets."""
    if node.tag == USE_TAG:
        return [doc.named[str(node.values["name"])]]
    deps = [*node.children, *node.signals.values()]
    for value in (*node.values.values(), *node.child_values.values()):
        if isinstance(value, Binding) and value.name in doc.named:
            deps.append(doc.named[value.name])
    return deps


def expanded_sizes(doc: Document, cap: int) -> dict[int, tuple[int, int]]:
    """Return ``id(node) → (nodes, depth)`` of every node's expanded tree.

    ``nodes`` counts the nodes building it makes (a ``<Use>`` counts as what it copies) and is
    capped at ``cap`` so that the numbers stay small; ``depth`` is the nesting depth (1 for a
    leaf).  The references must be acyclic (the validator has checked).
    """
    memo: dict[int, tuple[int, int]] = {}
    for root in doc.definitions.values():
        stack: list[tuple[Node, bool]] = [(root, False)]
        while stack:
            node, ready = stack.pop()
            key = id(node)
            if key in memo:
                continue
            deps = _dependencies(node, doc)
            if not ready:
                stack.append((node, True))
                stack.extend((d, False) for d in deps if id(d) not in memo)
                continue
            if node.tag == USE_TAG:
                memo[key] = memo[id(deps[0])]
                continue
            size = 1
            depth = 0
            for d in deps:
                sub_size, sub_depth = memo[id(d)]
                size = min(cap, size + sub_size)
                depth = max(depth, sub_depth)
            memo[key] = (size, depth + 1)
    return memo


def check_expansion(doc: Document, limits: Limits) -> None:
    """Refuse a document whose expanded definitions are too many or too deep (module doc).

    Every definition is built once at load, so their sizes add up.

    Raises
    ------
    BehaviourLimitError
        At the definition where the total passes ``max_motion_nodes``, or the first one
        nesting deeper than ``max_xml_depth``.
    """
    most = limits.max_motion_nodes
    sizes = expanded_sizes(doc, most + 1)
    total = 0
    for name, node in doc.definitions.items():
        size, depth = sizes[id(node)]
        if depth > limits.max_xml_depth:
            raise BehaviourLimitError(
                f"{shown(name)} nests {depth} levels deep once every <Use> is expanded, more "
                f"than the limit max_xml_depth={limits.max_xml_depth}; "
                + Limits.how_to_raise("max_xml_depth"),
                file=doc.file,
                line=node.line,
                element=node.tag,
            )
        total += size
        if total > most:
            if size > most:
                what = f"{shown(name)} alone builds more than {most} motion nodes"
            else:
                what = f"with {shown(name)} the definitions build {total} motion nodes"
            raise BehaviourLimitError(
                f"{what} once every <Use> is expanded, more than the limit "
                f"max_motion_nodes={most}; " + Limits.how_to_raise("max_motion_nodes"),
                file=doc.file,
                line=node.line,
                element=node.tag,
            )
