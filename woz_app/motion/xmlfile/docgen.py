"""Generate the tag reference of ``docs/behaviour-language.md`` from the schema.

``python -m woz_app.motion.xmlfile.docgen docs/behaviour-language.md`` rewrites the part of the
file between the ``BEGIN``/``END GENERATED`` markers; a test checks it is current.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from woz_app.motion.xmlfile.schema import Attr, TagSpec
from woz_app.motion.xmlfile.tags import SPECS
from woz_app.motion.xmlfile.values import RandomValue

__all__ = ["BEGIN", "END", "render_reference", "render_tags", "splice_generated", "update_file"]

BEGIN = "<!-- BEGIN GENERATED TAG REFERENCE (python -m woz_app.motion.xmlfile.docgen FILE) -->"
END = "<!-- END GENERATED TAG REFERENCE -->"

_CATEGORIES = (
    ("primitive", "Primitives"),
    ("signal", "Signals"),
    ("transform", "Transforms"),
    ("combiner", "Combiners"),
    ("sequence", "Sequences and loops"),
    ("choice", "Choices and state machines"),
    ("analysis", "Analysis: motion graphs and PCA"),
    ("reference", "References"),
)


def _default(attr: Attr) -> str:
    if attr.required:
        return "**required**"
    value: Any = attr.default
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return " ".join(f"{v:g}" for v in value) if value else "(none)"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, RandomValue):
        return str(value)
    return str(value)


def _extras(attr: Attr) -> str:
    out = []
    if attr.random:
        out.append("random")
    elif attr.once:
        out.append("random (drawn once)")
    if attr.signal:
        out.append("signal")
    return ", ".join(out)


def _attr_table(attrs: tuple[Attr, ...]) -> list[str]:
    lines = [
        "| attribute | type | default | units | also accepts | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for a in attrs:
        lines.append(
            f"| `{a.name}` | {a.kind.type_name} | {_default(a)} | {a.units or ''} | "
            f"{_extras(a)} | {a.doc} |"
        )
    return lines


def _tag(spec: TagSpec) -> list[str]:
    lines = [f"### `<{spec.tag}>`", "", spec.doc, ""]
    if spec.attrs:
        lines += [*_attr_table(spec.attrs), ""]
    if spec.children.max == 0:
        lines.append("Children: none.")
    else:
        what = re.sub(r"(<\w+>)", r"`\1`", spec.children.doc)
        lines.append(f"Children: {spec.children.describe_count()} — {what}.")
    if spec.child_attrs:
        lines += ["", "Per-child parameters (attributes on its children):", ""]
        lines += _attr_table(spec.child_attrs)
    if spec.example:
        lines += ["", "```xml", spec.example, "```"]
    lines.append("")
    return lines


def render_reference() -> str:
    """Return the generated Markdown reference of every tag (between the markers)."""
    return render_tags(SPECS.values(), _CATEGORIES, BEGIN, END)


def render_tags(
    specs: Iterable[TagSpec],
    categories: Iterable[tuple[str, str]],
    begin: str,
    end: str,
) -> str:
    """Return a Markdown reference of ``specs`` by category (``(key, title)`` pairs, in order).

    Used for the language's own tags and for the tags other packages add (the behaviour
    package's automatic behaviours); ``begin``/``end`` are the markers around the block.
    """
    all_specs = list(specs)
    lines = [begin, ""]
    for key, title in categories:
        chosen = [s for s in all_specs if s.category == key]
        if not chosen:
            continue
        lines += [f"## {title}", ""]
        for spec in chosen:
            lines += _tag(spec)
    lines.append(end)
    return "\n".join(lines)


def splice_generated(path: Path, begin: str, end: str, block: str) -> bool:
    """Replace the text from the ``begin`` marker to the ``end`` marker of ``path`` by ``block``.

    ``block`` carries the markers itself.  Returns whether the file changed (it is not
    rewritten when nothing changed).
    """
    text = path.read_text(encoding="utf-8")
    start, stop = text.index(begin), text.index(end) + len(end)
    new = text[:start] + block + text[stop:]
    if new == text:
        return False
    path.write_text(new, encoding="utf-8")
    return True


def update_file(path: Path) -> bool:
    """Rewrite the generated part of ``path``; return whether it changed."""
    return splice_generated(path, BEGIN, END, render_reference())


if __name__ == "__main__":
    for name in sys.argv[1:]:
        update_file(Path(name))
