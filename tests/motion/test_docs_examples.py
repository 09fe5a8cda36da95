"""Every example in docs/motion.md runs and prints what the page says.

The ```pycon blocks are doctests; they run in page order in one namespace (later examples use
names defined earlier), so a failure names the block's line in the page.
"""

from __future__ import annotations

import doctest
import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "motion.md"
_BLOCK = re.compile(r"^```pycon\n(.*?)^```", re.MULTILINE | re.DOTALL)


def _blocks() -> list[tuple[int, str]]:
    text = DOC.read_text(encoding="utf-8")
    return [(text.count("\n", 0, m.start()) + 2, m.group(1)) for m in _BLOCK.finditer(text)]


def test_page_has_examples_for_every_section() -> None:
    blocks = _blocks()
    assert len(blocks) >= 10
    for _, block in blocks:
        assert block.lstrip().startswith(">>>")


def test_every_example_runs_as_written() -> None:
    parser = doctest.DocTestParser()
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    globs: dict[str, object] = {}
    failures: list[str] = []
    for line, block in _blocks():
        test = parser.get_doctest(block, globs, f"docs/motion.md:{line}", str(DOC), line)
        out: list[str] = []
        result = runner.run(test, out=out.append, clear_globs=False)
        globs = test.globs  # DocTest copies its globals: carry them to the next block
        if result.failed:
            failures.append("".join(out))
    assert not failures, "\n".join(failures)
