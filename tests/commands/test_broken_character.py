"""``woz-app render`` and the desk never crash on a character: a message and the stand-in.

Broken character files of several kinds (NaN vertices or inverse bind matrices, a buffer outside
the folder, JSON nested 100 000 deep, a latin-1 ``character.toml``, scales that overflow) are
handed to the desk's loader and to ``woz-app render``.  The desk gets one message naming the
file and the stand-in figure; ``render`` writes a frame of the stand-in figure, prints one line
on stderr and exits 1.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pyrender")

from tests.hostile.bounded import woz_app
from tests.hostile.model_files import default_arrays, set_value, write_character, write_model
from woz_app.app import desk_clips, load_desk_character
from woz_app.render.figure import PrimitiveFigure


def _nan(name: str) -> dict[str, np.ndarray]:
    arr = default_arrays()[name].copy()
    arr[0, 0] = np.nan
    return {name: arr}


def _overflowing(doc: dict[str, Any]) -> None:
    doc["nodes"][0]["children"] = [2]
    doc["nodes"] += [
        {"name": f"n{i}", "scale": [1e5] * 3, **({"children": [i + 1]} if i < 11 else {})}
        for i in range(2, 12)
    ]


BROKEN: dict[str, tuple[Callable[[Path], Path], str]] = {
    "nan_positions": (lambda d: write_model(d, arrays=_nan("POSITION")), "non-finite"),
    "nan_weights": (lambda d: write_model(d, arrays=_nan("WEIGHTS_0")), "non-finite"),
    "nan_inverse_bind": (lambda d: write_model(d, arrays=_nan("IBM")), "non-finite"),
    "buffer_outside": (
        lambda d: write_model(d, set_value("buffers.0.uri", "/etc/passwd")),
        "outside",
    ),
    "deep_json": (
        lambda d: write_model(
            d, set_value("nodes.0.extras", "X"), replace=('"X"', "[" * 100_000 + "]" * 100_000)
        ),
        "max_json_depth",
    ),
    "latin1_toml": (
        lambda d: write_character(d, 'model = "model.gltf"\nname = "Jos\xe9"\n'.encode("latin-1")),
        "UTF-8",
    ),
    "scales_overflow": (lambda d: write_model(d, _overflowing), "max_coordinate"),
    "missing": (lambda d: d / "nothing.glb", "does not exist"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_the_desk_reports_a_broken_character_and_shows_the_stand_in(
    tmp_path: Path, case: str
) -> None:
    make, needle = BROKEN[case]
    path = make(tmp_path)
    messages: list[str] = []
    character, factory = load_desk_character(path, messages.append)
    assert character is None
    assert isinstance(factory(), PrimitiveFigure)
    assert len(messages) == 1, messages
    assert "stand-in" in messages[0] and needle in messages[0], messages[0]
    assert "\n" not in messages[0]
    assert desk_clips(character, messages.append) == {}


def test_the_desk_loads_the_unbroken_model(tmp_path: Path) -> None:
    messages: list[str] = []
    character, factory = load_desk_character(write_model(tmp_path), messages.append)
    assert character is not None and not messages
    assert not isinstance(factory(), PrimitiveFigure)
    assert set(desk_clips(character, messages.append)) == {"turn"} and not messages


@pytest.mark.gl
@pytest.mark.parametrize("case", ["nan_inverse_bind", "latin1_toml"])
def test_render_draws_the_stand_in_for_a_broken_character(tmp_path: Path, case: str) -> None:
    make, needle = BROKEN[case]
    path = make(tmp_path)
    out = tmp_path / "frame.png"
    done = woz_app(
        "render", "--character", str(path), "--out", str(out), "--size", "96x72", timeout_s=120
    )
    assert "Traceback" not in done.stderr, done.stderr[-3000:]
    lines = done.stderr_lines
    assert done.returncode == 1 and len(lines) == 1, done.stderr
    assert lines[0].startswith("woz-app render: ") and "stand-in" in lines[0]
    assert needle in lines[0]
    assert "stand-in" in done.stdout
    from PIL import Image

    with Image.open(out) as image:
        frame = np.asarray(image.convert("RGB"))
    assert frame.shape == (72, 96, 3) and frame.std() > 5  # the figure on its floor, not blank
