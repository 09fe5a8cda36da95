"""``woz-app check`` on a character folder names the behaviours the character cannot show.

A quadruped running Ada's behaviour is valid (exit 0) but each humanoid behaviour gets a
``note`` line saying it is off and why; Ada's own folder gets none.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.render.quadruped import write_quadruped_folder
from woz_app.cli import main

ADA = Path(__file__).resolve().parents[2] / "characters" / "ada"


def _dog(tmp_path: Path) -> Path:
    return write_quadruped_folder(tmp_path / "dog", ADA / "clips")


@pytest.mark.parametrize(
    "line",
    [
        "Gaze is off: the character has no head or eye bones",
        "Nod is off: the character has no neck or head bone",
        "Posture is off: the character has none of the bones its clips move",
        "Blink is off: the character has no morph or expression named 'blink'",
        "Smile is off: the character has no morph or expression named 'happy'",
    ],
)
def test_check_notes_each_behaviour_a_quadruped_cannot_show(tmp_path, capsys, line):
    folder = _dog(tmp_path)
    assert main(["check", str(folder)]) == 0  # valid: the behaviours are only off
    out = capsys.readouterr().out
    assert out.startswith(f"OK {folder / 'behaviour.xml'}")
    assert f"note {folder / 'behaviour.xml'}: {line}" in out


def test_check_of_the_bundled_character_notes_nothing_off(capsys):
    assert main(["check", str(ADA)]) == 0
    assert " is off" not in capsys.readouterr().out
