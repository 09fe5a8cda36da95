"""The examples in the audio package's docstrings run as written."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import woz_app.audio

MODULES = ["woz_app.audio"] + [
    f"woz_app.audio.{m.name}" for m in pkgutil.iter_modules(woz_app.audio.__path__)
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS, report=True)
    assert result.failed == 0


def test_the_package_docstring_has_an_example() -> None:
    assert ">>> engine = AudioEngine(" in (woz_app.audio.__doc__ or "")


def test_importing_the_package_does_not_initialise_portaudio() -> None:
    import subprocess
    import sys

    code = "import sys, woz_app.audio; print('sounddevice' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
