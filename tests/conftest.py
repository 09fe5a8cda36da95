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
