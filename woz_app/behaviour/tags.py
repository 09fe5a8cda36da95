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

from woz_app.behaviour import blink, gaze, nod, posture, proxemics, smile
from woz_app.behaviour.automatic import DecisionLog
from woz_app.motion.xmlfile.schema import TagSpec

__all__ = ["AUTOMATIC_CATEGORY", "behaviour_tags"]

AUTOMATIC_CATEGORY = ("automatic", "Automatic behaviours")
"""The documentation category of the behaviour package's tags (key, title)."""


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
