"""Every Python example (```pycon block) of README.md and docs/*.md runs as a doctest.

The blocks of one page run in page order in one namespace, so later examples may use names
that earlier ones defined; they run from a workspace that looks like the repository root
(``docblocks.make_workspace``), so relative paths such as ``characters/ada/behaviour.xml``
resolve and files the examples write land in a temporary folder.  ``docs/motion.md`` is left to
``tests/motion/test_docs_examples.py``, which runs its examples the same way.
"""

from __future__ import annotations

import doctest
from pathlib import Path

import pytest

from tests.docs.docblocks import DOC_FILES, blocks, make_workspace
from tests.paths import REPO_ROOT

RUN_ELSEWHERE = {REPO_ROOT / "docs" / "motion.md"}
PAGES = [
    p for p in DOC_FILES if p not in RUN_ELSEWHERE and any(b.lang == "pycon" for b in blocks(p))
]


def test_pages_with_examples_are_found() -> None:
    names = {p.name for p in PAGES}
    assert {"behaviour-language.md", "limits.md"} <= names


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO_ROOT)))
def test_every_example_runs_as_written(
    page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(make_workspace(tmp_path / "repo"))
    monkeypatch.delenv("WOZ_APP_LIMITS", raising=False)
    parser = doctest.DocTestParser()
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    globs: dict[str, object] = {}
    failures: list[str] = []
    examples = 0
    for block in (b for b in blocks(page) if b.lang == "pycon"):
        test = parser.get_doctest(block.text, globs, block.where, str(page), block.line)
        examples += len(test.examples)
        out: list[str] = []
        result = runner.run(test, out=out.append, clear_globs=False)
        globs = test.globs  # DocTest copies its globals: carry them on to the next block
        if result.failed:
            failures.append("".join(out))
    assert examples > 0
    assert not failures, "\n".join(failures)
