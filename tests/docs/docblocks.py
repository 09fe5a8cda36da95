"""Reading the fenced code blocks and shell commands of the documentation.

The pages are ``README.md`` and ``docs/*.md``.  A fenced block's info string says what it is:

* ``sh``: shell commands, one a line (``\\`` continues a line); a trailing ``# comment`` is
  prose, except that ``# exits N`` in it gives the exit status the command must have (0 when
  not given);
* ``console``: a transcript: ``$ command`` lines, each followed by the output it must print
  (stdout and stderr together; ``...`` matches anything, as in doctests);
* ``pycon``: Python examples, run as doctests;
* ``xml``: behaviour files; ``toml``: ``character.toml`` files; ``text``: diagrams and other
  text that is not run.

A test workspace (:func:`make_workspace`) is a temporary folder that looks like the repository
root to the commands (the bundled character, the tests' data and the docs are there) so that
files the commands write land in the temporary folder, never in the repository.
"""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from tests.paths import REPO_ROOT

__all__ = [
    "DOC_FILES",
    "LANGUAGES",
    "Block",
    "Command",
    "blocks",
    "commands",
    "make_workspace",
    "split_comment",
]

DOC_FILES: tuple[Path, ...] = (REPO_ROOT / "README.md", *sorted((REPO_ROOT / "docs").glob("*.md")))
"""Every page of the documentation."""

LANGUAGES = frozenset({"sh", "console", "pycon", "xml", "toml", "text"})
"""The info strings a fenced block may have (see the module docstring)."""

_FENCE = re.compile(r"^(?P<indent> *)```(?P<lang>\S*)\s*$")
_EXIT = re.compile(r"\bexits? (?:with status )?(?P<status>\d+)\b")


@dataclass(frozen=True)
class Block:
    """One fenced code block: its page, the line of its opening fence, language and text."""

    path: Path
    line: int
    lang: str
    text: str

    @property
    def where(self) -> str:
        """``page:line`` for messages."""
        return f"{self.path.relative_to(REPO_ROOT)}:{self.line}"


@dataclass(frozen=True)
class Command:
    """One shell command shown in the docs.

    Attributes
    ----------
    where
        ``page:line`` of the command.
    text
        The command as written, without its comment.
    status
        The exit status it must have.
    output
        For a ``console`` transcript, the output it must print; ``None`` for an ``sh`` block.
    """

    where: str
    text: str
    status: int = 0
    output: str | None = None


def blocks(path: Path) -> list[Block]:
    """Return the fenced code blocks of the page ``path``, in order (indented ones too)."""
    out: list[Block] = []
    lines = path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        opening = _FENCE.match(lines[i])
        if not opening:
            i += 1
            continue
        indent = opening.group("indent")
        body: list[str] = []
        j = i + 1
        while j < len(lines) and lines[j].strip() != "```":
            text = lines[j]
            body.append(text[len(indent) :] if text.startswith(indent) else text.lstrip())
            j += 1
        if j == len(lines):
            raise ValueError(f"{path}:{i + 1}: code block is never closed")
        out.append(Block(path, i + 1, opening.group("lang"), "\n".join(body) + "\n"))
        i = j + 1
    return out


def split_comment(line: str) -> tuple[str, str]:
    """Split a shell line into the command and its trailing ``# comment`` (outside quotes)."""
    quote = ""
    for k, char in enumerate(line):
        if quote:
            if char == quote:
                quote = ""
        elif char in "'\"":
            quote = char
        elif char == "#" and (k == 0 or line[k - 1].isspace()):
            return line[:k].rstrip(), line[k + 1 :].strip()
    return line.rstrip(), ""


def _status(comment: str) -> int:
    match = _EXIT.search(comment)
    return int(match.group("status")) if match else 0


def _sh_commands(block: Block) -> list[Command]:
    out: list[Command] = []
    lines = block.text.splitlines()
    k = 0
    while k < len(lines):
        start = k
        text = lines[k]
        while text.rstrip().endswith("\\") and k + 1 < len(lines):
            k += 1
            text = text.rstrip()[:-1] + " " + lines[k].strip()
        k += 1
        command, comment = split_comment(text.strip())
        if command:
            where = f"{block.where.rsplit(':', 1)[0]}:{block.line + 1 + start}"
            out.append(Command(where, command, _status(comment)))
    return out


def _console_commands(block: Block) -> list[Command]:
    out: list[Command] = []
    current: tuple[int, str, int] | None = None
    output: list[str] = []
    page = block.where.rsplit(":", 1)[0]

    def finish() -> None:
        if current is not None:
            line, text, status = current
            out.append(Command(f"{page}:{line}", text, status, "".join(output)))

    for offset, line in enumerate(block.text.splitlines()):
        if line.startswith("$ "):
            finish()
            command, comment = split_comment(line[2:].strip())
            current = (block.line + 1 + offset, command, _status(comment))
            output = []
        elif current is None:
            raise ValueError(f"{page}:{block.line + 1 + offset}: console output before a $ line")
        else:
            output.append(line + "\n")
    finish()
    return out


def commands(paths: tuple[Path, ...] = DOC_FILES) -> list[Command]:
    """Return every command of the ``sh`` and ``console`` blocks of ``paths``."""
    out: list[Command] = []
    for path in paths:
        for block in blocks(path):
            if block.lang == "sh":
                out += _sh_commands(block)
            elif block.lang == "console":
                out += _console_commands(block)
    return out


def make_workspace(folder: Path) -> Path:
    """Make ``folder`` look like the repository root to the documented commands; return it.

    The bundled characters and utterance libraries, the tests (their data, and
    ``tests.docs.limits_table`` for ``python -m``), the offline tools (``python -m
    tools.character_builder``) and uv's folder are linked; the docs, README
    and project files are copied, so commands that rewrite or add to them change the copies
    only.
    """
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("characters", "utterances", "scenarios", "tests", "tools", ".tools"):
        if (REPO_ROOT / name).exists():
            (folder / name).symlink_to(REPO_ROOT / name, target_is_directory=True)
    shutil.copytree(REPO_ROOT / "docs", folder / "docs")
    for name in ("README.md", "pyproject.toml", "uv.lock"):
        shutil.copy2(REPO_ROOT / name, folder / name)
    return folder
