"""The composition root: builds the desk's objects and wires them together.

Nothing else constructs long-lived objects.  Order matters for OpenGL: the GL platform is
chosen (:func:`~woz_app.render.ensure_gl_platform`) and the default surface format installed
before the ``QApplication`` exists and before anything imports ``OpenGL``.

::

    SessionClock (animation) ──now──▶ FrameLoop ──Pose──▶ CharacterView(s) ──▶ pyrender
    DeskController ◀── SessionPanel / DeskWindow        ▲ drawable per view (load_drawable)
        └── Session (own SessionClock) ── EventLogWriter thread ──▶ events.jsonl
"""

from __future__ import annotations

import logging
import signal
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from datetime import datetime
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from woz_app import __version__
from woz_app.control import ClipLayer, ClipPlayer, DeskConfig, DeskController, Level
from woz_app.control.clip_player import ClipLog
from woz_app.errors import WozError
from woz_app.render import ensure_gl_platform
from woz_app.session import Clock, JsonValue, SessionClock, Source

if TYPE_CHECKING:
    from PySide6.QtWidgets import QApplication, QWidget

    from woz_app.audio import AudioEngine
    from woz_app.character.model import Character
    from woz_app.gui.desk_living import DeskLiving
    from woz_app.gui.desk_utterances import DeskUtterances
    from woz_app.gui.desk_window import DeskWindow
    from woz_app.gui.frame_loop import FrameLoop
    from woz_app.motion import ClipData, Motion
    from woz_app.render.scene import Drawable
    from woz_app.speech import Synthesizer

__all__ = [
    "Desk",
    "DeskOptions",
    "build_desk",
    "character_behaviour",
    "default_motion",
    "desk_clips",
    "git_revision",
    "load_desk_character",
    "prepare_qt",
    "resolve_character",
    "run_desk",
]

_log = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True, slots=True)
class DeskOptions:
    """How the desk is started (from ``woz-app desk`` options).

    Attributes
    ----------
    character
        Character file or folder; ``None`` = the bundled character (or the stand-in figure).
    sessions_dir
        Where session folders go (default ``./sessions``).
    rate_hz
        Frame-loop rate.
    participant_screen
        Open the participant window on this screen index at start (``None``: don't).
    seed
        Behaviour seed recorded in ``session.json``.
    utterances
        Utterance library folder (recorded with its hash in ``session.json``); ``None``: the
        bundled ``utterances/demo`` when present.
    audio_device
        Output device (index or name part, see :func:`woz_app.audio.open_engine`); ``None``:
        the default device, or silence (the null backend) without one.
    tts
        The Say field's synthesizer: ``festival``, ``espeak``, ``None`` (the first available)
        or ``off``.
    gl_samples
        Multisampling of the GL views (0 = off); ``None`` (default): 4 with hardware OpenGL,
        off under software GL (Mesa llvmpipe), which runs about twice as fast without.
    framing
        The views' initial camera: ``conversation`` (head and torso) or ``full``.
    tracker
        Where the participant's head comes from (``simulated``, ``osc:PORT``, ``lsl:name=…``,
        ``replay:SESSION``; see :func:`woz_app.devices.open_tracker.open_tracker`); ``None``:
        ``simulated`` (dragged in the top-down view).
    calibration
        The tracker's calibration file (tracker frame → scene space); ``None``: identity.
    microphone
        Input device (index or name part) for the speaking detector, ``off``, or ``None``: the
        default input when there is one.
    record_mic
        Record the microphone to ``mic.wav`` in each session.
    lsl
        Publish each session's events and states on Lab Streaming Layer
        (:mod:`woz_app.devices.lsl_outlet`), for LabRecorder.
    """

    character: Path | None = None
    sessions_dir: Path = field(default_factory=lambda: Path("sessions"))
    rate_hz: float = 90.0
    participant_screen: int | None = None
    seed: int | None = None
    gl_samples: int | None = None
    utterances: Path | None = None
    framing: str = "conversation"
    audio_device: int | str | None = None
    tts: str | None = None
    tracker: str | None = None
    calibration: Path | None = None
    microphone: str | None = None
    record_mic: bool = False
    lsl: bool = True


@dataclass(slots=True)
class Desk:
    """The running desk's parts (for ``run_desk`` and the tests)."""

    app: QApplication
    window: DeskWindow
    controller: DeskController
    loop: FrameLoop
    animation_clock: Clock
    clip_player: ClipPlayer
    utterances: DeskUtterances | None = None
    living: DeskLiving | None = None
    character_problem: str | None = None
    """Why the asked-for character could not be loaded (the stand-in is shown), else ``None``."""

    def close(self) -> None:
        """Close the window (which stops the loop and any session), the audio and devices."""
        self.window.close()
        if self.utterances is not None:
            self.utterances.close()
        if self.living is not None:
            self.living.close()


def git_revision(root: Path = REPO_ROOT) -> str | None:
    """Return the commit the program runs from (``-dirty`` if modified), or ``None``."""
    if not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=40"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def prepare_qt(argv: list[str] | None = None, gl_samples: int | None = None) -> QApplication:
    """Choose the GL platform, install the surface format and return the ``QApplication``.

    ``gl_samples``: multisampling of the views; ``None`` chooses it: 4× with hardware OpenGL,
    off under software GL (it costs about half the frame rate there; the renderer is probed
    with a throw-away context).  An existing ``QApplication`` is returned as it is (its
    surface format was set before).
    """
    ensure_gl_platform(qt=True)
    from PySide6.QtWidgets import QApplication

    from woz_app.gui.surface import (
        install_default_surface_format,
        is_software_renderer,
        probe_gl_renderer,
    )
    from woz_app.gui.theme import apply_dark_theme

    existing = QApplication.instance()
    if isinstance(existing, QApplication):
        return existing
    install_default_surface_format(4 if gl_samples is None else gl_samples)
    app = QApplication(argv if argv is not None else sys.argv[:1])
    app.setApplicationName("woz-app")
    app.setApplicationVersion(__version__)
    apply_dark_theme(app)
    if gl_samples is None:
        renderer = probe_gl_renderer()
        if is_software_renderer(renderer):
            _log.info("software OpenGL (%s): multisampling off", renderer)
            install_default_surface_format(0)
    return app


_STAND_IN_NOTE = "; showing the stand-in figure."
"""The end of the desk's message for a character that cannot be loaded."""


def load_desk_character(
    path: Path | None, report: Callable[[str], object]
) -> tuple[Character | None, Callable[[], Drawable]]:
    """Load the character at ``path`` once; return it and a drawable factory for the views.

    Each view (GL context) gets its own drawable of the same loaded character; they share one
    deformer, so each frame's pose is deformed once however many views are open.  The mesh
    built to validate the file is the first view's, and the rest pose is measured once (as the
    views' framing will), so a file that loads but cannot be drawn fails here too.  A missing
    or broken character is reported (one message naming the file and the problem) and the
    stand-in figure is drawn (``None`` is returned).
    """
    from woz_app.render.figure import PrimitiveFigure

    if path is None:
        return None, PrimitiveFigure
    try:
        if not path.exists():
            raise FileNotFoundError(
                f"{path} does not exist; start woz-app without --character for the bundled "
                "character Ada"
            )
        from woz_app.character.character_file import load_character
        from woz_app.render.character_mesh import CharacterMesh
        from woz_app.render.framing import heights_of

        character = load_character(path)
        first = CharacterMesh(character)  # a broken file fails here, not per view
        heights_of(character)
    except (WozError, OSError, ValueError) as exc:  # ValueError: numpy's LinAlgError included
        report(f"The character cannot be loaded ({exc}){_STAND_IN_NOTE}")
        return None, PrimitiveFigure
    unused = [first]

    def make_drawable() -> Drawable:
        return unused.pop() if unused else CharacterMesh(character, share_with=first)

    return character, make_drawable


def desk_clips(character: Character | None, report: Callable[[str], object]) -> dict[str, ClipData]:
    """Return the character's clips for the clip panel (its own and ``[clips]`` files).

    Clip files that fail to load are reported and left out.
    """
    if character is None:
        return {}
    from woz_app.character.clip_files import character_clips_all

    try:
        clips, problems = character_clips_all(character)
    except (WozError, OSError, ValueError) as exc:
        report(f"The character's clips cannot be loaded ({exc}).")
        return {}
    for problem in problems:
        report(f"A clip of the character cannot be loaded: {problem}")
    return clips


def resolve_character(character: Path | None) -> Path | None:
    """Return the character path to use: the given one, else the bundled character's folder."""
    if character is not None:
        return character
    from woz_app.character.bundled import bundled_character_path

    return bundled_character_path()


def character_behaviour(character: Path | None) -> Path | None:
    """Return the behaviour file of a character folder (``character.toml``'s ``behaviour``).

    Raises
    ------
    WozError
        If ``character.toml`` is invalid.
    """
    if character is None or not character.is_dir():
        return None
    toml = character / "character.toml"
    if toml.is_file():
        from woz_app.character.character_file import read_character_file

        behaviour = read_character_file(toml).get("behaviour")
        return behaviour if isinstance(behaviour, Path) else None
    fallback = character / "behaviour.xml"
    return fallback if fallback.is_file() else None


def default_motion(
    behaviour: Path | None,
    report: Callable[[str], object],
    character: Character | None = None,
    seed: int | None = None,
) -> Motion:
    """Return the behaviour's ``main`` motion, or the built-in idle motion without one.

    ``src=`` clip files are loaded with the character package's loaders fitted to
    ``character``'s skeleton.  A behaviour that cannot be loaded is reported (with the file's
    own message) and the idle motion runs instead, so the desk always starts.
    """
    from woz_app.control import load_character_motion

    return load_character_motion(behaviour, character, report, seed)


def build_desk(
    options: DeskOptions,
    *,
    wall_clock: Callable[[], datetime] = datetime.now,
    session_clock: SessionClock | None = None,
    animation_clock: Clock | None = None,
    audio_engine: AudioEngine | None = None,
    synthesizer: Callable[[], Synthesizer] | None = None,
) -> Desk:
    """Build the desk (window not shown, loop not started).

    Parameters
    ----------
    options
        Start options.
    wall_clock
        Local time for session folder names.
    session_clock
        The clock sessions use (default: a fresh :class:`SessionClock`).
    animation_clock
        The clock the frame loop samples the motion at, started (default: a fresh, started
        :class:`SessionClock`; tests pass a :class:`~woz_app.session.ManualClock`).
    audio_engine
        A started audio engine on the animation clock (tests: a hand-stepped null backend);
        default: :func:`woz_app.audio.open_engine` on ``options.audio_device``.
    synthesizer
        Opens the Say field's synthesizer (default: from ``options.tts``).
    """
    app = prepare_qt(gl_samples=options.gl_samples)
    from woz_app.gui.desk_window import DeskWindow
    from woz_app.gui.frame_loop import FrameLoop

    messages: list[str] = []
    character_path = resolve_character(options.character)
    character, factory = load_desk_character(character_path, messages.append)
    behaviour: Path | None
    if character is not None:
        from woz_app.control import behaviour_path

        folder = character_path if character_path is not None and character_path.is_dir() else None
        behaviour = behaviour_path(character, folder)
    else:
        behaviour = None
    from woz_app.behaviour.automatic import DecisionLog
    from woz_app.control import idle_motion
    from woz_app.control.character_motion import load_character_behaviour
    from woz_app.gui.desk_utterances import utterance_setup

    clips = desk_clips(character, messages.append)
    decisions = DecisionLog()
    behaviour_clips: list[Path] = []
    loaded = load_character_behaviour(
        behaviour,
        character,
        messages.append,
        decisions,
        options.seed,
        utterances=utterance_setup(character, clips),
        read=behaviour_clips,
    )
    from woz_app.character.character_stages import with_base_stages, with_secondary_stages
    from woz_app.motion.plan import compile_tree

    motion = with_base_stages(loaded.main if loaded is not None else idle_motion(), character)
    from woz_app.render.framing import STAND_IN, heights_of

    heights = heights_of(character) if character is not None else STAND_IN
    from woz_app.gui.utterance_media import default_library

    library = options.utterances if options.utterances is not None else default_library()
    config = DeskConfig(
        sessions_dir=options.sessions_dir,
        app_version=__version__,
        git_revision=git_revision(),
        character=character_path
        if character_path is not None and character_path.exists()
        else None,
        behaviour=behaviour,
        utterances=library,
        seed=loaded.seed if loaded is not None else options.seed,  # the seed actually used
    )
    controller = DeskController(config, session_clock or SessionClock(), wall_clock)
    for text in messages:
        controller.report(Level.ERROR, text, "character")
    for warning in character.warnings if character is not None else ():
        controller.report(Level.WARNING, f"The character has a problem: {warning}", "character")
    if character is not None and loaded is not None:  # behaviours it lacks the bones for
        from woz_app.behaviour.requirements import missing_for

        for line in missing_for(loaded, character):
            controller.report(Level.WARNING, line, "character")
    if animation_clock is None:
        animation_clock = SessionClock()
        animation_clock.start()
    from woz_app.gui.desk_utterances import build_desk_utterances, synthesizer_for
    from woz_app.gui.utterance_panel import build_utterance_panel

    utterances = build_desk_utterances(
        motion,
        character,
        clips,
        library,
        controller,
        animation_clock.now,
        engine=audio_engine,
        synthesizer=synthesizer or synthesizer_for(options.tts),
        speech=options.tts != "off",
        audio_device=options.audio_device,
        on_panic=lambda: player.stop(),
    )
    controller.config = replace(
        config,
        files=desk_files(character_path, character, behaviour, behaviour_clips, utterances),
    )
    layer = ClipLayer(utterances.motion, clips=clips.values())
    player = ClipPlayer(
        layer, clips, controller.log_gesture, clip_log(controller, animation_clock.now)
    )
    # what the participant sees: lookAt maps, constraints and spring bones over everything
    staged = with_secondary_stages(layer, character)
    compile_tree(staged)  # the stages may have moved the behaviour onto a wider layout
    loop = FrameLoop(staged, animation_clock.now, controller, options.rate_hz)
    loop.tick_hooks.append(utterances.controller.tick)
    from woz_app.gui.desk_living import build_desk_living
    from woz_app.gui.living_docks import build_living_docks

    living = build_desk_living(
        loaded,
        decisions,
        layer,
        controller,
        animation_clock.now,
        lambda: character_heard(utterances),
        tracker=options.tracker,
        calibration=options.calibration,
        microphone=options.microphone,
        record_mic=options.record_mic,
    )
    loop.tick_hooks.append(living.tick)
    loop.pose_hooks.append(living.after_sample)
    if options.lsl:
        from woz_app.devices.lsl_outlet import publish_sessions

        controller.add_state_listener(
            publish_sessions(controller, lambda: living.runtime.participant_position)
        )
    panel = build_utterance_panel(utterances, animation_clock.now, DeskWindow.DESK_KEYS)
    reserved = {**DeskWindow.DESK_KEYS, **utterance_keys(panel)}
    docks = build_living_docks(living, animation_clock.now, reserved)
    window = DeskWindow(
        controller,
        loop,
        factory,
        clip_player=player,
        utterance_panel=panel,
        figure=heights,
        framing=options.framing,
        docks=docks,
    )
    problem = messages[0] if character is None and character_path is not None and messages else None
    return Desk(app, window, controller, loop, animation_clock, player, utterances, living, problem)


def desk_files(
    character_path: Path | None,
    character: Character | None,
    behaviour: Path | None,
    behaviour_clips: list[Path],
    utterances: DeskUtterances,
) -> tuple[tuple[str, Path], ...]:
    """Return ``(role, path)`` of every file the desk read, for ``session.json``'s ``files``.

    The character's file, model and clips, the behaviour and the clips its ``src=`` loaded,
    the utterance library's file and its utterances' audio and tracks
    (:mod:`woz_app.control.session_files`).
    """
    from woz_app.control.session_files import character_files, library_files

    files = character_files(character_path, character)
    if behaviour is not None:
        files.append(("behaviour", behaviour))
    files.extend(("behaviour_clip", p) for p in behaviour_clips)
    files.extend(library_files(utterances.library))
    return tuple(files)


def clip_log(controller: DeskController, now: Callable[[], float]) -> ClipLog:
    """Return the clip player's log: its events at their animation time, as session events.

    ``t`` is the layer's (animation clock) time, ``None``: now; the event is logged at the
    session time ``now() - t`` seconds ago, source ``operator``.
    """

    def log(kind: str, fields: dict[str, JsonValue], t: float | None) -> None:
        age = 0.0 if t is None else now() - t
        controller.log_event(kind, fields, Source.OPERATOR, age_s=age)

    return log


def character_heard(utterances: DeskUtterances) -> bool:
    """Return whether the character's own speech is being heard (an utterance past onset)."""
    playing = utterances.controller.now_playing
    return (
        playing is not None and playing.heard_s is not None and playing.heard_s < playing.duration_s
    )


def utterance_keys(panel: QWidget | None) -> dict[str, str]:
    """Return the keys the utterance panel took (Qt portable text → what), for other panels."""
    from PySide6.QtGui import QKeySequence

    from woz_app.gui.utterance_panel import PANEL_KEYS, UtterancePanel

    if not isinstance(panel, UtterancePanel):
        return {}
    keys = dict(PANEL_KEYS)
    for cue_id, shortcut in panel.shortcuts.items():
        keys[shortcut.key().toString(QKeySequence.SequenceFormat.PortableText)] = (
            f"utterance {cue_id}"
        )
    return keys


def build_desk_or_bundled(
    options: DeskOptions, ask: Callable[[str, str], bool] | None = None, **build: Any
) -> Desk:
    """Build the desk; if its character cannot be loaded, offer the bundled one instead.

    ``ask(problem, bundled_name)`` answers the offer (default: a question box,
    :func:`woz_app.gui.character_offer.ask_for_bundled`).  Declined, the desk keeps the
    stand-in figure; either way the load error is among the desk's messages.  ``build`` goes
    to :func:`build_desk` (tests: clocks).
    """
    desk = build_desk(options, **build)
    bundled = resolve_character(None)
    if desk.character_problem is None or options.character is None or bundled is None:
        return desk
    if ask is None:
        from woz_app.gui.character_offer import ask_for_bundled

        ask = ask_for_bundled
    problem = desk.character_problem
    if not ask(problem, bundled.name.capitalize()):
        return desk
    desk.close()
    desk = build_desk(replace(options, character=None), **build)
    cause = problem.removesuffix(_STAND_IN_NOTE)
    desk.controller.report(
        Level.WARNING, f"{cause}; the bundled character is shown instead.", "character"
    )
    return desk


def run_desk(options: DeskOptions) -> int:
    """Start the desk and run the Qt event loop; return the exit status."""
    desk = build_desk_or_bundled(options)
    previous_hook = sys.excepthook

    def excepthook(kind: type[BaseException], exc: BaseException, tb: TracebackType | None) -> None:
        # The Qt excepthook (house style rule 15): an exception escaping a slot is shown and
        # logged; the session goes on.
        _log.error("uncaught exception", exc_info=(kind, exc, tb))
        desk.controller.report(Level.ERROR, f"{kind.__name__}: {exc}", "desk")

    sys.excepthook = excepthook
    # Ctrl+C / SIGTERM close the window, which ends a running session properly ("quit").
    # Python runs signal handlers only when it has control, so a timer hands it control.
    from PySide6.QtCore import QTimer

    def close_desk() -> None:
        desk.window.close()
        desk.app.quit()

    def on_signal(signum: int, frame: object) -> None:
        # The handler may run between any two bytecodes of the main thread, even inside
        # paintGL, so it only schedules the close for the event loop.
        del frame
        _log.info("signal %d: closing the desk", signum)
        QTimer.singleShot(0, close_desk)

    previous_signals = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    wake = QTimer()
    wake.timeout.connect(lambda: None)
    wake.start(250)
    try:
        desk.window.show()
        if desk.utterances is not None:
            desk.utterances.warm_voice()
        if options.participant_screen is not None:
            desk.window.open_participant_window(options.participant_screen)
        desk.loop.start()
        return int(desk.app.exec())
    finally:
        wake.stop()
        for signum, handler in previous_signals.items():
            signal.signal(signum, handler)
        sys.excepthook = previous_hook
        desk.controller.shutdown()
        if desk.utterances is not None:
            desk.utterances.close()
        if desk.living is not None:
            desk.living.close()
