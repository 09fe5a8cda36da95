"""Every error path of the behaviour loader: bad snippet → BehaviourError naming file, line,
element and attribute and saying what was expected."""

from __future__ import annotations

import pytest

from woz_app.motion import BehaviourError, parse_behaviour

H = '<Behaviour version="1">\n'
E = "\n</Behaviour>"
KEY = '<Key t="0" morph="blink" value="1"/>'

# (document, expected line, element, attribute, substrings of the message)
CASES: list[tuple[str, int | None, str | None, str | None, tuple[str, ...]]] = [
    # XML level
    ("<Behaviour version='1'><Zero name='main'></Behaviour>", 1, None, None, ("not well-formed",)),
    ('<!DOCTYPE b [<!ENTITY x "y">]>\n' + H + '<Zero name="main"/>' + E, 1, None, None, ("DTD",)),
    (
        '<?xml version="1.0"?>\n<!DOCTYPE b SYSTEM "http://example.org/x.dtd">\n'
        + H
        + '<Zero name="main"/>'
        + E,
        2,
        None,
        None,
        ("DTD",),
    ),
    (H + '  <Zero name="main">text</Zero>' + E, 2, "Zero", None, ("unexpected text",)),
    ("", None, None, None, ("not well-formed",)),
    # the root
    (
        '<Motions version="1"><Zero name="main"/></Motions>',
        1,
        "Motions",
        None,
        ("root element must be <Behaviour",),
    ),
    ('<Behaviour><Zero name="main"/></Behaviour>', 1, "Behaviour", "version", ('version="1"',)),
    (
        '<Behaviour version="2"><Zero name="main"/></Behaviour>',
        1,
        "Behaviour",
        "version",
        ("unsupported version",),
    ),
    (
        '<Behaviour version="1" seed="x"><Zero name="main"/></Behaviour>',
        1,
        "Behaviour",
        "seed",
        ("whole number",),
    ),
    (
        '<Behaviour version="1" sed="1"><Zero name="main"/></Behaviour>',
        1,
        "Behaviour",
        "sed",
        ("unknown attribute", "version, seed"),
    ),
    # definitions and names
    (H + '  <Zero name="idle"/>' + E, 1, "Behaviour", None, ("no definition named 'main'",)),
    (H + "  <Zero/>" + E, 2, "Zero", "name", ("needs a name",)),
    (
        H + '  <Zero name="main"/>\n  <Zero name="main"/>' + E,
        3,
        "Zero",
        "name",
        ("duplicate name 'main'", "line 2"),
    ),
    (
        H + '  <Sequence name="main"><Zero name="x"/><Zero name="x"/></Sequence>' + E,
        2,
        "Zero",
        "name",
        ("duplicate name 'x'",),
    ),
    (
        H + '  <Curve name="main" times="0" values="0"/>' + E,
        2,
        "Curve",
        "name",
        ("'main' must be a motion",),
    ),
    (H + '  <Use name="main"/>' + E, 2, "Use", None, ("top-level element",)),
    (
        H + '  <Loop name="main"><Use name="nope"/></Loop>' + E,
        2,
        "Use",
        "name",
        ("'nope'", "not defined"),
    ),
    (
        H + '  <Loop name="main"><Use name="a"/></Loop>\n  <Loop name="a"><Use name="b"/></Loop>\n'
        '  <Loop name="b"><Use name="a"/></Loop>' + E,
        4,
        "Use",
        "name",
        ("cycle", "a → b → a"),
    ),
    (H + '  <Loop name="main"><Use name="main"/></Loop>' + E, 2, "Use", "name", ("cycle",)),
    (
        H
        + '  <Curve name="c" times="0" values="0"/>\n  <Loop name="main"><Use name="c"/></Loop>'
        + E,
        3,
        "Use",
        "name",
        ("is a signal", "motion is expected"),
    ),
    (
        H + '  <Zero name="z"/>\n  <Blend name="main"><weight><Use name="z"/></weight>'
        "<Zero/><Zero/></Blend>" + E,
        3,
        "Use",
        "name",
        ("is a motion", "signal is expected"),
    ),
    (
        H + '  <Blend name="main" weight="$main"><Zero/><Zero/></Blend>' + E,
        2,
        "Blend",
        None,
        ("$main refers to a motion",),
    ),
    (
        H + '  <Blend name="main" weight="$"><Zero/><Zero/></Blend>' + E,
        2,
        "Blend",
        "weight",
        ("$ followed by",),
    ),
    # tags and attributes
    (H + '  <Zeroo name="main"/>' + E, 2, "Zeroo", None, ("unknown element", "Zero")),
    (
        H + '  <Zero name="main" durration="1"/>' + E,
        2,
        "Zero",
        "durration",
        ("unknown attribute", "duration"),
    ),
    (
        H + '  <Loop name="main"><Zero duration="1" weight="2"/></Loop>' + E,
        2,
        "Zero",
        "weight",
        ("unknown attribute",),
    ),
    (
        H + '  <MultiBlend name="main"><Zero p="2"/></MultiBlend>' + E,
        2,
        "Zero",
        "p",
        ("as a child of <MultiBlend> also weight",),
    ),
    (
        H + '  <Zero name="main" duration="abc"/>' + E,
        2,
        "Zero",
        "duration",
        ("'abc' is not a number", "uniform(a, b)"),
    ),
    (H + '  <Zero name="main" duration="-1"/>' + E, 2, "Zero", "duration", (">= 0",)),
    (H + '  <Zero name="main" duration="nan"/>' + E, 2, "Zero", "duration", ("finite",)),
    (
        H + '  <Zero name="main" duration="uniform(3)"/>' + E,
        2,
        "Zero",
        "duration",
        ("two numbers",),
    ),
    (H + '  <Zero name="main" duration="uniform(6, 2)"/>' + E, 2, "Zero", "duration", ("a <= b",)),
    (
        H + '  <Zero name="main" duration="normal(1, -1)"/>' + E,
        2,
        "Zero",
        "duration",
        ("sigma >= 0",),
    ),
    (
        H + '  <TimeScale name="main" factor="0"><Zero/></TimeScale>' + E,
        2,
        "TimeScale",
        "factor",
        ("> 0",),
    ),
    (
        H + '  <Mask name="main" root="yes"><Zero/></Mask>' + E,
        2,
        "Mask",
        "root",
        ("not a boolean", "true, false, 1 or 0"),
    ),
    (
        H + '  <Loop name="main" count="1.5"><Zero/></Loop>' + E,
        2,
        "Loop",
        "count",
        ("whole number",),
    ),
    (H + '  <Loop name="main" count="0"><Zero/></Loop>' + E, 2, "Loop", "count", ("at least 1",)),
    (
        H + '  <Mask name="main" joints="haed"><Zero/></Mask>' + E,
        2,
        "Mask",
        "joints",
        ("VRM humanoid bone",),
    ),
    (
        H + '  <MotionGraph name="main" mode="walk"><Zero duration="1"/></MotionGraph>' + E,
        2,
        "MotionGraph",
        "mode",
        ("random, event",),
    ),
    (H + '  <Zero name="main" name2="x"/>' + E, 2, "Zero", "name2", ("unknown attribute",)),
    (H + '  <Zero name="9lives"/>' + E, 2, "Zero", "name", ("not a valid name",)),
    # arity and child kinds
    (
        H + '  <Loop name="main"><Zero/><Zero/></Loop>' + E,
        2,
        "Loop",
        None,
        ("exactly 1", "found 2"),
    ),
    (H + '  <Loop name="main"/>' + E, 2, "Loop", None, ("exactly 1", "found 0")),
    (
        H + '  <Blend name="main"><Zero/></Blend>' + E,
        2,
        "Blend",
        None,
        ("exactly 2", "two motions", "found 1"),
    ),
    (
        H + '  <Subtract name="main"><Zero/><Zero/><Zero/></Subtract>' + E,
        2,
        "Subtract",
        None,
        ("exactly 2",),
    ),
    (H + '  <Add name="main"/>' + E, 2, "Add", None, ("at least 1",)),
    (
        H + '  <Loop name="main"><Curve times="0" values="1"/></Loop>' + E,
        2,
        "Curve",
        None,
        ("cannot be a child of <Loop>",),
    ),
    (
        H + '  <TimeWarp name="main"><Zero/><Zero/></TimeWarp>' + E,
        2,
        "Zero",
        None,
        ("cannot be a child of <TimeWarp>", "a signal h"),
    ),
    (
        H + '  <Loop name="main"><Key t="0" morph="blink" value="1"/></Loop>' + E,
        2,
        "Key",
        None,
        ("cannot be a child of <Loop>",),
    ),
    (
        H + '  <Keyframes name="main"><Zero/></Keyframes>' + E,
        2,
        "Zero",
        None,
        ("cannot be a child of <Keyframes>",),
    ),
    # signal parameters
    (
        H + '  <Blend name="main"><weight><Zero/></weight><Zero/><Zero/></Blend>' + E,
        2,
        "weight",
        None,
        ("not a signal",),
    ),
    (
        H + '  <Blend name="main"><wait><Const/></wait><Zero/><Zero/></Blend>' + E,
        2,
        "wait",
        None,
        ("no parameter 'wait'", "weight"),
    ),
    (
        H + '  <Zero name="main"><duration><Const/></duration></Zero>' + E,
        2,
        "duration",
        None,
        ("no parameter 'duration' that takes a signal",),
    ),
    (
        H + '  <Blend name="main" weight="1"><weight><Const/></weight><Zero/><Zero/></Blend>' + E,
        2,
        "weight",
        "weight",
        ("given twice",),
    ),
    (
        H + '  <Blend name="main"><weight><Const/><Const/></weight><Zero/><Zero/></Blend>' + E,
        2,
        "weight",
        None,
        ("exactly one signal",),
    ),
    (
        H + '  <Blend name="main"><weight x="1"><Const/></weight><Zero/><Zero/></Blend>' + E,
        2,
        "weight",
        "x",
        ("takes no attributes",),
    ),
    (H + '  <weight name="main"/>' + E, 2, "weight", None, ("lowercase element",)),
    # keys
    (H + '  <Keyframes name="main"/>' + E, 2, "Keyframes", None, ("<Key> children or src",)),
    (
        H + '  <Keyframes name="main" src="a.json">' + KEY + "</Keyframes>" + E,
        2,
        "Keyframes",
        "src",
        ("not both",),
    ),
    (
        H + '  <Keyframes name="main" interpolation="bezier">' + KEY + "</Keyframes>" + E,
        2,
        "Keyframes",
        "interpolation",
        ("unknown interpolation 'bezier'", "cubic, linear or step"),
    ),
    (
        H + '  <Keyframes name="main"><Key morph="blink" value="1"/></Keyframes>' + E,
        2,
        "Key",
        "t",
        ("missing attribute: t",),
    ),
    (
        H + '  <Keyframes name="main"><Key t="0" joint="haed" euler="0 0 0"/></Keyframes>' + E,
        2,
        "Key",
        "joint",
        ("'haed' is not a VRM humanoid bone",),
    ),
    (
        H + '  <Keyframes name="main"><Key t="0" joint="head" euler="0 0"/></Keyframes>' + E,
        2,
        "Key",
        "euler",
        ("2 numbers, expected 3",),
    ),
    (
        H + '  <Keyframes name="main"><Key t="0" joint="head" quat="0 0 0"/></Keyframes>' + E,
        2,
        "Key",
        "quat",
        ("expected 4",),
    ),
    (
        H + '  <Keyframes name="main"><Key t="0" joint="head" quat="0 0 0 0"/></Keyframes>' + E,
        2,
        "Key",
        "quat",
        ("zero",),
    ),
    (
        H + '  <Keyframes name="main"><Key t="0" joint="head"/></Keyframes>' + E,
        2,
        "Key",
        "quat",
        ("exactly one of quat",),
    ),
    (
        H + '  <Keyframes name="main"><Key t="0" joint="head" quat="0 0 0 1" euler="0 0 0"/>'
        "</Keyframes>" + E,
        2,
        "Key",
        "quat",
        ("exactly one of quat",),
    ),
    (
        H + '  <Keyframes name="main"><Key t="0" morph="blink"/></Keyframes>' + E,
        2,
        "Key",
        "value",
        ("needs value",),
    ),
    (
        H + '  <Keyframes name="main"><Key t="0" morph="blink" value="1" euler="0 0 0"/>'
        "</Keyframes>" + E,
        2,
        "Key",
        "euler",
        ("does not go with morph",),
    ),
    (
        H + '  <Keyframes name="main"><Key t="0" morph="blink" joint="head" value="1"/>'
        "</Keyframes>" + E,
        2,
        "Key",
        "morph",
        ("exactly one channel",),
    ),
    (
        H + '  <Keyframes name="main">\n' + KEY + "\n" + KEY + "</Keyframes>" + E,
        4,
        "Key",
        "t",
        ("two keys at t=0", "line 3"),
    ),
    (
        H + '  <Keyframes name="main" src="missing.clip.json"/>' + E,
        2,
        "Keyframes",
        "src",
        ("cannot load the clip",),
    ),
    # signals
    (
        H + '  <Curve name="c" times="0 1" values="0"/>\n  <Zero name="main"/>' + E,
        2,
        "Curve",
        "values",
        ("need 2 values",),
    ),
    (
        H + '  <Curve name="c" times="1 0" values="0 1"/>\n  <Zero name="main"/>' + E,
        2,
        "Curve",
        "times",
        ("strictly increasing",),
    ),
    (
        H + '  <Curve name="c" times="" values=""/>\n  <Zero name="main"/>' + E,
        2,
        "Curve",
        "times",
        ("empty",),
    ),
    (
        H + '  <Input default="1"/>\n  <Zero name="main"/>' + E,
        2,
        "Input",
        "name",
        ("missing attribute: name",),
    ),
    # choices
    (
        H + '  <Choice name="main"><Zero/></Choice>' + E,
        2,
        "Zero",
        "name",
        ("needs a name", "event"),
    ),
    (
        H + '  <Choice name="main" default="zz"><Zero name="a"/></Choice>' + E,
        2,
        "Choice",
        "default",
        ("'zz' is not one of the children",),
    ),
    (
        H + '  <RandomChoice name="main"><Zero p="-1"/></RandomChoice>' + E,
        2,
        "Zero",
        "p",
        (">= 0",),
    ),
    (
        H + '  <FSM name="main"><Transition from="a" to="a" on="x"/></FSM>' + E,
        2,
        "FSM",
        None,
        ("at least one <State>",),
    ),
    (
        H + '  <FSM name="main"><State name="a"><Zero/></State>'
        '<Transition from="a" to="b" on="go"/></FSM>' + E,
        2,
        "Transition",
        "to",
        ("no state named 'b'",),
    ),
    (
        H + '  <FSM name="main" initial="c"><State name="a"><Zero/></State></FSM>' + E,
        2,
        "FSM",
        "initial",
        ("no state named 'c'",),
    ),
    (
        H + '  <FSM name="main"><State name="a"><Zero/></State>\n'
        '<State name="a"><Zero/></State></FSM>' + E,
        3,
        "State",
        "name",
        ("two states",),
    ),
    (H + '  <FSM name="main"><State name="a"/></FSM>' + E, 2, "State", None, ("exactly 1",)),
    (
        H + '  <FSM name="main"><State name="a"><Zero/></State>'
        '<Transition from="a" to="a"/></FSM>' + E,
        2,
        "Transition",
        "on",
        ("missing attribute",),
    ),
    # construction errors from the motion classes, located at their element
    (
        H + '  <SubMotion name="main" start="2" end="1"><Zero duration="3"/></SubMotion>' + E,
        2,
        "SubMotion",
        None,
        ("start",),
    ),
    (
        H + '  <PCA name="main" components="1" variance="0.5"><Zero duration="1"/></PCA>' + E,
        2,
        "PCA",
        "variance",
        ("not both",),
    ),
    (
        H + '  <PCA name="main" variance="1.5"><Zero duration="1"/></PCA>' + E,
        2,
        "PCA",
        "variance",
        ("(0, 1]",),
    ),
    (
        H + '  <Keyframes name="main" src="a.json" duration="2"/>' + E,
        2,
        "Keyframes",
        "duration",
        ("inline keys",),
    ),
    (H + '  <Use name="main"/>' + E, 2, "Use", None, ("top-level",)),
    (
        H + '  <Choice name="main"><Zero name="a"/><Zero name="b" p="1"/></Choice>' + E,
        2,
        "Zero",
        "p",
        ("unknown attribute",),
    ),
    (
        H + '  <Zero name="a"/>\n  <Choice name="main"><Use name="a"/><Use name="a"/></Choice>' + E,
        3,
        "Use",
        "name",
        ("two children named 'a'",),
    ),
    (
        H + '  <Loop name="main" count="uniform(1, 3)"><Zero/></Loop>' + E,
        2,
        "Loop",
        "count",
        ("cannot be random",),
    ),
    (
        H + '  <Sequence name="main" blend="$b"><Zero/></Sequence>' + E,
        2,
        "Sequence",
        "blend",
        ("cannot follow a signal",),
    ),
]


@pytest.mark.parametrize(("text", "line", "element", "attribute", "parts"), CASES)
def test_loader_error(
    text: str,
    line: int | None,
    element: str | None,
    attribute: str | None,
    parts: tuple[str, ...],
) -> None:
    with pytest.raises(BehaviourError) as info:
        parse_behaviour(text, file="bad.xml")
    err = info.value
    message = str(err)
    assert message.startswith("bad.xml"), message
    assert err.file == "bad.xml"
    if line is not None:
        assert err.line == line, message
        assert message.startswith(f"bad.xml:{line}"), message
    if element is not None:
        assert err.element == element, message
        assert f"<{element}>" in message
    assert err.attribute == attribute, message
    if attribute is not None:
        assert f"attribute '{attribute}'" in message
    for part in parts:
        assert part in message, message
