"""The XML behaviour language: loading, instancing, inputs, randomness (DESIGN §3.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.motion.xml_samples import CATALOGUE, DESIGN_EXAMPLE
from woz_app.motion import (
    Behaviour,
    BehaviourError,
    ClipData,
    Motion,
    Track,
    load_behaviour,
    parse_behaviour,
    quat,
    save_clip_json,
)
from woz_app.motion.xmlfile.tags import SPECS

H = '<Behaviour version="1">\n'


def doc(body: str, seed: str = "") -> str:
    return f'<Behaviour version="1"{seed}>\n{body}\n</Behaviour>'


def blink_onsets(motion: Motion, seconds: float, rate: float = 100.0) -> list[float]:
    """Times the blink weight first rises above 0.5 in each blink."""
    onsets, above = [], False
    for i in range(int(seconds * rate)):
        t = i / rate
        w = motion.sample(t).weight("blink")
        if w > 0.5 and not above:
            onsets.append(t)
        above = w > 0.5
    return onsets


# ---------------------------------------------------------------------- the DESIGN example
def test_design_example_loads_and_blinks() -> None:
    b = parse_behaviour(DESIGN_EXAMPLE)
    assert isinstance(b, Behaviour)
    assert b.definitions == ("blink_clip", "main")
    assert b.inputs == frozenset()
    assert math.isinf(b.main.duration)
    onsets = blink_onsets(b.main, 40.0)
    assert len(onsets) >= 6
    gaps = np.diff(onsets)
    # each cycle: 0.2 s blink + uniform(2, 6) s rest
    assert np.all(gaps >= 2.2 - 0.02) and np.all(gaps <= 6.2 + 0.02)
    # re-drawn each cycle: the rests differ
    assert len({round(g, 2) for g in gaps}) == len(gaps)


def test_design_example_peak_is_one_at_key_time() -> None:
    b = parse_behaviour(DESIGN_EXAMPLE)
    assert b.main.sample(0.08).weight("blink") == pytest.approx(1.0)
    assert b.main.sample(0.0).weight("blink") == pytest.approx(0.0)
    assert b.main.sample(0.14).weight("blink") == pytest.approx(0.5)


def test_seed_makes_samples_reproducible_and_seeds_differ() -> None:
    a = blink_onsets(parse_behaviour(DESIGN_EXAMPLE).main, 30.0)
    b = blink_onsets(parse_behaviour(DESIGN_EXAMPLE).main, 30.0)
    c = blink_onsets(parse_behaviour(DESIGN_EXAMPLE, seed=8).main, 30.0)
    file_seed_8 = DESIGN_EXAMPLE.replace('seed="7"', 'seed="8"')
    d = blink_onsets(parse_behaviour(file_seed_8).main, 30.0)
    assert a == b
    assert a != c
    assert c == d  # the seed argument overrides the file's seed


def test_fresh_instances_are_independent_and_reproducible() -> None:
    b = parse_behaviour(DESIGN_EXAMPLE)
    first, second = b["main"], b["main"]
    assert first is not second and first is not b.main
    assert blink_onsets(first, 20.0) != blink_onsets(second, 20.0)
    # the k-th instance of a name is seeded the same way in every load
    x = parse_behaviour(DESIGN_EXAMPLE)
    y = parse_behaviour(DESIGN_EXAMPLE)
    assert blink_onsets(x["main"], 20.0) == blink_onsets(y["main"], 20.0)


def test_use_makes_independent_copies() -> None:
    text = doc(
        """<Zero name="rest" duration="uniform(1, 5)"/>
<Sequence name="main"><Use name="rest"/><Use name="rest"/><Use name="rest"/></Sequence>"""
    )
    main = parse_behaviour(text).main
    kids = list(main.children)
    assert len({id(k) for k in kids}) == 3
    durations = [k.duration for k in kids]
    assert len(set(durations)) == 3
    assert all(1.0 <= d <= 5.0 for d in durations)
    assert all(k.name == "rest" for k in kids)


def test_unused_definitions() -> None:
    assert parse_behaviour(DESIGN_EXAMPLE).unused == frozenset()
    b = parse_behaviour(CATALOGUE)
    assert "utterances" not in b.unused and "nod" not in b.unused and "half" in b.unused
    assert "idle" not in b.unused  # nested inside a used definition


def test_nested_names_can_be_used() -> None:
    text = doc(
        """<Sequence name="outer"><Zero name="inner" duration="2"/></Sequence>
<Loop name="main" count="2"><Use name="inner"/></Loop>"""
    )
    b = parse_behaviour(text)
    assert b.main.duration == pytest.approx(4.0)
    assert "inner" in b and b.names == {"outer", "inner", "main"}


# ---------------------------------------------------------------------- inputs
def test_input_binding_with_feed_sample_and_hold() -> None:
    text = doc(
        """<Keyframes name="smile" interpolation="step"><Key t="0" morph="happy" value="1"/>
</Keyframes>
<Blend name="main" weight="$w"><Zero/><Use name="smile"/></Blend>"""
    )
    b = parse_behaviour(text)
    assert b.inputs == frozenset({"w"})
    m = b.main
    assert m.sample(0.5).weight("happy") == pytest.approx(0.0)  # 0 before the first sample
    b.feed("w", 1.0, 0.25)
    b.feed("w", 2.0, 1.0)
    table = [(0.5, 0.0), (1.0, 0.25), (1.5, 0.25), (2.0, 1.0), (9.0, 1.0)]
    for t, expected in table:
        assert m.sample(t).weight("happy") == pytest.approx(expected), t


def test_input_default_and_root_time_under_time_transform() -> None:
    text = doc(
        """<Input name="g" default="0.5"/>
<Keyframes name="smile" interpolation="step"><Key t="0" morph="happy" value="1"/></Keyframes>
<TimeScale name="main" factor="4">
  <Blend><weight><Use name="g"/></weight><Zero/><Use name="smile"/></Blend>
</TimeScale>"""
    )
    b = parse_behaviour(text)
    assert b.inputs == frozenset({"g"})
    m = b.main
    assert m.sample(0.1).weight("happy") == pytest.approx(0.5)
    b.feed("g", 1.0, 0.9)
    # the child runs at 4x, but the input is read in the behaviour's own time
    assert m.sample(0.5).weight("happy") == pytest.approx(0.5)
    assert m.sample(1.0).weight("happy") == pytest.approx(0.9)


def test_feed_reaches_every_instance_and_unknown_inputs_are_ignored() -> None:
    text = doc('<Procedural name="main" function="look" joints="head" yaw="$yaw" pitch="0"/>')
    b = parse_behaviour(text)
    other = b["main"]
    b.feed("yaw", 0.0, 30.0)
    b.feed("not_used", 0.0, 1.0)
    for m in (b.main, other):
        q = m.sample(1.0).rotation("head")
        assert q == pytest.approx(quat.from_euler([0.0, 30.0, 0.0]))


def test_signal_instance_reads_inputs_at_its_own_time() -> None:
    b = parse_behaviour(doc('<Input name="x" default="2"/>\n<Zero name="main"/>'))
    signal = b.signal("x")
    with pytest.raises(KeyError, match="is a signal"):
        b["x"]
    b.feed("x", 1.0, 5.0)
    assert signal.sample(0.5) == 2.0
    assert signal.sample(1.5) == 5.0


def test_named_signal_binding() -> None:
    text = doc(
        """<Curve name="ramp" times="0 2" values="0 1"/>
<Keyframes name="smile" interpolation="step"><Key t="0" morph="happy" value="1"/></Keyframes>
<Blend name="main" weight="$ramp"><Zero/><Use name="smile"/></Blend>"""
    )
    b = parse_behaviour(text)
    assert b.inputs == frozenset()
    assert b.main.sample(1.0).weight("happy") == pytest.approx(0.5)


# ---------------------------------------------------------------------- values
@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("true", True),
        ("TRUE", True),
        ("True", True),
        ("1", True),
        ("false", False),
        ("False", False),
        ("FALSE", False),
        ("0", False),
    ],
)
def test_booleans_any_case(text: str, expected: bool) -> None:
    body = f"""<Keyframes name="k"><Key t="0" joint="head" euler="10 0 0"/>
<Key t="0" root="1 2 3"/></Keyframes>
<Mask name="main" joints="head" root="{text}"><Use name="k"/></Mask>"""
    pose = parse_behaviour(doc(body)).main.sample(0.0)
    assert pose.has_root_position is expected


@pytest.mark.parametrize(
    ("euler", "axis"),
    [("90 0 0", [1, 0, 0]), ("0 90 0", [0, 1, 0]), ("0 0 90", [0, 0, 1])],
)
def test_euler_keys_are_degrees(euler: str, axis: list[float]) -> None:
    body = f'<Keyframes name="main"><Key t="0" joint="head" euler="{euler}"/></Keyframes>'
    q = parse_behaviour(doc(body)).main.sample(0.0).rotation("head")
    s = math.sqrt(0.5)
    assert q == pytest.approx([axis[0] * s, axis[1] * s, axis[2] * s, s])


def test_root_keys() -> None:
    body = """<Keyframes name="main" interpolation="linear">
<Key t="0" root="0 0 0"/><Key t="2" root="0 0 1"/>
<Key t="0" root_euler="0 0 0"/><Key t="2" root_euler="0 90 0"/></Keyframes>"""
    pose = parse_behaviour(doc(body)).main.sample(1.0)
    assert pose.root_position == pytest.approx([0, 0, 0.5])
    assert pose.root_rotation == pytest.approx(quat.from_euler([0, 45, 0]))


def test_custom_morph_names_extend_the_layout() -> None:
    b = parse_behaviour(CATALOGUE)
    assert "myCustomMorph" in b.layout.morphs
    assert b.layout.n_joints == 55
    assert b.main.layout == b.layout


def test_clip_file_src_relative_to_the_behaviour(tmp_path) -> None:  # type: ignore[no-untyped-def]
    clip = ClipData(
        "wave",
        rotations={
            "rightUpperArm": Track(np.array([0.0, 1.0]), quat.from_euler([[0, 0, 0], [0, 0, 60]]))
        },
        weights={"happy": Track(np.array([0.0, 1.0]), np.array([0.0, 1.0]))},
    )
    (tmp_path / "clips").mkdir()
    save_clip_json(clip, tmp_path / "clips" / "wave.clip.json")
    (tmp_path / "behaviour.xml").write_text(
        doc('<Keyframes name="main" src="clips/wave.clip.json" interpolation="linear"/>')
    )
    b = load_behaviour(tmp_path / "behaviour.xml")
    pose = b.main.sample(0.5)
    assert pose.weight("happy") == pytest.approx(0.5)
    assert pose.rotation("rightUpperArm") == pytest.approx(quat.from_euler([0, 0, 30]))


def test_custom_clip_loader_registry(tmp_path) -> None:  # type: ignore[no-untyped-def]
    def fake_bvh(path, fragment):  # type: ignore[no-untyped-def]
        assert fragment is None
        return ClipData(path.stem, weights={"sad": Track(np.array([0.0]), np.array([0.7]))})

    text = doc('<Keyframes name="main" src="take.bvh"/>')
    with pytest.raises(BehaviourError, match="no clip loader"):
        parse_behaviour(text, base_dir=tmp_path)
    b = parse_behaviour(text, base_dir=tmp_path, loaders={".bvh": fake_bvh})
    assert b.main.sample(0.0).weight("sad") == pytest.approx(0.7)


def test_catalogue_uses_every_tag_and_runs_with_events() -> None:
    tags = set(SPECS)
    for tag in tags:
        assert f"<{tag} " in CATALOGUE or f"<{tag}>" in CATALOGUE, tag
    b = parse_behaviour(CATALOGUE)
    assert b.inputs == frozenset({"gaze_yaw", "pitch"})
    m = b.main
    for i in range(0, 600):
        t = i / 90
        if i == 90:
            m.send("nod", t)
        if i == 200:
            m.send("lean", t)
            b.feed("gaze_yaw", t, -10.0)
        pose = m.sample(t)
        assert np.allclose(np.linalg.norm(pose.rotations, axis=1), 1.0)
    for name in sorted(b.names):
        if name in ("ramp", "half", "gaze_yaw"):
            b.signal(name).sample(1.0)
        else:
            b[name].sample(1.0)  # every definition instantiates on its own


def test_load_behaviour_missing_file(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(BehaviourError, match="no such behaviour file"):
        load_behaviour(tmp_path / "nope.xml")


def test_bad_seed_argument() -> None:
    with pytest.raises(BehaviourError, match="seed"):
        parse_behaviour(DESIGN_EXAMPLE, seed=-1)


def test_unknown_definition_is_key_error() -> None:
    with pytest.raises(KeyError):
        parse_behaviour(DESIGN_EXAMPLE)["nope"]


def test_behaviour_error_is_value_error() -> None:
    with pytest.raises(ValueError):
        parse_behaviour(H + "</Behaviour>")


def test_extra_tags_extend_the_language() -> None:
    from woz_app.motion import Procedural
    from woz_app.motion.xmlfile import Attr, Children, TagSpec
    from woz_app.motion.xmlfile.values import NAME, NUMBER

    def build(b, node):  # type: ignore[no-untyped-def]
        joint, amp = str(node.get("joint")), float(node.get("amplitude"))

        def fn(t, values):  # type: ignore[no-untyped-def]
            from woz_app.motion import Pose

            q = quat.from_euler([amp * math.sin(t), 0.0, 0.0])
            return Pose.from_channels(rotations={joint: q}, layout=b.layout)

        return Procedural(fn, layout=b.layout, name=node.name)

    wiggle = TagSpec(
        "Wiggle",
        "motion",
        "primitive",
        "a test element",
        attrs=(
            Attr("joint", NAME, "joint", required=True, channels="joints"),
            Attr("amplitude", NUMBER, "degrees", default=5.0),
        ),
        children=Children(),
        build=build,
    )
    text = doc('<Loop name="main"><Wiggle joint="neck" amplitude="10"/></Loop>')
    with pytest.raises(BehaviourError, match="unknown element"):
        parse_behaviour(text)
    b = parse_behaviour(text, tags=[wiggle])
    q = b.main.sample(math.pi / 2).rotation("neck")
    assert q == pytest.approx(quat.from_euler([10.0, 0.0, 0.0]))
    with pytest.raises(BehaviourError, match="attribute 'amplitude'"):
        parse_behaviour(text.replace('"10"', '"ten"'), tags=[wiggle])
    with pytest.raises(ValueError, match="cannot be redefined"):
        parse_behaviour(text, tags=[TagSpec("Loop", "motion", "x", "x", build=build)])
