"""What input devices hand to the main loop: tracker samples, microphone readings, health.

The device threads live in :mod:`woz_app.devices` (above this package in the layers); the
types they produce live here so that the pure runtime (:mod:`woz_app.control`) and
``woz-app simulate`` consume the same data without importing any device.

Time: ``t`` is the *desk clock* (the clock the frame loop samples the motion at) read when
the sample arrived, in seconds.  The runtime converts it to session time when it logs.
Positions are scene space after calibration (metres, +Y up, the character starts at the
origin facing +Z).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["MicReading", "SourceHealth", "TrackerSample"]

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class TrackerSample:
    """One accepted tracker sample (finite, in time order, not a duplicate).

    Attributes
    ----------
    t
        Desk-clock time of arrival (s), corrected for a device clock where the source knows
        one (LSL's clock offset).
    position
        The participant's head, scene space (m).
    orientation
        The head's rotation ``(x, y, z, w)`` in scene space, or ``None`` when the source sends
        none.
    """

    t: float
    position: Vec3
    orientation: Quat | None = None


@dataclass(frozen=True, slots=True)
class MicReading:
    """One block of microphone input as the speaking detector saw it.

    Attributes
    ----------
    t
        Desk-clock time of the block's end (s).
    level_db
        The block's RMS level in dBFS (−120 for digital silence).
    voice
        Whether the voice-activity detector found speech in the block.
    speaking
        The detector's state after the block (hysteresis and minimum durations applied).
    noise_floor_db
        The adaptive noise floor estimate (dBFS).
    """

    t: float
    level_db: float
    voice: bool
    speaking: bool
    noise_floor_db: float


@dataclass(frozen=True, slots=True)
class SourceHealth:
    """How an input source is doing, for the desk's input-health display and the log.

    Attributes
    ----------
    name
        The source (``osc 127.0.0.1:9000 /participant/head``, ``microphone``).
    kind
        ``tracker`` or ``microphone``.
    rate_hz
        Accepted samples per second over the last couple of seconds.
    accepted
        Samples accepted so far.
    dropped
        Samples dropped so far, by reason (``nan``, ``out_of_order``, ``duplicate``,
        ``malformed``, ``overflow``, …).
    last_t
        Desk-clock time of the last accepted sample, or ``None``.
    stale
        Whether no sample arrived within the source's stale timeout (or none ever did).
    running
        Whether the source's thread runs (``False`` after a failure or before ``start``).
    error
        The source's last failure (one line), or ``None``.
    """

    name: str
    kind: str
    rate_hz: float = 0.0
    accepted: int = 0
    dropped: Mapping[str, int] = field(default_factory=dict)
    last_t: float | None = None
    stale: bool = True
    running: bool = False
    error: str | None = None

    @property
    def dropped_total(self) -> int:
        """All dropped samples."""
        return sum(self.dropped.values())
