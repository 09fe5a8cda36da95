"""The ``<Utterances>`` element: the utterance layer as part of the behaviour tree.

A behaviour file may place the layer that plays the wizard's utterances (lips, gestures and
expression, on the audio clock: :class:`~woz_app.behaviour.utterance_layer.UtteranceLayer`)
in its own tree, so that the whole character — idle, automatic behaviours and speech — is one
tree, and the author decides what lies under the speech::

    <Utterances name="main">
      <Add> …idle, Gaze, Nod, Blink… </Add>
    </Utterances>

The desk and ``woz-app simulate`` find that layer (:func:`find_utterance_layer`) and play the
utterances through it; a tree without one is wrapped in a layer as before.  The layer needs to
know the character's mouth (its viseme → morph map), its expressions and its gesture clips:
the loader passes them as an :class:`UtteranceSetup` (``woz-app check`` builds it without one,
with an empty mouth).  Put it at the top of ``main``: it is stateful and plays one utterance
at a time, and a behaviour should hold one.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from woz_app.behaviour.utterance_layer import DEFAULT_FADE_S, UtteranceLayer
from woz_app.behaviour.viseme_map import VisemeMap
from woz_app.motion import ClipData, Motion
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Children, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import POSITIVE

__all__ = ["UtteranceSetup", "find_utterance_layer", "xml_tags"]


@dataclass(frozen=True, slots=True)
class UtteranceSetup:
    """What the utterance layer must know of the character.

    Attributes
    ----------
    visemes
        The viseme → mouth-morph map (``character.toml [visemes]``, or guessed from the
        morph names).
    morphs
        The character's morph names (its expressions join the layout).
    clips
        The gesture clips utterances may play.
    """

    visemes: VisemeMap
    morphs: tuple[str, ...] = ()
    clips: tuple[ClipData, ...] = ()

    @classmethod
    def of(
        cls,
        table: Mapping[str, Mapping[str, float]] | None,
        morphs: Iterable[str],
        clips: Iterable[ClipData] = (),
    ) -> UtteranceSetup:
        """Return the setup of a character with viseme ``table``, ``morphs`` and ``clips``."""
        names = tuple(morphs)
        return cls(VisemeMap.for_character(table, names), names, tuple(clips))


def find_utterance_layer(motion: Motion) -> UtteranceLayer | None:
    """Return the first utterance layer in ``motion``'s tree (depth first), or ``None``."""
    for node in motion.walk():
        if isinstance(node, UtteranceLayer):
            return node
    return None


def _check(node: Node) -> None:
    fade = node.values.get("fade_s")
    if fade is not None and not 0.0 < float(fade) <= 5.0:
        raise SpecError(f"{fade} must be more than 0 and at most 5 seconds", "fade_s")


def xml_tags(setup: UtteranceSetup | None = None) -> tuple[TagSpec, ...]:
    """Return the ``<Utterances>`` tag, building layers with ``setup`` (``None``: no mouth)."""
    chosen = setup if setup is not None else UtteranceSetup(VisemeMap.for_morphs(()))

    def build(b: Builder, node: Node) -> Motion:
        (child,) = b.children(node)
        return UtteranceLayer(
            child,
            chosen.visemes,
            morphs=chosen.morphs,
            clips=chosen.clips,
            fade_s=float(node.get("fade_s")),
            name=node.name,
        )

    return (
        TagSpec(
            "Utterances",
            "motion",
            "automatic",
            "The layer that plays the wizard's utterances (lips from the viseme track, "
            "gestures, the expression) over its child, on the audio's clock, with smooth "
            "interrupts.  Place it at the top of `main` to make speech part of the tree "
            "(the desk and `woz-app simulate` play utterances through it; without one they "
            "wrap the tree in a layer).  Its `speaking` state is the `$character.speaking` "
            "input the other behaviours read.",
            attrs=(
                Attr(
                    "fade_s",
                    POSITIVE,
                    "cross-fade of an interrupt or a switch between utterances (0–5)",
                    default=DEFAULT_FADE_S,
                    units="s",
                ),
            ),
            children=Children(1, 1, doc="one motion: the behaviour the utterances lie over"),
            example='<Utterances name="main"><Zero duration="1"/></Utterances>',
            build=build,
            check=_check,
        ),
    )
