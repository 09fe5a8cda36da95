"""The environment is the locked one: every installed package has a version that uv.lock pins.

``scripts/dev setup`` installs with ``uv sync --locked``; this catches an environment made any
other way (a plain ``pip install -e .``) or a lock file that no longer matches pyproject.toml.
"""

from __future__ import annotations

import importlib.metadata
import re
import tomllib

from tests.paths import REPO_ROOT


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _locked() -> dict[str, set[str]]:
    lock = tomllib.loads((REPO_ROOT / "uv.lock").read_text(encoding="utf-8"))
    versions: dict[str, set[str]] = {}
    for package in lock["package"]:
        if "version" in package:
            versions.setdefault(_normalise(package["name"]), set()).add(package["version"])
    return versions


def test_every_installed_package_is_at_a_locked_version():
    locked = _locked()
    installed = {
        _normalise(dist.metadata["Name"]): dist.version
        for dist in importlib.metadata.distributions()
    }
    unpinned = {name: v for name, v in installed.items() if name not in locked}
    # uv sync installs nothing beyond the lock (pip and setuptools come with a plain venv)
    assert set(unpinned) <= {"pip", "setuptools", "wheel"}, unpinned
    wrong = {
        n: (v, sorted(locked[n]))
        for n, v in installed.items()
        if n in locked and v not in locked[n]
    }
    assert not wrong, f"installed versions that uv.lock does not pin: {wrong}"


def test_the_lock_pins_every_direct_dependency_of_pyproject():
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    wanted = list(project["project"]["dependencies"])
    for extra in project["project"].get("optional-dependencies", {}).values():
        wanted += extra
    locked = _locked()
    names = {_normalise(re.split(r"[<>=!~\[ ;]", spec, maxsplit=1)[0]) for spec in wanted}
    assert names <= set(locked), names - set(locked)
