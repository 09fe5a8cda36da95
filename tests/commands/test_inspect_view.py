"""``woz-app inspect`` warns when a default framing would show nothing of the character."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from woz_app.character.character_file import load_character
from woz_app.cli import main
from woz_app.commands import inspect
from woz_app.render import framing
from woz_app.render.framing import FigureHeights

ADA = Path(__file__).resolve().parents[2] / "characters" / "ada"


def test_ada_is_in_view_in_every_framing(capsys):
    assert inspect.view_warnings(load_character(ADA)) == []
    assert main(["inspect", str(ADA)]) == 0
    assert "in view" not in capsys.readouterr().err


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_degenerate_bounds_warn_for_each_framing(monkeypatch, capsys, bad):
    broken = FigureHeights(bottom_y=0.0, top_y=bad, hips_y=0.9, eye_y=1.6)
    monkeypatch.setattr(framing, "heights_of", lambda character: broken)
    lines = inspect.view_warnings(load_character(ADA))
    assert [line.split(" framing")[0].rsplit(" ", 1)[1] for line in lines] == [
        "conversation",
        "full",
    ]
    assert main(["inspect", str(ADA)]) == 0  # a warning, not a refusal
    err = capsys.readouterr().err
    assert "woz-app inspect: warning: nothing of the character is in view in the full" in err
