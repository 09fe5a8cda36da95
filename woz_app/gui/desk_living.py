"""The desk's living character, built in one place for the composition root (no Qt).

:func:`build_desk_living` makes, around the character's behaviour and its motion tree:

* the :class:`~woz_app.control.living_character.LivingCharacter` runtime, whose events the
  desk controller logs while a session runs (each at its own desk-clock time, turned into
  session time by its age),
* the tracker source (``--tracker``, default ``simulated``: the participant the wizard drags
  in the top-down view) with its calibration, and
* the microphone (``--microphone``; default the default input device when there is one, else
  none) with the speaking detector, recording ``mic.wav`` into the session with
  ``--record-mic``.

Once per frame :meth:`DeskLiving.tick` hands the devices' new samples to the runtime and feeds
the tree's inputs; :meth:`DeskLiving.after_sample` gives the runtime the sampled pose and
drains the behaviours' decisions into the log.  A session's start and stop start and stop
``tracker.tsv`` / ``mic.tsv`` (and ``mic.wav``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from woz_app.behaviour.automatic import DecisionLog
from woz_app.control import DeskController, DeskState, Level
from woz_app.control.input_samples import MicReading, SourceHealth
from woz_app.control.living_character import LivingCharacter
from woz_app.control.posture_shift import PostureShiftDetector
from woz_app.devices.calibration import Calibration
from woz_app.devices.dragged_tracker import DraggedTracker
from woz_app.devices.errors import DeviceError
from woz_app.devices.mic_source import MicSource
from woz_app.devices.open_tracker import open_tracker
from woz_app.devices.tracker_source import TrackerSource
from woz_app.errors import WozError
from woz_app.motion import Behaviour, Motion, Pose
from woz_app.session import JsonValue, Source

__all__ = ["DEFAULT_HEAD_HEIGHT_M", "DeskLiving", "build_desk_living"]

_log = logging.getLogger(__name__)

DEFAULT_HEAD_HEIGHT_M = 1.6
"""Head height (m) of the participant the wizard drags (the top-down view gives x and z)."""


@dataclass(slots=True)
class DeskLiving:
    """What :func:`build_desk_living` made (closed with :meth:`close`).

    Attributes
    ----------
    runtime
        The living character.
    tracker
        The tracker source, or ``None`` (it could not be opened).
    microphone
        The microphone, or ``None``.
    record_mic
        Whether sessions record ``mic.wav``.
    simulated_speaking
        The wizard's "participant speaks" switch (OR-ed with the microphone's detector).
    mic_speaking
        The microphone detector's state after its last change.
    """

    runtime: LivingCharacter
    tracker: TrackerSource | None
    microphone: MicSource | None
    now: Callable[[], float]
    character_speaking: Callable[[], bool]
    record_mic: bool = False
    simulated_speaking: bool = False
    mic_speaking: bool = False
    head_height_m: float = DEFAULT_HEAD_HEIGHT_M

    # ------------------------------------------------------------------ frame
    def tick(self, t: float) -> None:
        """Hand the devices' new samples to the runtime and feed the tree's inputs at ``t``."""
        runtime = self.runtime
        if self.tracker is not None:
            runtime.add_tracker_samples(self.tracker.drain())
        mic = self.microphone
        if mic is not None:
            runtime.add_mic_readings(mic.drain(), update_speaking=False)
            for change in mic.drain_changes():  # logged when the voice started or stopped
                self.mic_speaking = change.speaking
                if not self.simulated_speaking:
                    runtime.set_participant_speaking(
                        change.t, change.speaking, delay_s=change.confirmed_t - change.t
                    )
        runtime.set_participant_speaking(t, self.simulated_speaking or self.mic_speaking)
        runtime.set_character_speaking(t, self.character_speaking())
        runtime.tick(t)

    def after_sample(self, t: float, pose: Pose) -> None:
        """Give the runtime the frame's pose; the behaviours' decisions go to the log."""
        self.runtime.after_sample(t, pose)

    # ------------------------------------------------------------------ wizard controls
    def drag(self, x: float, z: float) -> None:
        """Move the simulated participant to ``(x, z)`` on the floor (head at head height).

        Raises
        ------
        DeviceError
            If the tracker is not the simulated one (a real tracker cannot be dragged).
        """
        if not isinstance(self.tracker, DraggedTracker):
            raise DeviceError(
                "The participant comes from a real tracker; start the desk with "
                "--tracker simulated to drag them."
            )
        self.tracker.set_position(x, self.head_height_m, z)

    def set_simulated_speaking(self, speaking: bool) -> None:
        """Set the wizard's "participant speaks" switch."""
        self.simulated_speaking = bool(speaking)

    def sources(self) -> list[SourceHealth]:
        """Return every input source's health, for the input panel."""
        out = []
        if self.tracker is not None:
            out.append(self.tracker.health())
        if self.microphone is not None:
            out.append(self.microphone.health())
        return out

    def last_reading(self) -> MicReading | None:
        """Return the microphone's latest reading, or ``None``."""
        return self.microphone.last_reading if self.microphone is not None else None

    # ------------------------------------------------------------------ sessions
    def on_session(self, controller: DeskController, state: DeskState) -> None:
        """Start or stop the streams (and ``mic.wav``) with the session."""
        session = controller.session
        if state is DeskState.RUNNING and session is not None:
            self.runtime.start_recording(session.folder, self.now() - session.now())
            if self.record_mic and self.microphone is not None:
                try:
                    self.microphone.start_recording(session.folder)
                except (WozError, OSError) as exc:
                    controller.report(Level.ERROR, f"mic.wav cannot be recorded: {exc}", "mic")
            return
        self.runtime.stop_recording()
        if self.microphone is not None:
            self.microphone.stop_recording()

    def close(self) -> None:
        """Stop the devices and the streams (idempotent)."""
        self.runtime.stop_recording()
        for source in (self.tracker, self.microphone):
            if source is not None:
                source.stop()


def _open_microphone(
    device: str | None, now: Callable[[], float], report: Callable[[str], object]
) -> MicSource | None:
    if device == "off":
        return None
    from woz_app.devices.microphone import Microphone

    try:
        mic = Microphone(None if device in (None, "default") else _device(device), now=now)
        mic.start()
    except (WozError, OSError) as exc:
        if device is not None:
            report(
                f"The microphone cannot be opened ({exc}); participant speech comes only "
                "from the desk's 'Participant speaks' switch."
            )
        else:
            _log.info("no microphone: %s", exc)
        return None
    return mic


def _device(name: str) -> int | str:
    return int(name) if name.strip().isdigit() else name


def build_desk_living(
    behaviour: Behaviour | None,
    decisions: DecisionLog,
    motion: Motion,
    controller: DeskController,
    now: Callable[[], float],
    character_speaking: Callable[[], bool],
    *,
    tracker: str | None = None,
    calibration: Path | None = None,
    microphone: str | None = None,
    record_mic: bool = False,
) -> DeskLiving:
    """Build the runtime and open the devices (see the module docstring).

    Parameters
    ----------
    behaviour
        The loaded behaviour (its inputs are fed), or ``None`` (the idle motion).
    decisions
        The log the behaviour's automatic behaviours record into.
    motion
        The tree the frame loop samples (the behaviour under the utterance and clip layers).
    controller
        Logs the events and shows the problems.
    now
        The desk (animation) clock.
    character_speaking
        Whether the character's own speech is heard now.
    tracker
        Tracker spec (:func:`woz_app.devices.open_tracker.open_tracker`); ``None``:
        ``simulated``.
    calibration
        Calibration file of the tracker (``None``: identity).
    microphone
        Input device (index or name part), ``"off"``, or ``None``: the default input if any.
    record_mic
        Record ``mic.wav`` into each session.
    """

    def report(text: str) -> None:
        controller.report(Level.ERROR, text, "inputs")

    def log(kind: str, fields: Mapping[str, JsonValue], source: Source, t: float) -> None:
        controller.log_event(kind, fields, source, age_s=now() - t)

    runtime = LivingCharacter(
        behaviour,
        decisions,
        motion=motion,
        log=log,
        posture_detector=PostureShiftDetector(),
    )
    source: TrackerSource | None = None
    try:
        cal = Calibration.from_file(calibration) if calibration is not None else None
        source = open_tracker(tracker or "simulated", now, cal)
        source.start()
    except (WozError, OSError) as exc:
        report(f"The tracker cannot be opened ({exc}); the character does not see the participant.")
        source = None
    mic = _open_microphone(microphone, now, report)
    living = DeskLiving(
        runtime, source, mic, now, character_speaking, record_mic=record_mic and mic is not None
    )
    controller.add_state_listener(lambda state: living.on_session(controller, state))
    return living
