"""Input devices: tracker sources, the microphone and its speaking detector (DESIGN §6).

Threads, no Qt.  Every sample is time-stamped on arrival with the *desk clock* the source is
given (``now``, the clock the frame loop samples the motion at), checked by a gate that counts
and drops bad samples, and handed to the main loop through a bounded queue that the frame loop
empties once per frame.

Tracker sources (all :class:`TrackerSource`, made from a spec by :func:`open_tracker`):

* :class:`DraggedTracker` (``simulated``): the wizard drags the participant in the desk's
  top-down view, or a scripted ``[t, x, y, z]`` path plays;
* :class:`OscTracker` (``osc:[HOST:]PORT[/address]``): OSC messages over UDP, bound to
  127.0.0.1 unless told otherwise;
* :class:`LslTracker` (``lsl:name=NAME``, ``lsl:type=TYPE``): a Lab Streaming Layer inlet,
  its timestamps mapped to the desk clock through the stream's clock offset;
* :class:`ReplayTracker` (``replay:SESSION_DIR``): a recorded session's ``tracker.tsv``.

OSC and LSL report the tracker's own frame; a :class:`Calibration` maps it to scene space.
The frame loop uses a source like this (the simulated one needs no device)::

    >>> clock = iter([0.0, 0.0, 0.01, 0.02, 0.03, 0.04]).__next__
    >>> source = DraggedTracker(clock)
    >>> source.set_position(0.0, 1.6, 1.2)          # from the GUI thread, at t = 0.0
    >>> source.drain()
    [TrackerSample(t=0.0, position=(0.0, 1.6, 1.2), orientation=None)]
    >>> source.health().accepted, source.health().stale
    (1, False)

In the desk, ``start()`` the source (its thread then repeats the position at 30 Hz), call
``drain()`` once per frame and ``health()`` a few times a second, and ``stop()`` at exit.
"""

from woz_app.devices.calibration import Calibration
from woz_app.devices.dragged_tracker import DraggedTracker, ScriptedPath
from woz_app.devices.errors import (
    CalibrationError,
    DeviceError,
    DeviceOpenError,
    TrackerSpecError,
)
from woz_app.devices.file_microphone import FileMicrophone
from woz_app.devices.lsl_tracker import LslTracker
from woz_app.devices.message_layout import MessageLayout
from woz_app.devices.mic_recorder import MicRecorder
from woz_app.devices.mic_source import MicSource
from woz_app.devices.microphone import Microphone, input_devices
from woz_app.devices.open_tracker import TRACKER_SPECS, open_tracker
from woz_app.devices.osc_tracker import OscTracker
from woz_app.devices.replay_tracker import ReplayTracker, TrackerFileError
from woz_app.devices.speech_detector import DetectorSettings, SpeakingChange, SpeechDetector
from woz_app.devices.tracker_source import DropReason, SampleGate, TrackerSource

__all__ = [
    "TRACKER_SPECS",
    "Calibration",
    "CalibrationError",
    "DetectorSettings",
    "DeviceError",
    "DeviceOpenError",
    "DraggedTracker",
    "DropReason",
    "FileMicrophone",
    "LslTracker",
    "MessageLayout",
    "MicRecorder",
    "MicSource",
    "Microphone",
    "OscTracker",
    "ReplayTracker",
    "SampleGate",
    "ScriptedPath",
    "SpeakingChange",
    "SpeechDetector",
    "TrackerFileError",
    "TrackerSource",
    "TrackerSpecError",
    "input_devices",
    "open_tracker",
]
