"""docs/behaviour-language.md covers every tag, is generated from the schema, and its examples
load."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from woz_app.motion import parse_behaviour
from woz_app.motion.xmlfile.docgen import BEGIN, END, render_reference
from woz_app.motion.xmlfile.tags import SPECS

DOC = Path(__file__).resolve().parents[2] / "docs" / "behaviour-language.md"

HELPERS = {
    "nod": '<Keyframes name="nod"><Key t="0" joint="head" euler="0 0 0"/>'
    '<Key t="0.6" joint="head" euler="10 0 0"/></Keyframes>',
    "idle": '<Keyframes name="idle"><Key t="0" joint="neck" euler="0 0 0"/>'
    '<Key t="2" joint="head" euler="2 0 0"/></Keyframes>',
    "smile": '<Keyframes name="smile"><Key t="0" morph="happy" value="0"/>'
    '<Key t="1" morph="happy" value="1"/></Keyframes>',
    "happy_face": '<Keyframes name="happy_face"><Key t="0" morph="happy" value="1"/></Keyframes>',
    "sad_face": '<Keyframes name="sad_face"><Key t="0" morph="sad" value="1"/></Keyframes>',
    "lean_clip": '<Keyframes name="lean_clip"><Key t="0" joint="spine" euler="5 0 0"/></Keyframes>',
    "step": '<Keyframes name="step"><Key t="0" root="0 0 0"/><Key t="1" root="0 0 0.3"/>'
    "</Keyframes>",
    "blink_clip": '<Keyframes name="blink_clip"><Key t="0" morph="blink" value="0"/>'
    '<Key t="0.1" morph="blink" value="1"/></Keyframes>',
    "blink_then_rest": '<Sequence name="blink_then_rest"><Use name="blink_clip"/>'
    '<Zero duration="1"/></Sequence>',
}


def test_doc_reference_is_generated_from_the_schema() -> None:
    text = DOC.read_text(encoding="utf-8")
    generated = text[text.index(BEGIN) : text.index(END) + len(END)]
    assert generated == render_reference(), (
        "regenerate: python -m woz_app.motion.xmlfile.docgen docs/behaviour-language.md"
    )


def test_doc_mentions_every_tag_and_attribute() -> None:
    text = DOC.read_text(encoding="utf-8")
    for tag, spec in SPECS.items():
        assert f"### `<{tag}>`" in text, tag
        for attr in spec.attrs:
            assert f"`{attr.name}`" in text


def _write_clips(folder: Path) -> None:
    (folder / "clips").mkdir()
    for name, angle in (("idle_a", 5), ("idle_b", 8)):
        doc = {
            "format": "woz-clip",
            "version": 1,
            "joints": {
                "head": {"times": [0, 1, 2], "euler": [[0, 0, 0], [angle, 0, 0], [0, angle, 0]]}
            },
        }
        (folder / "clips" / f"{name}.clip.json").write_text(json.dumps(doc))


@pytest.mark.parametrize("tag", [t for t, s in SPECS.items() if s.example], ids=lambda t: str(t))
def test_examples_load(tag: str, tmp_path: Path) -> None:
    _write_clips(tmp_path)
    example = SPECS[tag].example
    if tag == "Use":
        example = f'<Loop name="main">{example}</Loop>'
    defined = set(re.findall(r'<(?!Use\b)(?!State\b)\w+[^>]*?\bname="([^"]+)"', example))
    body = [h for name, h in HELPERS.items() if name not in defined]
    body.append(example)
    if "main" not in defined:
        body.append('<Zero name="main"/>')
    text = '<Behaviour version="1">\n' + "\n".join(body) + "\n</Behaviour>"
    behaviour = parse_behaviour(text, base_dir=tmp_path)
    for name in defined:
        if SPECS[tag].produces == "signal":
            behaviour.signal(name).sample(0.5)
        else:
            behaviour[name].sample(0.5)


def test_every_complete_file_in_the_doc_loads() -> None:
    text = DOC.read_text(encoding="utf-8")
    blocks = re.findall(r"```xml\n(.*?)```", text, flags=re.S)
    files = [b for b in blocks if b.lstrip().startswith("<Behaviour")]
    assert len(files) >= 5
    for block in files:
        behaviour = parse_behaviour(block)
        for i in range(90):
            behaviour.main.sample(i / 30)


def _recipe(word: str) -> str:
    text = DOC.read_text(encoding="utf-8")
    blocks = re.findall(r"```xml\n(.*?)```", text, flags=re.S)
    return next(b for b in blocks if b.lstrip().startswith("<Behaviour") and word in b)


def test_recipe_utterance_plays_once_and_returns() -> None:
    m = parse_behaviour(_recipe('name="greeting"')).main
    peak = 0.0
    for i in range(0, 5 * 90):
        t = i / 90
        if i == 90:
            m.send("greeting", t)
        pose = m.sample(t)
        if t < 1.0:
            assert pose.weight("aa") == 0.0
        elif t < 2.0:
            peak = max(peak, pose.weight("aa"))
    assert peak > 0.5
    assert pose.weight("aa") == 0.0 and pose.weight("oh") == 0.0


def test_recipe_posture_follows_events() -> None:
    from woz_app.motion import quat

    m = parse_behaviour(_recipe("participant_leans")).main
    m.sample(0.0)
    m.send("participant_leans", 0.5)
    for i in range(1, 4 * 90):
        pose = m.sample(0.5 + i / 90)
    assert float(quat.angle(pose.rotation("spine"), quat.from_euler([8, 0, 0]))) < 1e-6
