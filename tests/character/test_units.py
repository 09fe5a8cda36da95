"""Units detection (woz_app.character.units): the factor table, real copies in cm/mm/inches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.character.scaled_models import ADA, rescaled_copy, root_scaled_copy
from woz_app.character.character_file import load_character
from woz_app.character.gltf import load_model
from woz_app.character.summary import summarise
from woz_app.character.units import (
    PLAUSIBLE_M,
    apply_units,
    decide_units,
    humanoid_height,
)
from woz_app.render.framing import heights_of

DATA = ADA.parents[2] / "tests" / "data"


@pytest.mark.parametrize(
    ("height", "override", "scale", "reason", "warns"),
    [
        (1.7, None, 1.0, "metres", False),
        (0.5, None, 1.0, "metres", False),
        (2.5, None, 1.0, "metres", False),
        (170.0, None, 0.01, "centimetres", False),
        (79.0, None, 0.01, "centimetres", False),  # cm wins over inches (2.0 m) where both fit
        (250.0, None, 0.01, "centimetres", False),
        (1700.0, None, 0.001, "millimetres", False),
        (900.0, None, 0.001, "millimetres", False),
        (40.0, None, 0.0254, "inches", False),
        (22.0, None, 0.0254, "inches", False),
        (9.15, None, 1.0, "fits no known unit", True),  # RiggedSimple: 9 m, nothing fits
        (0.1, None, 1.0, "fits no known unit", True),
        (0.4, None, 1.0, "fits no known unit", False),  # small, but not implausibly so
        (3.5, None, 1.0, "fits no known unit", False),
        (0.0, None, 1.0, "could not be measured", False),
        (math.nan, None, 1.0, "could not be measured", False),
        (-2.0, None, 1.0, "could not be measured", False),
        (170.0, 0.02, 0.02, "character.toml", False),  # 3.4 m: large, still under 4 m
        (170.0, 0.05, 0.05, "character.toml", True),  # 8.5 m
        (1.7, 0.1, 0.1, "character.toml", True),  # 0.17 m
        (170.0, 0.0, 0.01, "centimetres", False),  # a non-positive override is ignored
    ],
)
def test_factor_table(height, override, scale, reason, warns):
    units = decide_units(height, "humanoid head height", override)
    assert units.scale == pytest.approx(scale)
    assert reason in units.reason
    assert (units.warning is not None) is warns
    if warns:
        assert "implausibly sized" in units.warning and "scale =" in units.warning
    assert units.as_json() == {"scale": units.scale, "reason": units.reason}


@given(st.floats(min_value=1e-4, max_value=1e5, allow_nan=False))
def test_a_detected_unit_always_gives_a_plausible_height(height):
    units = decide_units(height)
    lo, hi = PLAUSIBLE_M
    if units.scale != 1.0:
        assert lo <= units.height_m <= hi
    if lo <= height <= hi:
        assert units.scale == 1.0


def test_bundled_ada_is_in_metres():
    ada = load_character(ADA.parent)
    assert ada.units is not None and ada.units.scale == 1.0
    assert ada.units.warning is None
    assert not any("implausibly sized" in w for w in ada.warnings)
    assert 1.3 < ada.units.height_m < 1.7


@pytest.mark.parametrize(
    ("metres", "unit", "expected"),
    [
        (1.0, 100.0, 0.01),  # Ada in centimetres (149 units to the head)
        (1.0, 1000.0, 0.001),  # millimetres
        (0.6, 1.0 / 0.0254, 0.0254),  # a 1 m child in inches (35 units; in cm it would be 0.35 m)
        (1.0, 1.0, 1.0),
    ],
)
def test_real_copies_in_other_units_come_out_in_metres(tmp_path, metres, unit, expected):
    ada = load_model(ADA)
    copy = load_model(rescaled_copy(ADA, tmp_path / "copy.glb", metres * unit))
    assert copy.units is not None and copy.units.scale == pytest.approx(expected)
    assert copy.units.height == pytest.approx(ada.units.height * metres * unit, rel=1e-5)
    # every consumer sees metres: framing heights, humanoid joints, inspect bounds
    a, c = heights_of(ada), heights_of(copy)
    for name in ("bottom_y", "top_y", "hips_y", "eye_y", "width_m"):
        assert getattr(c, name) == pytest.approx(metres * getattr(a, name), rel=1e-4, abs=1e-5)
    assert humanoid_height(copy.skeleton) == pytest.approx(metres * ada.units.height, rel=1e-5)
    np.testing.assert_allclose(
        summarise(copy)["bounds"], metres * np.asarray(summarise(ada)["bounds"]), atol=1e-5
    )


def test_root_node_scale_is_detected_too(tmp_path):
    copy = load_model(root_scaled_copy(ADA, tmp_path / "root.glb", 100.0))
    assert copy.units.scale == 0.01 and "centimetres" in copy.units.reason
    assert heights_of(copy).top_y == pytest.approx(heights_of(load_model(ADA)).top_y)


def test_a_model_without_humanoid_is_measured_by_its_skinned_bounds(tmp_path):
    small = load_model(DATA / "gltf" / "MorphPrimitivesTest" / "MorphPrimitivesTest.gltf")
    assert small.units.scale == 1.0 and "skinned rest height" in small.units.reason
    assert small.units.warning in small.warnings  # 0.1 m: the desk shows it
    figure = load_model(DATA / "gltf" / "RiggedFigure.glb")
    assert figure.units.scale == 1.0 and figure.units.warning is None


def _folder(tmp_path, model, extra=""):
    (tmp_path / "character.toml").write_text(f'model = "{model.name}"\n{extra}', encoding="utf-8")
    return tmp_path


def test_character_toml_scale_overrides_the_detection(tmp_path):
    rescaled_copy(ADA, tmp_path / "ada_cm.glb", 100.0)
    character = load_character(_folder(tmp_path, tmp_path / "ada_cm.glb", "scale = 0.005\n"))
    # load_character applies the override after the detection (0.01)
    assert character.units.scale == 0.005 and "character.toml" in character.units.reason
    assert heights_of(character).top_y == pytest.approx(0.5 * 1.705, rel=1e-3)
    assert character.units.warning is None
    before = character.skeleton
    apply_units(character)  # idempotent
    assert character.skeleton is before and character.units.scale == 0.005


def test_an_implausible_override_warns_once(tmp_path):
    rescaled_copy(ADA, tmp_path / "ada_cm.glb", 100.0)
    character = load_character(_folder(tmp_path, tmp_path / "ada_cm.glb", "scale = 0.05\n"))
    apply_units(character)
    apply_units(character)
    sized = [w for w in character.warnings if "implausibly sized" in w]
    assert len(sized) == 1 and "7.4" in sized[0]
    assert character.units.as_json() == {"scale": 0.05, "reason": "scale 0.05 from character.toml"}


def test_override_keeps_the_vrm0_turn_and_facing(tmp_path):
    vrm = DATA / "vrm" / "vrm0" / "custom_normal.vrm"
    (tmp_path / vrm.name).write_bytes(vrm.read_bytes())
    plain = load_model(vrm)
    character = apply_units(load_character(_folder(tmp_path, tmp_path / vrm.name, "scale = 2.0\n")))
    assert character.units.scale == 2.0
    np.testing.assert_allclose(
        character.skeleton.rest_global[:, :3, 3], 2.0 * plain.skeleton.rest_global[:, :3, 3]
    )
    # inspect bounds: the file's orientation, in metres
    np.testing.assert_allclose(
        summarise(character)["bounds"], 2.0 * np.asarray(summarise(plain)["bounds"]), atol=1e-5
    )
