"""Errors of the input devices.

A device that fails *while running* does not raise into the frame loop: its thread records
the failure in :attr:`~woz_app.control.input_samples.SourceHealth.error` and the desk shows
it.  These errors are raised where a caller can still act on them: a bad tracker spec or
calibration file, a port that cannot be bound.
"""

from __future__ import annotations

from woz_app.errors import WozError

__all__ = ["CalibrationError", "DeviceError", "DeviceOpenError", "TrackerSpecError"]


class DeviceError(WozError):
    """Base class of the devices package's errors; each message is one line."""


class DeviceOpenError(DeviceError, RuntimeError):
    """A device cannot be opened or started (a UDP port in use, a missing library)."""


class TrackerSpecError(DeviceError, ValueError):
    """A tracker spec (``osc:9000``, ``lsl:name=…``) or message layout is not understood.

    The message names the accepted forms.
    """


class CalibrationError(DeviceError, ValueError):
    """A calibration file or a set of calibration points cannot give a tracker → scene map.

    The message names the file (and key) or says what is wrong with the points; it never
    quotes the file's content.
    """
