"""MToon: parameters from VRM 1.0 and 0.x files, the toon ramp on screen, a golden image.

Parse tables use the add-on's MToon test models (``tests/data/vrm/addon``): the VRM 1.0 file
and its VRM 0.x twin carry the same materials, so the migrated 0.x values are checked against
the 1.0 ones.  The GL tests render offscreen (EGL) like ``test_character_mesh.py``; the golden
PNG lives in ``tests/render/golden/`` (regenerate with ``WOZ_UPDATE_GOLDEN=1``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from tests.character.glb_json import edited_copy
from tests.paths import TESTDATA
from woz_app.character.character_file import load_character
from woz_app.character.model import Texture
from woz_app.character.mtoon import (
    MToon,
    migrate_shading,
    mtoon_v0,
    mtoon_v1,
    read_mtoon,
    toon_ramp,
)
from woz_app.motion import Pose

GOLDEN = Path(__file__).resolve().parent / "golden"
ADDON = TESTDATA / "vrm" / "addon"


def _load(name: str):
    path = ADDON / name
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    return load_character(path)


def _by_name(character) -> dict[str, Any]:
    return {m.name: m for m in character.materials}


# ------------------------------------------------------------------------------- parsing
# name: shift, toony, gi, shade, rim colour, fresnel, lift, rim mix, outline mode, width,
#       outline colour, outline mix, z-write, queue offset
V1 = {
    "Cutout": (0.125, 0.75, 0.5, (0.0, 0.5, 1.0), (0.25, 0.25, 0.0), 0.0, 20.0, 0.75,
               "none", 0.0, (0.0, 0.0, 0.0), 1.0, False, -8),
    "Opaque": (-0.5, 1.0, 0.125, (1.0, 0.5, 1.0), (0.0, 1.0, 0.0), 2.0, 4.0, 0.25,
               "worldCoordinates", 0.0625, (0.0, 0.0, 0.5), 0.5, False, -9),
    "Transparent": (-0.2, 0.9, 0.75, (0.5, 0.5, 0.5), (0.25, 0.5, 0.5), 1.0, 1.0, 0.0,
                    "screenCoordinates", 0.0, (0.25, 0.5, 0.0), 1.0, False, 8),
    "TransparentWithZWrite": (-1.0, 1.0, 1.0, (1.0, 1.0, 0.0), (0.25, 1.0, 1.0), 0.0625, 0.75,
                              1.0, "screenCoordinates", 0.0125, (0.25, 0.25, 0.0), 0.75, True,
                              9),
}  # fmt: skip
FIELDS = (
    "shading_shift", "shading_toony", "gi_equalization", "shade_color", "rim_color",
    "rim_fresnel_power", "rim_lift", "rim_lighting_mix", "outline_width_mode", "outline_width",
    "outline_color", "outline_lighting_mix", "transparent_with_z_write", "render_queue_offset",
)  # fmt: skip


def _close(a: Any, b: Any, tol: float) -> bool:
    if isinstance(b, str | bool):
        return a == b
    return bool(np.allclose(a, b, atol=tol))


@pytest.mark.parametrize("name", list(V1))
def test_vrm1_mtoon_table(name: str) -> None:
    character = _load("mtoon1_2_20_61_vrm1.vrm")
    mtoon = _by_name(character)[name].mtoon
    assert isinstance(mtoon, MToon) and mtoon.version == "1.0"
    for field, want in zip(FIELDS, V1[name], strict=True):
        assert _close(getattr(mtoon, field), want, 1e-6), (name, field, getattr(mtoon, field))


def test_vrm1_out_of_spec_values_warn_and_clamp() -> None:
    character = _load("mtoon1_2_20_61_vrm1.vrm")
    # the file's rimLightingMixFactor 2.0 is outside the schema's [0, 1]: clamped (table: 1.0)
    assert any("rimLightingMixFactor is outside" in w for w in character.warnings)
    assert not any("parametricRimLiftFactor" in w for w in character.warnings)


def test_vrm1_shade_textures() -> None:
    mats = _by_name(_load("mtoon1_2_20_61_vrm1.vrm"))
    assert mats["Cutout"].mtoon.shade_texture is not None
    assert mats["Opaque"].mtoon.shade_texture is None
    zw = mats["TransparentWithZWrite"]
    assert zw.mtoon.shade_texture is not None
    assert zw.mtoon.shade_texture is not zw.base_color_texture


# The VRM 0.x twin: the same materials as 0.x properties (the 0.x colours are stored with a
# 2.2 gamma by the add-on; the loader uses the sRGB curve, hence the 0.01 on colours).
V0_DIFFERS = {"rim_lighting_mix", "outline_lighting_mix", "render_queue_offset"}
"""Fields the add-on's two files do not set to matching values (not a migration)."""


@pytest.mark.parametrize("name", list(V1))
def test_vrm0_mtoon_migrates_to_the_vrm1_values(name: str) -> None:
    v0 = _by_name(_load("mtoon1_2_20_61_vrm0.vrm"))[name].mtoon
    v1 = _by_name(_load("mtoon1_2_20_61_vrm1.vrm"))[name].mtoon
    assert v0 is not None and v0.version == "0.x"
    for field in FIELDS:
        if field in V0_DIFFERS:
            continue
        tol = 0.01 if field.endswith("color") else 1e-6
        assert _close(getattr(v0, field), getattr(v1, field), tol), (name, field)


def test_material_vrm_only_the_mtoon_shader_gets_mtoon() -> None:
    mats = _load("material.vrm").materials
    with_mtoon = [m.name for m in mats if m.mtoon is not None]
    assert with_mtoon == ["MToonUnversioned"]  # UnlitTransparentZWrite, GLTF shaders: none
    m = mats[0].mtoon
    assert m is not None
    # 0.x shift 0, toony 0.5: ramp from 0 to 0.5 → 1.0 toony 0.75, shift -0.25
    assert (m.shading_shift, m.shading_toony) == pytest.approx((-0.25, 0.75))
    assert m.gi_equalization == pytest.approx(0.5)
    assert m.shade_color == pytest.approx((1.0, 1.0, 1.0))
    assert m.outline_width_mode == "none"


@pytest.mark.parametrize(
    ("shift0", "toony0", "shift1", "toony1"),
    [
        (0.5, 1.0, -0.5, 1.0),
        (-0.375, 7 / 11, 0.125, 0.75),
        (0.1, 7 / 9, -0.2, 0.9),
        (1.0, 0.9, -1.0, 1.0),
        (0.0, 0.0, -0.5, 0.5),
        (-1.0, 0.0, 0.0, 0.0),
    ],
)
def test_migrate_shading_table(shift0, toony0, shift1, toony1) -> None:
    assert migrate_shading(shift0, toony0) == pytest.approx((shift1, toony1))


@given(
    st.floats(-1.0, 1.0),
    st.floats(0.0, 1.0),
    st.floats(-1.0, 1.0),
)
def test_migrated_ramp_equals_the_vrm0_ramp(shift0: float, toony0: float, nl: float) -> None:
    shift1, toony1 = migrate_shading(shift0, toony0)
    lo, hi = shift0, 1.0 + (shift0 - 1.0) * toony0  # 0.x: shaded at _ShadeShift, lit at hi
    if hi - lo < 1e-3:
        return  # a step: both are the same step up to where exactly the edge falls
    v0 = min(max((nl - lo) / (hi - lo), 0.0), 1.0)
    assert toon_ramp(nl, shift1, toony1) == pytest.approx(v0, abs=1e-6)


def _no_textures(ref: Any, where: str) -> Texture | None:
    return None


HOSTILE = [
    ({"shadeColorFactor": [2.0, -1.0, 0.5]}, "shade_color", (1.0, 0.0, 0.5), "outside [0, 1]"),
    ({"shadeColorFactor": [1.0, "x", 0.5]}, "shade_color", (1.0, 1.0, 1.0), "not a colour"),
    ({"shadeColorFactor": [1.0]}, "shade_color", (1.0, 1.0, 1.0), "not a colour"),
    ({"shadingToonyFactor": "0.5"}, "shading_toony", 0.9, "not a finite number"),
    ({"shadingToonyFactor": True}, "shading_toony", 0.9, "not a finite number"),
    ({"shadingToonyFactor": 1e308}, "shading_toony", 1.0, "outside"),
    ({"shadingShiftFactor": -7}, "shading_shift", -1.0, "outside"),
    ({"outlineWidthFactor": -0.1}, "outline_width", 0.0, "outside"),
    ({"outlineWidthMode": "thick"}, "outline_width_mode", "none", "outlineWidthMode"),
    ({"outlineWidthMode": ["none"]}, "outline_width_mode", "none", "outlineWidthMode"),
    ({"transparentWithZWrite": "yes"}, "transparent_with_z_write", False, "not a boolean"),
    ({"renderQueueOffsetNumber": 50}, "render_queue_offset", 9, "outside"),
    ({"parametricRimFresnelPowerFactor": None}, "rim_fresnel_power", 1.0, None),
]


@pytest.mark.parametrize(("ext", "field", "want", "warning"), HOSTILE)
def test_hostile_vrm1_values_warn_not_fail(ext, field, want, warning) -> None:
    warnings: list[str] = []
    mtoon = mtoon_v1({"specVersion": "1.0", **ext}, "m", _no_textures, warnings)
    assert getattr(mtoon, field) == (pytest.approx(want) if isinstance(want, float) else want)
    if warning is None:
        assert warnings == []
    else:
        assert len(warnings) == 1 and warning in warnings[0] and warnings[0].startswith("m.")
        assert "yes" not in warnings[0] and "thick" not in warnings[0]  # never the value text


def test_hostile_vrm0_properties_warn_not_fail() -> None:
    warnings: list[str] = []
    props = {
        "shader": "VRM/MToon",
        "floatProperties": {"_ShadeToony": "a", "_OutlineWidthMode": 7, "_BlendMode": -3},
        "vectorProperties": {"_ShadeColor": {"r": 1}, "_RimColor": [0.5, 0.5, 0.5, 1.0]},
        "textureProperties": [],
    }
    mtoon = mtoon_v0(props, "m", _no_textures, warnings)
    assert mtoon.outline_width_mode == "screenCoordinates"  # 7 clamped to 2
    assert mtoon.rim_color == pytest.approx((0.214, 0.214, 0.214), abs=1e-3)  # sRGB 0.5
    assert len(warnings) == 4
    # not an object, or not a MToon shader: no MToon, no failure
    w: list[str] = []
    assert read_mtoon({"extensions": {"VRMC_materials_mtoon": 5}}, 0, {}, _no_textures, w) is None
    assert len(w) == 1 and "not an object" in w[0]
    assert read_mtoon({}, 0, {"VRM": {"materialProperties": "x"}}, _no_textures, []) is None
    shaders = {"VRM": {"materialProperties": [{"shader": "VRM/UnlitTexture"}]}}
    assert read_mtoon({}, 0, shaders, _no_textures, []) is None


def test_hostile_file_loads_with_warnings(tmp_path: Path) -> None:
    def edit(doc: dict[str, Any]) -> None:
        ext = doc["materials"][1]["extensions"]["VRMC_materials_mtoon"]
        ext.update(shadeColorFactor=[9, 9, 9], shadingToonyFactor="x", outlineWidthMode=3)
        doc["materials"][2]["extensions"]["VRMC_materials_mtoon"] = [1, 2]

    path = edited_copy(ADDON / "mtoon1_2_20_61_vrm1.vrm", tmp_path / "bad.vrm", edit)
    character = load_character(path)
    mats = _by_name(character)
    assert mats["Opaque"].mtoon.shade_color == (1.0, 1.0, 1.0)
    assert mats["Opaque"].mtoon.shading_toony == 0.9
    assert mats["Transparent"].mtoon is None
    assert sum("materials[" in w for w in character.warnings) >= 4


@pytest.mark.parametrize(
    ("nl", "shift", "toony", "want"),
    [
        (0.0, 0.0, 0.0, 0.5),
        (1.0, 0.0, 0.0, 1.0),
        (-1.0, 0.0, 0.0, 0.0),
        (0.01, 0.0, 1.0, 1.0),
        (-0.01, 0.0, 1.0, 0.0),
        (0.2, -0.5, 1.0, 0.0),
        (0.0, 0.0, 0.5, 0.5),
        (0.25, 0.0, 0.5, 0.75),
        (0.6, 0.0, 0.5, 1.0),
    ],
)
def test_toon_ramp_table(nl, shift, toony, want) -> None:
    assert toon_ramp(nl, shift, toony) == pytest.approx(want)


# ------------------------------------------------------------------------------- rendering
@pytest.fixture(scope="module")
def gl():
    from woz_app.render import ensure_gl_platform

    ensure_gl_platform()
    from woz_app.render import offscreen

    with offscreen.OffscreenRenderer(128, 96, shadows=False) as renderer:
        yield renderer


def _raw(renderer, scene) -> np.ndarray:
    """Draw a bare pyrender scene with the fixture's context (one EGL context per module:
    deleting a second pyrender renderer would end the display under the first)."""
    from woz_app.render.toon import install_toon

    install_toon(renderer._renderer._renderer)
    color, _ = renderer._renderer.render(scene, flags=0)
    return np.asarray(color)[..., :3]


def _sphere_image(renderer, mtoon: MToon, base=(1.0, 1.0, 1.0, 1.0)) -> np.ndarray:
    """A unit sphere seen from +Z, lit by one directional light from +X (radiance 1, no
    ambient), drawn with the toon program; returns RGB (orthographic, x in ±1.1)."""
    import pyrender
    import trimesh

    from woz_app.render.toon import ToonMaterial

    material = ToonMaterial(mtoon, baseColorFactor=base, metallicFactor=0.0, roughnessFactor=1.0)
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    mesh = pyrender.Mesh.from_trimesh(sphere, material=material, smooth=True)
    scene = pyrender.Scene(bg_color=(0.0, 0.0, 0.0, 1.0), ambient_light=(0.0, 0.0, 0.0))
    scene.add(mesh)
    light = pyrender.DirectionalLight(color=np.ones(3), intensity=math.pi)  # radiance 1
    pose = np.eye(4)
    pose[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # -Z (light direction) → -X
    scene.add(light, pose=pose)
    cam = np.eye(4)
    cam[2, 3] = 3.0
    scene.add(pyrender.OrthographicCamera(xmag=1.1, ymag=1.1), pose=cam)
    return _raw(renderer, scene)


def _equator(image: np.ndarray, inner: float = 0.9) -> np.ndarray:
    """The middle row's pixels inside the sphere (|x| < ``inner`` of its radius on screen),
    left to right; the sphere's extent is measured from the background (black)."""
    row = image[image.shape[0] // 2].astype(int)
    inside = np.flatnonzero(row.max(axis=1) > 0)
    lo, hi = inside[0], inside[-1] + 1
    centre, radius = (lo + hi) / 2, (hi - lo) / 2
    xs = (np.arange(len(row)) + 0.5 - centre) / radius
    return row[np.abs(xs) < inner]


BLUE_SHADE = {"shade_color": (0.0, 0.0, 1.0), "shading_shift": 0.0, "rim_color": (0.0, 0.0, 0.0)}


@pytest.mark.gl
def test_toony_one_gives_two_flat_levels_with_the_shade_colour_in_shadow(gl) -> None:
    row = _equator(_sphere_image(gl, MToon(shading_toony=1.0, **BLUE_SHADE)))
    levels = {tuple(p) for p in row}
    assert len(levels) <= 4  # shade, lit and at most a couple of edge pixels
    left, right = row[: len(row) // 3], row[-len(row) // 3 :]
    assert np.all(np.abs(left - (0, 0, 255)) <= 2)  # shadowed half: the shade colour
    assert np.all(np.abs(right - (255, 255, 255)) <= 2)  # lit half: the base colour


@pytest.mark.gl
def test_toony_zero_gives_a_smooth_gradient(gl) -> None:
    row = _equator(_sphere_image(gl, MToon(shading_toony=0.0, **BLUE_SHADE)))
    red = row[:, 0]
    assert len(set(red.tolist())) > 30  # many levels
    assert np.all(np.diff(red) >= 0)  # monotonic towards the light
    assert np.max(np.diff(red)) <= 16  # no step
    assert row[0, 2] >= 250 and row[0, 0] < 100  # still blue-ish (shade) far from the light


@pytest.mark.gl
def test_shading_shift_moves_the_boundary(gl) -> None:
    def lit_share(shift: float) -> float:
        mtoon = MToon(shading_toony=1.0, **{**BLUE_SHADE, "shading_shift": shift})
        row = _equator(_sphere_image(gl, mtoon))
        return float(np.mean(row[:, 0] > 128))

    # lit where x + shift > 0 on the equator (N·L = x): share ≈ (0.9 + shift) / 1.8
    for shift, share in ((0.0, 0.5), (0.45, 0.75), (-0.45, 0.25)):
        assert lit_share(shift) == pytest.approx(share, abs=0.04)


@pytest.mark.gl
def test_rim_brightens_the_silhouette(gl) -> None:
    dark = dict(BLUE_SHADE, shade_color=(0.0, 0.0, 0.0))
    plain = _sphere_image(gl, MToon(shading_toony=1.0, **dark), base=(0.0, 0.0, 0.0, 1.0))
    rim = MToon(shading_toony=1.0, **{**dark, "rim_color": (1.0, 0.0, 0.0)}, rim_fresnel_power=4)
    image = _sphere_image(gl, rim, base=(0.0, 0.0, 0.0, 1.0))
    row = _equator(image, inner=0.98)[:, 0]
    assert plain.max() == 0
    assert row[0] > 200 and row[len(row) // 2] < 10  # red at the edge, dark facing the viewer


def _render_vrm(renderer, path: Path, yaw: float = 30.0, outlines: bool = False) -> np.ndarray:
    from woz_app.render import character_mesh, orbit, scene

    drawable = character_mesh.CharacterMesh(load_character(path), outlines=outlines)
    cam = orbit.OrbitCamera(target=(0.0, 1.7, 0.0), distance_m=5.5, yaw_deg=yaw, pitch_deg=10.0)
    s = scene.CharacterScene(drawable, cam, floor=False)
    s.update(Pose.neutral())
    return renderer.render(s)


def _compare(image: np.ndarray, name: str) -> None:
    path = GOLDEN / name
    if os.environ.get("WOZ_UPDATE_GOLDEN") == "1" or not path.is_file():
        GOLDEN.mkdir(parents=True, exist_ok=True)
        Image.fromarray(image).save(path)
        if os.environ.get("WOZ_UPDATE_GOLDEN") != "1":
            pytest.fail(f"golden image {name} was missing and has been written; check it")
    golden = np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)
    diff = np.abs(golden - image.astype(np.int16))
    assert diff.mean() < 3.0, f"{name}: mean difference {diff.mean():.2f}"
    assert np.mean(diff.max(axis=2) > 48) < 0.01, f"{name}: too many differing pixels"


def _dark_shade(doc: dict[str, Any]) -> None:
    """custom_normal.vrm's MToon with a dark blue shade, a hard ramp and a red rim."""
    props = doc["extensions"]["VRM"]["materialProperties"][0]
    props["vectorProperties"]["_ShadeColor"] = [0.2, 0.25, 0.6, 1.0]
    props["vectorProperties"]["_RimColor"] = [0.8, 0.1, 0.1, 1.0]
    props["floatProperties"].update(_ShadeToony=0.95, _ShadeShift=0.0, _RimFresnelPower=3.0)


@pytest.mark.gl
def test_golden_mtoon_vrm(gl, tmp_path: Path) -> None:
    path = edited_copy(TESTDATA / "vrm/vrm0/custom_normal.vrm", tmp_path / "toon.vrm", _dark_shade)
    image = _render_vrm(gl, path, yaw=90.0)
    _compare(image, "mtoon_custom_normal.png")
    # the ramp is visible: the dark blue shade and the near-white lit side are both there
    fg = image[np.any(image != image[0, 0], axis=2)].astype(int)
    shade = np.mean((fg[:, 2] > fg[:, 0] + 30) & (fg[:, 0] < 200))
    lit = np.mean(fg.min(axis=1) > 230)
    assert shade > 0.05 and lit > 0.2, (shade, lit)


@pytest.mark.gl
def test_outline_hull_draws_the_outline_colour(gl, tmp_path: Path) -> None:
    def outline(doc: dict[str, Any]) -> None:
        props = doc["extensions"]["VRM"]["materialProperties"][0]
        props["vectorProperties"]["_OutlineColor"] = [0.0, 1.0, 0.0, 1.0]
        props["floatProperties"].update(_OutlineWidthMode=1, _OutlineWidth=4.0)

    src = TESTDATA / "vrm/vrm0/custom_normal.vrm"
    outlined = edited_copy(src, tmp_path / "outline.vrm", outline)
    plain = _render_vrm(gl, src, outlines=True)
    off = _render_vrm(gl, outlined)  # outlines are opt-in
    lined = _render_vrm(gl, outlined, outlines=True)
    assert np.array_equal(off, plain)  # the files differ only in their outline settings
    green = (lined[..., 1] > 150) & (lined[..., 0] < 60) & (lined[..., 2] < 60)
    for image in (plain, off):
        assert not np.any((image[..., 1] > 150) & (image[..., 0] < 60) & (image[..., 2] < 60))
    assert 30 < np.count_nonzero(green) < 0.2 * green.size


@pytest.mark.gl
def test_non_mtoon_materials_render_as_before(gl) -> None:
    """The toon hook leaves every other material to pyrender: same pixels as a bare
    pyrender renderer, and PBR materials on the primitives."""
    import pyrender

    from woz_app.render import character_mesh, orbit, scene
    from woz_app.render.toon import ToonMaterial

    for rel in ("gltf/RiggedFigure.glb", "vrm/addon/material.vrm"):
        drawable = character_mesh.CharacterMesh(load_character(TESTDATA / rel))
        cam = orbit.OrbitCamera(target=(0.0, 0.8, 0.0), distance_m=5.0, yaw_deg=20.0)
        s = scene.CharacterScene(drawable, cam, floor=True)
        s.update(Pose.neutral())
        prims = [p for node in drawable.nodes for p in node.mesh.primitives]
        toon = [p for p in prims if isinstance(p.material, ToonMaterial)]
        if rel.endswith("material.vrm"):  # one MToon group, the 7 others PBR as before
            assert [p.material.name for p in toon] == ["MToonUnversioned"]
            others = [p.material for p in prims if p not in toon]
            assert len(others) == 7
            assert all(type(m) is pyrender.MetallicRoughnessMaterial for m in others)
            continue
        assert toon == []
        ours = _raw(gl, s.scene)
        inner = gl._renderer._renderer
        hooked = inner._get_primitive_program
        del inner._get_primitive_program  # pyrender's own method again
        try:
            theirs = np.asarray(gl._renderer.render(s.scene, flags=0)[0])[..., :3]
        finally:
            inner._get_primitive_program = hooked
        assert np.array_equal(ours, theirs)


@pytest.mark.gl
def test_toon_program_with_shadow_maps(gl, tmp_path: Path) -> None:
    """The shadow-map variant of the toon program compiles and still shows the ramp."""
    from pyrender.constants import RenderFlags

    path = edited_copy(TESTDATA / "vrm/vrm0/custom_normal.vrm", tmp_path / "toon.vrm", _dark_shade)
    flags = gl._flags
    gl._flags = RenderFlags.SHADOWS_DIRECTIONAL
    try:
        image = _render_vrm(gl, path, yaw=90.0)
    finally:
        gl._flags = flags
    fg = image[np.any(image != image[0, 0], axis=2)].astype(int)
    assert np.mean((fg[:, 2] > fg[:, 0] + 30) & (fg[:, 0] < 200)) > 0.05
    assert np.mean(fg.min(axis=1) > 230) > 0.1


def test_the_desk_renderer_has_the_toon_program() -> None:
    from woz_app.render import ensure_gl_platform

    ensure_gl_platform()
    from woz_app.render.framebuffer import FramebufferRenderer

    renderer = FramebufferRenderer(8, 8)  # no GL call until it draws
    assert getattr(renderer, "_woz_toon_cache", None) is not None
