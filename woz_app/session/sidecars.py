"""The JSON sidecars of the BIDS export: what every column of the events and streams means.

:func:`events_sidecar` describes each column of ``*_events.tsv`` (``LongName``,
``Description``, ``Units`` where the field's name or the design says them, ``Levels`` of
``trial_type`` and ``source``); the descriptions of the fields the desk logs (DESIGN §7) are
in :data:`FIELDS`, other fields get a generic one naming the event types that carry them.
:func:`physio_sidecar` gives a stream's ``SamplingFrequency``, ``StartTime``, ``Columns``
and a description and unit per column.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

from woz_app.session.events import JsonValue
from woz_app.session.tables import Cell, Table

__all__ = ["FIELDS", "events_sidecar", "physio_sidecar"]

_UNITS: Final = {"_s": "s", "_ms": "ms", "_deg": "deg", "_m": "m", "_db": "dB"}

FIELDS: Final[dict[str, tuple[str, str]]] = {
    "id": ("Utterance ID", "The utterance's ID in the utterance library."),
    "text": ("Text", "The utterance's text, or the operator's marker note."),
    "category": ("Utterance category", "The utterance's category in the library."),
    "mode": ("Play mode", "queue or interrupt: how the operator's trigger was played."),
    "queued": ("Queued", "true when the utterance waited for another to finish."),
    "free_text": ("Free text", "true for a sentence the operator typed (synthesised)."),
    "audio_s": ("Audio length", "Length of the utterance's audio."),
    "latency_ms": ("Latency", "From the operator's trigger to the audio onset heard."),
    "reason": ("Reason", "Why it ended (finished, interrupted …) or why the session ended."),
    "played_s": ("Played", "How much of the audio was heard."),
    "by": ("Interrupted by", "What interrupted the utterance (the next utterance's ID …)."),
    "clip": ("Clip", "The name of the animation clip."),
    "utterance": ("Utterance", "The ID of the utterance this belongs to."),
    "name": ("Name", "The parameter's, expression's or event's name."),
    "value": ("Value", "The value the parameter was set to."),
    "weight": ("Weight", "Strength of the expression or smile, 0 to 1."),
    "attack": ("Attack", "Rise time of the expression."),
    "release": ("Release", "Fall time of the expression."),
    "duration_s": ("Duration field", "The event's own duration as logged."),
    "double": ("Double blink", "true for a double blink."),
    "cause": ("Cause", "What triggered the behaviour (random, gaze_shift, pause …)."),
    "target": ("Gaze target", "participant, away, ahead or another target."),
    "amplitude_deg": ("Gaze amplitude", "Size of the gaze shift away from the target."),
    "direction_deg": ("Gaze direction", "Direction of the gaze shift in the image plane."),
    "posture": ("Posture", "The posture the character shifted to."),
    "direction": ("Step direction", "forward, back, turn_left or turn_right."),
    "distance_m": ("Distance", "Distance to the participant when the step was decided."),
    "angle_deg": ("Angle", "Participant's bearing when the step was decided."),
    "step_m": ("Step length", "Length of the step."),
    "turn_deg": ("Turn", "Angle of the turn."),
    "speaking": ("Participant speaking", "The microphone detector's state."),
    "delay_s": ("Detector delay", "How long the detector took to be sure."),
    "count": ("Count", "How many shifts the detector has seen."),
    "message": ("Message", "The error or warning text."),
    "where": ("Where", "The part of the program the error or warning concerns."),
    "participant": ("Participant", "The participant's ID as entered."),
}
"""``LongName`` and ``Description`` of the event fields the program logs."""

_TRIAL_TYPES: Final = {
    "utterance": "The character's utterance, heard from utterance_start to utterance_end.",
    "clip": "An animation clip played by the operator, from clip_start to its end or stop.",
    "participant_speaking": "The participant speaking (microphone detector on to off).",
}


def _units(name: str) -> str | None:
    return next((u for suffix, u in _UNITS.items() if name.endswith(suffix)), None)


def events_sidecar(
    columns: Sequence[str], fields: Sequence[str], rows: Sequence[Sequence[Cell]], fixed: int
) -> dict[str, JsonValue]:
    """Return the ``_events.json`` sidecar for an events table.

    ``columns`` and ``rows`` are the table (``onset``, ``duration``, ``trial_type``,
    ``source``, ``ended_by`` first), ``fields[k]`` the event field of column ``k`` and
    ``fixed`` the number of leading columns that are not fields.
    """
    trial_types = list(dict.fromkeys(str(r[2]) for r in rows))
    sources = list(dict.fromkeys(str(r[3]) for r in rows))
    types_of: dict[int, list[str]] = {}
    for row in rows:
        for k in range(fixed, len(columns)):
            if row[k] is not None:
                names = types_of.setdefault(k, [])
                if str(row[2]) not in names:
                    names.append(str(row[2]))
    sidecar: dict[str, JsonValue] = {
        "onset": {
            "LongName": "Onset",
            "Description": "Session seconds (monotonic clock, 0 at session start) of the "
            "start of the interval or of the point event.",
            "Units": "s",
        },
        "duration": {
            "LongName": "Duration",
            "Description": "Seconds from onset to the event that ended the interval "
            "(ended_by); a start that never ended lasts until the session_end event, or, when "
            "the log has none (a crash), until the latest time in the log. 0 for a point "
            "event, or its duration_s field when it has one.",
            "Units": "s",
        },
        "trial_type": {
            "LongName": "Event type",
            "Description": "The interval's kind, or for a point event the event type of the "
            "session log (events.jsonl).",
            "Levels": {
                t: _TRIAL_TYPES.get(t, f"The session log's {t} event.") for t in trial_types
            },
        },
        "source": {
            "LongName": "Source",
            "Description": "Who caused the event.",
            "Levels": {
                s: {
                    "operator": "the wizard at the desk",
                    "auto": "an automatic behaviour of the character",
                    "input": "a sensor (tracker, microphone)",
                    "system": "the program (session start and end, errors)",
                }.get(s, s)
                for s in sources
            },
        },
        "ended_by": {
            "LongName": "Ended by",
            "Description": "The event type that ended the interval (utterance_end, "
            "utterance_interrupt when no utterance_end followed, clip_end, clip_stop, the next "
            "clip_start, participant_speaking), session_end or log_end for a start that never "
            "ended (see duration), n/a for a point event.",
        },
    }
    for k in range(fixed, len(columns)):
        name = fields[k]
        base = name[4:] if name.startswith("end_") and name[4:] in FIELDS else name
        long_name, text = FIELDS.get(base, (name, f"The field {name!r} of the logged event."))
        if base != name:
            long_name, text = f"{long_name} at the end", f"{text} (from the ending event)"
        owners = ", ".join(types_of.get(k, []))
        entry: dict[str, JsonValue] = {
            "LongName": long_name,
            "Description": f"{text} Present for: {owners}. Text is escaped (\\t, \\n, \\r, "
            "\\\\, \\uXXXX); lists and objects are JSON; n/a: missing or empty.",
        }
        unit = _units(base)
        if unit is not None:
            entry["Units"] = unit
        sidecar[columns[k]] = entry
    return sidecar


_STREAM_UNITS: Final[dict[str, dict[str, tuple[str, str | None]]]] = {
    "tracker": {
        "t": ("Session time of the sample's arrival.", "s"),
        "x": ("Participant head position, scene x.", "m"),
        "y": ("Participant head position, scene y (up).", "m"),
        "z": ("Participant head position, scene z.", "m"),
        "qx": ("Head orientation quaternion x (n/a: not tracked).", None),
        "qy": ("Head orientation quaternion y.", None),
        "qz": ("Head orientation quaternion z.", None),
        "qw": ("Head orientation quaternion w.", None),
    },
    "mic": {
        "t": ("Session time of the microphone block.", "s"),
        "level_db": ("Block level.", "dBFS"),
        "voice": ("1 when the voice detector heard voice in the block.", None),
        "speaking": ("1 while the speaking detector (with hysteresis) says speaking.", None),
        "noise_floor_db": ("The detector's adaptive noise floor.", "dBFS"),
    },
    "character": {
        "t": ("Session time of the tick (k/10 s).", "s"),
        "root_x": ("Character root position, scene x.", "m"),
        "root_y": ("Character root position, scene y (up).", "m"),
        "root_z": ("Character root position, scene z.", "m"),
        "heading_deg": ("Heading about +Y, 0 = facing +Z.", "deg"),
        "facing_x": ("Facing direction (sin h, 0, cos h), x.", None),
        "facing_y": ("Facing direction, y.", None),
        "facing_z": ("Facing direction, z.", None),
        "gaze_x": ("Unit look direction of the eyes in scene space, x.", None),
        "gaze_y": ("Unit look direction of the eyes, y.", None),
        "gaze_z": ("Unit look direction of the eyes, z.", None),
    },
}


_STREAM_TEXT: Final = {
    "tracker": "The participant's head from the tracker (tracker.tsv), every accepted sample, "
    "stamped with the session clock on arrival (not strictly regular).",
    "mic": "The microphone's level and speaking detector per audio block (mic.tsv), stamped "
    "with the session clock on arrival (not strictly regular).",
    "frames": "The participant window's presented frames (frames.tsv), one row per swap.",
    "character": "The character's state (character_state events) evaluated from the motion "
    "tree at exact ticks of the session clock.",
}


def physio_sidecar(name: str, table: Table, column: str, rate: float) -> dict[str, JsonValue]:
    """Return the ``_physio.json`` sidecar of stream ``name`` (time column ``column``, Hz)."""
    first = table[column][0]
    sidecar: dict[str, JsonValue] = {
        "SamplingFrequency": rate,
        "StartTime": float(first) if isinstance(first, int | float) else 0.0,
        "Columns": list(table),
        "Description": _STREAM_TEXT.get(name, f"The session's {name} stream ({name}.tsv).")
        + f" SamplingFrequency is the median rate; the column {column} holds each sample's "
        "own session time (s), on the clock of the events' onsets.",
    }
    known = _STREAM_UNITS.get(name, {})
    for column in table:
        text, unit = known.get(column, (f"The column {column!r} of the stream.", None))
        entry: dict[str, JsonValue] = {"Description": text}
        if unit is not None:
            entry["Units"] = unit
        sidecar[column] = entry
    return sidecar
