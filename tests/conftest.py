"""Shared test setup.

OpenGL: woz_app uses EGL everywhere (offscreen frames and, through Qt's ``xcb_egl``
integration, the desk's GL widgets), and PyOpenGL fixes its platform at the first
``import OpenGL``, so the environment is set here, before any test module is imported.
GUI tests run under the Xvfb that pytest-xvfb starts (24-bit, with GLX; see pyproject.toml).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

from tests.paths import TESTDATA

# CI runs the property tests with a fixed derandomised seed so a run is reproducible; locally
# hypothesis explores new examples each run (and keeps failures in .hypothesis/).
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def _cache_bytecode_outside_the_tree() -> None:
    """Under ``PYTHONDONTWRITEBYTECODE``, cache bytecode in a folder of its own instead.

    With the variable set and no ``.pyc`` files in the environment (``uv sync`` writes none),
    every Python process the suite starts (``woz-app`` commands of the docs, the hostile-input
    children, the CLI tests) compiled numpy, scipy, pyrender and woz_app from source again:
    about 3.5 s of CPU each (``woz-app check characters/ada``: 7.4 s → 3.7 s).  Writing the
    bytecode under ``PYTHONPYCACHEPREFIX`` (a temporary folder, unless one is set) keeps the
    tree and the environment as clean as the variable asks, and this process and its
    children share the cache.
    """
    import sys
    import tempfile

    if not os.environ.get("PYTHONDONTWRITEBYTECODE"):
        return
    prefix = os.environ.get("PYTHONPYCACHEPREFIX") or str(
        Path(tempfile.gettempdir()) / f"woz-app-tests-pycache-{os.getuid()}"
    )
    os.environ["PYTHONPYCACHEPREFIX"] = prefix
    del os.environ["PYTHONDONTWRITEBYTECODE"]
    sys.pycache_prefix = prefix
    sys.dont_write_bytecode = False


_cache_bytecode_outside_the_tree()

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("QT_XCB_GL_INTEGRATION", "xcb_egl")

# The only reasons a test may skip: the environment truly cannot run it.  Under CI any other
# skip (above all one for missing data) fails the test, so a green CI means every test ran.
ACCEPTED_SKIP_REASONS = (
    "root can write into read-only folders",
    "needs SIGKILL",
    "needs /dev/full",
)


@pytest.fixture
def testdata() -> Path:
    """The real test files the suite carries in ``tests/data`` (see its SOURCES.md)."""
    if not TESTDATA.is_dir():
        pytest.fail(f"test data missing: {TESTDATA}")
    return TESTDATA


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Under CI, turn a skip whose reason is not in ACCEPTED_SKIP_REASONS into a failure."""
    outcome = yield
    report = outcome.get_result()
    if not (os.environ.get("CI") and report.skipped and not hasattr(report, "wasxfail")):
        return
    reason = str(report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr)
    if not any(accepted in reason for accepted in ACCEPTED_SKIP_REASONS):
        report.outcome = "failed"
        report.longrepr = f"skipped under CI for a reason CI does not accept: {reason}"


@pytest.fixture(autouse=True)
def _no_dangling_log_writers():
    """Fail a test that leaves an event-log writer thread running (house style rule 26)."""
    import threading

    before = {t.ident for t in threading.enumerate()}
    yield
    leaked = [
        t.name
        for t in threading.enumerate()
        if t.ident not in before and t.name.startswith("event-log:") and t.is_alive()
    ]
    assert not leaked, f"event log writer threads left running: {leaked}"
