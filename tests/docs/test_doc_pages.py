"""The documentation pages are self-contained and name only what exists on main.

Every fenced block says what it is (and so how it is tested: ``docblocks``); behaviour files in
the prose load; ``character.toml`` examples pass the loader's validation; every repository path
a page names exists; every ``woz-app`` command a page names outside its "Planned" section is a
real command; no page sends the reader to a design document that the repository does not have.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.docs.docblocks import DOC_FILES, LANGUAGES, blocks
from tests.paths import REPO_ROOT

PAGES = pytest.mark.parametrize("page", DOC_FILES, ids=lambda p: str(p.relative_to(REPO_ROOT)))

# Inline code that names a file or folder of the repository.
_PATH = re.compile(
    r"`((?:characters|docs|tests|woz_app|scripts|requirements|\.ci)/[^`\s]*|"
    r"(?:README\.md|pyproject\.toml|uv\.lock|Makefile))`"
)
_PLACEHOLDER = re.compile(r"[<>…*{}]|\.\.\.|\[|#")
_WOZ_COMMAND = re.compile(r"woz-app ([a-z][a-z-]*)")


def _sections(text: str) -> list[tuple[str, str]]:
    """``(heading, body)`` of each ``#``/``##`` section (the text before any heading: "")."""
    parts = re.split(r"^(#{1,2} .*)$", text, flags=re.MULTILINE)
    out = [("", parts[0])]
    out += [(parts[k], parts[k + 1]) for k in range(1, len(parts) - 1, 2)]
    return out


def _generated_lines(page: Path) -> set[int]:
    """The lines of the tag references generated into the page (empty if it has none)."""
    from woz_app.behaviour import docgen as behaviour_tags
    from woz_app.motion.xmlfile import docgen

    text = page.read_text(encoding="utf-8")
    lines: set[int] = set()
    for begin, end in ((docgen.BEGIN, docgen.END), (behaviour_tags.BEGIN, behaviour_tags.END)):
        if begin in text:
            first = text[: text.index(begin)].count("\n") + 1
            lines.update(range(first, text[: text.index(end)].count("\n") + 2))
    return lines


def _code(text: str) -> str:
    """The inline code spans and fenced blocks of ``text``, one a line."""
    fenced = re.findall(r"^ *```[^\n]*\n(.*?)^ *```", text, flags=re.MULTILINE | re.DOTALL)
    prose = re.sub(r"^ *```[^\n]*\n.*?^ *```", "", text, flags=re.MULTILINE | re.DOTALL)
    return "\n".join([*fenced, *re.findall(r"`([^`]+)`", prose)])


def test_every_page_is_found() -> None:
    names = {p.name for p in DOC_FILES}
    assert {
        "README.md",
        "motion.md",
        "behaviour-language.md",
        "characters.md",
        "conventions.md",
        "architecture.md",
        "limits.md",
    } <= names


@PAGES
def test_every_code_block_says_what_it_is(page: Path) -> None:
    unknown = [f"{b.where}: ```{b.lang}" for b in blocks(page) if b.lang not in LANGUAGES]
    assert not unknown, f"give each block one of {sorted(LANGUAGES)}: {unknown}"


@PAGES
def test_behaviour_files_in_the_prose_are_complete_and_load(page: Path) -> None:
    from woz_app.motion import parse_behaviour

    generated = _generated_lines(page)
    for block in blocks(page):
        if block.lang != "xml" or block.line in generated:
            continue  # generated references: tests/motion/test_xml_docs.py and
            # tests/behaviour/test_tags.py load those
        assert block.text.lstrip().startswith("<Behaviour"), (
            f"{block.where}: write a complete <Behaviour> file, so that it can be loaded"
        )
        behaviour = parse_behaviour(block.text)
        for i in range(30):
            behaviour.main.sample(i / 10)


def test_character_toml_examples_pass_validation(tmp_path: Path) -> None:
    from woz_app.character.character_file import read_character_file

    found = 0
    for page in DOC_FILES:
        for block in (b for b in blocks(page) if b.lang == "toml"):
            folder = tmp_path / f"{page.stem}-{block.line}"
            folder.mkdir()
            (folder / "character.toml").write_text(block.text, encoding="utf-8")
            settings = read_character_file(folder / "character.toml")
            assert settings["model"].name, block.where
            found += 1
    assert found >= 1


@PAGES
def test_every_repository_path_named_exists(page: Path) -> None:
    text = page.read_text(encoding="utf-8")
    missing = sorted(
        {
            m.group(1)
            for m in _PATH.finditer(text)
            if not _PLACEHOLDER.search(m.group(1))
            and not (REPO_ROOT / m.group(1).split("#")[0]).exists()
        }
    )
    assert not missing, f"{page.name} names files that are not in the repository: {missing}"


@PAGES
def test_woz_app_commands_named_exist_or_are_planned(page: Path) -> None:
    from woz_app.cli import COMMANDS

    wrong = []
    for heading, body in _sections(page.read_text(encoding="utf-8")):
        if "planned" in heading.lower():
            continue
        for match in _WOZ_COMMAND.finditer(_code(body)):
            if match.group(1) not in COMMANDS:
                wrong.append(f"{heading or '(top)'}: woz-app {match.group(1)}")
    assert not wrong, (
        f"{page.name} names commands that do not exist; describe them under a 'Planned' "
        f"heading: {wrong}"
    )


@PAGES
def test_no_page_relies_on_a_design_document_outside_the_repository(page: Path) -> None:
    text = page.read_text(encoding="utf-8")
    assert not re.search(r"DESIGN(\.md|\s*§)", text), f"{page.name} refers to DESIGN.md"
    assert "characters/alice" not in text, f"{page.name}: the bundled character is Ada"


def test_the_path_check_can_fail() -> None:
    # The path pattern must see the paths the pages use, or the check above proves nothing.
    text = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
    named = {m.group(1) for m in _PATH.finditer(text)}
    assert {"tests/data/SOURCES.md", "requirements/uv.txt", "uv.lock"} <= named


def test_the_command_check_sees_planned_commands() -> None:
    # The README's Planned section names commands that do not exist yet; the check must see
    # them there (and let them pass only because of the heading).
    text = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
    planned = [body for heading, body in _sections(text) if "planned" in heading.lower()]
    assert planned
    named = {m.group(1) for m in _WOZ_COMMAND.finditer(_code(planned[0]))}
    assert "replay" in named


def test_every_command_is_described_in_the_readme() -> None:
    # The other direction: a command that exists must not be left under "Planned" only.
    from woz_app.cli import COMMANDS

    text = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
    described = {
        m.group(1)
        for heading, body in _sections(text)
        if "planned" not in heading.lower()
        for m in _WOZ_COMMAND.finditer(_code(body))
    }
    missing = sorted(set(COMMANDS) - described)
    assert not missing, f"README.md does not describe these commands (outside Planned): {missing}"
