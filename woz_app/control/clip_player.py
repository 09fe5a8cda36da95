"""The desk's clip panel logic: a character's clips, played over the behaviour on command.

:class:`ClipPlayer` owns the clip table (name → :class:`~woz_app.motion.clip.ClipData`, e.g.
from :func:`woz_app.character.clip_files.character_clips_all`) and the
:class:`~woz_app.control.clip_layer.ClipLayer` the frame loop samples.  The panel's widgets
call :meth:`~ClipPlayer.play`, :meth:`~ClipPlayer.stop` and :meth:`~ClipPlayer.set_loop` and
show :attr:`~ClipPlayer.playing`; listeners hear of every change, including a one-shot clip
that ends by itself during a frame.  Every play is logged through ``log_gesture`` (the desk
controller writes a ``gesture`` event when a session runs).

Through ``log(type, fields, t)`` (``t``: the layer's time, ``None`` = now) the player also
logs what the operator did and how it ended (DESIGN §7; :mod:`woz_app.session.pairing`
pairs them by ``clip``):

* ``clip_start`` ``{"clip", "loop": bool}`` on every play;
* ``clip_end`` ``{"clip"}`` when a one-shot clip played to its end (at the layer time it
  ended);
* ``clip_stop`` ``{"clip"}`` when Stop was pressed while it played;
* ``clip_loop`` ``{"loop": bool, "clip": name or None}`` when Loop is toggled (a repeated
  value is not logged).

A clip replaced by another one gets no end event: the next ``clip_start`` ends it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

from woz_app.control.clip_layer import ClipLayer
from woz_app.control.errors import DeskInputError
from woz_app.motion import ClipData
from woz_app.session import JsonValue

__all__ = ["ClipInfo", "ClipLog", "ClipPlayer"]


class ClipLog(Protocol):
    """Where the player's events go: ``(type, fields, layer time or None = now)``."""

    def __call__(self, kind: str, fields: dict[str, JsonValue], t: float | None) -> object:
        """Log one clip event."""
        ...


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
    log
        Receives the ``clip_*`` events (see the module docstring; ``None``: not logged).
    """

    def __init__(
        self,
        layer: ClipLayer,
        clips: Mapping[str, ClipData],
        log_gesture: Callable[[str], object] | None = None,
        log: ClipLog | None = None,
    ) -> None:
        self.layer = layer
        self._clips = dict(clips)
        self._log = log_gesture
        self._log_event = log
        self._loop = False
        self._listeners: list[Listener] = []
        layer.add_end_listener(self._ended)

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
        self._emit("clip_start", {"clip": name, "loop": self._loop}, t)
        self._changed()

    def stop(self, t: float | None = None) -> None:
        """Fade the playing clip out into the behaviour (nothing happens when none plays)."""
        playing = self.playing
        if playing is None:
            return
        self.layer.stop(t)
        self._emit("clip_stop", {"clip": playing}, t)
        self._changed()

    def set_loop(self, loop: bool) -> None:
        """Loop the playing clip and the next ones, or let them end by themselves."""
        loop = bool(loop)
        changed = loop != self._loop
        self._loop = loop
        self.layer.set_loop(loop)
        if changed:
            self._emit("clip_loop", {"loop": loop, "clip": self.playing}, None)
        self._changed()

    def _ended(self, name: str) -> None:
        """Log that a one-shot clip played to its end (called inside the layer's sample)."""
        self._emit("clip_end", {"clip": name}, self.layer.sample_time)
        self._changed()

    def _emit(self, kind: str, fields: dict[str, JsonValue], t: float | None) -> None:
        if self._log_event is not None:
            self._log_event(kind, fields, t)

    def _changed(self) -> None:
        for listener in list(self._listeners):
            listener()
