"""Generate the tag reference of ``docs/living-character.md`` from the behaviour package's tags.

``python -m woz_app.behaviour.docgen docs/living-character.md`` rewrites the part of the file
between the ``BEGIN``/``END`` markers; a test checks it is current.
"""

from __future__ import annotations

import sys
from pathlib import Path

from woz_app.behaviour.automatic import DecisionLog
from woz_app.behaviour.tags import AUTOMATIC_CATEGORY, behaviour_tags
from woz_app.motion.xmlfile.docgen import render_tags, splice_generated

__all__ = ["BEGIN", "END", "render_behaviour_reference", "update_file"]

BEGIN = "<!-- BEGIN GENERATED BEHAVIOUR TAGS (python -m woz_app.behaviour.docgen FILE) -->"
END = "<!-- END GENERATED BEHAVIOUR TAGS -->"


def render_behaviour_reference() -> str:
    """Return the Markdown reference of the automatic behaviours' tags (between the markers)."""
    return render_tags(behaviour_tags(DecisionLog()), (AUTOMATIC_CATEGORY,), BEGIN, END)


def update_file(path: Path) -> bool:
    """Rewrite the generated part of ``path``; return whether it changed."""
    return splice_generated(path, BEGIN, END, render_behaviour_reference())


if __name__ == "__main__":
    for name in sys.argv[1:]:
        update_file(Path(name))
