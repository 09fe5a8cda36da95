"""The behaviour package's elements of the XML language: the automatic behaviours.

:func:`behaviour_tags` returns ``<Blink>``, ``<Smile>``, ``<Gaze>``, ``<Proxemics>``,
``<Posture>`` and ``<Nod>`` as :class:`~woz_app.motion.xmlfile.schema.TagSpec` entries for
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

import sys
from collections.abc import Mapping
from pathlib import Path

from woz_app.behaviour import blink, gaze, nod, posture, proxemics, smile
from woz_app.behaviour.automatic import DecisionLog
from woz_app.motion import Behaviour, ClipLoader, ClipLoaders
from woz_app.motion import load_behaviour as _load_behaviour
from woz_app.motion import parse_behaviour as _parse_behaviour
from woz_app.motion.xmlfile.docgen import render_tags, splice_generated
from woz_app.motion.xmlfile.schema import TagSpec

__all__ = [
    "AUTOMATIC_CATEGORY",
    "BEGIN",
    "END",
    "behaviour_tags",
    "load_behaviour",
    "parse_behaviour",
    "render_behaviour_reference",
    "update_file",
]

AUTOMATIC_CATEGORY = ("automatic", "Automatic behaviours")
"""The documentation category of the behaviour package's tags (key, title)."""

BEGIN = "<!-- BEGIN GENERATED BEHAVIOUR TAGS (python -m woz_app.behaviour.tags FILE) -->"
END = "<!-- END GENERATED BEHAVIOUR TAGS -->"


def behaviour_tags(decisions: DecisionLog) -> tuple[TagSpec, ...]:
    """Return the automatic behaviours' tags, recording decisions into ``decisions``."""
    return (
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
    return _load_behaviour(path, seed, loaders=loaders, tags=behaviour_tags(log))


def parse_behaviour(
    text: str | bytes,
    base_dir: str | Path | None = None,
    seed: int | None = None,
    *,
    decisions: DecisionLog | None = None,
    loaders: ClipLoaders | Mapping[str, ClipLoader] | None = None,
    file: str | None = None,
) -> Behaviour:
    """Parse behaviour XML with the automatic behaviours in the language.

    As :func:`woz_app.motion.parse_behaviour`, with :func:`behaviour_tags` added (see
    :func:`load_behaviour`).
    """
    log = decisions if decisions is not None else DecisionLog()
    return _parse_behaviour(
        text, base_dir, seed, file=file, loaders=loaders, tags=behaviour_tags(log)
    )


def render_behaviour_reference() -> str:
    """Return the Markdown reference of the automatic behaviours' tags (between the markers)."""
    return render_tags(behaviour_tags(DecisionLog()), (AUTOMATIC_CATEGORY,), BEGIN, END)


def update_file(path: Path) -> bool:
    """Rewrite the generated part of ``path``; return whether it changed."""
    return splice_generated(path, BEGIN, END, render_behaviour_reference())


if __name__ == "__main__":
    for name in sys.argv[1:]:
        update_file(Path(name))
