"""Which morphs shape the mouth for each of the 15 Oculus visemes (DESIGN §3.1, §4).

A character's ``character.toml`` maps each viseme to morph weights (``[visemes]``, read by
:func:`woz_app.character.character_file.read_character_file` into
``Character.settings["visemes"]``)::

    [visemes]
    PP = { lipsClosed = 1.0 }
    E = { ee = 0.8, aa = 0.3 }

A :class:`VisemeMap` holds that table as a ``(15, n)`` array over its *mouth morphs* (every
morph any viseme names), so the lips of one frame are one row lookup and one blend.  A viseme
the table leaves out shows the mouth at rest (all mouth morphs 0), as ``sil`` does.  Without a
table, :meth:`VisemeMap.for_morphs` picks one from the morph names: one ``viseme_<name>`` morph
per viseme (Ready Player Me, Oculus rigs), else VRM's five vowels (:data:`VRM_VOWEL_TABLE`).

>>> m = VisemeMap.from_table({"PP": {"lipsClosed": 1.0}, "aa": {"aa": 1.0}})
>>> m.morphs, m.weights("PP"), m.weights("sil")
(('lipsClosed', 'aa'), {'lipsClosed': 1.0, 'aa': 0.0}, {'lipsClosed': 0.0, 'aa': 0.0})

Pure: no clock, no I/O.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from woz_app.motion.names import VISEMES
from woz_app.motion.pose import FloatArray

__all__ = ["VRM_VOWEL_TABLE", "VisemeMap", "viseme_index"]

_INDEX: Mapping[str, int] = MappingProxyType({name: i for i, name in enumerate(VISEMES)})

VRM_VOWEL_TABLE: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        "sil": {},
        "PP": {},
        "FF": {"ih": 0.3},
        "TH": {"aa": 0.2, "ih": 0.3},
        "DD": {"aa": 0.3, "ih": 0.3},
        "kk": {"aa": 0.3, "ih": 0.3},
        "CH": {"ou": 0.4, "ee": 0.3},
        "SS": {"ih": 0.5, "ee": 0.3},
        "nn": {"aa": 0.2, "ih": 0.4},
        "RR": {"ou": 0.5, "oh": 0.2},
        "aa": {"aa": 1.0},
        "E": {"ee": 0.8, "aa": 0.3},
        "ih": {"ih": 0.9},
        "oh": {"oh": 1.0},
        "ou": {"ou": 1.0},
    }
)
"""The 15 visemes on VRM's vowel expressions ``aa ih ou ee oh`` (closed lips are the rest)."""

_RPM_NAMES = {"ih": ("I", "ih"), "oh": ("O", "oh"), "ou": ("U", "ou")}


def viseme_index(name: str) -> int:
    """Return the Oculus index 0–14 of viseme ``name`` (exact spelling, e.g. ``"kk"``).

    Raises
    ------
    KeyError
        Not one of the 15 names.
    """
    return _INDEX[name]


@dataclass(frozen=True, slots=True, eq=False)
class VisemeMap:
    """Viseme → mouth-morph weights, as a table over the mouth morphs.

    Attributes
    ----------
    morphs
        The mouth morphs, in column order (each named by at least one viseme).
    table
        ``(15, len(morphs))`` read-only weights, one row per viseme in Oculus order.
    """

    morphs: tuple[str, ...]
    table: FloatArray

    @classmethod
    def from_table(
        cls,
        table: Mapping[str, Mapping[str, float]],
        known_morphs: Collection[str] | None = None,
    ) -> VisemeMap:
        """Build the map from ``character.toml``'s ``[visemes]`` (viseme → morph → weight).

        Viseme names that are not Oculus names are ignored (the character file rejects them);
        with ``known_morphs``, morphs the model lacks are left out (the character loader warns
        about them).
        """
        morphs: list[str] = []
        for targets in table.values():
            for morph in targets:
                if morph not in morphs and (known_morphs is None or morph in known_morphs):
                    morphs.append(morph)
        column = {m: k for k, m in enumerate(morphs)}
        values = np.zeros((len(VISEMES), len(morphs)))
        for name, targets in table.items():
            row = _INDEX.get(name)
            if row is None:
                continue
            for morph, weight in targets.items():
                if morph in column:
                    values[row, column[morph]] = float(weight)
        values.setflags(write=False)
        return cls(tuple(morphs), values)

    @classmethod
    def for_morphs(cls, morph_names: Collection[str]) -> VisemeMap:
        """Choose a map for a model without a ``[visemes]`` table, from its morph names.

        One ``viseme_<name>`` morph per viseme when the model has them (``viseme_I``/``O``/``U``
        accepted for ``ih``/``oh``/``ou``), else :data:`VRM_VOWEL_TABLE` on the vowels the
        model has; an empty map (the mouth is not animated) when it has neither.
        """
        names = set(morph_names)
        direct: dict[str, dict[str, float]] = {}
        for viseme in VISEMES:
            for spelling in _RPM_NAMES.get(viseme, (viseme,)):
                morph = f"viseme_{spelling}"
                if morph in names:
                    direct[viseme] = {morph: 1.0}
                    break
        if len(direct) >= 10:
            direct.pop("sil", None)  # the rest is all zeros, not a shape to blend in
            return cls.from_table(direct)
        return cls.from_table(VRM_VOWEL_TABLE, names)

    @classmethod
    def for_character(
        cls, table: Mapping[str, Mapping[str, float]] | None, morph_names: Collection[str]
    ) -> VisemeMap:
        """Use the character's own ``[visemes]`` table when it has one, else :meth:`for_morphs`."""
        if table:
            return cls.from_table(table, morph_names)
        return cls.for_morphs(morph_names)

    def row(self, viseme: str) -> FloatArray:
        """Return the mouth-morph weights of ``viseme`` (read-only ``(len(morphs),)``)."""
        out: FloatArray = self.table[_INDEX[viseme]]
        return out

    def weights(self, viseme: str) -> dict[str, float]:
        """Return ``{morph: weight}`` of ``viseme`` over every mouth morph."""
        return {m: float(w) for m, w in zip(self.morphs, self.row(viseme), strict=True)}
