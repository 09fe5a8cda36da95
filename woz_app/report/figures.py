"""The report's figures, drawn with matplotlib's Agg canvas into PNG bytes.

No pyplot and no global matplotlib state: each figure is a :class:`matplotlib.figure.Figure`
on its own :class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`, so drawing needs no
display and leaves no window or registry behind.  Times on the x axes are session seconds.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Final

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from woz_app.session.measures import Geometry, Span, Step

__all__ = ["TimelineData", "geometry_png", "timeline_png"]

DPI: Final = 100
WIDTH_IN: Final = 11.0

_PALETTE: Final = (  # without the two speech colours below
    "#55A868",
    "#C44E52",
    "#8172B3",
    "#937860",
    "#DA8BC3",
    "#8C8C8C",
    "#CCB974",
    "#64B5CD",
    "#2F4F4F",
    "#B8860B",
)
_OUTLINED_BARS: Final = 60
"""Up to this many bars in a lane get a white outline (to part neighbours); more would be
all outline."""
_SPEECH_CHARACTER: Final = "#4C72B0"
_SPEECH_PARTICIPANT: Final = "#DD8452"


@dataclass(frozen=True)
class TimelineData:
    """What the timeline shows, one row each (times in session seconds).

    Attributes
    ----------
    length
        The session's length; the x axis runs from 0 to it.
    operator
        ``(t, type)`` of the wizard's point actions (triggers, gestures, markers …).
    utterances
        ``(span, id)`` of each utterance heard.
    participant
        The participant's speech.
    gaze, posture
        The character's gaze target and posture over time.
    clips
        ``(span, clip)`` of the clips played.
    automatic
        ``(t, type)`` of automatic decisions (blinks, nods, smiles, steps).
    """

    length: float
    operator: Sequence[tuple[float, str]] = ()
    utterances: Sequence[tuple[Span, str]] = ()
    participant: Sequence[Span] = ()
    gaze: Sequence[Step] = ()
    posture: Sequence[Step] = ()
    clips: Sequence[tuple[Span, str]] = ()
    automatic: Sequence[tuple[float, str]] = field(default_factory=tuple)


def _png(figure: Figure) -> bytes:
    FigureCanvasAgg(figure)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    return buffer.getvalue()


def _short(label: str, most: int = 40) -> str:
    """``label`` cut to ``most`` characters (with an ellipsis), for legends and bar labels."""
    return label if len(label) <= most else label[: most - 1] + "…"


class _Colours:
    """One colour per name across a figure, in the order names are first asked for."""

    def __init__(self) -> None:
        self._names: dict[str, str] = {}

    def __getitem__(self, name: str) -> str:
        if name not in self._names:
            self._names[name] = _PALETTE[len(self._names) % len(_PALETTE)]
        return self._names[name]


def timeline_png(data: TimelineData) -> bytes:
    """Draw the timeline: one lane per row of :class:`TimelineData`, top to bottom."""
    lanes = [
        "Operator actions",
        "Character speech",
        "Participant speech",
        "Gaze target",
        "Posture",
        "Clips",
        "Automatic",
    ]
    figure = Figure(figsize=(WIDTH_IN, 4.6))
    ax = figure.add_axes((0.14, 0.22, 0.84, 0.74))
    length = max(data.length, 1e-3)
    ax.set_xlim(0.0, length)
    ax.set_ylim(-0.6, len(lanes) - 0.4)
    ax.set_yticks(range(len(lanes)), labels=list(reversed(lanes)))
    ax.set_xlabel("session time (s)")
    ax.grid(axis="x", color="#dddddd", linewidth=0.6)
    ax.set_axisbelow(True)

    def lane(name: str) -> float:
        return float(len(lanes) - 1 - lanes.index(name))

    def empty(name: str) -> None:
        ax.text(length * 0.005, lane(name), "none logged", va="center", color="#999999", size=8)

    legend: dict[str, str] = {}
    palette = _Colours()

    def points(name: str, rows: Sequence[tuple[float, str]]) -> None:
        if not rows:
            empty(name)
            return
        y = lane(name)
        for kind in dict.fromkeys(k for _, k in rows):
            colour = palette[kind]
            ts = [t for t, k in rows if k == kind]
            ax.vlines(ts, y - 0.32, y + 0.32, colors=colour, linewidth=1.4)
            legend[_short(kind)] = colour

    def bars(
        name: str,
        rows: Sequence[tuple[float, float, str]],
        *,
        labels: bool,
        colour: str | None = None,
    ) -> None:
        if not rows:
            empty(name)
            return
        y = lane(name)
        for value in dict.fromkeys(v for _, _, v in rows):
            fill = colour if colour is not None else palette[f"{name}: {value}"]
            chosen = [(a, max(b - a, length * 1e-3)) for a, b, v in rows if v == value]
            ax.broken_barh(
                chosen,
                (y - 0.32, 0.64),
                facecolors=fill,
                edgecolors="white",
                linewidth=0.8 if len(rows) <= _OUTLINED_BARS else 0.0,
                alpha=0.85,
            )
            if not labels and colour is None:
                legend[_short(f"{name.lower()}: {value}")] = fill
        if labels:
            for a, b, value in rows:
                if b - a > length * 0.06:
                    ax.text(a + length * 0.003, y, _short(value), va="center", size=7, color="w")

    points("Operator actions", data.operator)
    utterances = [(s.start, s.end, label) for s, label in data.utterances]
    bars("Character speech", utterances, labels=True, colour=_SPEECH_CHARACTER)
    speech = [(s.start, s.end, "speaking") for s in data.participant]
    bars("Participant speech", speech, labels=False, colour=_SPEECH_PARTICIPANT)
    bars("Gaze target", [(s.start, s.end, s.value) for s in data.gaze], labels=False)
    bars("Posture", [(s.start, s.end, s.value) for s in data.posture], labels=False)
    clips = [(s.start, s.end, label) for s, label in data.clips]
    bars("Clips", clips, labels=True, colour="#6B8E23")
    points("Automatic", data.automatic)
    if legend:
        entries = list(legend.items())[:24]
        handles = [ax.plot([], [], color=c, linewidth=6, label=n)[0] for n, c in entries]
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.16),
            ncol=6,
            fontsize=8,
            frameon=False,
        )
    return _png(figure)


def _shade(ax: Axes, spans: Sequence[Span], colour: str) -> None:
    """Shade ``spans`` over the full height of ``ax`` (one collection, however many)."""
    if spans:
        ax.broken_barh(
            [(s.start, s.end - s.start) for s in spans],
            (0.0, 1.0),
            transform=ax.get_xaxis_transform(),
            facecolors=colour,
            alpha=0.12,
            linewidth=0,
        )


def geometry_png(
    geo: Geometry,
    length: float,
    *,
    character_speech: Sequence[Span] = (),
    participant_speech: Sequence[Span] = (),
) -> bytes:
    """Plot interpersonal distance (m) and facing error (deg) over time.

    Character speech is shaded blue, participant speech orange; samples without a
    participant position are gaps in the lines.
    """
    figure = Figure(figsize=(WIDTH_IN, 4.4))
    top = figure.add_axes((0.08, 0.56, 0.9, 0.38))
    bottom = figure.add_axes((0.08, 0.12, 0.9, 0.38), sharex=top)
    nan = float("nan")
    distance = [nan if d is None else d for d in geo.distance_m]
    facing = [nan if f is None else f for f in geo.facing_error_deg]
    for ax in (top, bottom):
        _shade(ax, character_speech, _SPEECH_CHARACTER)
        _shade(ax, participant_speech, _SPEECH_PARTICIPANT)
        ax.grid(color="#dddddd", linewidth=0.6)
        ax.set_axisbelow(True)
    top.plot(geo.t, distance, color="#222222", linewidth=1.2)
    top.set_ylabel("distance (m)")
    top.tick_params(labelbottom=False)
    bottom.plot(geo.t, facing, color="#C44E52", linewidth=1.2)
    bottom.set_ylabel("facing error (°)")
    bottom.set_xlabel("session time (s)")
    bottom.set_xlim(0.0, max(length, 1e-3))
    bottom.set_ylim(bottom=0.0)
    handles = [
        top.fill_between([], [], color=_SPEECH_CHARACTER, alpha=0.25, label="character speaks"),
        top.fill_between([], [], color=_SPEECH_PARTICIPANT, alpha=0.25, label="participant speaks"),
    ]
    figure.legend(handles=handles, loc="upper right", ncol=2, fontsize=8, frameon=False)
    return _png(figure)
