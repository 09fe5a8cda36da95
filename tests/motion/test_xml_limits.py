"""Behaviour files against the input limits: sizes, depths and counts checked before building,
times bounded, ``src=`` confined to the file's folder, messages that stay one short line."""

from __future__ import annotations

from pathlib import Path

import pytest

from woz_app.errors import InputLimitError
from woz_app.limits import Limits, use_limits
from woz_app.motion import BehaviourError, parse_behaviour, save_clip_json
from woz_app.motion.clip import ClipData, Track
from woz_app.motion.errors import BehaviourLimitError
from woz_app.motion.xmlfile.document import validate
from woz_app.motion.xmlfile.expansion import expanded_sizes
from woz_app.motion.xmlfile.tags import SPECS
from woz_app.motion.xmlfile.tree import parse_xml


def _limits(text: str) -> Limits:
    return Limits.from_text(text)


def bomb(levels: int) -> str:
    lines = ['<Behaviour version="1">', '<Zero name="f0" duration="1"/>']
    lines += [
        f'<Sequence name="f{i}"><Use name="f{i - 1}"/><Use name="f{i - 1}"/></Sequence>'
        for i in range(1, levels + 1)
    ]
    lines.append(f'<Loop name="main"><Use name="f{levels}"/></Loop></Behaviour>')
    return "\n".join(lines)


def nested(depth: int) -> str:
    """``main`` plus ``depth`` Loops around a Zero: ``depth + 3`` levels with the root."""
    return (
        '<Behaviour version="1"><Loop name="main">'
        + "<Loop>" * depth
        + '<Zero duration="1"/>'
        + "</Loop>" * depth
        + "</Loop></Behaviour>"
    )


def chain(length: int) -> str:
    lines = ['<Behaviour version="1">', '<Zero name="c0" duration="1"/>']
    lines += [f'<Loop name="c{i}"><Use name="c{i - 1}"/></Loop>' for i in range(1, length + 1)]
    lines.append(f'<Loop name="main"><Use name="c{length}"/></Loop></Behaviour>')
    return "\n".join(lines)


# ---------------------------------------------------------------------- <Use> expansion
def test_expanded_sizes_count_every_copy() -> None:
    doc = validate(parse_xml(bomb(4)), SPECS, None)
    sizes = expanded_sizes(doc, 10**9)
    for i in range(5):
        assert sizes[id(doc.named[f"f{i}"])] == (2 ** (i + 1) - 1, i + 1)
    assert sizes[id(doc.named["main"])] == (2**5, 6)


def test_named_signals_bound_with_dollar_are_copies_too() -> None:
    text = (
        '<Behaviour version="1"><Curve name="w" times="0 1" values="0 1"/>'
        '<Blend name="main" weight="$w"><Zero duration="1"/>'
        '<Blend weight="$w"><Zero duration="1"/><Zero duration="1"/></Blend></Blend>'
        "</Behaviour>"
    )
    doc = validate(parse_xml(text), SPECS, None)
    assert expanded_sizes(doc, 10**9)[id(doc.named["main"])] == (7, 3)


def test_a_use_bomb_is_refused_before_anything_is_built() -> None:
    with pytest.raises(BehaviourLimitError) as info:
        parse_behaviour(bomb(30), file="bomb.xml")
    message = str(info.value)
    assert message.startswith("bomb.xml:")
    assert "max_motion_nodes=100000" in message and "WOZ_APP_LIMITS" in message
    assert isinstance(info.value, InputLimitError) and isinstance(info.value, BehaviourError)


def test_the_motion_node_limit_is_the_sum_of_the_definitions() -> None:
    # f0..f6 and main: 1 + 3 + 7 + 15 + 31 + 63 + 127 + 128 = 375 nodes
    with use_limits(_limits("max_motion_nodes=375")):
        assert parse_behaviour(bomb(6)).main.duration == float("inf")
    with use_limits(_limits("max_motion_nodes=374")), pytest.raises(BehaviourLimitError) as info:
        parse_behaviour(bomb(6), file="b.xml")
    assert str(info.value).startswith("b.xml:9 <Loop>: with 'main' the definitions build 375")


def test_expanded_depth_is_limited_like_element_depth() -> None:
    with use_limits(_limits("max_xml_depth=30")):
        parse_behaviour(chain(28))  # main: Loop + 28 × (Loop) + Zero = 30 levels
        with pytest.raises(BehaviourLimitError) as info:
            parse_behaviour(chain(29), file="c.xml")
    assert "'main' nests 31 levels deep once every <Use> is expanded" in str(info.value)
    assert "max_xml_depth=30" in str(info.value)


def test_a_long_chain_of_uses_is_refused_without_recursion_errors() -> None:
    with pytest.raises(BehaviourLimitError, match="max_xml_depth=64"):
        parse_behaviour(chain(5000))


def test_a_long_use_cycle_is_found_without_recursion_errors() -> None:
    text = chain(5000).replace(
        '<Zero name="c0" duration="1"/>', '<Loop name="c0"><Use name="c5000"/></Loop>'
    )
    with pytest.raises(BehaviourError) as info:
        parse_behaviour(text, file="cyc.xml")
    message = str(info.value)
    assert "form a cycle: c0 → c5000 → c4999 → c4998 → … → c2 → c1 → c0" in message
    assert len(message) < 300


# ---------------------------------------------------------------------- the document itself
def test_element_depth_at_and_past_the_limit() -> None:
    assert "main" in parse_behaviour(nested(61))  # 64 levels
    with pytest.raises(BehaviourLimitError) as info:
        parse_behaviour(nested(62), file="deep.xml")
    assert str(info.value).startswith("deep.xml:1 <Zero>: elements nest deeper than 64")


def test_deep_nesting_past_python_s_stack_is_a_clean_error() -> None:
    with use_limits(_limits("max_xml_depth=5000,max_motion_nodes=10000000")):
        with pytest.raises(BehaviourLimitError, match="too deeply"):
            parse_behaviour(nested(2000), file="deep.xml")


def test_element_count_limit_names_the_line() -> None:
    body = "\n".join('<Zero duration="1"/>' for _ in range(20))
    text = f'<Behaviour version="1">\n<Sequence name="main">\n{body}\n</Sequence></Behaviour>'
    with use_limits(_limits("max_xml_elements=22")):
        assert "main" in parse_behaviour(text)
    with use_limits(_limits("max_xml_elements=21")), pytest.raises(BehaviourLimitError) as info:
        parse_behaviour(text, file="many.xml")
    assert str(info.value).startswith("many.xml:22 <Zero>: more than 21 elements")


def test_text_over_the_size_limit() -> None:
    text = '<Behaviour version="1"><Zero name="main" duration="1"/></Behaviour>' + " " * 2000
    with use_limits(_limits("max_text_mb=0.001")), pytest.raises(BehaviourLimitError) as info:
        parse_behaviour(text, file="big.xml")
    assert "max_text_mb=0.001" in str(info.value)


def test_a_file_over_the_size_limit_is_not_read(tmp_path: Path) -> None:
    from woz_app.motion import load_behaviour

    path = tmp_path / "big.xml"
    with path.open("wb") as handle:
        handle.truncate(2 * 1024 * 1024)
    with use_limits(_limits("max_text_mb=1")), pytest.raises(BehaviourLimitError) as info:
        load_behaviour(path)
    assert str(info.value).startswith(f"{path}: the behaviour file has 2.0 MiB")


def test_text_content_is_not_quoted() -> None:
    with pytest.raises(BehaviourError) as info:
        parse_behaviour('<Behaviour version="1"><Zero name="main">SECRET</Zero></Behaviour>')
    assert "SECRET" not in str(info.value)
    assert "unexpected text inside the element" in str(info.value)


def test_long_and_multi_line_values_are_shown_short_on_one_line() -> None:
    value = "x&#10;y" + "z" * 5000
    with pytest.raises(BehaviourError) as info:
        parse_behaviour(
            f'<Behaviour version="1"><Zero name="main" duration="{value}"/></Behaviour>'
        )
    message = str(info.value)
    assert "\n" not in message and len(message) < 300
    assert "'x?yzzz" in message and "…'" in message


# ---------------------------------------------------------------------- numbers and times
@pytest.mark.parametrize(
    ("element", "needle"),
    [
        ('<Zero name="main" duration="nan"/>', "'nan' is not a finite number"),
        ('<Zero name="main" duration="-inf"/>', "'-inf' is not a finite number"),
        ('<Zero name="main" duration="1e309"/>', "'1e309' is not a finite number"),
        ('<Zero name="main" duration="uniform(0, inf)"/>', "'inf' is not a finite number"),
        ('<Zero name="main" duration="86401"/>', "max_duration_s=86400"),
        ('<Zero name="main" duration="normal(10, 1e6)"/>', "max_duration_s=86400"),
        ('<Keyframes name="main"><Key t="1e7" morph="m" value="1"/></Keyframes>', "attribute 't'"),
        (
            '<Loop name="main"><TimeOffset offset="-1e9"><Zero duration="1"/></TimeOffset></Loop>',
            "max_duration_s",
        ),
        (
            '<Loop name="main" count="2000000000"><Zero duration="1"/></Loop>',
            "at most 1000000000",
        ),
    ],
)
def test_non_finite_and_absurd_numbers(element: str, needle: str) -> None:
    with pytest.raises(BehaviourError) as info:
        parse_behaviour(f'<Behaviour version="1">\n{element}\n</Behaviour>', file="n.xml")
    assert str(info.value).startswith("n.xml:2 <")
    assert needle in str(info.value)


def test_a_day_is_still_a_valid_duration() -> None:
    b = parse_behaviour('<Behaviour version="1"><Zero name="main" duration="86400"/></Behaviour>')
    assert b.main.duration == 86400.0


@pytest.mark.parametrize("tag", ["MotionGraph", "PCA"])
def test_analysis_of_too_many_frames_is_refused(tag: str) -> None:
    text = (
        '<Behaviour version="1"><Keyframes name="k"><Key t="0" joint="head" euler="0 0 0"/>'
        '<Key t="10" joint="head" euler="10 0 0"/></Keyframes>'
        f'<{tag} name="main" rate="100"><Use name="k"/><Use name="k"/></{tag}></Behaviour>'
    )
    with use_limits(_limits("max_analysis_frames=2002")):
        assert "main" in parse_behaviour(text)
    with (
        use_limits(_limits("max_analysis_frames=2001")),
        pytest.raises(BehaviourLimitError) as info,
    ):
        parse_behaviour(text, file="a.xml")
    assert str(info.value).startswith(f"a.xml:1 <{tag}> attribute 'rate': its clips sampled")
    assert "2002 frames" in str(info.value)


# ---------------------------------------------------------------------- src= confinement
@pytest.fixture
def folder(tmp_path: Path) -> Path:
    clip = ClipData("c", weights={"blink": Track([0.0, 1.0], [[0.0], [1.0]])})
    (tmp_path / "char" / "clips").mkdir(parents=True)
    save_clip_json(clip, tmp_path / "char" / "clips" / "c.clip.json")
    save_clip_json(clip, tmp_path / "outside.clip.json")
    (tmp_path / "char" / "clips" / "link.clip.json").symlink_to(tmp_path / "outside.clip.json")
    return tmp_path / "char"


def _src(src: str) -> str:
    return f'<Behaviour version="1">\n<Keyframes name="main" src="{src}"/>\n</Behaviour>'


@pytest.mark.parametrize("src", ["clips/c.clip.json", "./clips/../clips/c.clip.json"])
def test_clips_inside_the_folder_load(folder: Path, src: str) -> None:
    assert parse_behaviour(_src(src), folder).main.duration == 1.0


@pytest.mark.parametrize(
    "src",
    ["../outside.clip.json", "{abs}", "clips/link.clip.json", "clips/../../outside.clip.json"],
)
def test_clips_outside_the_folder_are_refused_unless_allowed(folder: Path, src: str) -> None:
    src = src.format(abs=folder.parent / "outside.clip.json")
    with pytest.raises(BehaviourError) as info:
        parse_behaviour(_src(src), folder, file="b.xml")
    assert str(info.value) == (
        f"b.xml:2 <Keyframes> attribute 'src': the clip file is outside the behaviour's folder "
        f"{folder.resolve()}; set WOZ_APP_LIMITS=allow_outside_files=1 to allow it"
    )
    with use_limits(_limits("allow_outside_files=1")):
        assert parse_behaviour(_src(src), folder).main.duration == 1.0


def test_text_without_a_folder_is_confined_to_the_current_directory(
    folder: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(folder)
    assert parse_behaviour(_src("clips/c.clip.json")).main.duration == 1.0
    with pytest.raises(BehaviourError, match="outside the behaviour's folder"):
        parse_behaviour(_src("../outside.clip.json"))


def test_the_bundled_character_behaviour_loads_its_own_clips() -> None:
    from woz_app.behaviour import load_behaviour

    path = Path(__file__).resolve().parents[2] / "characters" / "ada" / "behaviour.xml"
    assert "main" in load_behaviour(path)
