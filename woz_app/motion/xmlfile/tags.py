"""The complete tag table of the behaviour language: tag name → :class:`TagSpec`."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from woz_app.motion.xmlfile.schema import TagSpec
from woz_app.motion.xmlfile.tags_basic import BASIC_SPECS
from woz_app.motion.xmlfile.tags_choice import CHOICE_SPECS
from woz_app.motion.xmlfile.tags_lookat import LOOKAT_SPECS

__all__ = ["SPECS"]

SPECS: Mapping[str, TagSpec] = MappingProxyType(
    {spec.tag: spec for spec in (*BASIC_SPECS, *LOOKAT_SPECS, *CHOICE_SPECS)}
)
"""Every element of the language by tag, in documentation order."""
