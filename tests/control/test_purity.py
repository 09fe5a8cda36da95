"""The pure packages import no Qt, GL or audio at run time (import-linter checks it statically)."""

from __future__ import annotations

import subprocess
import sys

FORBIDDEN = ("PySide6", "pyrender", "OpenGL", "sounddevice", "soundfile", "trimesh")


def test_pure_packages_import_no_qt_gl_or_audio():
    code = (
        "import sys, woz_app.session, woz_app.control, woz_app.motion\n"
        f"bad = [m for m in {FORBIDDEN!r} if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ""
