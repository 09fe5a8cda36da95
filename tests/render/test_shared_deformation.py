"""Views of one character share its deformer: a frame's pose is deformed once."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyrender")

from woz_app.motion import Pose
from woz_app.render.character_mesh import CharacterMesh, bundled_character_path


@pytest.fixture(scope="module")
def character():  # type: ignore[no-untyped-def]
    path = bundled_character_path()
    if path is None:
        pytest.fail("no bundled character")
    from woz_app.character.character_file import load_character

    return load_character(path)


def test_a_shared_mesh_reuses_the_deformation_of_the_same_pose(character, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    first = CharacterMesh(character)
    second = CharacterMesh(character, share_with=first)
    assert second.deformer is first.deformer
    calls = []
    original = first.deformer.deform
    monkeypatch.setattr(
        first.deformer, "deform", lambda *a, **k: calls.append(1) or original(*a, **k)
    )
    pose = Pose.from_channels(rotations={"head": [0.0, 0.2588, 0.0, 0.9659]})
    first.update(pose)
    second.update(pose)
    assert len(calls) == 1
    for a, b in zip(first._prims, second._prims, strict=True):
        np.testing.assert_array_equal(a[2], b[2])
    second.update(Pose.from_channels(rotations={"head": [0.0, -0.2588, 0.0, 0.9659]}))
    assert len(calls) == 2
    # only the second view was updated: the head's vertices now differ between the views
    assert any(
        not np.array_equal(a[2], b[2]) for a, b in zip(first._prims, second._prims, strict=True)
    )


def test_the_desk_factory_hands_out_the_validated_mesh_first(character) -> None:  # type: ignore[no-untyped-def]
    from woz_app.app import load_desk_character

    assert character.path is not None
    _, make = load_desk_character(bundled_character_path(), report=print)
    a, b = make(), make()
    assert isinstance(a, CharacterMesh) and isinstance(b, CharacterMesh)
    assert a is not b and b.deformer is a.deformer
