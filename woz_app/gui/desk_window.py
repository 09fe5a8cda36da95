"""The desk: the character view, the session panel, messages and the status bar."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import ClassVar

from PySide6.QtCore import Qt, QTimer
from PySide6.QtGui import QAction, QActionGroup, QCloseEvent, QGuiApplication, QShowEvent
from PySide6.QtWidgets import QDockWidget, QLabel, QMainWindow, QMenu, QWidget

from woz_app import __version__
from woz_app.control import ClipPlayer, DeskController, DeskMessage, DeskState, Level
from woz_app.gui.clip_panel import ClipPanel
from woz_app.gui.frame_loop import FrameLoop
from woz_app.gui.gl_view import CharacterView
from woz_app.gui.living_docks import LivingDock
from woz_app.gui.messages_panel import MessagesPanel
from woz_app.gui.participant_window import ParticipantWindow
from woz_app.gui.session_panel import SessionPanel
from woz_app.render import OrbitCamera
from woz_app.render.framing import (
    DESK_YAW_DEG,
    STAND_IN,
    FigureHeights,
    Framing,
    framing_camera,
)
from woz_app.render.scene import Drawable

__all__ = ["DeskWindow"]


class DeskWindow(QMainWindow):
    """The wizard's control desk.

    Parameters
    ----------
    controller
        The desk's logic.
    loop
        The frame loop; the window adds its views to it.
    drawable_factory
        Makes a drawable per view (the desk view and the participant view).
    clip_player
        The character's clips (the Clips panel); ``None``: no clip panel.
    utterance_panel
        The utterance panel to dock (built with :attr:`DESK_KEYS` as its reserved keys);
        ``None``: none.
    figure
        The character's heights, for the camera framings (default: the stand-in's).
    framing
        The desk view's initial framing (``conversation`` or ``full``); the participant
        window always uses the conversational framing, straight from the front.  Both views
        follow the character as it moves (until the wizard moves the desk camera by hand),
        and warn once when nothing of it is in view.
    docks
        Further panels to dock (the living character's behaviours, floor, inputs and
        events); docks for the same area after the first are tabbed with it, each visible
        one's ``refresh()`` is called :attr:`PANEL_REFRESH_MS` apart and its
        ``error_shown`` goes to the status bar.
    """

    STATUS_INTERVAL_MS = 500

    DESK_KEYS: ClassVar[dict[str, str]] = {
        "Ctrl+Q": "Quit",
        "Ctrl+M": "the marker field",
        "Alt+1": "conversational framing",
        "Alt+2": "full-body framing",
    }
    """The window's own keys (utterance hotkeys must not take them)."""

    def __init__(
        self,
        controller: DeskController,
        loop: FrameLoop,
        drawable_factory: Callable[[], Drawable],
        parent: QWidget | None = None,
        *,
        clip_player: ClipPlayer | None = None,
        utterance_panel: QWidget | None = None,
        figure: FigureHeights = STAND_IN,
        framing: Framing | str = Framing.CONVERSATION,
        docks: Sequence[LivingDock] = (),
    ) -> None:
        super().__init__(parent)
        self.controller = controller
        self.loop = loop
        self._factory = drawable_factory
        self.figure = figure
        self.framing = Framing(framing)
        self.participant_window: ParticipantWindow | None = None
        self.setWindowTitle(f"woz-app desk {__version__}")
        self.resize(1200, 760)

        self.view = CharacterView(drawable_factory, self.framing_camera(self.framing))
        self.view.follow(self.figure, self.framing, DESK_YAW_DEG)
        self.setCentralWidget(self.view)
        loop.add_view(self.view)
        loop.pose_hooks.append(self._on_frame)
        self._out_of_view_reported: set[tuple[str, str]] = set()

        self.session_panel = SessionPanel(controller)
        self.session_panel.notes.setTabChangesFocus(True)  # keyboard alone: Tab leaves Notes
        self.messages = MessagesPanel()
        self._dock("Session", self.session_panel, Qt.DockWidgetArea.RightDockWidgetArea)
        right_tab: QDockWidget | None = None  # the Floor is tabbed with the Clips
        self.clip_panel: ClipPanel | None = None
        if clip_player is not None:
            self.clip_panel = ClipPanel(clip_player)
            self.clip_panel.error_shown.connect(self._on_panel_error)
            right_tab = self._dock("Clips", self.clip_panel, Qt.DockWidgetArea.RightDockWidgetArea)
        self.utterance_panel = utterance_panel
        if utterance_panel is not None:
            self._dock("Utterances", utterance_panel, Qt.DockWidgetArea.LeftDockWidgetArea)
            shown = getattr(utterance_panel, "error_shown", None)
            if shown is not None:
                shown.connect(self._on_panel_error)
        messages_dock = self._dock(
            "Messages", self.messages, Qt.DockWidgetArea.BottomDockWidgetArea
        )
        self.docks: dict[str, QWidget] = {}
        tab_with: dict[Qt.DockWidgetArea, QDockWidget] = {
            Qt.DockWidgetArea.BottomDockWidgetArea: messages_dock
        }
        if right_tab is not None:
            tab_with[Qt.DockWidgetArea.RightDockWidgetArea] = right_tab
        raised: list[QDockWidget] = []
        for extra in docks:
            dock = self._dock(extra.title, extra.widget, extra.area)
            first = tab_with.get(extra.area)
            if first is None:
                tab_with[extra.area] = dock
            else:
                self.tabifyDockWidget(first, dock)
            if extra.area != Qt.DockWidgetArea.BottomDockWidgetArea and not raised:
                raised.append(dock)
            self.docks[extra.title] = extra.widget
            shown = getattr(extra.widget, "error_shown", None)
            if shown is not None:
                shown.connect(self._on_panel_error)
        for dock in (*raised, messages_dock):
            dock.raise_()
        self.resizeDocks([messages_dock], [190 if docks else 130], Qt.Orientation.Vertical)

        self.frame_label = QLabel("– fps")
        self.session_label = QLabel("No session")
        self.statusBar().addPermanentWidget(self.session_label)
        self.statusBar().addPermanentWidget(self.frame_label)

        self._build_menus()
        controller.add_listener(self._on_message)
        controller.add_state_listener(self._on_state_changed)
        self.view.gl_failed.connect(self._on_view_failed)
        self.view.draw_failed.connect(self._on_view_failed)
        self.view.gl_ready.connect(self._on_view_ready)
        self.view.out_of_view.connect(lambda framing: self._on_out_of_view("desk view", framing))
        for message in controller.messages:
            self.messages.add_message(message)

        self._status_timer = QTimer(self)
        self._status_timer.setInterval(self.STATUS_INTERVAL_MS)
        self._status_timer.timeout.connect(self._on_status_timer)
        self._status_timer.start()
        self._panel_timer = QTimer(self)
        self._panel_timer.setInterval(self.PANEL_REFRESH_MS)
        self._panel_timer.timeout.connect(self._refresh_panels)
        if self.docks:
            self._panel_timer.start()

    PANEL_REFRESH_MS = 66
    """How often the docked panels re-read what they show (about 15 Hz)."""

    def _refresh_panels(self) -> None:
        for widget in self.docks.values():
            refresh = getattr(widget, "refresh", None)
            if refresh is not None and widget.isVisible():
                refresh()

    # ------------------------------------------------------------------ layout
    def _dock(self, title: str, widget: QWidget, area: Qt.DockWidgetArea) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(f"dock_{title.lower()}")
        dock.setWidget(widget)
        dock.setFeatures(
            QDockWidget.DockWidgetFeature.DockWidgetMovable
            | QDockWidget.DockWidgetFeature.DockWidgetFloatable
        )
        self.addDockWidget(area, dock)
        return dock

    def _build_menus(self) -> None:
        file_menu = self.menuBar().addMenu("&File")
        quit_action = QAction("&Quit", self)
        quit_action.setShortcut("Ctrl+Q")
        quit_action.triggered.connect(self.close)
        file_menu.addAction(quit_action)

        view_menu = self.menuBar().addMenu("&View")
        group = QActionGroup(self)
        group.setExclusive(True)
        self.framing_actions: dict[Framing, QAction] = {}
        for mode, label, key in (
            (Framing.CONVERSATION, "&Conversational framing (head and torso)", "Alt+1"),
            (Framing.FULL, "&Full body", "Alt+2"),
        ):
            action = QAction(label, self, checkable=True)
            action.setShortcut(key)
            action.setChecked(mode is self.framing)
            action.triggered.connect(lambda _=False, m=mode: self.set_framing(m))
            group.addAction(action)
            view_menu.addAction(action)
            self.framing_actions[mode] = action
        view_menu.addSeparator()
        self.participant_menu = QMenu("Open &participant window on", self)
        self.participant_menu.aboutToShow.connect(self._fill_screen_menu)
        view_menu.addMenu(self.participant_menu)
        self._fill_screen_menu()
        self.close_participant_action = QAction("&Close participant window", self)
        self.close_participant_action.triggered.connect(self.close_participant_window)
        self.close_participant_action.setEnabled(False)
        view_menu.addAction(self.close_participant_action)

    def _fill_screen_menu(self) -> None:
        self.participant_menu.clear()
        for index, screen in enumerate(QGuiApplication.screens()):
            geometry = screen.geometry()
            label = f"Screen {index + 1}: {screen.name()} ({geometry.width()}×{geometry.height()})"
            action = QAction(label, self)
            action.triggered.connect(lambda _=False, i=index: self.open_participant_window(i))
            self.participant_menu.addAction(action)

    # ------------------------------------------------------------------ framing
    def framing_camera(self, framing: Framing | str, yaw_deg: float = DESK_YAW_DEG) -> OrbitCamera:
        """Return the camera of ``framing`` for this character (seen a little from the side)."""
        view = getattr(self, "view", None)
        aspect = view.width() / max(view.height(), 1) if view is not None else 4.0 / 3.0
        return framing_camera(self.figure, framing, yaw_deg=yaw_deg, aspect=aspect)

    def set_framing(self, framing: Framing | str) -> None:
        """Put the desk view's camera at ``framing`` (``conversation`` or ``full``)."""
        self.framing = Framing(framing)
        self.view.set_camera(self.framing_camera(self.framing))
        self.view.follow(self.figure, self.framing, DESK_YAW_DEG)
        self.framing_actions[self.framing].setChecked(True)

    def _on_frame(self, t: float, _pose: object) -> None:
        """Hand the frame loop's time to the views that follow the character."""
        self.view.set_frame_time(t)
        if self.participant_window is not None:
            self.participant_window.view.set_frame_time(t)

    def _on_out_of_view(self, view: str, framing: str) -> None:
        """Warn once per view and framing that the character cannot be seen."""
        if (view, framing) in self._out_of_view_reported:
            return
        self._out_of_view_reported.add((view, framing))
        self.controller.report(
            Level.WARNING,
            f"Nothing of the character is in view in the {view}'s {framing} framing: it "
            "may be far from the origin, or its size or units may be wrong (see `woz-app "
            "inspect`).",
            "render",
        )

    # ------------------------------------------------------------------ participant window
    def open_participant_window(self, screen_index: int = -1, full_screen: bool = True) -> None:
        """Show the participant window on screen ``screen_index`` (−1: the last screen).

        With two screens the last one is usually the participant's.  Opening it again moves it.
        """
        screens = QGuiApplication.screens()
        screen = (
            screens[screen_index]
            if screens and -len(screens) <= screen_index < len(screens)
            else QGuiApplication.primaryScreen()
        )
        if self.participant_window is None:
            camera = framing_camera(
                self.figure,
                Framing.CONVERSATION,
                aspect=screen.geometry().width() / max(screen.geometry().height(), 1)
                if screen is not None
                else 16.0 / 9.0,
            )
            window = ParticipantWindow(self._factory, camera, figure=self.figure)
            window.view.out_of_view.connect(
                lambda framing: self._on_out_of_view("participant window", framing)
            )
            window.closed.connect(self._on_participant_closed)
            window.view.gl_failed.connect(self._on_view_failed)
            window.view.draw_failed.connect(self._on_view_failed)
            self.loop.add_view(window.view)
            self.participant_window = window
        self.participant_window.show_on(screen, full_screen)
        self.close_participant_action.setEnabled(True)
        name = screen.name() if screen is not None else ""
        self.controller.note_setting("participant_window", f"open on {name}".strip())

    def close_participant_window(self) -> None:
        """Close the participant window if open."""
        if self.participant_window is not None:
            self.participant_window.close()

    def _on_participant_closed(self) -> None:
        window = self.participant_window
        if window is not None:
            self.loop.remove_view(window.view)
            window.deleteLater()
        self.participant_window = None
        self.close_participant_action.setEnabled(False)
        self.controller.note_setting("participant_window", "closed")

    # ------------------------------------------------------------------ slots
    def _on_message(self, message: DeskMessage) -> None:
        self.messages.add_message(message)
        if message.level is not Level.INFO:
            self.statusBar().showMessage(f"{message.level.value.upper()}: {message.text}", 15000)
        else:
            self.statusBar().showMessage(message.text, 5000)

    def _on_panel_error(self, text: str) -> None:
        self.statusBar().showMessage(text, 8000)

    def _on_view_failed(self, text: str) -> None:
        self.controller.report(Level.ERROR, text, "render")

    def _on_view_ready(self, info: str) -> None:
        self.statusBar().showMessage(f"OpenGL {info}", 8000)
        if self.view.software_gl:
            samples = self.view.samples
            msaa = (
                f"multisampling is {samples}x (`woz-app desk --msaa 0` about doubles the rate)"
                if samples > 1
                else "multisampling is off"
            )
            self.controller.report(
                Level.WARNING,
                f"OpenGL runs in software ({info}): expect a low frame rate. "
                f"Shadows are off; {msaa}.",
                "render",
            )

    def _on_state_changed(self, state: DeskState) -> None:
        if state is DeskState.IDLE:
            self.session_label.setText("No session")
            self._show_log_failure(None)

    def _on_status_timer(self) -> None:
        summary = self.view.stats.summary()
        self.frame_label.setText(summary.text() if summary.frames else "– fps")
        t = self.controller.session_time()
        session = self.controller.session
        if t is not None and session is not None:
            minutes, seconds = divmod(int(t), 60)
            failure = session.failure
            alarm = "  LOG NOT WRITTEN" if failure is not None else ""
            self.session_label.setText(
                f"● {session.folder.name} {minutes:02d}:{seconds:02d}{alarm}"
            )
            self._show_log_failure(failure)
            self.session_panel.refresh_time()

    def _show_log_failure(self, failure: str | None) -> None:
        """Mark the status bar's session label while the session log is not being written."""
        if (failure or "") == self.session_label.toolTip():
            return  # unchanged: no restyling every status tick
        self.session_label.setToolTip(failure or "")
        self.session_label.setStyleSheet(
            f"color: {self.LOG_FAILURE_COLOR}; font-weight: bold" if failure else ""
        )

    LOG_FAILURE_COLOR = "#f07070"

    GL_CHECK_DELAY_MS = 3000

    def showEvent(self, event: QShowEvent) -> None:
        """Check a few seconds after showing that the views got a GL context."""
        super().showEvent(event)
        QTimer.singleShot(self.GL_CHECK_DELAY_MS, self, self._check_views)

    def _check_views(self) -> None:
        self.view.check_gl()
        if self.participant_window is not None:
            self.participant_window.view.check_gl()

    def closeEvent(self, event: QCloseEvent) -> None:
        """Stop the session (logged as ``quit``), the loop and the participant window."""
        self._status_timer.stop()
        self._panel_timer.stop()
        self.loop.stop()
        self.close_participant_window()
        self.controller.shutdown()
        super().closeEvent(event)
