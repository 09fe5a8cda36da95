"""``woz-app bench render`` runs and prints its JSON line (a smoke test; no timing checks)."""

from __future__ import annotations

import json

import pytest

from tests.paths import TESTDATA
from woz_app import cli


@pytest.mark.slow
def test_bench_render_without_gl_prints_the_contract_keys(
    capsys: pytest.CaptureFixture[str],
) -> None:
    model = TESTDATA / "gltf" / "RiggedFigure.glb"
    if not model.is_file():
        pytest.fail("test data missing from tests/data")
    args = ["bench", "render", "--json", "--no-gl", "--frames", "3", "--character", str(model)]
    assert cli.main(args) == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {"deform_ms_p99", "upload_ms_p99", "frame_ms_p50", "vertices"} <= set(data)
    assert data["vertices"] == 370
    assert data["deform_ms_p99"] > 0.0
