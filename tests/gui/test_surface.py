"""Choosing GL defaults: the renderer probe and the software-GL test."""

from __future__ import annotations

import pytest

from woz_app.gui.surface import is_software_renderer, probe_gl_renderer

pytestmark = [pytest.mark.gui, pytest.mark.gl]


@pytest.mark.parametrize(
    ("info", "software"),
    [
        ("llvmpipe (LLVM 15.0.6, 256 bits)", True),
        ("4.5 (Core Profile) Mesa 22.3.6 / llvmpipe (LLVM 15.0.6, 256 bits)", True),
        ("softpipe", True),
        ("NVIDIA GeForce RTX 3060/PCIe/SSE2", False),
        ("AMD Radeon Pro 5500M OpenGL Engine", False),
        ("", False),
    ],
)
def test_software_renderers_are_recognised(info, software):
    assert is_software_renderer(info) is software


def test_the_probe_names_the_renderer_of_this_display(qapp):
    renderer = probe_gl_renderer()
    assert renderer  # under pytest-xvfb: Mesa's llvmpipe
    assert isinstance(renderer, str)
