"""Run a command in a child process under a memory and time limit (the hostile-input corpus).

Each case of the corpus runs ``woz-app …`` (or a Python snippet) in a subprocess whose address
space is capped with ``RLIMIT_AS`` and whose wall time is capped by a timeout, so a case that
would exhaust memory fails with an allocation error instead of taking the test machine down,
and one that would hang fails on time.  :func:`assert_clean_error` then checks what a user
must see: exit status 1 and a single line on stderr naming the problem, no traceback.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "DEFAULT_MEMORY_MB",
    "Outcome",
    "assert_clean_error",
    "python_case",
    "run_batch",
    "run_bounded",
    "run_python",
    "woz_app_case",
]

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


# ------------------------------------------------------------------ several cases in one child

_BATCH_CHILD = r"""
import json, os, sys, tempfile, traceback, warnings

cases = json.load(sys.stdin)
report = os.fdopen(os.dup(1), "w")
base_env = dict(os.environ)


def run_case(kind, payload):
    if kind == "woz_app":
        from woz_app import cli

        return cli.main(payload)
    exec(compile(payload, "<case>", "exec"), {"__name__": "__main__"})
    return 0


for name, (kind, payload, env) in cases.items():
    print(json.dumps({"started": name}), file=report, flush=True)
    os.environ.clear()
    os.environ.update({**base_env, **env})
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = os.dup(1), os.dup(2)
        os.dup2(out.fileno(), 1)
        os.dup2(err.fileno(), 2)
        try:
            with warnings.catch_warnings():  # a warning shown by an earlier case shows again
                code = run_case(kind, payload)
        except SystemExit as exc:
            code = exc.code
            if code is None:
                code = 0
            elif not isinstance(code, int):
                print(code, file=sys.stderr)
                code = 1
        except BaseException:
            traceback.print_exc()
            code = 1
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
        texts = []
        for fh in (out, err):
            fh.seek(0)
            texts.append(fh.read().decode("utf-8", "replace"))
    print(json.dumps({"done": name, "outcome": [code, *texts]}), file=report, flush=True)
"""


def woz_app_case(*args: str, env: dict[str, str] | None = None) -> tuple[str, object, dict]:
    """A case of :func:`run_batch`: ``woz-app ARGS`` with ``env`` added to the environment."""
    return ("woz_app", list(args), dict(env or {}))


def python_case(code: str, env: dict[str, str] | None = None) -> tuple[str, object, dict]:
    """A case of :func:`run_batch`: a Python snippet run as ``__main__``."""
    return ("python", code, dict(env or {}))


def run_batch(
    cases: dict[str, tuple[str, object, dict]],
    *,
    memory_mb: int = DEFAULT_MEMORY_MB,
    timeout_s: float = 120.0,
    cwd: Path | None = None,
) -> dict[str, Outcome]:
    """Run several cases one after another in ONE child under the caps: name → its outcome.

    The child pays the interpreter and import start-up once instead of once per case; each
    case still gets its own environment (``env`` added to this one's) and its own stdout and
    stderr (file descriptors 1 and 2 redirected, so output from C libraries is caught too).
    Its status is what ``python -m woz_app.cli`` (or ``python -c``) would exit with: the
    returned status, a ``SystemExit``'s code, or 1 after printing the traceback of any other
    exception.  The caps apply to the batch as a whole: a case that hangs or exhausts memory
    fails the batch, naming the case that was running.  Use it only for cases whose check is
    the same with or without a fresh interpreter (no case may rely on module state).
    """
    full_env = {**os.environ, "PYTHONFAULTHANDLER": "0"}
    try:
        done = subprocess.run(
            [sys.executable, "-c", _BATCH_CHILD],
            input=json.dumps(cases),
            capture_output=True,
            text=True,
            errors="replace",
            timeout=timeout_s,
            cwd=cwd or REPO_ROOT,
            env=full_env,
            preexec_fn=_limit(memory_mb),
            check=False,
        )
        stdout, stderr, returncode = done.stdout, done.stderr, done.returncode
    except subprocess.TimeoutExpired as exc:
        stdout = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        stderr, returncode = f"ran longer than {timeout_s} s", None
    outcomes: dict[str, Outcome] = {}
    started = None
    for line in stdout.splitlines():
        message = json.loads(line)
        if "started" in message:
            started = message["started"]
        else:
            outcomes[message["done"]] = Outcome(*message["outcome"])
            started = None
    if started is not None or len(outcomes) != len(cases):
        raise AssertionError(
            f"the batch child stopped (status {returncode}) while running case {started!r}: "
            f"{stderr[-3000:]}"
        )
    return outcomes
