"""The desk's clip panel logic: a character's clips, played over the behaviour on command.

:class:`ClipPlayer` owns the clip table (name → :class:`~woz_app.motion.clip.ClipData`, e.g.
from :func:`woz_app.character.clip_files.character_clips_all`) and the
:class:`~woz_app.control.clip_layer.ClipLayer` the frame loop samples.  The panel's widgets
call :meth:`~ClipPlayer.play`, :meth:`~ClipPlayer.stop` and :meth:`~ClipPlayer.set_loop` and
show :attr:`~ClipPlayer.playing`; listeners hear of every change, including a one-shot clip
that ends by itself during a frame.  Every play is logged through ``log_gesture`` (the desk
controller writes a ``gesture`` event when a session runs).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from woz_app.control.clip_layer import ClipLayer
from woz_app.control.errors import DeskInputError
from woz_app.motion import ClipData

__all__ = ["ClipInfo", "ClipPlayer"]


@dataclass(frozen=True, slots=True)
class ClipInfo:
    """One entry of the clip list: name and length in seconds."""

    name: str
    duration_s: float

    @property
    def label(self) -> str:
        """``"wave  (2.40 s)"`` for the list."""
        return f"{self.name}  ({self.duration_s:.2f} s)"


Listener = Callable[[], None]


class ClipPlayer:
    """Play a character's clips through a :class:`ClipLayer` (see the module docstring).

    Parameters
    ----------
    layer
        The layer the frame loop samples.
    clips
        The clips, in list order.
    log_gesture
        Called with the clip name on every play (``None``: not logged).
    """

    def __init__(
        self,
        layer: ClipLayer,
        clips: Mapping[str, ClipData],
        log_gesture: Callable[[str], object] | None = None,
    ) -> None:
        self.layer = layer
        self._clips = dict(clips)
        self._log = log_gesture
        self._loop = False
        self._listeners: list[Listener] = []
        layer.add_end_listener(lambda _name: self._changed())

    # ------------------------------------------------------------------ state
    @property
    def clips(self) -> list[ClipInfo]:
        """The clip list, in order."""
        return [ClipInfo(n, c.length) for n, c in self._clips.items()]

    @property
    def names(self) -> list[str]:
        """Clip names, in order."""
        return list(self._clips)

    @property
    def playing(self) -> str | None:
        """The clip playing, or ``None``."""
        return self.layer.playing

    @property
    def loop(self) -> bool:
        """Whether clips loop (applies to the playing clip and the next ones)."""
        return self._loop

    @property
    def can_stop(self) -> bool:
        """Whether Stop has anything to stop."""
        return self.playing is not None

    def add_listener(self, listener: Listener) -> None:
        """Call ``listener()`` after every change of :attr:`playing` or :attr:`loop`."""
        self._listeners.append(listener)

    # ------------------------------------------------------------------ commands
    def play(self, name: str, t: float | None = None) -> None:
        """Cross-fade into clip ``name`` (from its start; replaces a playing clip).

        ``t``: layer time; ``None`` = the next frame.

        Raises
        ------
        DeskInputError
            No clip is chosen or there is no clip of that name.
        """
        if not name:
            raise DeskInputError("Choose a clip from the list first.")
        clip = self._clips.get(name)
        if clip is None:
            raise DeskInputError(f"There is no clip named {name!r}.")
        if clip.name != name:
            clip = ClipData(
                name=name,
                rotations=clip.rotations,
                weights=clip.weights,
                root_position=clip.root_position,
                root_rotation=clip.root_rotation,
                duration=clip.duration,
            )
        self.layer.play(clip, loop=self._loop, t=t)
        if self._log is not None:
            self._log(name)
        self._changed()

    def stop(self, t: float | None = None) -> None:
        """Fade the playing clip out into the behaviour (nothing happens when none plays)."""
        if self.playing is None:
            return
        self.layer.stop(t)
        self._changed()

    def set_loop(self, loop: bool) -> None:
        """Loop the playing clip and the next ones, or let them end by themselves."""
        self._loop = bool(loop)
        self.layer.set_loop(self._loop)
        self._changed()

    def _changed(self) -> None:
        for listener in list(self._listeners):
            listener()
