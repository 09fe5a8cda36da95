"""Every shell command that README.md and docs/*.md show runs, and does what the page says.

Commands of ``sh`` blocks must exit with status 0 (or the status their ``# exits N`` comment
gives); commands of ``console`` transcripts must also print the output shown.  They run as
separate processes from a temporary workspace that looks like the repository root
(``docblocks.make_workspace``), so files they write stay out of the repository.

A few commands cannot run inside a test: they start the desk's GUI and never return, run the
whole suite (which includes this test), change ``uv.lock`` over the network or rewrite the
source tree.  They are listed in :data:`NOT_RUN` with what covers them instead; a command in
the docs that is neither runnable nor listed fails :func:`test_every_command_is_run_or_listed`,
and a listed command the docs no longer show fails :func:`test_not_run_list_has_no_stale_entries`.
"""

from __future__ import annotations

import doctest
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from tests.docs.docblocks import Command, commands, make_workspace
from tests.paths import REPO_ROOT

BIN = Path(sys.executable).parent

NOT_RUN: dict[str, str] = {
    # The desk: a GUI that runs until closed. tests/gui/test_desk_window.py builds and drives
    # it under Xvfb; test_not_run_desk_commands_parse checks these options and paths exist.
    "woz-app": "starts the desk (tests/gui/test_desk_window.py)",
    "woz-app desk --framing full --participant-screen 1": "starts the desk (tests/gui)",
    "woz-app --character tests/data/vrm/vrm1/basic_armature_vrm1.vrm": "starts the desk",
    # The living character's devices: tests/gui/test_living_desk.py (simulated tracker, a bad
    # spec), tests/devices (OSC and LSL over loopback, calibration files, the microphone).
    "woz-app desk --tracker osc:9000 --microphone off": "starts the desk (tests/gui)",
    "woz-app desk --tracker simulated": "starts the desk (tests/gui/test_living_desk.py)",
    "woz-app desk --tracker osc:9000 --calibration tracker.toml": "starts the desk",
    "woz-app desk --tracker lsl:type=Mocap --microphone 2 --record-mic": "starts the desk",
    # scripts/dev: .ci/run runs `scripts/dev setup` and `scripts/dev test` on a clean clone,
    # and `scripts/dev test` runs lint (ruff check, ruff format --check, mypy, lint-imports)
    # and pytest, so these are exercised on every CI run.
    "scripts/dev run": "installs, then starts the desk (setup: .ci/run; desk: tests/gui)",
    "scripts/dev test": "runs this suite itself (.ci/run runs it)",
    "scripts/dev lint": "part of scripts/dev test (.ci/run)",
    'scripts/dev pytest -m "not gui"': "runs the suite (.ci/run runs scripts/dev test)",
    ".venv/bin/ruff format .": "rewrites the tree; scripts/dev lint runs ruff format --check",
    # Refreshing the lock file resolves against the package index (network) and rewrites
    # uv.lock; it is done by hand, deliberately, and the result is reviewed and committed.
    "scripts/dev lock": "rewrites uv.lock from the package index (network)",
    "scripts/dev lock --upgrade-package numpy": "rewrites uv.lock from the package index",
    "scripts/dev lock --upgrade": "rewrites uv.lock from the package index",
}
"""Documented commands the test does not run: the command as written → what covers it."""

_PROGRAMS = {
    "woz-app": [str(BIN / "woz-app")],
    "python": [sys.executable],
    ".tools/uv/bin/uv": [str(REPO_ROOT / ".tools" / "uv" / "bin" / "uv")],
}
_ASSIGNMENT = re.compile(r"^[A-Z_][A-Z0-9_]*=")
_TIMEOUT_S = 300


def _split(command: Command) -> tuple[dict[str, str], list[str]]:
    tokens = shlex.split(command.text)
    env: dict[str, str] = {}
    while tokens and _ASSIGNMENT.match(tokens[0]):
        name, _, value = tokens.pop(0).partition("=")
        env[name] = value
    return env, tokens


def _marks(command: Command) -> list[pytest.MarkDecorator]:
    _, argv = _split(command)
    words = argv[:3]
    marks = []
    if words[:2] == ["woz-app", "render"] or (
        words[:3] == ["woz-app", "bench", "render"] and "--no-gl" not in argv
    ):
        marks.append(pytest.mark.gl)
    if words[:3] == ["python", "-m", "tools.character_builder"] or words[1:2] == ["bench"]:
        marks.append(pytest.mark.slow)
    return marks


ALL = commands()
RUN: list[Command] = []
for _command in ALL:  # a command shown on several pages runs once, as the first page shows it
    if _command.text not in NOT_RUN and all(
        (c.text, c.status, c.output) != (_command.text, _command.status, _command.output)
        for c in RUN
    ):
        RUN.append(_command)


def _params(cmds: list[Command]) -> list[object]:
    return [pytest.param(c, id=f"{c.where} {c.text[:60]}", marks=_marks(c)) for c in cmds]


def test_the_docs_show_commands() -> None:
    # A parser that finds nothing would make every other test here pass vacuously.
    pages = {c.where.rsplit(":", 1)[0] for c in ALL}
    assert {"README.md", "docs/behaviour-language.md", "docs/limits.md"} <= pages
    assert len(RUN) >= 15


def test_every_command_is_run_or_listed() -> None:
    unknown = [
        f"{c.where}: {c.text}" for c in RUN if not _split(c)[1] or _split(c)[1][0] not in _PROGRAMS
    ]
    assert not unknown, (
        "commands the docs show that this test cannot run; make them runnable here or list "
        "them in NOT_RUN with what covers them:\n" + "\n".join(unknown)
    )


def test_not_run_list_has_no_stale_entries() -> None:
    shown = {c.text for c in ALL}
    assert not sorted(set(NOT_RUN) - shown)


def _dev_subcommands() -> set[str]:
    text = (REPO_ROOT / "scripts" / "dev").read_text(encoding="utf-8")
    body = text[text.index('case "$command" in') :]
    return set(re.findall(r"^\s+([a-z][a-z-]*)\)", body, flags=re.MULTILINE))


def test_not_run_commands_exist() -> None:
    """What is not run still names a real script, subcommand, program and files."""
    from woz_app.cli import build_parser

    parser = build_parser()
    for command in (c for c in ALL if c.text in NOT_RUN):
        _, argv = _split(command)
        program = argv[0]
        if program == "scripts/dev":
            assert argv[1] in _dev_subcommands(), command
        elif program == "woz-app":
            args = argv[1:]
            if not args or (args[0].startswith("-") and args[0] not in ("-h", "--help")):
                args = ["desk", *args]
            parser.parse_args(args)  # exits (status 2) on an unknown option
            for token in args:
                if "/" in token and not token.startswith("-"):
                    assert (REPO_ROOT / token).exists(), f"{command.where}: {token} is missing"
        elif program.startswith(".venv/bin/"):
            assert (BIN / Path(program).name).is_file(), command
        else:
            raise AssertionError(f"{command.where}: no existence check for {program}")


@pytest.mark.parametrize("command", _params(RUN))
def test_documented_command_runs(command: Command, tmp_path: Path) -> None:
    env_updates, argv = _split(command)
    if argv[0] not in _PROGRAMS:
        pytest.fail(f"{command.where}: cannot run {argv[0]} (see test_every_command_is_run...)")
    workspace = make_workspace(tmp_path / "repo")
    env = {k: v for k, v in os.environ.items() if k != "WOZ_APP_LIMITS"}
    env.update(env_updates)
    env.setdefault("PYOPENGL_PLATFORM", "egl")
    result = subprocess.run(
        [*_PROGRAMS[argv[0]], *argv[1:]],
        cwd=workspace,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        timeout=_TIMEOUT_S,
        check=False,
    )
    shown = f"{command.where}: {command.text}\n--- output ---\n{result.stdout[-4000:]}"
    assert result.returncode == command.status, shown
    if command.output is not None:
        checker = doctest.OutputChecker()
        flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
        assert checker.check_output(command.output, result.stdout, flags), (
            f"{shown}\n--- the page shows ---\n{command.output}"
        )
