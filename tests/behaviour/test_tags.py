"""The behaviour package's tags: one set for the language, documented in
docs/living-character.md (generated), each example loads, and Ada's behaviour uses them all."""

from __future__ import annotations

import pytest

from tests.paths import REPO_ROOT
from woz_app.behaviour.automatic import AutomaticBehaviour, DecisionLog
from woz_app.behaviour.docgen import BEGIN, END, render_behaviour_reference
from woz_app.behaviour.tags import behaviour_tags
from woz_app.behaviour.utterance_layer import UtteranceLayer
from woz_app.behaviour.utterance_tag import find_utterance_layer
from woz_app.motion import load_behaviour, parse_behaviour
from woz_app.motion.xmlfile.tags import SPECS

DOC = REPO_ROOT / "docs" / "living-character.md"
ADA = REPO_ROOT / "characters" / "ada"
TAGS = {spec.tag: spec for spec in behaviour_tags(DecisionLog())}


def test_the_six_behaviours_and_the_utterance_layer_are_tags_outside_the_core_language() -> None:
    assert set(TAGS) == {"Utterances", "Blink", "Smile", "Gaze", "Proxemics", "Posture", "Nod"}
    assert not set(TAGS) & set(SPECS)
    assert {spec.category for spec in TAGS.values()} == {"automatic"}


def test_the_doc_reference_is_generated_from_the_tags() -> None:
    text = DOC.read_text(encoding="utf-8")
    generated = text[text.index(BEGIN) : text.index(END) + len(END)]
    assert generated == render_behaviour_reference(), (
        "regenerate: python -m woz_app.behaviour.docgen docs/living-character.md"
    )
    for tag, spec in TAGS.items():
        assert f"### `<{tag}>`" in text
        for attr in spec.attrs:
            assert f"`{attr.name}`" in generated


@pytest.mark.parametrize("tag", sorted(TAGS))
def test_each_example_loads_and_records_into_the_log(tag: str) -> None:
    spec = TAGS[tag]
    log = DecisionLog()
    example = spec.example.replace(' name="', ' name="main_', 1)
    text = f'<Behaviour version="1" seed="3"><Add name="main">{example}</Add></Behaviour>'
    behaviour = parse_behaviour(text, ADA, tags=behaviour_tags(log))
    if tag == "Utterances":
        assert any(isinstance(n, UtteranceLayer) for n in behaviour.main.walk())
        return
    found = [n for n in behaviour.main.walk() if isinstance(n, AutomaticBehaviour)]
    assert len(found) == 1 and found[0].decisions is log


def test_ada_composes_every_automatic_behaviour_in_one_tree() -> None:
    log = DecisionLog()
    behaviour = load_behaviour(ADA / "behaviour.xml", tags=behaviour_tags(log))
    layer = find_utterance_layer(behaviour.main)
    assert layer is not None  # speech is part of the tree, over every behaviour
    assert find_utterance_layer(layer.base) is None
    kinds = {n.kind for n in behaviour.main.walk() if isinstance(n, AutomaticBehaviour)}
    assert kinds == {"blink", "smile", "gaze", "proxemics", "posture", "nod"}
    assert {
        "participant.position",
        "participant.speaking",
        "participant.posture_shift",
        "character.speaking",
    } <= behaviour.inputs
