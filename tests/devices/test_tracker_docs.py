"""The examples in the tracker modules' docstrings run as written; importing stays cheap."""

from __future__ import annotations

import doctest
import importlib
import subprocess
import sys

import pytest

MODULES = [
    "woz_app.devices",
    "woz_app.devices.calibration",
    "woz_app.devices.dragged_tracker",
    "woz_app.devices.lsl_tracker",
    "woz_app.devices.message_layout",
    "woz_app.devices.open_tracker",
    "woz_app.devices.osc_tracker",
    "woz_app.devices.replay_tracker",
    "woz_app.devices.tracker_source",
    "woz_app.control.posture_shift",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS, report=True)
    assert result.failed == 0


def test_the_package_docstring_has_an_example() -> None:
    import woz_app.devices

    assert ">>> source = DraggedTracker(" in (woz_app.devices.__doc__ or "")


def test_importing_the_package_loads_neither_liblsl_nor_qt() -> None:
    code = (
        "import sys, woz_app.devices\n"
        "print(sorted(m for m in ('pylsl', 'PySide6') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"
