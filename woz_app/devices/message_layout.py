"""Which value of a tracker message is which: ``"x y z"``, ``"t x y z qx qy qz qw"``.

OSC messages and LSL samples are flat lists of numbers; a :class:`MessageLayout` names them.
Field names: ``x y z`` (required, the position in tracker units), ``qx qy qz qw`` (all four or
none, the orientation quaternion), ``t`` (optional, the device's own time in seconds; the
source uses it to order samples and spot resent ones, see
:mod:`woz_app.devices.tracker_source`), and ``_`` for a value to skip.  Names are separated by
spaces or commas.

>>> layout = MessageLayout.parse("t x y z qx qy qz qw")
>>> layout.unpack([1.5, 0.0, 1.6, 1.2, 0, 0, 0, 1])
RawSample(position=(0.0, 1.6, 1.2), orientation=(0, 0, 0, 1), device_t=1.5)
>>> MessageLayout.parse("x y z").unpack([1, 2]) is None    # wrong count: malformed
True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from woz_app.devices.errors import TrackerSpecError

__all__ = ["DEFAULT_LAYOUT", "MessageLayout", "RawSample"]

_NAMES = ("t", "x", "y", "z", "qx", "qy", "qz", "qw", "_")
_QUAT = ("qx", "qy", "qz", "qw")
MAX_FIELDS = 64
"""Most values a layout may name (skipped ones included)."""


@dataclass(frozen=True, slots=True)
class RawSample:
    """One message's values sorted into fields, not yet checked (see ``SampleGate``).

    Attributes
    ----------
    position
        The three position values, as received (any type; the gate checks them).
    orientation
        The four quaternion values ``(x, y, z, w)``, or ``None`` when the layout has none.
    device_t
        The device's time (s), or ``None`` when the layout has no ``t``.
    """

    position: tuple[object, object, object]
    orientation: tuple[object, object, object, object] | None = None
    device_t: object | None = None


@dataclass(frozen=True, slots=True)
class MessageLayout:
    """The field names of a message's values, in order.

    Attributes
    ----------
    fields
        One name per value: ``t``, ``x``, ``y``, ``z``, ``qx``, ``qy``, ``qz``, ``qw`` or
        ``_`` (skipped).
    """

    fields: tuple[str, ...]

    @classmethod
    def parse(cls, text: str) -> MessageLayout:
        """Parse ``"x y z"``, ``"t,x,y,z,qx,qy,qz,qw"`` and the like.

        Raises
        ------
        TrackerSpecError
            An unknown name, a name twice (but ``_``), ``x``/``y``/``z`` missing, only some
            of ``qx qy qz qw``, or more than :data:`MAX_FIELDS` values.
        """
        names = tuple(text.replace(",", " ").split())
        accepted = "a list of t, x, y, z, qx, qy, qz, qw and _ such as 't x y z qx qy qz qw'"
        if not names or len(names) > MAX_FIELDS:
            raise TrackerSpecError(f"message layout: expected {accepted}")
        bad = [n for n in names if n not in _NAMES]
        if bad:
            raise TrackerSpecError(f"message layout: unknown field {bad[0][:20]!r}; {accepted}")
        twice = [n for n in set(names) if n != "_" and names.count(n) > 1]
        if twice:
            raise TrackerSpecError(f"message layout: field {twice[0]!r} appears twice")
        if not all(n in names for n in ("x", "y", "z")):
            raise TrackerSpecError("message layout: needs x, y and z")
        quats = [n for n in _QUAT if n in names]
        if quats and len(quats) != 4:
            raise TrackerSpecError("message layout: give all of qx qy qz qw or none")
        return cls(names)

    @property
    def has_time(self) -> bool:
        """Whether messages carry the device's time (``t``)."""
        return "t" in self.fields

    @property
    def has_orientation(self) -> bool:
        """Whether messages carry an orientation."""
        return "qw" in self.fields

    def __str__(self) -> str:
        return " ".join(self.fields)

    def unpack(self, values: Sequence[object]) -> RawSample | None:
        """Sort ``values`` into fields; ``None`` when their count is not the layout's."""
        if len(values) != len(self.fields):
            return None
        named = dict(zip(self.fields, values, strict=True))
        orientation = (
            (named["qx"], named["qy"], named["qz"], named["qw"]) if self.has_orientation else None
        )
        return RawSample(
            position=(named["x"], named["y"], named["z"]),
            orientation=orientation,
            device_t=named.get("t"),
        )


DEFAULT_LAYOUT = MessageLayout(("x", "y", "z"))
"""Three numbers, the position: what most OSC head trackers send."""
