"""Implementation of the XML behaviour language.

Parsing (:mod:`.tree`), the schema (:mod:`.schema`, :mod:`.tags`), validation (:mod:`.document`),
building (:mod:`.build`) and saving (:mod:`.writer`).  The public entry points are in
:mod:`woz_app.motion.behaviour_file`; the names below are what a package needs to add its own
elements (``parse_behaviour(..., tags=[TagSpec(...)])``).
"""

from __future__ import annotations

from woz_app.motion.xmlfile.schema import Attr, Children, Node, SpecError, TagSpec

__all__ = ["Attr", "Children", "Node", "SpecError", "TagSpec"]
