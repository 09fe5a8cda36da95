"""Where the bundled character is found (``woz_app.character.bundled``), and that the builder
that writes it is an offline tool outside the runtime package."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.paths import REPO_ROOT
from woz_app.character.bundled import REPOSITORY_CHARACTERS, bundled_character_path

# (files to create under characters/, the folder expected back; None: no character)
CASES = [
    pytest.param([], None, id="empty folder"),
    pytest.param(["notes.txt"], None, id="only a file at the top"),
    pytest.param(["ada.glb"], None, id="a model directly in characters/ is not a folder"),
    pytest.param(["empty/"], None, id="an empty sub-folder"),
    pytest.param(["docs/readme.md"], None, id="a sub-folder without a model"),
    pytest.param(["ada/character.toml"], "ada", id="character.toml"),
    pytest.param(["ada/ada.glb"], "ada", id=".glb"),
    pytest.param(["ada/ada.gltf"], "ada", id=".gltf"),
    pytest.param(["ada/ADA.VRM"], "ada", id=".VRM in upper case"),
    pytest.param(["ada/model.fbx"], None, id="a format the loader does not read"),
    pytest.param(["ada/model.glb/"], None, id="a folder named like a model"),
    pytest.param(["ada/character.toml/"], None, id="a folder named character.toml"),
    pytest.param(["b/b.vrm", "a/a.glb"], "a", id="sorted by name"),
    pytest.param(["a/readme.md", "b/b.vrm"], "b", id="skips folders without a model"),
]


def _make(root: Path, entries: list[str]) -> None:
    root.mkdir()
    for entry in entries:
        path = root / entry
        if entry.endswith("/"):
            path.mkdir(parents=True)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(b"")


@pytest.mark.parametrize(("entries", "expected"), CASES)
def test_the_first_character_folder_is_found(
    tmp_path: Path, entries: list[str], expected: str | None
) -> None:
    root = tmp_path / "characters"
    _make(root, entries)
    found = bundled_character_path(root)
    assert found == (None if expected is None else root / expected)


def test_a_missing_characters_folder_gives_none(tmp_path: Path) -> None:
    assert bundled_character_path(tmp_path / "characters") is None
    (tmp_path / "characters").write_bytes(b"")  # a file, not a folder
    assert bundled_character_path(tmp_path / "characters") is None


def test_the_repository_character_is_ada() -> None:
    assert REPOSITORY_CHARACTERS == REPO_ROOT / "characters"
    assert bundled_character_path() == REPO_ROOT / "characters" / "ada"


def test_the_renderer_re_exports_the_same_function() -> None:
    pytest.importorskip("pyrender")
    from woz_app.render import character_mesh

    assert character_mesh.bundled_character_path is bundled_character_path


def test_the_runtime_package_does_not_hold_the_builder() -> None:
    assert not (REPO_ROOT / "woz_app" / "character" / "builder").exists()
    assert (REPO_ROOT / "tools" / "character_builder" / "__main__.py").is_file()


def test_importing_the_runtime_does_not_import_the_builder() -> None:
    code = (
        "import sys, woz_app.cli, woz_app.app, woz_app.character.character_file\n"
        "print(sorted(m for m in sys.modules if m == 'tools' or m.startswith('tools.')))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert result.stdout.strip() == "[]"
