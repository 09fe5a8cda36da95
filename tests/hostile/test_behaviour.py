"""Hostile behaviour XML files: ``woz-app check`` refuses each with one line naming the file,
the place and the limit, in bounded memory and time (each case runs in a child process under
RLIMIT_AS and a timeout, see :mod:`tests.hostile.bounded`).  The runs under the default cap
share one child (:func:`tests.hostile.bounded.run_batch`, built by the ``checks`` fixture);
the use bomb (1 GiB cap) and the run with a FIFO run alone."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.hostile.bounded import Outcome, assert_clean_error, run_batch, woz_app, woz_app_case

_NO_LIMITS = {"WOZ_APP_LIMITS": ""}


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def use_bomb(levels: int = 30) -> str:
    """``f_i`` is a Sequence of two ``f_(i-1)``: 2 KB describing 2^30 motion nodes."""
    lines = ['<Behaviour version="1">', '<Zero name="f0" duration="1"/>']
    lines += [
        f'<Sequence name="f{i}"><Use name="f{i - 1}"/><Use name="f{i - 1}"/></Sequence>'
        for i in range(1, levels + 1)
    ]
    lines.append(f'<Loop name="main"><Use name="f{levels}"/></Loop></Behaviour>')
    return "\n".join(lines)


def use_chain(length: int, *, cycle: bool = False) -> str:
    """``c_i`` uses ``c_(i-1)``; with ``cycle`` the first uses the last."""
    first = f'<Use name="c{length}"/>' if cycle else '<Zero duration="1"/>'
    lines = ['<Behaviour version="1">', f'<Loop name="c0" count="1">{first}</Loop>']
    lines += [
        f'<Loop name="c{i}" count="1"><Use name="c{i - 1}"/></Loop>' for i in range(1, length + 1)
    ]
    lines.append(f'<Loop name="main"><Use name="c{length}"/></Loop></Behaviour>')
    return "\n".join(lines)


def nested(depth: int) -> str:
    return (
        '<Behaviour version="1"><Loop name="main">'
        + "<Loop>" * depth
        + '<Zero duration="1"/>'
        + "</Loop>" * depth
        + "</Loop></Behaviour>"
    )


def test_a_2kb_use_bomb_is_refused_before_building(tmp_path: Path) -> None:
    path = _write(tmp_path / "bomb.xml", use_bomb())
    assert path.stat().st_size < 2500
    line = assert_clean_error(
        woz_app("check", str(path), memory_mb=1024, timeout_s=60, env=_NO_LIMITS),
        str(path),
        "<Sequence>",
        "once every <Use> is expanded",
        "max_motion_nodes=100000",
        "WOZ_APP_LIMITS=max_motion_nodes",
    )
    assert line.startswith(f"{path}:")


@pytest.fixture(scope="module")
def checks(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Outcome, list[Path]]]:
    """``woz-app check`` of each case's files, in one child: case → (outcome, the files)."""
    folder = tmp_path_factory.mktemp("checks")
    files = {
        "chain": [_write(folder / "chain.xml", use_chain(5000))],
        "cycle": [_write(folder / "cycle.xml", use_chain(5000, cycle=True))],
        "raised": [_write(folder / "deep.xml", nested(2000))],
        "numbers": _bad_numbers(tmp_path_factory.mktemp("numbers")),
        "outside": _outside_clips(tmp_path_factory.mktemp("outside")),
    }
    raised = {"WOZ_APP_LIMITS": "max_xml_depth=5000,max_motion_nodes=10000000"}
    cases = {
        name: woz_app_case(
            "check", *map(str, paths), env=raised if name == "raised" else _NO_LIMITS
        )
        for name, paths in files.items()
    }
    outcomes = run_batch(cases, timeout_s=300.0)
    return {name: (outcomes[name], files[name]) for name in cases}


def test_5000_chained_uses_are_refused_by_their_expanded_depth(checks) -> None:
    outcome, (path,) = checks["chain"]
    assert_clean_error(
        outcome,
        f"{path}:65 <Loop>: 'c63' nests 65 levels deep once every <Use> is expanded",
        "max_xml_depth=64",
    )


def test_a_5000_long_use_cycle_is_found_without_recursion(checks) -> None:
    outcome, (path,) = checks["cycle"]
    line = assert_clean_error(
        outcome,
        str(path),
        "form a cycle: c0 → c5000 → c4999",
    )
    assert len(line) < 400


def test_raised_limits_past_python_s_stack_give_a_clean_error(checks) -> None:
    outcome, (path,) = checks["raised"]
    assert_clean_error(
        outcome,
        str(path),
        "too deeply",
        "max_xml_depth",
    )


def _lines_by_file(outcome: Outcome, paths: list[Path]) -> dict[Path, str]:
    """Check a run over several files: status 1, no traceback, one stderr line per file."""
    assert "Traceback" not in outcome.stderr, outcome.stderr[-3000:]
    assert outcome.returncode == 1, outcome.stderr
    lines = outcome.stderr_lines
    assert len(lines) == len(paths), outcome.stderr
    by_file = {p: line for p in paths for line in lines if line.startswith(f"{p}:")}
    assert set(by_file) == set(paths), outcome.stderr
    return by_file


def test_files_past_the_structural_limits_each_give_one_line(tmp_path: Path) -> None:
    deep = _write(tmp_path / "deep.xml", nested(200))
    body = '<Zero duration="1"/>' * 100_001
    many = _write(
        tmp_path / "many.xml",
        f'<Behaviour version="1"><Sequence name="main">{body}</Sequence></Behaviour>',
    )
    huge = tmp_path / "huge.xml"
    with huge.open("wb") as handle:  # sparse: 40 MiB without writing them
        handle.truncate(40 * 1024 * 1024)
    fifo = tmp_path / "fifo.xml"
    os.mkfifo(fifo)
    zero = tmp_path / "zero.xml"
    zero.symlink_to("/dev/zero")
    graph = _write(
        tmp_path / "graph.xml",
        '<Behaviour version="1"><Keyframes name="k"><Key t="0" joint="head" euler="0 0 0"/>'
        '<Key t="3000" joint="head" euler="0 0 0"/></Keyframes>'
        '<MotionGraph name="main" rate="1000"><Use name="k"/></MotionGraph></Behaviour>',
    )
    expected = {
        deep: [f"{deep}:1 <Loop>", "max_xml_depth=64"],
        many: [f"{many}:1 <Zero>", "max_xml_elements=100000"],
        huge: [f"{huge}: ", "max_text_mb=32"],
        fifo: [f"{fifo}: ", "not a regular file"],
        zero: [f"{zero}: ", "not a regular file"],
        graph: [
            f"{graph}:1 <MotionGraph> attribute 'rate'",
            "3000001 frames",
            "max_analysis_frames=5000",
        ],
    }
    paths = list(expected)
    by_file = _lines_by_file(
        woz_app("check", *map(str, paths), memory_mb=2048, timeout_s=60, env=_NO_LIMITS), paths
    )
    for path, needles in expected.items():
        for needle in needles:
            assert needle in by_file[path], (needle, by_file[path])


# (file name, attribute text, needles)
BAD_NUMBERS = [
    ("nan", '<Zero name="main" duration="nan"/>', ["<Zero> attribute 'duration'", "finite"]),
    ("inf", '<Zero name="main" duration="inf"/>', ["attribute 'duration'", "finite"]),
    ("overflow", '<Zero name="main" duration="1e309"/>', ["'1e309' is not a finite number"]),
    (
        "nan_in_list",
        '<Loop name="main"><Blend><weight><Curve times="0 nan" values="0 1"/></weight>'
        '<Zero duration="1"/><Zero duration="1"/></Blend></Loop>',
        ["<Curve> attribute 'times'", "finite"],
    ),
    (
        "nan_in_random",
        '<Loop name="main"><Zero duration="uniform(0, nan)"/></Loop>',
        ["attribute 'duration'", "finite"],
    ),
    (
        "inf_euler",
        '<Keyframes name="main"><Key t="0" joint="head" euler="0 inf 0"/></Keyframes>',
        ["<Key> attribute 'euler'", "finite"],
    ),
    ("a_year", '<Zero name="main" duration="31536000"/>', ["max_duration_s=86400"]),
    (
        "a_year_at_random",
        '<Loop name="main"><Zero duration="uniform(1, 1e300)"/></Loop>',
        ["attribute 'duration'", "max_duration_s"],
    ),
    (
        "key_time",
        '<Keyframes name="main"><Key t="1e12" morph="blink" value="1"/></Keyframes>',
        ["<Key> attribute 't'", "max_duration_s"],
    ),
    ("count", '<Loop name="main" count="1e3"><Zero duration="1"/></Loop>', ["whole number"]),
    (
        "huge_count",
        '<Loop name="main" count="99999999999999999999"><Zero duration="1"/></Loop>',
        ["at most 1000000000"],
    ),
]


def _bad_numbers(folder: Path) -> list[Path]:
    return [
        _write(folder / f"{name}.xml", f'<Behaviour version="1">\n{body}\n</Behaviour>\n')
        for name, body, _ in BAD_NUMBERS
    ]


def test_non_finite_and_absurd_numbers_name_line_element_and_attribute(checks) -> None:
    outcome, paths = checks["numbers"]
    by_file = _lines_by_file(outcome, paths)
    for path, (_, _, needles) in zip(paths, BAD_NUMBERS, strict=True):
        line = by_file[path]
        assert line.startswith(f"{path}:2 <"), line
        for needle in needles:
            assert needle in line, (needle, line)


def _outside_clips(tmp_path: Path) -> list[Path]:
    folder = tmp_path / "char"
    (folder / "clips").mkdir(parents=True)
    outside = tmp_path / "secret.clip.json"
    outside.write_text("{}")
    (folder / "clips" / "link.clip.json").symlink_to(outside)
    sources = {
        "absolute": "/etc/passwd",
        "parent": "../secret.clip.json",
        "deep_parent": "clips/../../secret.clip.json",
        "symlink": "clips/link.clip.json",
        "fragment": "../secret.glb#wave",
    }
    paths = [
        _write(
            folder / f"{name}.xml",
            f'<Behaviour version="1">\n<Keyframes name="main" src="{src}"/>\n</Behaviour>\n',
        )
        for name, src in sources.items()
    ]
    return paths


def test_clip_files_outside_the_behaviour_folder_are_refused(checks) -> None:
    outcome, paths = checks["outside"]
    by_file = _lines_by_file(outcome, paths)
    for path in paths:
        line = by_file[path]
        assert line.startswith(f"{path}:2 <Keyframes> attribute 'src': "), line
        assert "outside the behaviour's folder" in line, line
        assert "allow_outside_files=1" in line, line
