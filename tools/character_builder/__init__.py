"""The builder of the bundled character (``characters/ada``), from code only.

``python -m tools.character_builder [OUT_DIR]`` writes ``ada.glb`` (VRM 1.0), its
``character.toml``, ``behaviour.xml`` and ``clips/*.clip.json``.  The body is modelled as
signed distance fields (smooth unions of ellipsoids and round cones), meshed by surface nets
with gradient normals (finer round the lips); eyes, lids, brows, teeth, gums and the tongue are
parametric, and the mouth cavity is grown from the lips' slit so that skin and cavity are one
closed surface.  The build is deterministic.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from tools.character_builder.assemble import build_pieces
from tools.character_builder.clips import clip_documents
from tools.character_builder.export import CHARACTER_NAME, to_glb
from tools.character_builder.face import MORPHS
from tools.character_builder.files import behaviour_xml, character_toml, readme

__all__ = ["build_character"]

_LOG = logging.getLogger(__name__)


def build_character(out_dir: str | Path) -> Path:
    """Write the bundled character into ``out_dir`` (created if needed); return the .glb path."""
    out = Path(out_dir)
    (out / "clips").mkdir(parents=True, exist_ok=True)
    pieces = build_pieces()
    glb = out / f"{CHARACTER_NAME.lower()}.glb"
    glb.write_bytes(to_glb(pieces))
    docs = clip_documents()
    for name, doc in docs.items():
        (out / "clips" / f"{name}.clip.json").write_text(
            json.dumps(doc, indent=1, sort_keys=False) + "\n", encoding="utf-8"
        )
    (out / "character.toml").write_text(
        character_toml(CHARACTER_NAME, glb.name, docs), encoding="utf-8"
    )
    (out / "behaviour.xml").write_text(behaviour_xml(), encoding="utf-8")
    (out / "README.md").write_text(readme(CHARACTER_NAME, docs, MORPHS), encoding="utf-8")
    _LOG.info("wrote %s (%d pieces, %d clips)", glb, len(pieces), len(docs))
    return glb
