"""A stand-in for ``woz_app.control.living_character.LivingCharacter`` for the desk widgets.

It follows the runtime API of issue 11 (parameters / set_parameter / events / send and the
view state) with real :class:`ParameterSpec` range checks, and records every call, so the
widget tests need no behaviour tree.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from woz_app.behaviour.automatic import ENABLED_SPEC, ParameterError, ParameterSpec
from woz_app.control.errors import DeskInputError

SPECS: dict[str, tuple[ParameterSpec, ...]] = {
    "blink": (
        ENABLED_SPEC,
        ParameterSpec("rate_per_min", "Blinks per minute", 0.0, 60.0, 17.0, "/min", 1.0),
        ParameterSpec("double_share", "Share of double blinks", 0.0, 0.5, 0.1, "", 0.05),
    ),
    "proxemics": (
        ENABLED_SPEC,
        ParameterSpec("target_distance", "Distance kept (m)", 0.5, 3.0, 1.2, "m", 0.05),
    ),
    "nod": (
        ENABLED_SPEC,
        ParameterSpec("probability", "Nod chance per pause", 0.0, 1.0, 0.3, "", 0.05),
    ),
}


@dataclass(frozen=True, slots=True)
class LiveParameter:
    name: str
    behaviour: str
    spec: ParameterSpec
    value: float


@dataclass
class FakeRuntime:
    """The runtime API the desk widgets code against, with call records."""

    events: tuple[str, ...] = ("greet", "sit_down", "wave_back")
    values: dict[str, float] = field(default_factory=dict)
    calls: list[tuple[str, float, float | None]] = field(default_factory=list)
    sent: list[tuple[str, float | None]] = field(default_factory=list)
    refuse: set[str] = field(default_factory=set)
    """Parameter names whose every change is refused (as a runtime might)."""
    specs: dict[str, tuple[ParameterSpec, ...]] = field(default_factory=lambda: dict(SPECS))
    participant_position: tuple[float, float, float] | None = None
    participant_present: bool = False
    participant_speaking: bool = False
    character_root: tuple[float, float, float] = (0.0, 0.0, 0.0)
    character_heading_deg: float = 0.0

    def __post_init__(self) -> None:
        for behaviour, specs in self.specs.items():
            for spec in specs:
                self.values.setdefault(f"{behaviour}.{spec.name}", spec.default)

    def _spec(self, name: str) -> ParameterSpec:
        behaviour, _, short = name.partition(".")
        for spec in self.specs.get(behaviour, ()):
            if spec.name == short:
                return spec
        raise ParameterError(f"no parameter {name!r}")

    def parameters(self) -> list[LiveParameter]:
        return [
            LiveParameter(f"{b}.{s.name}", b, s, self.values[f"{b}.{s.name}"])
            for b, specs in self.specs.items()
            for s in specs
        ]

    def set_parameter(self, name, value, source=None, t=None) -> None:
        self.calls.append((name, value, t))
        spec = self._spec(name)
        number = spec.check(value, name.partition(".")[0])
        if name in self.refuse:
            raise ParameterError(f"{name} cannot be changed now")
        if spec.name == "enabled":
            number = 1.0 if number >= 0.5 else 0.0
        self.values[name] = number

    def send(self, event, t=None, source=None) -> None:
        self.sent.append((event, t))
        if event not in self.events:
            raise DeskInputError(f"the behaviour listens for no event {event!r}")
