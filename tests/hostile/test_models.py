"""Hostile model and character files: a clear one-line error or a clean load, bounded.

Every case builds its file in ``tmp_path``.  The cases that would exhaust memory or time before
issue 9 (a buffer of ``/dev/zero``, an accessor of 10¹² elements, a 200 000-node skeleton,
resampling a day of animation, nesting 100 000 deep) run ``woz-app`` in a child process capped
by :mod:`tests.hostile.bounded` (``RLIMIT_AS`` and a timeout), so a regression fails the test
instead of taking the machine down.  The others run ``woz-app inspect``/``render`` in this
process and check the same things: exit status 1, exactly one line on stderr naming the file
and the place, no traceback (or exit 0 for a clean load, with ``--json`` output that is valid
strict JSON).
"""

from __future__ import annotations

import json
import struct
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.hostile.bounded import assert_clean_error, run_bounded, run_python, woz_app
from tests.hostile.model_files import (
    F32,
    default_arrays,
    set_value,
    write_character,
    write_model,
)
from woz_app import cli


def inspect(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, list[str], str]:
    """Run ``woz-app inspect ARGS`` in this process: status, stderr lines, stdout."""
    status = cli.main(["inspect", *args])
    out, err = capsys.readouterr()
    return status, [line for line in err.splitlines() if line.strip()], out


def strict_json(text: str) -> Any:
    """Parse JSON refusing NaN/Infinity (what other programs accept)."""

    def refuse(name: str) -> Any:
        raise ValueError(f"invalid JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def assert_one_line(status: int, lines: list[str], *needles: str) -> str:
    __tracebackhide__ = True
    assert status == 1, lines
    assert len(lines) == 1, lines
    for needle in needles:
        assert needle.lower() in lines[0].lower(), (needle, lines[0])
    return lines[0]


# ---------------------------------------------------------------------- bounded cases


def _bombs(folder: Path) -> dict[str, tuple[Path, dict[str, str], tuple[str, ...]]]:
    """Files that asked for terabytes or read devices: name → (path, env, needles)."""

    def model(name: str, change: Callable[[dict[str, Any]], object], **kw: Any) -> Path:
        return write_model(folder, change, name=f"{name}.gltf", **kw)

    def zeros(count: int, type_: str) -> dict[str, Any]:
        return {"componentType": F32, "count": count, "type": type_}

    def add_primitive(doc: dict[str, Any]) -> None:
        doc["accessors"].append(zeros(10**12, "VEC3"))
        doc["meshes"][0]["primitives"].append({"attributes": {"POSITION": 6}})

    def sparse(doc: dict[str, Any]) -> None:
        doc["accessors"][0]["sparse"] = {
            "count": 10**10,
            "indices": {"bufferView": 0, "componentType": 5125},
            "values": {"bufferView": 0},
        }

    n = 50_000
    many = {
        "POSITION": np.random.default_rng(1).random((n, 3), dtype=np.float32),
        "JOINTS_0": np.zeros((n, 4), np.uint8),
        "WEIGHTS_0": np.tile(np.array([1, 0, 0, 0], np.float32), (n, 1)),
    }

    def shared_targets(doc: dict[str, Any]) -> None:
        doc["meshes"][0]["primitives"][0]["targets"] = [{"POSITION": 0}] * 20_000

    (folder / "zero.bin").symlink_to("/dev/zero")
    outside = {"WOZ_APP_LIMITS": "allow_outside_files=1"}
    return {
        "dev_zero": (model("dev_zero", set_value("buffers.0.uri", "/dev/zero")), {}, ("outside",)),
        "dev_zero_allowed": (
            folder / "dev_zero.gltf",
            outside,
            ("buffers[0]", "/dev/zero", "not a regular file"),
        ),
        "dev_zero_link": (
            model("dev_zero_link", set_value("buffers.0.uri", "zero.bin")),
            {},
            ("buffers[0]", "outside"),
        ),
        "trillion_vertices": (
            model("trillion_vertices", add_primitive),
            {},
            ("primitives[1]", "max_vertices"),
        ),
        "trillion_matrices": (
            model("trillion_matrices", set_value("accessors.3", zeros(10**12, "MAT4"))),
            {},
            ("accessors[3]", "inverseBindMatrices", "max_array_mb"),
        ),
        "trillion_keys": (
            model("trillion_keys", set_value("accessors.4", zeros(10**12, "SCALAR"))),
            {},
            ("max_clip_keys",),
        ),
        "huge_output": (
            model("huge_output", set_value("accessors.5", zeros(2 * 10**11, "VEC4"))),
            {},
            ("accessors[5]", "max_array_mb"),
        ),
        "petabyte_buffer": (
            model("petabyte_buffer", set_value("buffers.0.byteLength", 10**15)),
            {},
            ("buffers[0].byteLength", "max_model_mb"),
        ),
        "sparse_count": (model("sparse_count", sparse), {}, ("sparse.count",)),
        "shared_targets": (
            model("shared_targets", shared_targets, arrays=many),
            {},
            ("max_model_arrays_mb",),
        ),
    }


_BATCH = """
import json, os, sys
from woz_app.character.character_file import load_character
from woz_app.character.summary import summarise
from woz_app.errors import WozError
from woz_app.limits import Limits, use_limits
for name, (path, env) in json.loads(sys.argv[1]).items():
    try:
        with use_limits(Limits.from_text(env.get("WOZ_APP_LIMITS", ""))):
            summarise(load_character(path))
        outcome = ["loaded", ""]
    except WozError as exc:
        outcome = [type(exc).__name__, str(exc)]
    print(json.dumps({name: outcome}), flush=True)
"""


@pytest.fixture(scope="module")
def bomb_outcomes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Load every bomb in one child capped at 1.5 GiB and 120 s: name → (type, message)."""
    folder = tmp_path_factory.mktemp("bombs")
    cases = _bombs(folder)
    arg = json.dumps({k: (str(p), env) for k, (p, env, _) in cases.items()})
    done = run_bounded([sys.executable, "-c", _BATCH, arg], memory_mb=1536, timeout_s=120)
    assert "Traceback" not in done.stderr, done.stderr[-3000:]
    outcomes: dict[str, Any] = {}
    for line in done.stdout.splitlines():
        outcomes.update(json.loads(line))
    return {name: (outcomes.get(name), needles) for name, (_, _, needles) in cases.items()}


@pytest.mark.parametrize(
    "name",
    [
        "dev_zero",
        "dev_zero_allowed",
        "dev_zero_link",
        "trillion_vertices",
        "trillion_matrices",
        "trillion_keys",
        "huge_output",
        "petabyte_buffer",
        "sparse_count",
        "shared_targets",
    ],
)
def test_files_asking_for_terabytes_or_devices_fail_cleanly_within_1_5_gib(
    bomb_outcomes: dict[str, Any], name: str
) -> None:
    outcome, needles = bomb_outcomes[name]
    assert outcome is not None, f"{name}: the child died before reporting (memory? time?)"
    kind, message = outcome
    assert kind in (
        "InputLimitError",
        "OutsideFolderError",
        "CharacterFileError",
        "CharacterError",
    ), outcome
    assert "\n" not in message
    for needle in needles:
        assert needle in message, (needle, message)


def test_a_buffer_of_dev_zero_is_one_line_from_the_command(tmp_path: Path) -> None:
    model = write_model(tmp_path, set_value("buffers.0.uri", "/dev/zero"))
    done = woz_app("inspect", str(model), "--json", env={"WOZ_APP_LIMITS": "allow_outside_files=1"})
    assert_clean_error(done, "woz-app inspect", "model.gltf", "buffers[0]", "regular file")


def _chain(n: int) -> dict[str, Any]:
    names = ["Hips", "Spine", "Chest", "Neck", "Head"]
    nodes: list[dict[str, Any]] = [
        {"name": names[i] if i < len(names) else f"joint_{i}", "translation": [0, 0.001, 0]}
        for i in range(n)
    ]
    for i in range(n - 1):
        nodes[i]["children"] = [i + 1]
    return {
        "asset": {"version": "2.0"},
        "nodes": nodes,
        "scenes": [{"nodes": [0]}],
        "skins": [{"joints": list(range(n))}],
    }


@pytest.mark.slow
def test_deep_skeletons_load_in_linear_time_and_the_node_limit_refuses_200k(
    tmp_path: Path,
) -> None:
    """Humanoid guessing was quadratic (a 20 000-node chain took 66 s; now about 2 s)."""
    chain = tmp_path / "chain50k.gltf"
    chain.write_text(json.dumps(_chain(50_000)))
    done = woz_app("inspect", str(chain), "--json", timeout_s=90)
    assert done.returncode == 0, done.stderr
    data = strict_json(done.stdout)
    assert len(data["joints"]) == 50_000 and data["humanoid"]["hips"] == "Hips"
    big = tmp_path / "chain200k.gltf"
    big.write_text(json.dumps(_chain(200_000)))
    assert_clean_error(woz_app("inspect", str(big), timeout_s=60), "'nodes'", "max_nodes")


@pytest.mark.slow
def test_resampling_a_day_of_animation_is_refused(tmp_path: Path) -> None:
    """A CUBICSPLINE clip of two keys a day apart would resample to millions of keys."""

    def change(doc: dict[str, Any]) -> None:
        doc["nodes"][0]["name"] = "Hips"
        doc["animations"][0]["samplers"][0]["interpolation"] = "CUBICSPLINE"

    arrays = {
        "TIMES": np.array([[0.0], [86_000.0]], np.float32),
        "ROTATIONS": np.array([[0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]] * 2, np.float32),
    }
    model = write_model(tmp_path, change, arrays=arrays)
    code = (
        "from woz_app.character.clip_files import load_clip\n"
        "from woz_app.errors import InputLimitError\n"
        "import sys\n"
        "try:\n"
        f"    load_clip({str(model) + '#turn'!r}, joints='all')\n"
        "except InputLimitError as exc:\n"
        "    print(exc, file=sys.stderr); sys.exit(1)\n"
    )
    assert_clean_error(run_python(code, memory_mb=1536, timeout_s=60), "max_clip_keys")


@pytest.mark.parametrize("where", ["extras", "clip", "toml-array", "toml-table"])
def test_deep_nesting_is_a_depth_error_not_a_recursion_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str
) -> None:
    depth = 100_000
    if where == "extras":
        target = write_model(
            tmp_path,
            set_value("nodes.0.extras", "DEEP"),
            replace=('"DEEP"', "[" * depth + "]" * depth),
        )
        needle = "max_json_depth"
    elif where == "clip":
        write_character(tmp_path, 'model = "model.gltf"\n[clips]\nx = "x.clip.json"\n')
        (tmp_path / "x.clip.json").write_text(
            '{"format": "woz-clip", "version": 1, "joints": ' + "[" * depth + "]" * depth + "}"
        )
        target, needle = tmp_path, "max_json_depth"
    elif where == "toml-array":
        write_character(tmp_path, 'model = "model.gltf"\nname = ' + "[" * depth + "]" * depth)
        target, needle = tmp_path, "max_toml_depth"
    else:
        keys = ".".join(["a"] * 2000)
        write_character(tmp_path, f'model = "model.gltf"\n[visemes.{keys}]\nb = 1\n')
        target, needle = tmp_path, "max_toml_depth"
    status, lines, _ = inspect(capsys, str(target), "--json")
    assert_one_line(status, lines, needle)


# ---------------------------------------------------------------------- files outside the folder


@pytest.mark.parametrize(
    ("field", "uri"),
    [
        ("buffers.0.uri", "/etc/passwd"),
        ("buffers.0.uri", "../../../../../../etc/passwd"),
        ("buffers.0.uri", "%2Fetc%2Fpasswd"),
    ],
)
def test_buffer_uris_outside_the_model_folder_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], field: str, uri: str
) -> None:
    model = write_model(tmp_path, set_value(field, uri))
    status, lines, out = inspect(capsys, str(model), "--json")
    line = assert_one_line(status, lines, "model.gltf", "buffers[0].uri", "outside")
    assert out == "" and "root:" not in line  # nothing of the file comes back


def test_an_image_uri_outside_the_folder_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def change(doc: dict[str, Any]) -> None:
        doc["images"] = [{"uri": "/etc/shadow"}]
        doc["textures"] = [{"source": 0}]
        doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        doc["meshes"][0]["primitives"][0]["material"] = 0

    status, lines, _ = inspect(capsys, str(write_model(tmp_path, change)))
    assert_one_line(status, lines, "images[0].uri", "outside")


def test_a_missing_image_is_only_a_warning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def change(doc: dict[str, Any]) -> None:
        doc["images"] = [{"uri": "missing.png"}]
        doc["textures"] = [{"source": 0}]
        doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]

    status, lines, out = inspect(capsys, str(write_model(tmp_path, change)), "--json")
    assert status == 0 and strict_json(out)["vertices"] == 3
    assert len(lines) == 1 and "warning" in lines[0] and "missing.png" in lines[0]


@pytest.mark.parametrize(
    ("toml", "needle"),
    [
        ('model = "/etc/passwd"\n', "model"),
        ('model = "../elsewhere/model.gltf"\n', "model"),
        ('model = "model.gltf"\nbehaviour = "/etc/passwd"\n', "behaviour"),
        ('model = "model.gltf"\n[clips]\nx = "../../x.clip.json"\n', "clips.x"),
        ('model = "model.gltf"\n[clips]\nx = "/etc/model.glb#wave"\n', "clips.x"),
    ],
)
def test_character_toml_paths_stay_in_the_character_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], toml: str, needle: str
) -> None:
    folder = tmp_path / "ada"
    folder.mkdir()
    write_character(folder, toml)
    status, lines, _ = inspect(capsys, str(folder), "--json")
    assert_one_line(status, lines, "character.toml", needle, "outside")


def test_a_symlink_out_of_the_character_folder_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    outside = write_model(tmp_path)
    folder = tmp_path / "ada"
    folder.mkdir()
    (folder / "model.gltf").symlink_to(outside)
    write_character(folder, 'model = "model.gltf"\n', model=False)
    status, lines, _ = inspect(capsys, str(folder))
    assert_one_line(status, lines, "model", "outside")
    monkeypatch.setenv("WOZ_APP_LIMITS", "allow_outside_files=1")
    status, lines, out = inspect(capsys, str(folder), "--json")
    assert status == 0 and strict_json(out)["vertices"] == 3


# ---------------------------------------------------------------------- numbers


def _nan(name: str, row: int = 0) -> dict[str, np.ndarray]:
    arr = default_arrays()[name].copy()
    arr[row, 0] = np.nan
    return {name: arr}


@pytest.mark.parametrize(
    ("arrays", "needles"),
    [
        (_nan("POSITION"), ["accessors[0]", "POSITION", "meshes[0].primitives[0]", "non-finite"]),
        (_nan("WEIGHTS_0"), ["accessors[2]", "WEIGHTS_0", "non-finite"]),
        (_nan("IBM"), ["accessors[3]", "skins[0].inverseBindMatrices", "non-finite"]),
        (_nan("TIMES", 1), ["accessors[4]", "animations[0].channels[0] input", "non-finite"]),
        (_nan("ROTATIONS"), ["accessors[5]", "output", "non-finite"]),
        (
            {"POSITION": np.full((3, 3), 1e30, np.float32)},
            ["accessors[0]", "POSITION", "1e+30", "max_coordinate"],
        ),
        ({"TIMES": np.array([[0.0], [1e9]], np.float32)}, ["input", "1e+09", "max_duration_s"]),
        (
            {"ROTATIONS": np.zeros((2, 4), np.float32)},
            ["animations[0].channels[0] output", "not a unit quaternion", "length 0"],
        ),
    ],
)
def test_non_finite_and_absurd_accessor_values_are_errors_naming_the_place(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], arrays: dict[str, Any], needles: list[str]
) -> None:
    status, lines, _ = inspect(capsys, str(write_model(tmp_path, arrays=arrays)), "--json")
    assert_one_line(status, lines, "model.gltf", *needles)


@pytest.mark.parametrize(
    ("change", "replace", "needles"),
    [
        (
            set_value("nodes.0.translation", [0, "NUM", 0]),
            ('"NUM"', "1e400"),
            ["nodes[0].translation[1]", "non-finite"],
        ),
        (
            set_value("nodes.0.translation", [0, 1e308, 0]),
            None,
            ["nodes[0].translation[1]", "max_coordinate"],
        ),
        (
            set_value("nodes.0.rotation", [0, 0, 0, 0]),
            None,
            ["nodes[0].rotation", "not a unit quaternion"],
        ),
        (set_value("nodes.0.scale", [1e300, 1, 1]), None, ["nodes[0].scale[0]", "max_coordinate"]),
        (set_value("nodes.0.matrix", [1] * 15 + ["x"]), None, ["nodes[0].matrix[15]", "a string"]),
        (set_value("skins.0.skeleton", 9999), None, ["skins[0].skeleton", "nodes[9999]"]),
        (set_value("skins.0.joints", [9999]), None, ["skins[0].joints", "node 9999"]),
        (set_value("nodes.1.skin", 9999), None, ["nodes[1].skin", "skins[9999]"]),
        (set_value("bufferViews.0.byteStride", -4), None, ["bufferViews[0].byteStride", "-4"]),
        (
            set_value("bufferViews.0.byteStride", 4),
            None,
            ["accessors[0]", "byteStride 4", "element"],
        ),
        (set_value("accessors.0.count", -1), None, ["accessors[0]", "count", "-1"]),
        (
            set_value("accessors.0.count", 4),
            None,
            ["accessors[0]", "4 elements", "bufferView has 36"],
        ),
        (
            set_value("animations.0.channels.0.target.node", 9999),
            None,
            ["channels[0]", "node 9999"],
        ),
        (set_value("meshes.0.primitives.0.mode", 99), None, ["primitives[0].mode", "99"]),
        (
            set_value("materials", [{"alphaCutoff": "NUM"}]),
            ('"NUM"', "-1e999"),
            ["alphaCutoff", "non-finite"],
        ),
    ],
)
def test_bad_json_values_are_errors_naming_the_place(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    change: Callable[[dict[str, Any]], None],
    replace: tuple[str, str] | None,
    needles: list[str],
) -> None:
    model = write_model(tmp_path, change, replace=replace)
    status, lines, _ = inspect(capsys, str(model), "--json")
    assert_one_line(status, lines, "model.gltf", *needles)


def test_a_near_unit_quaternion_is_normalised(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = write_model(tmp_path, set_value("nodes.0.rotation", [0, 0, 0, 1.02]))
    status, lines, out = inspect(capsys, str(model), "--json")
    assert status == 0 and not lines
    assert strict_json(out)["bounds"] == [[0.0, 1.0, 0.0], [1.0, 2.0, 0.0]]


def test_scales_that_compound_to_overflow_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def change(doc: dict[str, Any]) -> None:
        n = 10  # 1e5 ** 10: each scale is in range, their product is not
        doc["nodes"][0]["children"] = [2]
        doc["nodes"] += [
            {
                "name": f"n{i}",
                "scale": [1e5, 1e5, 1e5],
                **({"children": [i + 1]} if i + 1 < n + 2 else {}),
            }
            for i in range(2, n + 2)
        ]

    status, lines, _ = inspect(capsys, str(write_model(tmp_path, change)), "--json")
    assert_one_line(status, lines, "model.gltf", "rest transform", "max_coordinate")


def test_inspect_json_is_always_strict_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = write_model(tmp_path)
    status, lines, out = inspect(capsys, str(model), "--json", "--clip", "turn", "--time", "0.5")
    assert status == 0 and not lines
    data = strict_json(out)
    assert data["clips"] == {"turn": 1.0} and data["vertices"] == 3
    for bad in ("nan", "inf", "-inf", "1e12"):
        status, lines, out = inspect(
            capsys, str(model), "--json", "--clip", "turn", f"--time={bad}"
        )
        assert_one_line(status, lines, "--time")
        assert out == ""


# ---------------------------------------------------------------------- character.toml and clips


@pytest.mark.parametrize(
    ("toml", "needles"),
    [
        ('model = "model.gltf"\nvisemes = [1, 2]\n', ["visemes", "must be a table"]),
        ('model = "model.gltf"\n[visemes]\naa = 3\n', ["visemes.aa", "morph name"]),
        ('model = "model.gltf"\n[visemes]\naa = { x = nan }\n', ["visemes.aa.x", "from -10 to 10"]),
        ('model = "model.gltf"\n[visemes]\naa = { x = inf }\n', ["visemes.aa.x"]),
        ('model = "model.gltf"\n[visemes]\naa = { x = "a" }\n', ["visemes.aa.x", "a string"]),
        ('model = "model.gltf"\ngaze = "head"\n', ["gaze", "must be a table"]),
        ('model = "model.gltf"\n[gaze]\nhead = 1\n', ["gaze.head", "string"]),
        ('model = "model.gltf"\n[gaze]\nnose = "hips"\n', ["gaze.nose", "not a gaze role"]),
        ('model = "model.gltf"\nclips = ["a"]\n', ["clips", "must be a table"]),
        ('model = "model.gltf"\n[clips]\nx = 5\n', ["clips.x", "clip file"]),
        ('model = "model.gltf"\nhumanoid = 1\n', ["humanoid", "must be a table"]),
        ('model = "model.gltf"\nfacing = [1]\n', ["facing", "an array"]),
        ("model = 5\n", ["model", "required"]),
        ('model = "model.gltf"\nname = 5\n', ["name", "string"]),
        ('model = "model.gltf"\nbehaviour = 5\n', ["behaviour", "file name"]),
        ('model = "model.gltf"\nextra = 1\n', ["extra", "unknown key"]),
        ('model = "model.gltf\n', ["invalid TOML"]),
    ],
)
def test_character_toml_types_are_checked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], toml: str, needles: list[str]
) -> None:
    status, lines, _ = inspect(capsys, str(write_character(tmp_path, toml)), "--json")
    assert_one_line(status, lines, "character.toml", *needles)


def test_a_latin1_character_toml_is_refused_with_the_offset(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = write_character(tmp_path, 'model = "model.gltf"\nname = "Jos\xe9"\n'.encode("latin-1"))
    status, lines, _ = inspect(capsys, str(folder))
    line = assert_one_line(status, lines, "character.toml", "UTF-8", "offset 32")
    assert "Jos" not in line  # the content is not quoted


def test_visemes_mapped_to_missing_morphs_are_warnings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = write_character(tmp_path, 'model = "model.gltf"\n[visemes]\naa = "jawOpen"\n')
    status, lines, out = inspect(capsys, str(folder), "--json")
    assert status == 0 and strict_json(out)["vertices"] == 3
    assert len(lines) == 1
    assert "warning" in lines[0] and "visemes.aa" in lines[0] and "'jawOpen'" in lines[0]


def _clip(**extra: Any) -> dict[str, Any]:
    return {
        "format": "woz-clip",
        "version": 1,
        "joints": {"hips": {"times": [0, 1], "quat": [[0, 0, 0, 1], [0, 0, 0, 1]]}},
        **extra,
    }


@pytest.mark.parametrize(
    ("clip", "encoding", "needles"),
    [
        (_clip(), "utf-16", None),  # a BOM says UTF-16: a clean load
        (_clip(), "utf-16-le", ["x.clip.json", "not valid JSON"]),  # no BOM: UTF-8 with NULs
        (b"\xff\xfe\x00\xd8", None, ["x.clip.json", "not UTF-16-LE text", "offset 2"]),
        (_clip(speed=2), "utf-8", ["x.clip.json", "unknown key 'speed'"]),
        (
            _clip(joints={"hips": {"times": [0, 1], "quat": [[0, 0, 0, 1]] * 2, "tempo": 1}}),
            "utf-8",
            ["joint 'hips'", "unknown key 'tempo'"],
        ),
        (_clip(duration=1e308), "utf-8", ["duration", "max_duration_s"]),
        (
            _clip(joints={"hips": {"times": [0, 1e12], "quat": [[0, 0, 0, 1]] * 2}}),
            "utf-8",
            ["joint 'hips' times", "max_duration_s"],
        ),
        (
            _clip(joints={"hips": {"times": [0, 1], "quat": [[0, 0, 0, 0]] * 2}}),
            "utf-8",
            ["joint 'hips' quat", "not a unit quaternion"],
        ),
        (
            _clip(morphs={"blink": {"times": [0], "values": [1e300]}}),
            "utf-8",
            ["morph 'blink' values", "max_coordinate"],
        ),
    ],
)
def test_clip_json_files(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    clip: dict[str, Any] | bytes,
    encoding: str | None,
    needles: list[str] | None,
) -> None:
    folder = write_character(tmp_path, 'model = "model.gltf"\n[clips]\nx = "x.clip.json"\n')
    raw = clip if isinstance(clip, bytes) else json.dumps(clip).encode(encoding or "utf-8")
    (folder / "x.clip.json").write_bytes(raw)
    status, lines, out = inspect(capsys, str(folder), "--json")
    if needles is None:
        assert status == 0 and not lines
        assert strict_json(out)["clips"]["x"] == 1.0
    else:
        assert_one_line(status, lines, *needles)


# ---------------------------------------------------------------------- containers


def test_json_of_millions_of_empty_arrays_is_refused_before_parsing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """18 MB of ``[],`` would be 6 million Python lists (about 400 MB) once parsed."""
    target = tmp_path / "lists.gltf"
    target.write_text('{"asset": {"version": "2.0"}, "extras": [' + "[]," * 6_000_000 + "[]]}")
    status, lines, _ = inspect(capsys, str(target))
    assert_one_line(status, lines, "lists.gltf", "max_json_containers")
    folder = write_character(tmp_path, 'model = "model.gltf"\n[clips]\nx = "x.clip.json"\n')
    (folder / "x.clip.json").write_text('{"format": "woz-clip", "x": [' + "[]," * 6_000_000 + "1]}")
    status, lines, _ = inspect(capsys, str(folder))
    assert_one_line(status, lines, "x.clip.json", "max_json_containers")


def test_many_instances_of_one_mesh_and_many_skin_joints_meet_the_node_limit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def instances(doc: dict[str, Any]) -> None:
        doc["meshes"][0]["primitives"] *= 1000
        doc["nodes"] += [{"mesh": 0} for _ in range(200)]
        doc["scenes"][0]["nodes"] += list(range(2, 202))

    status, lines, _ = inspect(capsys, str(write_model(tmp_path, instances)))
    assert_one_line(status, lines, "the scene draws 201000 primitives", "max_nodes")

    def skins(doc: dict[str, Any]) -> None:
        doc["skins"] = [{"joints": [0] * 100} for _ in range(2000)]

    status, lines, _ = inspect(capsys, str(write_model(tmp_path, skins, name="skins.gltf")))
    assert_one_line(status, lines, "skins[1000]", "100100 joints or more in all", "max_nodes")


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (b"", "not a glTF file"),
        (b"\xff\xfe\x00junk", "not a glTF file"),
        (b"glTF" + struct.pack("<II", 2, 10**9) + b"\0" * 12, "GLB header says"),
        (b"glTF" + struct.pack("<IIII", 2, 28, 10**9, 0x4E4F534A) + b"\0" * 8, "runs past the end"),
        (b"[" * 100 + b"]" * 100, "max_json_depth"),
        (b'{"asset": {"version": "2.0"}, "nodes": {"a": 1}}', "'nodes' must be an array"),
        (b'{"asset": {"version": NaN}}', "not a glTF file"),
    ],
)
def test_broken_containers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], data: bytes, needle: str
) -> None:
    target = tmp_path / "broken.glb"
    target.write_bytes(data)
    status, lines, _ = inspect(capsys, str(target), "--json")
    assert_one_line(status, lines, "broken.glb", needle)


# ---------------------------------------------------------------------- render


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--time", "nan"], "--time"),
        (["--time", "inf"], "--time"),
        (["--supersample", "64", "--size", "8192x8192"], "supersample"),
        (["--supersample", "2", "--size", "8192x8192"], "per side"),
        (["--supersample", "0"], "supersample"),
        (["--supersample", "1", "--size", "8192x8000"], "in all"),
    ],
)
def test_render_refuses_bad_times_and_sizes_before_starting_gl(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], needle: str
) -> None:
    status = cli.main(["render", "--out", str(tmp_path / "x.png"), *args])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert_one_line(status, err, "woz-app render", needle)
    assert not (tmp_path / "x.png").exists()
