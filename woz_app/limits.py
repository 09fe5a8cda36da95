"""Resource limits on every input: one policy, in one place.

Every reader of a file, packet or device checks sizes, counts and nesting depth against a
:class:`Limits` *before* it allocates, so a small hostile file cannot exhaust memory or time.
A limit that is hit raises :class:`~woz_app.errors.InputLimitError`, whose message names the
file, the limit and how to raise it.

The limits in force are :func:`current_limits`: :data:`DEFAULT_LIMITS` unless a caller has
entered :func:`use_limits`.  The ``woz-app`` command enters it with the limits of the
environment variable ``WOZ_APP_LIMITS`` (:meth:`Limits.from_environ`), a comma-separated list
of ``name=value`` pairs, for example::

    WOZ_APP_LIMITS="max_model_mb=2048,bvh_max_frames=2000000" woz-app inspect big.glb
    WOZ_APP_LIMITS="allow_outside_files=1" woz-app --character my_character/

The current limits live in a :class:`contextvars.ContextVar`: a new thread starts with the
defaults (threads do not inherit a context), so code that loads files on a worker thread passes
the limits it was given or enters :func:`use_limits` itself.

>>> current_limits().max_xml_depth
64
>>> with use_limits(Limits.from_text("max_xml_depth=200")):
...     current_limits().max_xml_depth
200
>>> Limits.from_text("max_xml_depht=3")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
woz_app.errors.InputLimitError: ...unknown limit 'max_xml_depht' (did you mean 'max_xml_depth'?)
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import difflib
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from woz_app.errors import InputLimitError

__all__ = [
    "DEFAULT_LIMITS",
    "ENVIRONMENT_VARIABLE",
    "Limits",
    "current_limits",
    "use_limits",
]

ENVIRONMENT_VARIABLE = "WOZ_APP_LIMITS"
"""The environment variable the ``woz-app`` command reads its limits from."""

_MB = 1024 * 1024


@dataclass(frozen=True, slots=True)
class Limits:
    """The resource limits applied to every input.

    Sizes ending in ``_mb`` are mebibytes; counts are whole numbers; depths count nesting
    levels (the root is level 1).  Every field can be raised with ``WOZ_APP_LIMITS``.
    """

    allow_outside_files: bool = False
    """Let a character, behaviour or library read files outside its own folder."""

    max_model_mb: float = 512.0
    """A glTF/GLB/VRM/VRMA file, or one external buffer or image it names."""
    max_text_mb: float = 32.0
    """A text file: behaviour XML, character.toml, clip JSON, utterances.toml, session.json."""
    max_motion_mb: float = 256.0
    """A BVH motion file."""
    max_audio_mb: float = 512.0
    """An audio file of an utterance library."""
    max_event_line_kb: float = 1024.0
    """One line of a session's ``events.jsonl``, or one event (an OSC packet, a marker)."""
    max_log_mb: float = 2048.0
    """A session's ``events.jsonl`` (or its fallback file) read back whole."""
    max_stream_mb: float = 256.0
    """A session's high-rate stream (``tracker.tsv``, ``mic.tsv``) read back whole (replay)."""

    max_json_depth: int = 64
    """Nesting depth of a JSON document (glTF, clip JSON, an event line)."""
    max_json_containers: int = 5_000_000
    """Objects and arrays (tables) in one glTF JSON, clip JSON or character.toml document."""
    max_toml_depth: int = 32
    """Nesting depth of a TOML document."""
    max_xml_depth: int = 64
    """Nesting depth of the elements of a behaviour file."""
    max_xml_elements: int = 100_000
    """Elements in one behaviour file."""
    max_motion_nodes: int = 100_000
    """Motion nodes a behaviour builds, counted after every ``<Use>`` is expanded."""
    max_analysis_frames: int = 5_000
    """Frames a behaviour's MotionGraph or PCA samples its clips into (all clips, at its rate)."""
    max_utterances: int = 10_000
    """Utterances of one utterance library (``utterances.toml``)."""
    max_scenario_entries: int = 200_000
    """Entries of one ``woz-app simulate`` scenario file, all its lists together."""

    max_nodes: int = 100_000
    """Nodes, meshes, accessors or other array entries of one glTF file."""
    max_vertices: int = 5_000_000
    """Vertices of one character (all primitives together)."""
    max_array_mb: float = 1024.0
    """The decoded size of one array read from a file (an accessor, a clip's samples)."""
    max_model_arrays_mb: float = 2048.0
    """All a model file makes the loader hold: every accessor read, every external file."""
    max_image_pixels: int = 67_108_864
    """Pixels of one texture image (8192 × 8192)."""
    max_spring_joints: int = 4096
    """VRM spring bone joints, colliders and groups of one model, all together (over it: none)."""
    max_node_constraints: int = 1024
    """VRM node constraints (``VRMC_node_constraint``) of one model (over it: none, a warning)."""

    bvh_max_frames: int = 1_000_000
    """Frames of one BVH motion."""
    bvh_max_channels: int = 4096
    """Channels of one BVH skeleton."""
    bvh_max_joints: int = 1024
    """Joints of one BVH skeleton (End Sites not counted)."""
    max_clip_keys: int = 10_000_000
    """Keys of one clip, all channels together."""
    max_track_cues: int = 1_000_000
    """Words, phones or viseme cues of one lip-sync track (a viseme track or a Rhubarb file)."""
    max_duration_s: float = 86_400.0
    """Any time or duration in an input file, in seconds (a day)."""
    max_coordinate: float = 1e6
    """The magnitude of any position, translation or matrix entry in an input file."""

    def bytes_limit(self, name: str) -> int:
        """Return the size limit ``name`` (a ``max_*_mb`` or ``*_kb`` field) in bytes."""
        value = float(getattr(self, name))
        scale = 1024 if name.endswith("_kb") else _MB
        return int(value * scale)

    def exceeded_message(self, what: str, name: str) -> str:
        """Return ``"<what>, more than the limit <name>=<value>; raise it with …"``.

        ``what`` says what the input has (``"big.bvh:12: 'Frames: 300000000'"``); every
        limit error of the program is worded through this one sentence.
        """
        return f"{what}, more than the limit {name}={getattr(self, name)}; " + self.how_to_raise(
            name
        )

    def exceeded(self, what: str, name: str) -> InputLimitError:
        """Return the :class:`InputLimitError` of :meth:`exceeded_message`."""
        return InputLimitError(self.exceeded_message(what, name))

    @staticmethod
    def how_to_raise(name: str) -> str:
        """Return the sentence an error gives on how to raise the limit ``name``."""
        if name == "allow_outside_files":
            return f"set {ENVIRONMENT_VARIABLE}=allow_outside_files=1 to allow it"
        return f"raise it with {ENVIRONMENT_VARIABLE}={name}=…"

    @classmethod
    def from_text(cls, text: str, base: Limits | None = None) -> Limits:
        """Return ``base`` (default: the defaults) with the ``name=value,…`` pairs of ``text``.

        Raises
        ------
        InputLimitError
            An unknown name, a pair without ``=``, or a value that is not a positive finite
            number (a boolean for ``allow_outside_files``).
        """
        limits = base if base is not None else DEFAULT_LIMITS
        fields = {f.name: f for f in dataclasses.fields(cls)}
        changes: dict[str, object] = {}
        for raw in text.split(","):
            item = raw.strip()
            if not item:
                continue
            name, sep, value = (part.strip() for part in item.partition("="))
            if not sep:
                raise InputLimitError(f"{ENVIRONMENT_VARIABLE}: '{item}' is not name=value")
            if name not in fields:
                close = difflib.get_close_matches(name, fields, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise InputLimitError(f"{ENVIRONMENT_VARIABLE}: unknown limit '{name}'{hint}")
            changes[name] = _parse_value(name, value, getattr(limits, name))
        return dataclasses.replace(limits, **changes)  # type: ignore[arg-type]

    @classmethod
    def from_environ(cls, environ: Mapping[str, str]) -> Limits:
        """Return the limits that ``environ[WOZ_APP_LIMITS]`` sets (the defaults without it)."""
        return cls.from_text(environ.get(ENVIRONMENT_VARIABLE, ""))


def _parse_value(name: str, value: str, current: object) -> object:
    if isinstance(current, bool):
        lowered = value.lower()
        if lowered in ("1", "true", "yes"):
            return True
        if lowered in ("0", "false", "no"):
            return False
        raise InputLimitError(f"{ENVIRONMENT_VARIABLE}: {name} takes 1 or 0, not '{value}'")
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not math.isfinite(number) or number <= 0:
        raise InputLimitError(
            f"{ENVIRONMENT_VARIABLE}: {name} takes a positive number, not '{value}'"
        )
    if isinstance(current, int):
        if number != int(number):
            raise InputLimitError(
                f"{ENVIRONMENT_VARIABLE}: {name} takes a whole number, not '{value}'"
            )
        return int(number)
    return number


DEFAULT_LIMITS = Limits()
"""The limits in force unless :func:`use_limits` says otherwise."""

_CURRENT: contextvars.ContextVar[Limits] = contextvars.ContextVar(
    "woz_app_limits", default=DEFAULT_LIMITS
)


def current_limits() -> Limits:
    """Return the limits in force in this context (thread)."""
    return _CURRENT.get()


@contextlib.contextmanager
def use_limits(limits: Limits) -> Iterator[Limits]:
    """Apply ``limits`` to every reader called inside the ``with`` block (this thread only)."""
    token = _CURRENT.set(limits)
    try:
        yield limits
    finally:
        _CURRENT.reset(token)
