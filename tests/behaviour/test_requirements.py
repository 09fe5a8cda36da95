"""missing_for: which automatic behaviours a character cannot show, one line each.

Real characters: the bundled Ada (everything), the test data's robot RiggedFigure (no eyes,
no morphs), a synthetic quadruped (no humanoid bones at all) and a VRM with its own morphs.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.render.quadruped import write_quadruped
from woz_app.behaviour import parse_behaviour
from woz_app.behaviour.requirements import behaviours_in, missing_for
from woz_app.character.character_file import load_character
from woz_app.control import behaviour_loaders

ROOT = Path(__file__).resolve().parents[2]
ADA = ROOT / "characters" / "ada"
DATA = ROOT / "tests" / "data"


@pytest.fixture(scope="module")
def characters(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dog")
    return {
        "ada": load_character(ADA),
        "robot": load_character(DATA / "gltf" / "RiggedFigure.glb"),
        "dog": load_character(write_quadruped(folder / "dog.glb")),
        "vrm": load_character(DATA / "vrm" / "vrm1" / "expression_migration.vrm"),
    }


def _behaviour(body: str, character):
    return parse_behaviour(
        f'<Behaviour version="1"><Add name="main">{body}</Add></Behaviour>',
        base_dir=ADA,
        loaders=behaviour_loaders(character),
    )


ALL = (
    '<Posture name="posture"><Keyframes src="clips/posture_weight_left.clip.json"/></Posture>'
    '<Nod name="nod"/><Gaze name="gaze"/><Blink name="blink"/><Smile name="smile"/>'
)


@pytest.mark.parametrize(
    ("who", "expected"),
    [
        ("ada", []),
        (
            "robot",
            [
                "Gaze turns the head only: the character has no eye bones (leftEye, rightEye)",
                "Blink is off: the character has no morph or expression named 'blink'",
                "Smile is off: the character has no morph or expression named 'happy'",
            ],
        ),
        (
            "dog",
            [
                "Posture is off: the character has none of the bones its clips move",
                "Nod is off: the character has no neck or head bone",
                "Gaze is off: the character has no head or eye bones (neck, head, leftEye, "
                "rightEye)",
                "Blink is off: the character has no morph or expression named 'blink'",
                "Smile is off: the character has no morph or expression named 'happy'",
            ],
        ),
    ],
)
def test_each_behaviour_the_character_cannot_show_is_named_once(characters, who, expected):
    character = characters[who]
    assert missing_for(_behaviour(ALL, character), character) == expected


@pytest.mark.parametrize(
    ("body", "who", "expected"),
    [
        ('<Nod name="nod" joints="head"/>', "dog", ["Nod is off: the character has no head bone"]),
        ('<Nod name="nod" joints="neck head"/>', "robot", []),  # it has both
        (
            '<Blink name="blink" morphs="blinkLeft blinkRight"/>',
            "ada",
            [],
        ),
        (
            '<Blink name="blink" morphs="blinkLeft winkOther"/>',
            "ada",
            ["Blink is partly off: the character has no morph or expression named 'winkOther'"],
        ),
        ('<Smile name="grin" morph="relaxed"/>', "ada", []),
        (
            '<Smile name="grin" morph="grin"/>',
            "ada",
            ["Smile 'grin' is off: the character has no morph or expression named 'grin'"],
        ),
        (
            '<Gaze name="gaze" mode="expression"/>',
            "dog",
            [
                "Gaze is off: the character has no head or look expressions (neck, head, "
                "lookLeft, lookRight, lookUp, lookDown)"
            ],
        ),
        ('<Gaze name="gaze" head_joints="head"/>', "ada", []),
        (  # the root only: nothing needed
            '<Proxemics name="proxemics"><Keyframes src="clips/step_forward.clip.json"/>'
            "</Proxemics>",
            "dog",
            [],
        ),
    ],
)
def test_parameters_decide_what_is_needed(characters, body, who, expected):
    character = characters[who]
    assert missing_for(_behaviour(body, character), character) == expected


def test_each_behaviour_is_named_and_a_shared_one_counted_once(characters):
    dog = characters["dog"]
    behaviour = _behaviour('<Gaze name="gaze"/><Gaze name="gaze2"/>', dog)
    assert len(list(behaviours_in(behaviour))) == 2
    lines = missing_for(behaviour, dog)
    assert len(lines) == 2  # named apart: Gaze and Gaze 'gaze2'
    assert lines[1].startswith("Gaze 'gaze2' is off")
    same = _behaviour('<Gaze name="gaze"/><Use name="gaze"/>', dog)  # one motion used twice
    assert len(missing_for(same, dog)) == 1


def test_the_bundled_behaviour_runs_whole_on_ada_and_is_walked_to_every_behaviour(characters):
    from woz_app.behaviour import load_behaviour

    ada = characters["ada"]
    behaviour = load_behaviour(ADA / "behaviour.xml", loaders=behaviour_loaders(ada))
    kinds = {type(b).__name__ for b in behaviours_in(behaviour)}
    assert kinds >= {"Gaze", "Nod", "Posture", "Blink", "Smile", "Proxemics"}
    assert missing_for(behaviour, ada) == []
    assert missing_for(behaviour.main, ada) == []
