"""Fake automatic behaviours for the runtime's and ``woz-app simulate``'s tests.

:class:`Probe` (``<Probe>``) reads every input the runtime feeds and records what it saw at
each sample, and takes a decision at the times it is told.  :class:`FakeProxemics`
(``<FakeProxemics>``) has the live parameter ``target_distance`` (m) the shipped scenarios
change, records its value at each sample and decides a ``proxemic_step`` whenever it changes.
Neither defines a channel, so layered with ``<Add>`` they change no pose.  :func:`fake_tags`
makes their XML tags with their decisions going to a given log, as the behaviour package's
``xml_tags(decisions)`` do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

from woz_app.behaviour.automatic import (
    CHARACTER_HEADING,
    CHARACTER_ROOT,
    CHARACTER_SPEAKING,
    PARTICIPANT_POSITION,
    PARTICIPANT_POSTURE_SHIFT,
    PARTICIPANT_PRESENT,
    PARTICIPANT_SPEAKING,
    AutomaticBehaviour,
    DecisionLog,
    ParameterSpec,
)
from woz_app.motion import Pose
from woz_app.motion.pose import ChannelLayout
from woz_app.motion.signals import Signal
from woz_app.motion.xmlfile import Attr, TagSpec
from woz_app.motion.xmlfile.values import NUMBER

__all__ = ["INPUT_DEFAULTS", "FakeProxemics", "Probe", "fake_tags"]

INPUT_DEFAULTS: Mapping[str, Any] = {
    PARTICIPANT_POSITION: (0.0, 0.0, 0.0),
    PARTICIPANT_PRESENT: 0.0,
    PARTICIPANT_SPEAKING: 0.0,
    PARTICIPANT_POSTURE_SHIFT: 0.0,
    CHARACTER_SPEAKING: 0.0,
    CHARACTER_ROOT: (0.0, 0.0, 0.0),
    CHARACTER_HEADING: 0.0,
}
"""Every input the runtime feeds, with the value a behaviour sees before the first feed."""


def _plain(value: Any) -> Any:
    if hasattr(value, "tolist"):
        value = value.tolist()
    return tuple(value) if isinstance(value, list) else float(value)


class Probe(AutomaticBehaviour):
    """Records its inputs at every sample; decides ``blink`` at each time in ``decide_at``."""

    kind: ClassVar[str] = "probe"
    parameter_specs: ClassVar[Sequence[ParameterSpec]] = (
        ParameterSpec("gain", "a test gain", 0.0, 2.0, 1.0, "", 0.1),
    )

    def __init__(
        self,
        inputs: Mapping[str, Signal],
        layout: ChannelLayout,
        *,
        decisions: DecisionLog,
        name: str | None = None,
        values: Mapping[str, float] | None = None,
        decide_at: Sequence[float] = (),
    ) -> None:
        super().__init__(values, decisions=decisions, name=name)
        self.inputs = dict(inputs)
        self.layout = layout
        self.decide_at = sorted(decide_at)
        self.seen: list[tuple[float, dict[str, Any]]] = []

    @property
    def duration(self) -> float:
        return math.inf

    def sample(self, t: float) -> Pose:
        self.enable_weight(t)
        self.seen.append((t, {n: _plain(s.sample(t)) for n, s in self.inputs.items()}))
        while self.decide_at and self.decide_at[0] <= t:
            at = self.decide_at.pop(0)
            self.decide(at, "blink", double=False, cause="random", where=(1.0, 2.0), source="x")
        return Pose.empty(self.layout)

    def at(self, t: float) -> dict[str, Any]:
        """The inputs seen by the last sample at ``t``."""
        return next(v for u, v in reversed(self.seen) if u == t)


class FakeProxemics(AutomaticBehaviour):
    """A proxemics stand-in: ``target_distance`` (m); a ``proxemic_step`` at each change."""

    kind: ClassVar[str] = "proxemics"
    parameter_specs: ClassVar[Sequence[ParameterSpec]] = (
        ParameterSpec("target_distance", "preferred distance", 0.3, 5.0, 1.2, "m", 0.05),
    )

    def __init__(
        self,
        position: Signal,
        layout: ChannelLayout,
        *,
        decisions: DecisionLog,
        name: str | None = None,
    ) -> None:
        super().__init__(None, decisions=decisions, name=name)
        self.position = position
        self.layout = layout
        self.targets: list[tuple[float, float]] = []
        self._last: float | None = None

    @property
    def duration(self) -> float:
        return math.inf

    def sample(self, t: float) -> Pose:
        self.enable_weight(t)
        target = self.parameter("target_distance")
        self.targets.append((t, target))
        if self._last is not None and target != self._last and self.active:
            direction = "back" if target > self._last else "forward"
            self.decide(
                t, "proxemic_step", direction=direction, distance_m=abs(target - self._last)
            )
        self._last = target
        return Pose.empty(self.layout)


def fake_tags(
    decisions: DecisionLog, *, probes: list[Probe] | None = None, decide_at: Sequence[float] = ()
) -> tuple[TagSpec, ...]:
    """Return ``<Probe>`` and ``<FakeProxemics>``; built probes are appended to ``probes``."""

    def build_probe(b: Any, node: Any) -> Probe:
        inputs = {name: b.input(name, default) for name, default in INPUT_DEFAULTS.items()}
        probe = Probe(
            inputs,
            b.layout,
            decisions=decisions,
            name=node.name,
            values={"gain": float(node.get("gain"))},
            decide_at=decide_at,
        )
        if probes is not None:
            probes.append(probe)
        return probe

    def build_proxemics(b: Any, node: Any) -> FakeProxemics:
        position = b.input(PARTICIPANT_POSITION, INPUT_DEFAULTS[PARTICIPANT_POSITION])
        return FakeProxemics(position, b.layout, decisions=decisions, name=node.name)

    probe = TagSpec(
        "Probe",
        "motion",
        "test",
        "records the runtime's inputs",
        attrs=(Attr("gain", NUMBER, "a test gain", default=1.0),),
        build=build_probe,
    )
    proxemics = TagSpec(
        "FakeProxemics", "motion", "test", "a proxemics stand-in", build=build_proxemics
    )
    return probe, proxemics
