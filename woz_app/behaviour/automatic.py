"""What every automatic behaviour shares: live parameters, an on/off switch, logged decisions.

The automatic behaviours (blink, smile, gaze, proxemics, posture, nod) are motions like any
other, built from the motion model and usable from the XML language, but each also

* exposes a few **live parameters** (:class:`ParameterSpec`) that the desk's behaviour panel
  and a scenario's ``parameters`` change while it runs, named ``<behaviour>.<parameter>``
  (``proxemics.target_distance``, ``blink.rate_per_min``); every behaviour has ``enabled``
  (1 = on, 0 = off);
* reports each **decision** it takes (a blink starts, the gaze moves away, a step back) as a
  :class:`Decision` in a shared :class:`DecisionLog`, which the controller drains once per
  frame into the session log (DESIGN §7: ``blink``, ``smile``, ``gaze``, ``nod``,
  ``posture_shift``, ``proxemic_step``).

Decisions are data, not log events: this package is below ``session`` in the layers, and a
behaviour sampled in a test needs no session.  Nothing here reads a clock; a decision's time is
the behaviour's own time at which it takes effect.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import ClassVar, Final

from woz_app.motion import Motion, MotionError
from woz_app.motion.ops import smoothstep

__all__ = [
    "CHARACTER_HEADING",
    "CHARACTER_ROOT",
    "CHARACTER_SPEAKING",
    "ENABLED",
    "PARTICIPANT_POSITION",
    "PARTICIPANT_POSTURE_SHIFT",
    "PARTICIPANT_PRESENT",
    "PARTICIPANT_SPEAKING",
    "AutomaticBehaviour",
    "Decision",
    "DecisionLog",
    "DecisionValue",
    "ParameterError",
    "ParameterSpec",
]

PARTICIPANT_POSITION: Final = "participant.position"
"""Input: the participant's head, ``(x, y, z)`` metres in scene space (tracker, calibrated)."""
PARTICIPANT_SPEAKING: Final = "participant.speaking"
"""Input: 1 while the participant speaks (microphone speaking detector), else 0."""
PARTICIPANT_POSTURE_SHIFT: Final = "participant.posture_shift"
"""Input: how many participant posture shifts were detected so far (0, 1, 2 … ; a new shift
is the count going up, which survives sample-and-hold and dropped frames)."""
PARTICIPANT_PRESENT: Final = "participant.present"
"""Input: 1 while the tracker delivers fresh samples, 0 when it is stale or absent (gaze and
proxemics then fall back to idle behaviour: look around ahead, stand still)."""
CHARACTER_SPEAKING: Final = "character.speaking"
"""Input: 1 while the character's own utterance or free speech is heard, else 0."""
CHARACTER_ROOT: Final = "character.root"
"""Input: the character's root ``(x, y, z)`` m in scene space, from the previous frame's pose."""
CHARACTER_HEADING: Final = "character.heading_deg"
"""Input: the character's heading about +Y in degrees (0 = facing +Z), from the previous frame."""

ENABLED: Final = "enabled"
"""The on/off parameter every behaviour has (1 on, 0 off)."""

DecisionValue = str | float | int | bool | tuple[float, ...] | None
"""What a decision's fields hold (JSON-ready: a tuple becomes a list)."""


class ParameterError(MotionError):
    """A live parameter was given an unknown name or a value outside its range."""


@dataclass(frozen=True, slots=True)
class ParameterSpec:
    """One live parameter of a behaviour, as the behaviour panel shows it.

    Attributes
    ----------
    name
        Name within the behaviour (``target_distance``); the panel and scenarios use
        ``<behaviour>.<name>``.
    doc
        One line for the panel's tooltip and the documentation.
    minimum, maximum
        The accepted range (inclusive); values outside raise :class:`ParameterError`.
    default
        The value a behaviour starts with unless its XML element gives another.
    units
        Shown next to the value (``m``, ``/min``, ``s``, ``deg``, ``""`` for a fraction).
    step
        The panel's spin-box step.
    """

    name: str
    doc: str
    minimum: float
    maximum: float
    default: float
    units: str = ""
    step: float = 0.1

    def check(self, value: float, owner: str = "") -> float:
        """Return ``value`` as a float, or raise :class:`ParameterError` naming the range."""
        label = f"{owner}.{self.name}" if owner else self.name
        if isinstance(value, bool):
            value = float(value)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{label} must be a number, got {value!r}") from None
        if not math.isfinite(number) or not self.minimum <= number <= self.maximum:
            unit = f" {self.units}" if self.units else ""
            raise ParameterError(
                f"{label} must be between {self.minimum:g} and {self.maximum:g}{unit}, "
                f"got {value!r}"
            )
        return number


ENABLED_SPEC: Final = ParameterSpec(
    ENABLED, "1 = the behaviour runs, 0 = off", 0.0, 1.0, 1.0, "", 1
)


@dataclass(frozen=True, slots=True)
class Decision:
    """One decision of an automatic behaviour.

    Attributes
    ----------
    t
        The behaviour's time (s) at which the decision takes effect (a blink's start).
    type
        The session-log event type: ``blink``, ``smile``, ``gaze``, ``nod``,
        ``posture_shift``, ``proxemic_step``.
    behaviour
        The name of the behaviour that decided (its parameter prefix).
    fields
        The event's fields (``{"target": "away"}``, ``{"direction": "back"}``).
    """

    t: float
    type: str
    behaviour: str
    fields: Mapping[str, DecisionValue] = field(default_factory=dict)


class DecisionLog:
    """A bounded buffer of decisions, shared by the behaviours of one tree.

    Behaviours :meth:`record`; the controller :meth:`drain` s once per frame.  When more than
    ``capacity`` decisions wait (nobody drains), the oldest are dropped and counted in
    :attr:`dropped`, so a behaviour sampled without a controller never grows memory.
    :meth:`latest` lets one behaviour react to another's decision (a blink at a large gaze
    shift) without draining.
    """

    def __init__(self, capacity: int = 4096) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self._pending: deque[Decision] = deque()
        self._capacity = capacity
        self._latest: dict[str, Decision] = {}
        self.dropped = 0
        """Decisions lost because nobody drained the log in time."""
        self.recorded = 0
        """Decisions recorded so far."""

    def record(self, decision: Decision) -> None:
        """Keep ``decision`` for the next :meth:`drain`."""
        if len(self._pending) >= self._capacity:
            self._pending.popleft()
            self.dropped += 1
        self._pending.append(decision)
        self._latest[decision.type] = decision
        self.recorded += 1

    def drain(self) -> list[Decision]:
        """Return the decisions recorded since the last drain, oldest first, and forget them."""
        out = list(self._pending)
        self._pending.clear()
        return out

    def latest(self, kind: str) -> Decision | None:
        """Return the most recent decision of type ``kind`` (drained or not), or ``None``."""
        return self._latest.get(kind)

    def __len__(self) -> int:
        return len(self._pending)


class AutomaticBehaviour(Motion):
    """Base of the automatic behaviours: live parameters, ``enabled`` and decisions.

    Subclasses set :attr:`kind` (the default name and parameter prefix) and
    :attr:`parameter_specs`, store each parameter's value through :meth:`set_parameter` (the
    constructor calls it for every spec with the value given), implement ``sample`` and may
    override :meth:`_parameter_changed`.  ``enabled`` is handled here: :meth:`enable_weight`
    gives a smoothstep ramp over :attr:`enable_fade_s` that a subclass multiplies its output
    by, and :attr:`active` says whether it may take new decisions.

    Parameters
    ----------
    values
        Parameter values by name (missing ones take their spec's default).
    decisions
        Where decisions go (``None``: a private log, drained by nobody).
    name
        The behaviour's name (default :attr:`kind`).
    """

    kind: ClassVar[str] = "behaviour"
    """Default name: ``blink``, ``smile``, ``gaze``, ``proxemics``, ``posture``, ``nod``."""
    parameter_specs: ClassVar[Sequence[ParameterSpec]] = ()
    """The live parameters besides ``enabled``."""
    enable_fade_s: ClassVar[float] = 0.3
    """Seconds over which switching the behaviour off or on fades its output."""

    stateful = True
    shared_attributes: ClassVar[frozenset[str]] = frozenset({"decisions"})
    """A copy records into the same decision log (the one the session drains)."""

    def __init__(
        self,
        values: Mapping[str, float] | None = None,
        *,
        decisions: DecisionLog | None = None,
        name: str | None = None,
    ) -> None:
        self.name = name if name is not None else self.kind
        self.decisions = decisions if decisions is not None else DecisionLog(256)
        self._specs: dict[str, ParameterSpec] = {
            s.name: s for s in (ENABLED_SPEC, *self.parameter_specs)
        }
        self._values: dict[str, float] = {}
        given = dict(values or {})
        unknown = sorted(set(given) - set(self._specs))
        if unknown:
            raise ParameterError(
                f"{self.name}: unknown parameter {unknown[0]!r}; "
                f"expected one of {sorted(self._specs)}"
            )
        for spec in self._specs.values():
            self._values[spec.name] = spec.check(given.get(spec.name, spec.default), self.label)
        self._switch_t: float | None = None  # time of the last on/off switch, None: never
        self._switch_from = 1.0 if self.enabled else 0.0

    # ------------------------------------------------------------------ parameters
    @property
    def label(self) -> str:
        """The behaviour's name: its parameter prefix and the ``behaviour`` of its decisions."""
        return self.name or self.kind

    @property
    def specs(self) -> Mapping[str, ParameterSpec]:
        """Every live parameter by name, ``enabled`` first."""
        return self._specs

    def parameter(self, name: str) -> float:
        """Return the current value of parameter ``name``.

        Raises
        ------
        ParameterError
            If the behaviour has no such parameter.
        """
        try:
            return self._values[name]
        except KeyError:
            raise ParameterError(
                f"{self.name} has no parameter {name!r}; expected one of {sorted(self._specs)}"
            ) from None

    @property
    def parameters(self) -> Mapping[str, float]:
        """Every parameter's current value by name (a copy)."""
        return dict(self._values)

    def set_parameter(self, name: str, value: float, t: float | None = None) -> None:
        """Set parameter ``name`` to ``value`` from time ``t`` on (``None``: the next sample).

        ``enabled`` takes 0 or 1 (a value ≥ 0.5 is on); switching fades the output over
        :attr:`enable_fade_s` starting at ``t`` (or at the next sample).

        Raises
        ------
        ParameterError
            For an unknown name or a value outside the parameter's range.
        """
        spec = self._specs.get(name)
        if spec is None:
            raise ParameterError(
                f"{self.name} has no parameter {name!r}; expected one of {sorted(self._specs)}"
            )
        number = spec.check(value, self.label)
        if name == ENABLED:
            number = 1.0 if number >= 0.5 else 0.0
            if number != self._values[name]:
                self._switch_from = self._ramp(t if t is not None else self._last_t)
                self._switch_t = t
                self._pending_switch = t is None
        old = self._values[name]
        self._values[name] = number
        if number != old:
            self._parameter_changed(name)

    def _parameter_changed(self, name: str) -> None:
        """Recompute derived values after parameter ``name`` changed (hook)."""

    # ------------------------------------------------------------------ on / off
    @property
    def enabled(self) -> bool:
        """Whether the behaviour is switched on."""
        return self._values[ENABLED] >= 0.5

    @property
    def active(self) -> bool:
        """Whether the behaviour may take new decisions (it is switched on)."""
        return self.enabled

    _pending_switch = False
    _last_t: float | None = None

    def enable_weight(self, t: float) -> float:
        """Return the output weight at time ``t``: 1 on, 0 off, a smoothstep ramp in between.

        A switch requested without a time starts at the first ``t`` this is called with.
        """
        if self._pending_switch:
            self._switch_t = t
            self._pending_switch = False
        self._last_t = t
        return self._ramp(t)

    def _ramp(self, t: float | None) -> float:
        target = 1.0 if self.enabled else 0.0
        if self._pending_switch:
            return self._switch_from
        if self._switch_t is None:
            return target
        if t is None:
            return self._switch_from
        x = (t - self._switch_t) / self.enable_fade_s
        if x >= 1.0:
            return target
        if x <= 0.0:
            return self._switch_from
        return self._switch_from + (target - self._switch_from) * smoothstep(x)

    def on_restart(self) -> None:
        """Forget an on/off ramp in progress (the state the behaviour was built with)."""
        super().on_restart()
        self._switch_t = None
        self._pending_switch = False
        self._last_t = None

    # ------------------------------------------------------------------ decisions
    def decide(self, t: float, kind: str, **fields: DecisionValue) -> Decision:
        """Record (and return) a decision of type ``kind`` taking effect at time ``t``."""
        decision = Decision(float(t), kind, self.label, fields)
        self.decisions.record(decision)
        return decision
