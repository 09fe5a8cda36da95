"""Run a command in a child process under a memory and time limit (the hostile-input corpus).

Each case of the corpus runs ``woz-app …`` (or a Python snippet) in a subprocess whose address
space is capped with ``RLIMIT_AS`` and whose wall time is capped by a timeout, so a case that
would exhaust memory fails with an allocation error instead of taking the test machine down,
and one that would hang fails on time.  :func:`assert_clean_error` then checks what a user
must see: exit status 1 and a single line on stderr naming the problem, no traceback.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["DEFAULT_MEMORY_MB", "Outcome", "assert_clean_error", "run_bounded", "run_python"]

DEFAULT_MEMORY_MB = 3072
"""Address-space cap of a case: numpy, scipy and the loaders fit well inside it."""

REPO_ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Outcome:
    """What a bounded child process did."""

    returncode: int
    stdout: str
    stderr: str

    @property
    def stderr_lines(self) -> list[str]:
        return [line for line in self.stderr.splitlines() if line.strip()]


def _limit(memory_mb: int):
    def apply() -> None:
        cap = memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

    return apply


def run_bounded(
    argv: Sequence[str],
    *,
    memory_mb: int = DEFAULT_MEMORY_MB,
    timeout_s: float = 60.0,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
) -> Outcome:
    """Run ``argv`` under the caps; a timeout fails the calling test with the command."""
    full_env = {**os.environ, "PYTHONFAULTHANDLER": "0", **(env or {})}
    try:
        done = subprocess.run(
            list(argv),
            capture_output=True,
            text=True,
            errors="replace",
            timeout=timeout_s,
            cwd=cwd or REPO_ROOT,
            env=full_env,
            preexec_fn=_limit(memory_mb),
            check=False,
        )
    except subprocess.TimeoutExpired as exc:
        raise AssertionError(f"{' '.join(argv)} ran longer than {timeout_s} s") from exc
    return Outcome(done.returncode, done.stdout, done.stderr)


def woz_app(*args: str, **kwargs: object) -> Outcome:
    """Run ``woz-app ARGS`` (this interpreter's ``woz_app.cli``) under the caps."""
    return run_bounded([sys.executable, "-m", "woz_app.cli", *args], **kwargs)  # type: ignore[arg-type]


def run_python(code: str, **kwargs: object) -> Outcome:
    """Run a Python snippet under the caps."""
    return run_bounded([sys.executable, "-c", code], **kwargs)  # type: ignore[arg-type]


def assert_clean_error(outcome: Outcome, *needles: str) -> str:
    """Assert exit status 1 and one stderr line, with no traceback, containing ``needles``.

    Returns the line.  ``needles`` are matched case-insensitively.
    """
    __tracebackhide__ = True
    lines = outcome.stderr_lines
    assert "Traceback" not in outcome.stderr, outcome.stderr[-3000:]
    assert outcome.returncode == 1, (outcome.returncode, outcome.stderr[-3000:])
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{outcome.stderr}"
    line = lines[0]
    for needle in needles:
        assert needle.lower() in line.lower(), f"{needle!r} not in {line!r}"
    return line
