"""The report page: a loaded session → one self-contained HTML document (a ``str``).

Sections, each with an ``id``: ``summary`` (who, what, when), ``numbers`` (counts and rates,
:mod:`woz_app.session.measures`), ``timeline``, ``geometry`` (distance and facing error),
``operator`` (the wizard's actions, at most :data:`MAX_OPERATOR_ROWS` rows) and
``definitions``.  Figures are ``data:image/png;base64`` images; the page has no scripts, no
links and no references outside itself.  Text from the log is HTML-escaped.  A measure the
session cannot give reads ``n/a — no <what> in this session``.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from typing import Final

from woz_app.report.figures import TimelineData, geometry_png, timeline_png
from woz_app.session import Interval, LoadedSession, pair_events
from woz_app.session.events import Event, Source
from woz_app.session.measures import (
    MUTUAL_THRESHOLD_DEG,
    Cover,
    Geometry,
    Share,
    Span,
    blink_times,
    character_speech,
    geometry,
    mutual_gaze_share,
    nod_times,
    participant_speech,
    per_minute,
    reaction_times,
    session_length,
    spread,
    steps,
    total_length,
)
from woz_app.session.tables import Table

__all__ = ["MAX_OPERATOR_ROWS", "render_report"]

MAX_OPERATOR_ROWS: Final = 500
"""The operator table shows at most this many rows (and says how many it left out)."""

_SPEECH_PARTS: Final = frozenset(
    {"utterance_start", "utterance_end", "utterance_interrupt", "clip_start", "clip_end",
     "clip_stop"}
)  # fmt: skip
_STEP_TYPES: Final = frozenset({"gaze", "posture_shift", "character_state"})

_STYLE: Final = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 1150px; color: #222; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { margin-top: 1.6em; font-size: 1.25em; }
.meta { color: #555; } table { border-collapse: collapse; }
td, th { padding: 0.25em 0.8em; border-bottom: 1px solid #e4e4e4; text-align: left;
         vertical-align: top; }
.cards { display: flex; flex-wrap: wrap; gap: 0.8em; }
.card { border: 1px solid #ddd; border-radius: 6px; padding: 0.6em 0.9em; min-width: 15em;
        flex: 1 1 15em; background: #fafafa; }
.card .name { font-size: 0.85em; color: #555; } .card .value { font-size: 1.35em; }
.card .detail { font-size: 0.8em; color: #666; }
.na { color: #888; font-style: italic; } img { max-width: 100%; height: auto; }
.note { background: #fff6e0; border-left: 4px solid #e0a800; padding: 0.4em 0.8em; }
"""


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


def _na(what: str) -> str:
    return f"n/a — no {what} in this session"


def _card(name: str, value: str | None, detail: str, missing: str) -> str:
    shown = (
        f'<div class="value">{_e(value)}</div>'
        if value is not None
        else f'<div class="value na">{_e(missing)}</div>'
    )
    return (
        f'<div class="card"><div class="name">{_e(name)}</div>{shown}'
        f'<div class="detail">{_e(detail)}</div></div>'
    )


def _image(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img alt="{_e(alt)}" src="data:image/png;base64,{data}">'


def _share_text(share: Share) -> str | None:
    if share.share is None:
        return None
    return f"{share.share * 100:.0f}% ({share.hits} of {share.n} samples)"


def _describe(event: Event) -> str:
    parts = []
    for name, value in event.fields.items():
        text = str(value)
        parts.append(f"{name}={text if len(text) <= 80 else text[:77] + '…'}")
    return ", ".join(parts)


def _when(metadata: dict[str, object]) -> str:
    epoch = metadata.get("clock_epoch")
    if isinstance(epoch, int | float) and not isinstance(epoch, bool) and math.isfinite(epoch):
        try:
            return datetime.fromtimestamp(float(epoch), tz=UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
        except (OverflowError, OSError, ValueError):
            return "unknown"
    return "unknown"


def _file_name(value: object) -> str:
    if isinstance(value, dict):
        return str(value.get("path", "—"))
    return "—" if value is None else str(value)


def _summary(session: LoadedSession, length: float) -> str:
    m = session.metadata
    rows = [
        ("Participant", m.get("participant", "—")),
        ("Condition", m.get("condition", "—")),
        ("Operator", m.get("operator", "—")),
        ("Started", _when(m)),
        ("Length", f"{length:.1f} s ({length / 60:.1f} min)"),
        ("Seed", m.get("seed", "—")),
        ("Character", _file_name(m.get("character"))),
        ("Behaviour", _file_name(m.get("behaviour"))),
        ("Utterances", _file_name(m.get("utterances"))),
        ("App version", m.get("app_version", "—")),
        ("Events", len(session.all_events)),
    ]
    body = "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows)
    note = ""
    if not session.log_complete:
        note = (
            '<p class="note">The log is incomplete (the session did not close normally, or its '
            "writer failed): the numbers cover what was logged.</p>"
        )
    return f'<section id="summary"><table>{body}</table>{note}</section>'


def _geometry_gap(geo: Geometry, has_tracker: bool) -> str | None:
    """Return what the session lacks for the geometry measures, or ``None`` when it has them."""
    if not has_tracker:
        return "tracker"
    if not geo.t:
        return "character_state"
    if not geo.known:
        return "tracker position at a character_state time"
    return None


def _numbers(
    events: Sequence[Event],
    intervals: Sequence[Interval],
    length: float,
    geo: Geometry,
    has_tracker: bool,
    speech: Sequence[Span],
    talk: Sequence[Span],
) -> str:
    cards: list[str] = []
    blinks = blink_times(events)
    rate = per_minute(len(blinks), length) if blinks else None
    cards.append(
        _card(
            "Blinks per minute",
            None if rate is None else f"{rate:.1f} /min",
            f"{len(blinks)} blinks in {length:.1f} s",
            _na("blinks"),
        )
    )
    speech_s = total_length(speech)
    cover = Cover(speech)
    nods = [t for t in nod_times(events) if t in cover]
    nod_rate = per_minute(len(nods), speech_s) if speech else None
    cards.append(
        _card(
            "Nods per minute of participant speech",
            None if nod_rate is None else f"{nod_rate:.1f} /min",
            f"{len(nods)} nods in {speech_s:.1f} s of participant speech",
            _na("participant speech"),
        )
    )
    no_geo = _geometry_gap(geo, has_tracker)
    for name, during, outside, phase, nobody in (
        ("Mutual gaze while speaking", talk, (), "the character speaks", "character speech"),
        (
            "Mutual gaze while listening",
            speech,
            talk,
            "the participant speaks, the character is silent",
            "participant speech",
        ),
    ):
        share = mutual_gaze_share(geo, during, outside=outside)
        if no_geo is not None:
            missing = _na(no_geo)
        elif not during:
            missing = _na(nobody)
        else:
            missing = _na(f"tracked sample while {phase}")
        cards.append(
            _card(
                name,
                _share_text(share),
                f"{phase}; gaze within {MUTUAL_THRESHOLD_DEG:.0f}° of the participant's head",
                missing,
            )
        )
    reactions = spread(reaction_times(events, intervals=intervals))
    cards.append(
        _card(
            "Reaction time (speech end → next utterance trigger)",
            None
            if reactions is None
            else f"median {reactions.median:.2f} s, IQR {reactions.iqr:.2f} s, n = {reactions.n}",
            "" if reactions is None else f"quartiles {reactions.q1:.2f}–{reactions.q3:.2f} s",
            _na("participant speech end followed by an utterance trigger"),
        )
    )
    for name, values, unit, digits in (
        ("Interpersonal distance", geo.distance_m, " m", 2),
        ("Facing error", geo.facing_error_deg, "°", 1),
    ):
        known = [v for v in values if v is not None]
        middle = spread(known)
        cards.append(
            _card(
                name,
                None if middle is None else f"median {middle.median:.{digits}f}{unit}",
                "" if not known else f"range {min(known):.{digits}f}–{max(known):.{digits}f}{unit}",
                _na(no_geo or "tracker"),
            )
        )
    triggers = [e for e in events if e.type == "utterance_trigger"]
    cards.append(
        _card(
            "Utterances triggered",
            f"{len(triggers)}",
            f"{len(talk)} stretches of character speech, {total_length(talk):.1f} s; "
            f"{len(speech)} of participant speech, {speech_s:.1f} s",
            _na("utterance"),
        )
    )
    return (
        '<section id="numbers"><h2>Counts and rates</h2>'
        f'<div class="cards">{"".join(cards)}</div></section>'
    )


def _timeline_data(
    events: Sequence[Event],
    intervals: Sequence[Interval],
    length: float,
    speech: Sequence[Span],
) -> TimelineData:
    utterances = [
        (Span(r.onset, r.onset + r.duration), str(r.fields.get("id", "?")))
        for r in intervals
        if r.trial_type == "utterance"
    ]
    clips = [
        (Span(r.onset, r.onset + r.duration), str(r.fields.get("clip", "?")))
        for r in intervals
        if r.trial_type == "clip"
    ]
    operator = [
        (float(e.t), e.type)
        for e in events
        if e.source is Source.OPERATOR and e.type not in _SPEECH_PARTS
    ]
    automatic = [
        (float(e.t), e.type)
        for e in events
        if e.source is Source.AUTO and e.type not in _STEP_TYPES and e.type not in _SPEECH_PARTS
    ]
    return TimelineData(
        length=length,
        operator=operator,
        utterances=utterances,
        participant=speech,
        gaze=steps(events, "gaze", "target", length),
        posture=steps(events, "posture_shift", "posture", length),
        clips=clips,
        automatic=automatic,
    )


def _operator_table(events: Sequence[Event]) -> str:
    rows = [e for e in events if e.source is Source.OPERATOR]
    if not rows:
        return (
            '<section id="operator"><h2>Operator actions</h2>'
            f'<p class="na">{_na("operator actions")}</p></section>'
        )
    shown = rows[:MAX_OPERATOR_ROWS]
    body = "".join(
        f"<tr><td>{e.t:.2f}</td><td>{_e(e.type)}</td><td>{_e(_describe(e))}</td></tr>"
        for e in shown
    )
    more = ""
    if len(rows) > len(shown):
        more = f"<p>… and {len(rows) - len(shown)} more (see events.jsonl or woz-app export).</p>"
    return (
        '<section id="operator"><h2>Operator actions</h2>'
        f"<table><tr><th>t (s)</th><th>event</th><th>fields</th></tr>{body}</table>{more}"
        "</section>"
    )


_DEFINITIONS: Final = f"""
<section id="definitions"><h2>Definitions</h2><ul>
<li><b>Times</b> are session seconds (monotonic, from the session's start).</li>
<li><b>Participant speech</b>: from a <code>participant_speaking</code> true to the next false
(an open one lasts to the session's end). <b>Character speech</b>: <code>utterance_start</code>
(audio onset heard) to its <code>utterance_end</code>, overlaps merged.</li>
<li><b>Blinks per minute</b>: <code>blink</code> events per minute of session (a double blink
counts once).</li>
<li><b>Nods</b>: <code>nod</code> events and <code>gesture</code> events whose clip name contains
“nod”; per minute of participant speech, counting the nods during it.</li>
<li><b>Reaction time</b>: from the end of a participant's speech to the wizard's next
<code>utterance_trigger</code>, if it comes before the participant speaks again; median,
interquartile range (inclusive quartiles) and n, the number of answered speech ends.</li>
<li><b>Interpersonal distance</b>: horizontal (x–z) distance from the character's root to the
participant's head (the newest tracker sample at or before each 10 Hz
<code>character_state</code>).</li>
<li><b>Facing error</b>: the angle (0–180°) in the horizontal plane between the character's
facing (sin h, 0, cos h) and the direction from its root to the participant's head.</li>
<li><b>Mutual gaze</b>: the participant's eyes are not tracked, so a sample counts as mutual
gaze when the character's logged gaze direction lies within {MUTUAL_THRESHOLD_DEG:.0f}° of the
line from its eyes (1.6 m above the root, 5 cm in front) to the participant's tracked head;
the participant is assumed to look back. <i>While speaking</i>: samples during character
speech; <i>while listening</i>: during participant speech while the character is silent.</li>
</ul></section>
"""


def render_report(
    session: LoadedSession,
    *,
    tracker: Table | None = None,
    progress: Callable[[str], None] | None = None,
) -> str:
    """Return the report page of ``session`` as HTML text.

    Parameters
    ----------
    session
        The loaded session folder.
    tracker
        Its ``tracker`` stream table, or ``None`` when it has none (the geometry and gaze
        measures then read "n/a — no tracker in this session").
    progress
        Called with a short label before each slow step (drawing a figure).
    """
    say = progress if progress is not None else (lambda _label: None)
    events = session.all_events
    length = session_length(events, session.metadata.get("duration_s"))
    intervals = pair_events(events)
    speech = participant_speech(events, intervals=intervals)
    talk = character_speech(events, intervals=intervals)
    geo = geometry(events, tracker)
    title = f"Session {session.metadata.get('session', session.folder.name)}"
    say("timeline")
    timeline = _image(timeline_png(_timeline_data(events, intervals, length, speech)), "timeline")
    if geo.known:
        say("distance and facing")
        plots = _image(
            geometry_png(geo, length, character_speech=talk, participant_speech=speech),
            "distance and facing error over time",
        )
    else:
        what = "tracker" if tracker is None else "character_state with a tracked head"
        plots = f'<p class="na">{_e(_na(what))}</p>'
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(title)}</title><style>{_STYLE}</style></head><body>\n"
        f"<h1>{_e(title)}</h1>"
        f'<p class="meta">woz-app session report · {_e(session.folder.name)}</p>\n'
        f"{_summary(session, length)}\n"
        f"{_numbers(events, intervals, length, geo, tracker is not None, speech, talk)}\n"
        '<section id="timeline"><h2>Timeline</h2>'
        f"{timeline}</section>\n"
        '<section id="geometry"><h2>Distance and facing error</h2>'
        f"{plots}</section>\n"
        f"{_operator_table(events)}\n"
        f"{_DEFINITIONS}\n"
        "</body></html>\n"
    )
