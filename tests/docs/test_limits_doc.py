"""docs/limits.md lists every field of woz_app.limits.Limits with its real default.

The table is generated (``python -m tests.docs.limits_table docs/limits.md``); these tests check
the page is current, and independently of the generator that its rows are exactly the
dataclass's fields, in order, and that each default shown is the field's default as
``WOZ_APP_LIMITS`` parses it.
"""

from __future__ import annotations

import dataclasses
import re

from tests.docs.limits_table import BEGIN, END, field_docs, readers, render_table
from tests.paths import REPO_ROOT
from woz_app.limits import DEFAULT_LIMITS, Limits

DOC = REPO_ROOT / "docs" / "limits.md"
_ROW = re.compile(r"^\| `(?P<name>\w+)` \| (?P<default>[^|]+) \|", re.MULTILINE)


def _table() -> str:
    text = DOC.read_text(encoding="utf-8")
    return text[text.index(BEGIN) : text.index(END) + len(END)]


def test_the_table_is_generated_from_the_code() -> None:
    assert _table() == render_table(), (
        "regenerate: python -m tests.docs.limits_table docs/limits.md"
    )


def test_the_rows_are_the_fields_of_limits_in_order() -> None:
    rows = [m.group("name") for m in _ROW.finditer(_table())]
    assert rows == [f.name for f in dataclasses.fields(Limits)]


def test_each_default_shown_is_the_fields_default() -> None:
    for match in _ROW.finditer(_table()):
        name, shown = match.group("name"), match.group("default").strip()
        parsed = getattr(Limits.from_text(f"{name}={shown}"), name)
        assert parsed == getattr(DEFAULT_LIMITS, name), f"{name}: the page shows {shown}"


def test_every_limit_has_a_description() -> None:
    docs = field_docs()
    undocumented = [f.name for f in dataclasses.fields(Limits) if not docs.get(f.name)]
    assert not undocumented, "give these fields a docstring in woz_app/limits.py"


def test_the_readers_column_finds_readers() -> None:
    # safe_files applies the folder rule and JSON depth: a scan that misses it finds nothing.
    assert "safe_files.py" in readers("allow_outside_files")
    assert "safe_files.py" in readers("max_json_depth")
    assert readers("no_such_limit_anywhere") == []
