"""The table of limits in ``docs/limits.md``, generated from :class:`woz_app.limits.Limits`.

``python -m tests.docs.limits_table docs/limits.md`` rewrites the part of the page between the
``BEGIN``/``END`` markers from the dataclass: one row per field, in field order, with its
default as ``WOZ_APP_LIMITS`` takes it, its unit (from the name's suffix), the one-line
docstring written after the field in ``woz_app/limits.py``, and the modules of ``woz_app``
whose source names the limit (where it is checked; none: not checked yet).
``tests/docs/test_limits_doc.py`` checks the page is current.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import itertools
import re
import sys
from pathlib import Path

from woz_app import limits as limits_module
from woz_app.limits import Limits
from woz_app.motion.xmlfile.docgen import splice_generated

__all__ = [
    "BEGIN",
    "END",
    "PACKAGE",
    "default_text",
    "field_docs",
    "readers",
    "render_table",
    "unit",
    "update_file",
]

BEGIN = "<!-- BEGIN GENERATED LIMITS TABLE (python -m tests.docs.limits_table docs/limits.md) -->"
END = "<!-- END GENERATED LIMITS TABLE -->"
PACKAGE = Path(limits_module.__file__).resolve().parent
"""The ``woz_app`` package folder, whose modules :func:`readers` searches."""

_UNITS = (
    ("_mb", "MiB"),
    ("_kb", "KiB"),
    ("_s", "s"),
    ("_depth", "levels"),
    ("_pixels", "pixels"),
)


def field_docs() -> dict[str, str]:
    """Return each field's docstring (the string literal after it in the class body)."""
    tree = ast.parse(inspect.getsource(limits_module))
    cls = next(
        node for node in tree.body if isinstance(node, ast.ClassDef) and node.name == "Limits"
    )
    docs: dict[str, str] = {}
    body = cls.body
    for node, after in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def default_text(value: object) -> str:
    """Return ``value`` as one writes it in ``WOZ_APP_LIMITS`` (``1``/``0`` for booleans)."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


def unit(name: str, value: object) -> str:
    """Return the unit of the limit ``name`` (from its suffix; ``count`` for other integers)."""
    if isinstance(value, bool):
        return "on/off"
    for suffix, text in _UNITS:
        if name.endswith(suffix):
            return text
    if name == "max_coordinate":
        return "file units (m)"
    return "count" if isinstance(value, int) else ""


def readers(name: str, package: Path = PACKAGE) -> list[str]:
    """Return the modules of ``package`` (relative paths) whose source names the limit ``name``.

    ``woz_app/limits.py`` itself is left out.  A module that names a limit is where it is
    checked (or passed on to a check); an empty list means no reader checks it yet.
    """
    pattern = re.compile(rf"\b{re.escape(name)}\b")
    found = []
    for path in sorted(package.rglob("*.py")):
        relative = path.relative_to(package.parent).as_posix()
        if relative != "woz_app/limits.py" and pattern.search(path.read_text(encoding="utf-8")):
            found.append(relative.removeprefix("woz_app/"))
    return found


def render_table() -> str:
    """Return the generated table, markers included."""
    docs = field_docs()
    lines = [
        BEGIN,
        "",
        "| limit | default | unit | what it bounds | read by (`woz_app/…`) |",
        "|---|---|---|---|---|",
    ]
    for field in dataclasses.fields(Limits):
        name, default = field.name, field.default
        doc = docs.get(name, "").replace("``", "`").replace("|", "\\|")
        used = ", ".join(f"`{m}`" for m in readers(name)) or "**not checked yet**"
        lines.append(
            f"| `{name}` | {default_text(default)} | {unit(name, default)} | {doc} | {used} |"
        )
    lines += ["", END]
    return "\n".join(lines)


def update_file(path: Path) -> bool:
    """Rewrite the generated part of ``path``; return whether it changed."""
    return splice_generated(path, BEGIN, END, render_table())


if __name__ == "__main__":
    for name in sys.argv[1:]:
        update_file(Path(name))
