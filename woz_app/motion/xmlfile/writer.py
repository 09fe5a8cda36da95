"""Writing a validated :class:`~woz_app.motion.xmlfile.document.Document` back to XML.

Attributes are written as they were read (the raw text), so saving loses nothing: a saved file
loads into the same definitions and, for the same seed, gives the same samples.  Signal
parameters given as elements come first inside their element, then the children in order.
"""

from __future__ import annotations

from collections.abc import Callable
from xml.sax.saxutils import escape, quoteattr

from woz_app.motion.xmlfile.document import ROOT_TAG, Document
from woz_app.motion.xmlfile.schema import Node

__all__ = ["AttrRewrite", "to_xml"]

AttrRewrite = Callable[[Node, str, str], str]
"""``rewrite(node, attribute, text) -> text``: a hook that changes attribute text on save
(used to re-base ``src=`` paths on the saved file's folder)."""

_INDENT = "  "


def to_xml(
    doc: Document,
    rewrite: AttrRewrite | None = None,
    comment: str | None = None,
    seed: int | None = None,
) -> str:
    """Return the behaviour file text of ``doc`` (UTF-8 XML declaration, 2-space indent).

    ``seed`` overrides the document's own ``seed`` attribute.
    """
    lines = ['<?xml version="1.0" encoding="UTF-8"?>']
    if comment:
        lines.append(f"<!-- {escape(comment).replace('--', '- -')} -->")
    seed = doc.seed if seed is None else seed
    root_attrs = ' version="1"' + ("" if seed is None else f' seed="{seed}"')
    lines.append(f"<{ROOT_TAG}{root_attrs}>")
    for node in doc.definitions.values():
        _write(node, 1, lines, rewrite)
    lines.append(f"</{ROOT_TAG}>")
    return "\n".join(lines) + "\n"


def _write(node: Node, depth: int, lines: list[str], rewrite: AttrRewrite | None) -> None:
    pad = _INDENT * depth
    parts = []
    for key, text in (*node.raw.items(), *node.child_raw.items()):
        if rewrite is not None:
            text = rewrite(node, key, text)
        parts.append(f" {key}={quoteattr(text)}")
    head = f"{pad}<{node.tag}{''.join(parts)}"
    if not node.children and not node.signals:
        lines.append(head + "/>")
        return
    lines.append(head + ">")
    for param, signal in node.signals.items():
        lines.append(f"{pad}{_INDENT}<{param}>")
        _write(signal, depth + 2, lines, rewrite)
        lines.append(f"{pad}{_INDENT}</{param}>")
    for child in node.children:
        _write(child, depth + 1, lines, rewrite)
    lines.append(f"{pad}</{node.tag}>")
