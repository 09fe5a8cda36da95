"""The live parameters of an automatic behaviour as attributes of its XML element.

Every behaviour element (``<Blink>``, ``<Gaze>`` …) takes its live parameters as attributes
of the same names, plus ``enabled`` (a boolean: ``true``/``false`` or ``1``/``0``);
:func:`parameter_attrs` makes those attributes from the behaviour's
:class:`~woz_app.behaviour.automatic.ParameterSpec` list and :func:`parameter_values` reads
them back, range-checked, for the behaviour's constructor.  A value outside its range raises
:class:`~woz_app.motion.xmlfile.schema.SpecError` naming the attribute, so the loader's
message names the file, line, element and attribute.
"""

from __future__ import annotations

from collections.abc import Sequence

from woz_app.behaviour.automatic import ENABLED, ParameterError, ParameterSpec
from woz_app.motion.xmlfile.schema import Attr, Node, SpecError
from woz_app.motion.xmlfile.values import BOOL, NUMBER

__all__ = ["ENABLED_ATTR", "parameter_attrs", "parameter_values"]

ENABLED_ATTR = Attr(ENABLED, BOOL, "whether the behaviour starts switched on", default=True)
"""The ``enabled`` attribute every behaviour element has."""


def parameter_attrs(specs: Sequence[ParameterSpec]) -> tuple[Attr, ...]:
    """Return a number attribute per live parameter (name, default), then ``enabled``."""
    attrs = tuple(
        Attr(
            s.name,
            NUMBER,
            f"{s.doc} ({s.minimum:g}–{s.maximum:g}; live)",
            default=s.default,
            units=s.units,
        )
        for s in specs
        if s.name != ENABLED
    )
    return (*attrs, ENABLED_ATTR)


def parameter_values(node: Node, specs: Sequence[ParameterSpec]) -> dict[str, float]:
    """Return the parameters the element gives (``enabled`` as 1 or 0), range-checked.

    Raises
    ------
    SpecError
        A value outside its parameter's range (naming the attribute).
    """
    out: dict[str, float] = {}
    label = node.name or node.tag.lower()
    for spec in specs:
        if spec.name != ENABLED and spec.name in node.values:
            try:
                out[spec.name] = spec.check(float(node.values[spec.name]), label)
            except ParameterError as exc:
                raise SpecError(str(exc), spec.name) from None
    if ENABLED in node.values:
        out[ENABLED] = 1.0 if node.values[ENABLED] else 0.0
    return out
