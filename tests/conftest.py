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

# CI runs the property tests with a fixed derandomised seed so a run is reproducible; locally
# hypothesis explores new examples each run (and keeps failures in .hypothesis/).
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("QT_XCB_GL_INTEGRATION", "xcb_egl")

REPO_ROOT = Path(__file__).resolve().parents[1]
TESTDATA = REPO_ROOT / ".." / "shared" / "testdata"


@pytest.fixture
def testdata() -> Path:
    """The shared real test files (skips the test when they are absent)."""
    if not TESTDATA.is_dir():
        pytest.skip("shared test data not available")
    return TESTDATA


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
