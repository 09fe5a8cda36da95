"""Where the test suite's own files are.

``tests/data/`` holds the real glTF, VRM and BVH files the suite reads, copied from public
projects with their licences (``tests/data/SOURCES.md``), so a plain clone runs every test.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["REPO_ROOT", "TESTDATA"]

REPO_ROOT = Path(__file__).resolve().parents[1]
TESTDATA = REPO_ROOT / "tests" / "data"
