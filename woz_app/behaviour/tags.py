"""The behaviour package's elements of the XML language: the automatic behaviours.

:func:`behaviour_tags` returns ``<Utterances>`` (the utterance layer in the tree,
:mod:`~woz_app.behaviour.utterance_tag`), ``<Blink>``, ``<Smile>``, ``<Gaze>``,
``<Proxemics>``, ``<Posture>`` and ``<Nod>`` as
:class:`~woz_app.motion.xmlfile.schema.TagSpec` entries for
:func:`woz_app.motion.parse_behaviour` / :func:`~woz_app.motion.load_behaviour` (``tags=``).
Every behaviour built from them records its decisions in the one :class:`DecisionLog` given,
which the runtime drains into the session log.

>>> from woz_app.motion import parse_behaviour
>>> log = DecisionLog()
>>> b = parse_behaviour('<Behaviour version="1"><Blink name="main"/></Behaviour>',
...                     tags=behaviour_tags(log))
>>> type(b.main).__name__, sorted(b.inputs)
('Blink', [])
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from woz_app.behaviour import blink, gaze, nod, posture, proxemics, smile, utterance_tag
from woz_app.behaviour.automatic import DecisionLog
from woz_app.behaviour.utterance_tag import UtteranceSetup
from woz_app.motion import Behaviour, ClipLoader, ClipLoaders
from woz_app.motion import load_behaviour as _load_behaviour
from woz_app.motion import parse_behaviour as _parse_behaviour
from woz_app.motion.xmlfile.schema import TagSpec

__all__ = [
    "AUTOMATIC_CATEGORY",
    "behaviour_tags",
    "load_behaviour",
    "parse_behaviour",
]

AUTOMATIC_CATEGORY = ("automatic", "Automatic behaviours")
"""The documentation category of the behaviour package's tags (key, title)."""


def behaviour_tags(
    decisions: DecisionLog, utterances: UtteranceSetup | None = None
) -> tuple[TagSpec, ...]:
    """Return the behaviour package's tags, recording decisions into ``decisions``.

    ``utterances``: the character's mouth, expressions and clips for ``<Utterances>``
    (``None``: a layer without a mouth, enough to validate a file).
    """
    return (
        *utterance_tag.xml_tags(utterances),
        *blink.xml_tags(decisions),
        *smile.xml_tags(decisions),
        *gaze.xml_tags(decisions),
        *proxemics.xml_tags(decisions),
        *posture.xml_tags(decisions),
        *nod.xml_tags(decisions),
    )


def load_behaviour(
    path: str | Path,
    seed: int | None = None,
    *,
    decisions: DecisionLog | None = None,
    loaders: ClipLoaders | Mapping[str, ClipLoader] | None = None,
    utterances: UtteranceSetup | None = None,
) -> Behaviour:
    """Load a behaviour file with the automatic behaviours in the language.

    As :func:`woz_app.motion.load_behaviour`, with :func:`behaviour_tags` added; the
    behaviours record their decisions into ``decisions`` (default: a fresh log, reachable as
    each behaviour's ``decisions``).

    Raises
    ------
    BehaviourError
        For an unreadable or invalid file (the message names the file, line and element).
    """
    log = decisions if decisions is not None else DecisionLog()
    return _load_behaviour(path, seed, loaders=loaders, tags=behaviour_tags(log, utterances))


def parse_behaviour(
    text: str | bytes,
    base_dir: str | Path | None = None,
    seed: int | None = None,
    *,
    decisions: DecisionLog | None = None,
    loaders: ClipLoaders | Mapping[str, ClipLoader] | None = None,
    file: str | None = None,
    utterances: UtteranceSetup | None = None,
) -> Behaviour:
    """Parse behaviour XML with the automatic behaviours in the language.

    As :func:`woz_app.motion.parse_behaviour`, with :func:`behaviour_tags` added (see
    :func:`load_behaviour`).
    """
    log = decisions if decisions is not None else DecisionLog()
    return _parse_behaviour(
        text, base_dir, seed, file=file, loaders=loaders, tags=behaviour_tags(log, utterances)
    )
